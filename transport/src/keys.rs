//! Key expressions. Everything lives under a run prefix (default `plato`), so several runs can
//! share a router:
//!
//! | key | kind | from → to | payload |
//! |---|---|---|---|
//! | `P/automaton/ldba` | queryable | any client → automaton service | [`proto::wire::AutomatonRequest`] (JSON or envelope) → LDBA |
//! | `P/automaton/sequences` | queryable | any client → automaton service | request with `state` → sequences |
//! | `P/weights` | pub/sub | learner → actors | envelope: [`proto::wire::Weights`] |
//! | `P/weights/latest` | queryable | actor → learner | empty → the latest weights |
//! | `P/trajectories/ACTOR` | pub/sub | actor → learner | envelope: [`proto::TrajectoryBatch`] |
//! | `P/actors/ACTOR` | liveliness | actor | token while the actor runs |
//! | `P/learner` | liveliness | learner | token while the learner runs |
//! | `P/automaton` | liveliness | automaton service | token while it serves |
//!
//! JSON clients use `P/automaton/ldba` and `P/automaton/sequences` with the default prefix,
//! i.e. `plato/automaton/ldba` and `plato/automaton/sequences`.

pub const DEFAULT_PREFIX: &str = "plato";

/// The key expressions of one run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Keys {
    prefix: String,
}

impl Keys {
    pub fn new(prefix: &str) -> Self {
        let prefix = prefix.trim_matches('/');
        Keys {
            prefix: if prefix.is_empty() {
                DEFAULT_PREFIX.to_string()
            } else {
                prefix.to_string()
            },
        }
    }

    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    pub fn ldba(&self) -> String {
        format!("{}/automaton/ldba", self.prefix)
    }

    pub fn sequences(&self) -> String {
        format!("{}/automaton/sequences", self.prefix)
    }

    pub fn automaton_alive(&self) -> String {
        format!("{}/automaton", self.prefix)
    }

    pub fn weights(&self) -> String {
        format!("{}/weights", self.prefix)
    }

    pub fn weights_latest(&self) -> String {
        format!("{}/weights/latest", self.prefix)
    }

    pub fn trajectories(&self, actor: u32) -> String {
        format!("{}/trajectories/{actor}", self.prefix)
    }

    pub fn all_trajectories(&self) -> String {
        format!("{}/trajectories/*", self.prefix)
    }

    pub fn actor_alive(&self, actor: u32) -> String {
        format!("{}/actors/{actor}", self.prefix)
    }

    pub fn all_actors(&self) -> String {
        format!("{}/actors/*", self.prefix)
    }

    pub fn learner_alive(&self) -> String {
        format!("{}/learner", self.prefix)
    }

    /// The actor id at the end of an actor or trajectory key.
    pub fn actor_of(key: &str) -> Option<u32> {
        key.rsplit('/').next()?.parse().ok()
    }
}

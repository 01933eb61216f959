//! Tasks: what an episode asks of the agent, how it progresses, and what it pays.
//!
//! - [`program`]: Boolean formulae compiled to postfix programs over a truth vector;
//! - [`sequence`]: reach-avoid and reach-stay sequence tasks (training rewards);
//! - [`ltl`]: LTL formula tasks tracked through their LDBA (evaluation);
//! - [`templates`]: the paper's evaluation templates (`data/formulas.toml`) and their
//!   instantiation on an environment reset.
//!
//! A [`Task`] fixes the order of its propositions ([`Task::propositions`]); the environment
//! compiles them once per episode and fills a truth vector in that order on every step.

pub mod ltl;
pub mod program;
pub mod sequence;
pub mod templates;

use proto::Proposition;
use serde::{Deserialize, Serialize};

pub use ltl::LtlTask;
pub use program::Program;
pub use sequence::{SequenceSpec, SequenceTask};
pub use templates::{Instance, SpecKind, TaskError, Template, instantiate, template, templates};

/// Where an episode stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Running,
    /// The task is met (last reach, finite specification accepted).
    Success,
    /// An avoid was met, the automaton entered its sink, or the agent left the world.
    Violation,
    /// The environment produced an assignment its own alphabet constraints exclude (a bug in
    /// the constraints); the episode is abandoned with reward 0.
    Invalid,
}

/// The result of one step (simulator or ε) for the task.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    pub reward: f32,
    pub status: Status,
    /// Whether what the policy conditions on changed (next sequence step, new LDBA state).
    pub changed: bool,
}

impl Progress {
    pub fn running(changed: bool) -> Progress {
        Progress {
            reward: 0.0,
            status: Status::Running,
            changed,
        }
    }

    pub fn done(reward: f32, status: Status) -> Progress {
        Progress {
            reward,
            status,
            changed: true,
        }
    }

    pub fn is_done(&self) -> bool {
        self.status != Status::Running
    }
}

/// The progress tracker of a task.
#[derive(Clone, Debug)]
pub enum Tracker {
    Sequence(SequenceTask),
    Ltl(Box<LtlTask>),
}

/// A task for one episode.
#[derive(Clone, Debug)]
pub struct Task {
    pub tracker: Tracker,
    /// The curriculum stage that sampled it (0-based), if any.
    pub stage: Option<usize>,
}

impl Task {
    pub fn sequence(spec: SequenceSpec, stage: Option<usize>) -> Task {
        Task {
            tracker: Tracker::Sequence(SequenceTask::new(spec)),
            stage,
        }
    }

    pub fn ltl(task: LtlTask) -> Task {
        Task {
            tracker: Tracker::Ltl(Box::new(task)),
            stage: None,
        }
    }

    /// The propositions, in truth-vector order.
    pub fn propositions(&self) -> &[Proposition] {
        match &self.tracker {
            Tracker::Sequence(t) => t.propositions(),
            Tracker::Ltl(t) => t.propositions(),
        }
    }

    /// One simulator step with assignment `truth`.
    #[inline]
    pub fn step(&mut self, truth: &[bool]) -> Progress {
        match &mut self.tracker {
            Tracker::Sequence(t) => t.step(truth),
            Tracker::Ltl(t) => t.step(truth),
        }
    }

    /// The ε-action on the current assignment `truth` (a no-op where not allowed).
    pub fn epsilon(&mut self, truth: &[bool]) -> Progress {
        match &mut self.tracker {
            Tracker::Sequence(t) => t.epsilon(truth),
            Tracker::Ltl(t) => t.epsilon(),
        }
    }

    /// Whether the ε-action is allowed on the current assignment.
    pub fn epsilon_allowed(&self, truth: &[bool]) -> bool {
        match &self.tracker {
            Tracker::Sequence(t) => t.epsilon_allowed(truth),
            Tracker::Ltl(t) => t.epsilon_allowed(),
        }
    }

    /// A one-line description: the remaining sequence, or the formula and automaton state.
    pub fn describe(&self) -> String {
        match &self.tracker {
            Tracker::Sequence(t) => {
                let mut s = proto::Sequence::new(t.remaining().to_vec()).to_string();
                if t.spec().repeat_last > 1 {
                    s.push_str(&format!(" stay {}", t.spec().repeat_last));
                }
                s
            }
            Tracker::Ltl(t) => format!("{} @q{}", t.ldba().formula, t.state()),
        }
    }

    pub fn as_sequence(&self) -> Option<&SequenceTask> {
        match &self.tracker {
            Tracker::Sequence(t) => Some(t),
            Tracker::Ltl(_) => None,
        }
    }

    pub fn as_ltl(&self) -> Option<&LtlTask> {
        match &self.tracker {
            Tracker::Ltl(t) => Some(t),
            Tracker::Sequence(_) => None,
        }
    }

    pub fn as_ltl_mut(&mut self) -> Option<&mut LtlTask> {
        match &mut self.tracker {
            Tracker::Ltl(t) => Some(t),
            Tracker::Sequence(_) => None,
        }
    }
}

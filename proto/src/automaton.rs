//! The automaton service's reply schema: automata and reach-avoid sequences as the CLI prints
//! them and the query service answers, in JSON for any client and bincode for Rust clients.
//! Field names are a contract with outside clients: add fields, never rename.

use serde::{Deserialize, Serialize};

use crate::{BoolFormula, Constraint, ReachAvoid};

/// Which part of the automaton a state belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Component {
    /// The deterministic af-part, before any ε-jump.
    Initial,
    /// The deterministic part that checks a guess (or the whole automaton, for the portfolio).
    Accepting,
    /// The rejecting sink.
    Sink,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct StateJson {
    pub id: usize,
    pub component: Component,
    /// What the state still has to satisfy.
    pub description: String,
    /// On an accepting cycle.
    pub accepting_scc: bool,
    pub sink: bool,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct EdgeJson {
    pub from: usize,
    pub to: usize,
    /// A Boolean formula over the atoms (impossible assignments as don't-cares).
    pub label: BoolFormula,
    pub accepting: bool,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct EpsilonJson {
    pub from: usize,
    pub to: usize,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct StatsJson {
    /// All states, the sink included.
    pub states: usize,
    /// States without the sink (the count Owl and Rabinizer report).
    pub live_states: usize,
    /// Letter edges not into the sink.
    pub live_edges: usize,
    pub epsilon: usize,
}

/// A reach-avoid sequence with the automaton path it follows.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SequenceJson {
    pub steps: Vec<ReachAvoid>,
    /// States visited; `path[i]` is where step `i` starts.
    pub path: Vec<usize>,
    /// Step where the unrolled loop begins; null for a finite specification.
    pub loop_start: Option<usize>,
    pub accepting_visits: usize,
    /// Per step: whether it is an ε-jump.
    pub epsilon_steps: Vec<bool>,
}

/// The reply to a sequences query, and the output of `automaton-service sequences`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SequencesJson {
    pub formula: String,
    pub state: usize,
    pub finite: bool,
    pub sequences: Vec<SequenceJson>,
}

/// The reply to an LDBA query, and the output of `automaton-service ldba --format json`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct LdbaJson {
    pub formula: String,
    pub atoms: Vec<crate::Proposition>,
    pub constraints: Vec<Constraint>,
    pub initial: usize,
    pub finite: bool,
    pub deterministic: bool,
    pub states: Vec<StateJson>,
    pub edges: Vec<EdgeJson>,
    pub epsilon: Vec<EpsilonJson>,
    /// Rejecting sinks: states with no path to an accepting cycle (merged into one).
    pub sinks: Vec<usize>,
    /// Reach-avoid sequences from the initial state.
    pub sequences: Vec<SequenceJson>,
    pub stats: StatsJson,
}

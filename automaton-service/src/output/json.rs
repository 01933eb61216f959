//! The JSON schema of automata and sequences, shared by the CLI (`ldba --format json`,
//! `sequences`) and the query service's JSON replies. Field names are a contract with outside
//! clients: add fields, never rename.

use proto::BoolFormula;
use serde::{Deserialize, Serialize};

use crate::automaton::{Component, Ldba};
use crate::constraints::Constraint;
use crate::sequences::{PathSequence, SequenceOptions, Transition, sequences};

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
    pub steps: Vec<proto::ReachAvoid>,
    /// States visited; `path[i]` is where step `i` starts.
    pub path: Vec<usize>,
    /// Step where the unrolled loop begins; null for a finite specification.
    pub loop_start: Option<usize>,
    pub accepting_visits: usize,
    /// Per step: whether it is an ε-jump.
    pub epsilon_steps: Vec<bool>,
}

impl From<&PathSequence> for SequenceJson {
    fn from(s: &PathSequence) -> Self {
        SequenceJson {
            steps: s.sequence.steps.clone(),
            path: s.path.clone(),
            loop_start: s.loop_start,
            accepting_visits: s.accepting_visits,
            epsilon_steps: s
                .transitions
                .iter()
                .map(|t| matches!(t, Transition::Epsilon { .. }))
                .collect(),
        }
    }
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
    pub atoms: Vec<proto::Proposition>,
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

pub fn ldba_json(ldba: &mut Ldba, opts: &SequenceOptions) -> LdbaJson {
    let seqs = sequences(ldba, ldba.initial, opts);
    LdbaJson {
        formula: ldba.formula.clone(),
        atoms: ldba.atoms.clone(),
        constraints: ldba.constraints.clone(),
        initial: ldba.initial,
        finite: ldba.finite,
        deterministic: ldba.num_epsilon() == 0,
        states: ldba
            .states
            .iter()
            .enumerate()
            .map(|(id, s)| StateJson {
                id,
                component: s.component,
                description: s.description.clone(),
                accepting_scc: s.accepting_scc,
                sink: ldba.is_sink(id),
            })
            .collect(),
        edges: ldba
            .states
            .iter()
            .enumerate()
            .flat_map(|(from, s)| {
                s.edges.iter().map(move |e| EdgeJson {
                    from,
                    to: e.to,
                    label: e.formula.clone(),
                    accepting: e.accepting,
                })
            })
            .collect(),
        epsilon: ldba
            .states
            .iter()
            .enumerate()
            .flat_map(|(from, s)| s.epsilon.iter().map(move |&to| EpsilonJson { from, to }))
            .collect(),
        sinks: ldba.sink.into_iter().collect(),
        sequences: seqs.iter().map(SequenceJson::from).collect(),
        stats: StatsJson {
            states: ldba.num_states(),
            live_states: ldba.num_live_states(),
            live_edges: ldba.num_live_edges(),
            epsilon: ldba.num_epsilon(),
        },
    }
}

pub fn sequences_json(ldba: &mut Ldba, state: usize, opts: &SequenceOptions) -> SequencesJson {
    let seqs = sequences(ldba, state, opts);
    SequencesJson {
        formula: ldba.formula.clone(),
        state,
        finite: ldba.finite,
        sequences: seqs.iter().map(SequenceJson::from).collect(),
    }
}

//! The JSON schema of automata and sequences, shared by the CLI (`ldba --format json`,
//! `sequences`) and the query service's JSON replies. Field names are a contract with outside
//! clients: add fields, never rename.

pub use proto::automaton::{
    EdgeJson, EpsilonJson, LdbaJson, SequenceJson, SequencesJson, StateJson, StatsJson,
};

use crate::automaton::Ldba;
use crate::sequences::{PathSequence, SequenceOptions, Transition, sequences};

/// The JSON form of a sequence.
pub fn sequence_json(s: &PathSequence) -> SequenceJson {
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
        sequences: seqs.iter().map(sequence_json).collect(),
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
        sequences: seqs.iter().map(sequence_json).collect(),
    }
}

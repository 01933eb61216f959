//! The reach-avoid sequences of an automaton checked against the automaton itself, from every
//! state and on every allowed assignment:
//! - an assignment satisfies reach_i iff it takes the path's next transition (ε: EPSILON and
//!   the path's next state is an ε-target);
//! - an assignment satisfying avoid_i leaves the path: to the sink or back to an earlier
//!   state, never to the current or the next one.

use automaton_service::sequences::Transition;
use automaton_service::{Ldba, SequenceOptions, sequences};

fn assignments(ldba: &Ldba) -> Vec<Vec<bool>> {
    let n = ldba.atoms.len();
    (0..1u32 << n)
        .map(|m| (0..n).map(|i| m >> i & 1 == 1).collect::<Vec<bool>>())
        .filter(|t| ldba.allowed(t))
        .collect()
}

/// Whether an accepting cycle is reachable from `start` through states outside `blocked`.
fn accepting_cycle_avoiding(ldba: &Ldba, start: usize, blocked: &[usize]) -> bool {
    let n = ldba.num_states();
    let allowed = |q: usize| !blocked.contains(&q);
    let succ = |q: usize| -> Vec<usize> {
        ldba.states[q]
            .edges
            .iter()
            .map(|e| e.to)
            .chain(ldba.epsilon(q).iter().copied())
            .filter(|&t| allowed(t))
            .collect()
    };
    let mut seen = vec![false; n];
    let mut stack = vec![start];
    let mut reach = Vec::new();
    while let Some(q) = stack.pop() {
        if seen[q] || !allowed(q) {
            continue;
        }
        seen[q] = true;
        reach.push(q);
        stack.extend(succ(q));
    }
    // An accepting edge u -> v inside the reachable set lies on a cycle iff v reaches u.
    reach.iter().any(|&u| {
        ldba.states[u]
            .edges
            .iter()
            .filter(|e| e.accepting && seen[e.to])
            .any(|e| {
                let mut seen2 = vec![false; n];
                let mut st = vec![e.to];
                while let Some(q) = st.pop() {
                    if q == u {
                        return true;
                    }
                    if seen2[q] || !allowed(q) {
                        continue;
                    }
                    seen2[q] = true;
                    st.extend(succ(q));
                }
                false
            })
    })
}

/// Checks every sequence from every state of `ldba` (named `name` in failures); returns the
/// number of sequences checked.
pub fn check_sequences(name: &str, ldba: &mut Ldba) -> usize {
    let sigma = assignments(ldba);
    let mut checked = 0;
    for q in 0..ldba.num_states() {
        let seqs = sequences(ldba, q, &SequenceOptions::default());
        if ldba.is_sink(q) {
            assert!(seqs.is_empty());
            continue;
        }
        // Every live state has a way to an accepting cycle.
        assert!(
            !seqs.is_empty() || (ldba.finite && ldba.states[q].accepting_scc),
            "{name}: state {q} has no sequence"
        );
        for s in &seqs {
            assert_eq!(s.path.len(), s.sequence.len() + 1);
            for (i, step) in s.sequence.steps.iter().enumerate() {
                let (from, to) = (s.path[i], s.path[i + 1]);
                match s.transitions[i] {
                    Transition::Letter { edge } => {
                        let e = ldba.states[from].edges[edge].clone();
                        assert_eq!(e.to, to);
                        for t in &sigma {
                            let holds = step.reach.eval(&mut |p| t[ldba.atom_index(p).unwrap()]);
                            assert_eq!(
                                holds,
                                ldba.label_holds(&e, t),
                                "{name} state {from}: reach {} vs edge {}",
                                step.reach,
                                e.formula
                            );
                        }
                    }
                    Transition::Epsilon { to: target } => {
                        assert!(step.reach.is_epsilon());
                        assert_eq!(target, to);
                        assert!(ldba.epsilon(from).contains(&to));
                    }
                }
                for t in &sigma {
                    if step.avoid.eval(&mut |p| t[ldba.atom_index(p).unwrap()]) {
                        let next = ldba.step(from, t).unwrap().next;
                        assert!(
                            next != from && next != to,
                            "{name}: avoid {} keeps the path",
                            step.avoid
                        );
                        assert!(
                            ldba.is_sink(next)
                                || s.path[..i].contains(&next)
                                || !accepting_cycle_avoiding(ldba, next, &s.path[..=i]),
                            "{name}: avoid {} at step {i} of {} (path {:?}) takes {t:?} to {next}",
                            step.avoid,
                            s.sequence,
                            s.path
                        );
                    }
                }
                checked += 1;
            }
        }
    }
    checked
}

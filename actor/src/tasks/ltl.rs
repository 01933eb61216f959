//! Progress of an LTL formula task through its LDBA (evaluation).
//!
//! The truth vector is indexed like [`Ldba::atoms`]. Each simulator step reads one assignment
//! with [`Ldba::step`]:
//! - into the rejecting sink: reward −1, episode over (violation);
//! - an accepting transition: reward +1 and one more accepting visit; a *finite*
//!   specification is then met (episode over, success), an infinite one counts visits to the
//!   step limit (the paper's infinite-horizon metric);
//! - otherwise reward 0.
//!
//! ε-jumps are chosen by the caller (the policy picks a reach-avoid sequence whose first reach
//! is `EPSILON`, and that sequence's path names the target). An ε-action with no valid target
//! is a no-op, as for sequence tasks.

use automaton_service::{Error, Ldba, Options, translate};
use proto::Proposition;

use super::{Progress, Status};
use crate::env::warn_once;

/// Tracks one episode of an LTL task.
#[derive(Clone)]
pub struct LtlTask {
    ldba: Ldba,
    state: usize,
    visits: u32,
    epsilon_target: Option<usize>,
}

impl std::fmt::Debug for LtlTask {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LtlTask")
            .field("formula", &self.ldba.formula)
            .field("state", &self.state)
            .field("visits", &self.visits)
            .finish()
    }
}

impl LtlTask {
    pub fn new(ldba: Ldba) -> LtlTask {
        let state = ldba.initial;
        LtlTask {
            ldba,
            state,
            visits: 0,
            epsilon_target: None,
        }
    }

    /// Translates `formula` under `options` (use the environment's constraints).
    pub fn from_formula(formula: &str, options: &Options) -> Result<LtlTask, Error> {
        Ok(LtlTask::new(translate(formula, options)?))
    }

    pub fn ldba(&self) -> &Ldba {
        &self.ldba
    }

    /// Mutable access, for reach-avoid sequence search (`automaton_service::sequences`).
    pub fn ldba_mut(&mut self) -> &mut Ldba {
        &mut self.ldba
    }

    /// The propositions, in truth-vector order.
    pub fn propositions(&self) -> &[Proposition] {
        &self.ldba.atoms
    }

    /// The current automaton state.
    pub fn state(&self) -> usize {
        self.state
    }

    /// Accepting transitions taken so far.
    pub fn accepting_visits(&self) -> u32 {
        self.visits
    }

    /// Whether the task started in (or has reached) the rejecting sink.
    pub fn in_sink(&self) -> bool {
        self.ldba.is_sink(self.state)
    }

    /// The ε-jumps available now.
    pub fn epsilon_targets(&self) -> &[usize] {
        self.ldba.epsilon(self.state)
    }

    /// Chooses the target of the next ε-action (default: the first available).
    pub fn set_epsilon_target(&mut self, target: Option<usize>) {
        self.epsilon_target = target;
    }

    /// Whether an ε-action would jump.
    pub fn epsilon_allowed(&self) -> bool {
        !self.epsilon_targets().is_empty()
    }

    /// One simulator step with assignment `truth`.
    #[inline]
    pub fn step(&mut self, truth: &[bool]) -> Progress {
        match self.ldba.step(self.state, truth) {
            Ok(s) => {
                let changed = s.next != self.state;
                self.state = s.next;
                if s.sink {
                    return Progress::done(-1.0, Status::Violation);
                }
                if s.accepting {
                    self.visits += 1;
                    if self.ldba.finite {
                        return Progress::done(1.0, Status::Success);
                    }
                    return Progress {
                        reward: 1.0,
                        status: Status::Running,
                        changed,
                    };
                }
                Progress::running(changed)
            }
            Err(_) => {
                warn_once(format!("ltl:outside:{}", self.ldba.formula), || {
                    format!(
                        "the environment produced an assignment outside the alphabet \
                         constraints of '{}'; ending the episode",
                        self.ldba.formula
                    )
                });
                Progress::done(0.0, Status::Invalid)
            }
        }
    }

    /// The ε-action: jumps to the chosen (or first) ε-target without reading an assignment.
    pub fn epsilon(&mut self) -> Progress {
        let targets = self.ldba.epsilon(self.state);
        let target = match self.epsilon_target.take() {
            Some(t) if targets.contains(&t) => Some(t),
            Some(_) => None,
            None => targets.first().copied(),
        };
        match target {
            Some(t) => {
                self.state = t;
                Progress::running(true)
            }
            None => Progress::running(false),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finite_and_sink() {
        let mut t = LtlTask::from_formula("!b U a", &Options::exclusive()).unwrap();
        let ia = t.ldba().atom_index(&Proposition::atom("a")).unwrap();
        let ib = t.ldba().atom_index(&Proposition::atom("b")).unwrap();
        let mut truth = vec![false; 2];
        assert_eq!(t.step(&truth).status, Status::Running);
        truth[ia] = true;
        assert_eq!(t.step(&truth), Progress::done(1.0, Status::Success));
        let mut t = LtlTask::from_formula("!b U a", &Options::exclusive()).unwrap();
        let mut truth = vec![false; 2];
        truth[ib] = true;
        assert_eq!(t.step(&truth), Progress::done(-1.0, Status::Violation));
        assert!(t.in_sink());
    }

    #[test]
    fn infinite_counts_visits_and_epsilon_jumps() {
        let mut t = LtlTask::from_formula("F G a", &Options::default()).unwrap();
        let ia = t.ldba().atom_index(&Proposition::atom("a")).unwrap();
        let mut truth = vec![false; 1];
        assert!(t.epsilon_allowed());
        truth[ia] = true;
        // Without the jump, staying in a is never accepting.
        for _ in 0..3 {
            assert_eq!(t.step(&truth).reward, 0.0);
        }
        assert_eq!(t.epsilon(), Progress::running(true));
        for k in 1..=3 {
            let p = t.step(&truth);
            assert_eq!(p.reward, 1.0);
            assert_eq!(p.status, Status::Running);
            assert_eq!(t.accepting_visits(), k);
        }
        truth[ia] = false;
        assert_eq!(t.step(&truth).status, Status::Violation);
    }
}

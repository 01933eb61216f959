//! Progress and reward of a reach-avoid sequence task (training; the paper's section
//! "Training a Generalist Policy").
//!
//! On each simulator step, with `(β⁺, β⁻)` the current step:
//! - the assignment satisfies `β⁻`: reward −1, episode over (violation). Avoid is checked
//!   before reach, so an assignment satisfying both is a violation;
//! - else it satisfies `β⁺`: the sequence advances; on the last step, reward +1 and the
//!   episode is over (success);
//! - else: reward 0.
//!
//! One assignment advances at most one step: the next step's reach and avoid apply from the
//! next assignment on, as in the automaton the sequences come from.
//!
//! `EPSILON` reaches are met only by the ε-action, which is *allowed* when the current reach is
//! `EPSILON` and the current assignment does not satisfy the next step's avoid (DeepLTL's
//! rule). An allowed ε-action advances the sequence without stepping the simulator (reward 0,
//! or +1 if it was the last step). A disallowed one is a **no-op**: nothing advances, reward 0
//! — DeepLTL masks it so a policy never takes it; here it only costs a time step.
//!
//! **Reach-stay** tasks `((ε, β⁻₀), (p, ¬p))` carry `repeat_last = n`: the last step must be
//! met on `n` consecutive assignments (DeepLTL repeats the last step `n` times). Failing the
//! stay — `¬p` after the ε — is its avoid, hence a violation.

use proto::{Proposition, ReachAvoid, Sequence};
use serde::{Deserialize, Serialize};

use super::program::Program;
use super::{Progress, Status};

/// A sequence task as sampled: the sequence and its stay requirement.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SequenceSpec {
    #[serde(flatten)]
    pub sequence: Sequence,
    /// Consecutive assignments the last step must hold for (0 or 1: once).
    #[serde(default)]
    pub repeat_last: u32,
}

/// Tracks one episode of a sequence task.
#[derive(Clone, Debug)]
pub struct SequenceTask {
    spec: SequenceSpec,
    props: Vec<Proposition>,
    programs: Vec<(Program, Program)>,
    index: usize,
    stayed: u32,
}

impl SequenceTask {
    pub fn new(spec: SequenceSpec) -> SequenceTask {
        let props = spec.sequence.propositions();
        let programs = spec
            .sequence
            .steps
            .iter()
            .map(|s| {
                (
                    Program::compile_for(&s.reach, &props),
                    Program::compile_for(&s.avoid, &props),
                )
            })
            .collect();
        SequenceTask {
            spec,
            props,
            programs,
            index: 0,
            stayed: 0,
        }
    }

    pub fn spec(&self) -> &SequenceSpec {
        &self.spec
    }

    /// The task's propositions: slot `i` of the truth vector is `propositions()[i]`.
    pub fn propositions(&self) -> &[Proposition] {
        &self.props
    }

    /// Index of the current step.
    pub fn index(&self) -> usize {
        self.index
    }

    /// Consecutive assignments the last step has held for so far.
    pub fn stayed(&self) -> u32 {
        self.stayed
    }

    /// The steps still to do, current first (what the policy conditions on).
    pub fn remaining(&self) -> &[ReachAvoid] {
        &self.spec.sequence.steps[self.index.min(self.spec.sequence.steps.len())..]
    }

    fn is_last(&self) -> bool {
        self.index + 1 >= self.programs.len()
    }

    /// Whether the ε-action is allowed on the current assignment.
    pub fn epsilon_allowed(&self, truth: &[bool]) -> bool {
        match self.programs.get(self.index) {
            Some((reach, _)) if reach.is_epsilon() => self
                .programs
                .get(self.index + 1)
                .is_none_or(|(_, next_avoid)| !next_avoid.eval(truth)),
            _ => false,
        }
    }

    /// One simulator step with assignment `truth`.
    #[inline]
    pub fn step(&mut self, truth: &[bool]) -> Progress {
        let Some((reach, avoid)) = self.programs.get(self.index) else {
            // An empty sequence is trivially met.
            return Progress::done(1.0, Status::Success);
        };
        if avoid.eval(truth) {
            return Progress::done(-1.0, Status::Violation);
        }
        if reach.eval(truth) {
            if self.is_last() {
                self.stayed += 1;
                if self.stayed >= self.spec.repeat_last.max(1) {
                    return Progress::done(1.0, Status::Success);
                }
                return Progress::running(false);
            }
            self.index += 1;
            self.stayed = 0;
            return Progress::running(true);
        }
        // Staying must be consecutive.
        self.stayed = 0;
        Progress::running(false)
    }

    /// The ε-action, on the current assignment `truth` (the simulator does not move).
    pub fn epsilon(&mut self, truth: &[bool]) -> Progress {
        if !self.epsilon_allowed(truth) {
            tracing::trace!(
                step = self.index,
                "ε-action not allowed here; treated as a no-op"
            );
            return Progress::running(false);
        }
        if self.is_last() {
            return Progress::done(1.0, Status::Success);
        }
        self.index += 1;
        self.stayed = 0;
        Progress::running(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proto::BoolFormula;

    fn ra(reach: &str, avoid: &str) -> ReachAvoid {
        ReachAvoid {
            reach: BoolFormula::parse(reach).unwrap(),
            avoid: BoolFormula::parse(avoid).unwrap(),
        }
    }

    fn truth(task: &SequenceTask, on: &[&str]) -> Vec<bool> {
        task.propositions()
            .iter()
            .map(|p| on.contains(&p.name.as_str()))
            .collect()
    }

    #[test]
    fn reach_avoid_rewards() {
        let spec = SequenceSpec {
            sequence: Sequence::new(vec![ra("a | b", "c"), ra("d", "false")]),
            repeat_last: 0,
        };
        let mut t = SequenceTask::new(spec.clone());
        let none = truth(&t, &[]);
        assert_eq!(t.step(&none), Progress::running(false));
        let a = truth(&t, &["a"]);
        assert_eq!(t.step(&a), Progress::running(true));
        assert_eq!(t.index(), 1);
        // c is no longer avoided at step 2.
        let c = truth(&t, &["c"]);
        assert_eq!(t.step(&c), Progress::running(false));
        let d = truth(&t, &["d"]);
        assert_eq!(t.step(&d), Progress::done(1.0, Status::Success));

        let mut t = SequenceTask::new(spec.clone());
        let ac = truth(&t, &["a", "c"]);
        assert_eq!(t.step(&ac), Progress::done(-1.0, Status::Violation));

        // One assignment advances one step only.
        let mut t = SequenceTask::new(spec);
        let ad = truth(&t, &["a", "d"]);
        assert_eq!(t.step(&ad), Progress::running(true));
        assert_eq!(t.step(&ad), Progress::done(1.0, Status::Success));
    }

    #[test]
    fn reach_stay() {
        let spec = SequenceSpec {
            sequence: Sequence::new(vec![ra("EPSILON", "b"), ra("a", "!a")]),
            repeat_last: 3,
        };
        let mut t = SequenceTask::new(spec.clone());
        let none = truth(&t, &[]);
        let a = truth(&t, &["a"]);
        let b = truth(&t, &["b"]);
        // Before ε: only b is avoided; a does nothing.
        assert_eq!(t.step(&a), Progress::running(false));
        // ε is not allowed where the next avoid (!a) holds: a no-op.
        assert!(!t.epsilon_allowed(&none));
        assert_eq!(t.epsilon(&none), Progress::running(false));
        assert_eq!(t.index(), 0);
        assert!(t.epsilon_allowed(&a));
        assert_eq!(t.epsilon(&a), Progress::running(true));
        assert_eq!(t.step(&a), Progress::running(false));
        assert_eq!(t.step(&a), Progress::running(false));
        assert_eq!(t.step(&a), Progress::done(1.0, Status::Success));

        let mut t = SequenceTask::new(spec.clone());
        assert_eq!(t.step(&b), Progress::done(-1.0, Status::Violation));

        // Leaving p during the stay is a violation.
        let mut t = SequenceTask::new(spec);
        t.epsilon(&a);
        t.step(&a);
        assert_eq!(t.step(&none), Progress::done(-1.0, Status::Violation));
    }

    #[test]
    fn epsilon_not_allowed_on_letter_reach() {
        let spec = SequenceSpec {
            sequence: Sequence::new(vec![ra("a", "false")]),
            repeat_last: 0,
        };
        let mut t = SequenceTask::new(spec);
        let a = truth(&t, &["a"]);
        assert!(!t.epsilon_allowed(&a));
        assert_eq!(t.epsilon(&a), Progress::running(false));
        assert_eq!(t.step(&a), Progress::done(1.0, Status::Success));
    }
}

//! Where a training iteration's time goes: wall-clock totals per phase, for
//! `learner train --profile`.
//!
//! The actor, policy and learner crates time their phases with [`span`]; the embedded run has
//! them all in one process, so the learner reads the totals with [`snapshot`]. Off by default:
//! a span then costs one relaxed atomic load and takes no time stamp.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

/// The phases of one iteration, in pipeline order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Actor: a whole rollout (contains the actor phases below).
    Collect,
    /// Simulator steps.
    EnvStep,
    /// Evaluating the task's propositions on the new state.
    Labeling,
    /// Following the task's automaton and reach-avoid sequence after a step or ε-jump.
    TaskProgress,
    /// Starting episodes: curriculum sampling, automaton translation, sequences.
    TaskStart,
    /// Encoding and embedding sequences not yet in the policy's cache.
    SequenceEmbedding,
    /// The policy's forward pass for the acting batch (and truncation values).
    Inference,
    /// Sampling actions and their log-probabilities.
    Sampling,
    /// Actor: encoding and publishing its batch.
    Send,
    /// Actor: waiting for new weights, receiving and checking them (contains
    /// [`Phase::LoadWeights`]).
    AwaitWeights,
    /// Actor: decoding and loading new weights.
    LoadWeights,
    /// Actor: evaluation episodes, when the weights ask for them.
    Evaluate,
    /// Learner: waiting for batches.
    Wait,
    /// Learner: decoding and validating batches.
    Decode,
    /// Learner: assembling the update's tensors, advantages and returns (GAE).
    Gae,
    /// Learner: forward passes and losses of the minibatches.
    Forward,
    /// Learner: backpropagation and gradient clipping.
    Backward,
    /// Learner: Adam steps.
    Optimizer,
    /// Learner: serialising, encoding and publishing weights.
    Publish,
    /// Learner: checkpoints, metrics and plots.
    Bookkeeping,
}

impl Phase {
    pub const ALL: [Phase; 20] = [
        Phase::Collect,
        Phase::EnvStep,
        Phase::Labeling,
        Phase::TaskProgress,
        Phase::TaskStart,
        Phase::SequenceEmbedding,
        Phase::Inference,
        Phase::Sampling,
        Phase::Send,
        Phase::AwaitWeights,
        Phase::LoadWeights,
        Phase::Evaluate,
        Phase::Wait,
        Phase::Decode,
        Phase::Gae,
        Phase::Forward,
        Phase::Backward,
        Phase::Optimizer,
        Phase::Publish,
        Phase::Bookkeeping,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Phase::Collect => "actor: rollout (total)",
            Phase::EnvStep => "actor: environment steps",
            Phase::Labeling => "actor: labeling",
            Phase::TaskProgress => "actor: automaton and sequence progress",
            Phase::TaskStart => "actor: episode starts (curriculum, automaton lookups)",
            Phase::SequenceEmbedding => "actor: sequence encoding and embedding",
            Phase::Inference => "actor: inference (forward)",
            Phase::Sampling => "actor: action sampling",
            Phase::Send => "actor: batch encode and publish",
            Phase::AwaitWeights => "actor: waiting for and checking weights",
            Phase::LoadWeights => "actor: weights decode and load",
            Phase::Evaluate => "actor: evaluation episodes",
            Phase::Wait => "learner: waiting for batches",
            Phase::Decode => "learner: wire decode and validation",
            Phase::Gae => "learner: batch tensors and GAE",
            Phase::Forward => "learner: forward and loss",
            Phase::Backward => "learner: backward and gradient clip",
            Phase::Optimizer => "learner: Adam",
            Phase::Publish => "learner: weights serialise and publish",
            Phase::Bookkeeping => "learner: checkpoints, metrics, plots",
        }
    }

    /// Whether the phase runs inside [`Phase::Collect`].
    pub fn in_rollout(self) -> bool {
        matches!(
            self,
            Phase::EnvStep
                | Phase::Labeling
                | Phase::TaskProgress
                | Phase::TaskStart
                | Phase::SequenceEmbedding
                | Phase::Inference
                | Phase::Sampling
        )
    }
}

static ENABLED: AtomicBool = AtomicBool::new(false);
#[allow(clippy::declare_interior_mutable_const)]
const ZERO: AtomicU64 = AtomicU64::new(0);
static NANOS: [AtomicU64; Phase::ALL.len()] = [ZERO; Phase::ALL.len()];

/// Turns timing on for the whole process.
pub fn enable() {
    ENABLED.store(true, Ordering::Relaxed);
}

pub fn enabled() -> bool {
    ENABLED.load(Ordering::Relaxed)
}

/// Times the enclosing scope as `phase` (when profiling is on).
pub fn span(phase: Phase) -> Span {
    Span {
        phase,
        start: enabled().then(Instant::now),
    }
}

/// A running [`span`]; adds its time when dropped.
pub struct Span {
    phase: Phase,
    start: Option<Instant>,
}

impl Drop for Span {
    fn drop(&mut self) {
        if let Some(t) = self.start {
            let ns = u64::try_from(t.elapsed().as_nanos()).unwrap_or(u64::MAX);
            NANOS[self.phase as usize].fetch_add(ns, Ordering::Relaxed);
        }
    }
}

/// Seconds per phase so far, indexed like [`Phase::ALL`].
pub fn snapshot() -> [f64; Phase::ALL.len()] {
    std::array::from_fn(|i| NANOS[i].load(Ordering::Relaxed) as f64 / 1e9)
}

/// A table of the time per phase over `iterations` iterations that took `wall` seconds.
pub fn report(seconds: &[f64; Phase::ALL.len()], wall: f64, iterations: u64) -> String {
    let per = |s: f64| s / iterations.max(1) as f64;
    let mut out = format!(
        "profile over {iterations} iterations, {:.3} s each (wall):\n",
        per(wall)
    );
    out.push_str("| phase | s / iteration | share of wall |\n|---|---|---|\n");
    let mut rollout_parts = 0.0;
    for p in Phase::ALL {
        let s = seconds[p as usize];
        if p.in_rollout() {
            rollout_parts += s;
        }
        out.push_str(&format!(
            "| {} | {:.4} | {:.1}% |\n",
            p.name(),
            per(s),
            100.0 * s / wall.max(1e-9)
        ));
    }
    let other = (seconds[Phase::Collect as usize] - rollout_parts).max(0.0);
    out.push_str(&format!(
        "| actor: other (batch assembly, contexts) | {:.4} | {:.1}% |\n",
        per(other),
        100.0 * other / wall.max(1e-9)
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_add_only_when_enabled() {
        let before = snapshot()[Phase::Bookkeeping as usize];
        {
            let _s = span(Phase::Bookkeeping);
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        assert_eq!(snapshot()[Phase::Bookkeeping as usize], before);
        enable();
        {
            let _s = span(Phase::Bookkeeping);
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        let after = snapshot()[Phase::Bookkeeping as usize];
        assert!(after - before >= 0.002, "{before} -> {after}");
        let table = report(&snapshot(), 1.0, 1);
        assert!(table.contains("learner: checkpoints"), "{table}");
    }
}

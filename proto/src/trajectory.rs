//! Trajectories, as actors ship them to the learner.
//!
//! A batch is `num_steps × num_envs` transitions, step-major: transition `(t, e)` is at index
//! `t * num_envs + e`. Each transition points at a task context: the reach-avoid sequence the
//! policy was conditioned on and the task's propositions. Contexts are stored once per batch,
//! so the learner embeds each distinct sequence once.

use serde::{Deserialize, Serialize};

use crate::{Proposition, Sequence};

/// What the policy was conditioned on.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Context {
    /// The remaining reach-avoid sequence, current step first.
    pub sequence: Sequence,
    /// The task's propositions, in order of first appearance (their integer encoding).
    pub props: Vec<Proposition>,
}

/// One finished episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeStats {
    pub ret: f32,
    pub length: u32,
    /// The task was completed (the last reach met, or the specification's goal reached).
    pub success: bool,
    /// Curriculum stage the episode's task came from (0-based).
    pub stage: u32,
}

/// Transitions gathered by one actor with one policy version.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryBatch {
    pub actor_id: u32,
    /// The weights version the actions were sampled with.
    pub policy_version: u64,
    pub num_envs: usize,
    pub num_steps: usize,
    pub obs_len: usize,
    /// Floats per action: the continuous dimension, or 1 (the index) for discrete actions.
    pub action_width: usize,
    /// `[num_steps × num_envs × obs_len]`
    pub obs: Vec<f32>,
    /// `[num_steps × num_envs × action_width]`; zeros (or the ε index) for ε-actions.
    pub actions: Vec<f32>,
    /// Whether the ε-action was taken.
    pub took_eps: Vec<bool>,
    /// Whether the ε-action was available.
    pub eps_allowed: Vec<bool>,
    /// Log-probability of the action under the acting policy.
    pub log_probs: Vec<f32>,
    /// Critic value at the transition's state.
    pub values: Vec<f32>,
    pub rewards: Vec<f32>,
    /// The episode ended with this transition (success, violation or time limit).
    pub dones: Vec<bool>,
    /// The episode ended by the time limit, not by the task: the return continues beyond it,
    /// and `final_values` estimates it.
    pub truncated: Vec<bool>,
    /// Critic value of the last state of a truncated episode (0 elsewhere), for bootstrapping.
    pub final_values: Vec<f32>,
    /// Index into `contexts` per transition.
    pub context_of: Vec<u32>,
    pub contexts: Vec<Context>,
    /// Critic value of each environment's state after the last step, for bootstrapping.
    pub next_values: Vec<f32>,
    /// Episodes that finished during the batch.
    pub episodes: Vec<EpisodeStats>,
    /// The actor's curriculum state after the batch (JSON), for the learner's checkpoints.
    pub curriculum: Option<String>,
    /// The actor's curriculum stage (0-based) after the batch.
    pub stage: u32,
    /// Evaluation result, when the weights asked for one: mean success on the environment's
    /// reach-avoid templates.
    pub eval_success: Option<f64>,
}

impl TrajectoryBatch {
    pub fn len(&self) -> usize {
        self.num_steps * self.num_envs
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Checks that every array has the length the header promises and every context index is
    /// in range: a batch from the wire is not trusted.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.len();
        let checks = [
            ("obs", self.obs.len(), n * self.obs_len),
            ("actions", self.actions.len(), n * self.action_width),
            ("took_eps", self.took_eps.len(), n),
            ("eps_allowed", self.eps_allowed.len(), n),
            ("log_probs", self.log_probs.len(), n),
            ("values", self.values.len(), n),
            ("rewards", self.rewards.len(), n),
            ("dones", self.dones.len(), n),
            ("truncated", self.truncated.len(), n),
            ("final_values", self.final_values.len(), n),
            ("context_of", self.context_of.len(), n),
            ("next_values", self.next_values.len(), self.num_envs),
        ];
        for (name, got, want) in checks {
            if got != want {
                return Err(format!("field {name} has {got} entries, expected {want}"));
            }
        }
        if let Some(&c) = self
            .context_of
            .iter()
            .find(|&&c| c as usize >= self.contexts.len())
        {
            return Err(format!(
                "context index {c} out of range ({} contexts)",
                self.contexts.len()
            ));
        }
        let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
        if !finite(&self.obs)
            || !finite(&self.rewards)
            || !finite(&self.values)
            || !finite(&self.log_probs)
        {
            return Err("non-finite values in the batch".to_string());
        }
        Ok(())
    }
}

//! Trajectories, as actors ship them to the learner.
//!
//! A batch is `num_steps × num_envs` transitions, step-major: transition `(t, e)` is at index
//! `t * num_envs + e`. Each transition points at a task context: the reach-avoid sequence the
//! policy was conditioned on and the task's propositions. Contexts are stored once per batch,
//! so the learner embeds each distinct sequence once.

use serde::{Deserialize, Serialize};

use crate::curriculum::CurriculumState;
use crate::rejections::RejectCounts;
use crate::{ActionSpace, PredicateSpec, Proposition, Sequence};

/// Largest magnitude accepted for any float in a batch: observations, actions, log-probabilities,
/// values, rewards, episode returns and proposition parameters. Our environments give rewards in
/// [−1, 1] and observations in [−1, 1] (grid cells up to 20), and values estimate discounted
/// returns of such rewards (|v| ≤ 1/(1 − γ) = 1000 for γ = 0.999). 1e6 leaves room for other
/// reward scales, yet every square (1e12) and every GAE sum over a message-sized batch stays far
/// inside f32's 3.4e38, so no finite batch can overflow the update.
pub const MAX_MAGNITUDE: f32 = 1e6;
/// Longest reach-avoid sequence in a context (curriculum tasks have a handful of steps).
pub const MAX_SEQUENCE_STEPS: usize = 64;
/// Largest reach or avoid formula, in syntax-tree nodes.
pub const MAX_FORMULA_SIZE: usize = 256;
/// Most distinct propositions in a context (the paper's templates have at most 9); DeepLTL
/// enumerates assignments over them, so this bounds its cost.
pub const MAX_CONTEXT_PROPS: usize = 64;
/// Most parameters of one proposition.
pub const MAX_PARAMS: usize = 8;
/// Longest predicate name, in bytes.
pub const MAX_NAME: usize = 64;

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
/// An in-training evaluation on the reach-avoid templates (the paper's evaluation curves):
/// mean success and mean episode length over the templates, on the training propositions and,
/// where the actor was asked to, on the unseen ones.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalSummary {
    pub success: f64,
    /// Steps per episode, successful or not.
    pub length: f64,
    pub unseen_success: Option<f64>,
    pub unseen_length: Option<f64>,
}

impl EvalSummary {
    /// Success rates in `[0, 1]`, lengths finite and in `[0, MAX_MAGNITUDE]`, and the unseen
    /// figures both present or both absent.
    pub fn validate(&self) -> Result<(), String> {
        let rate = |name: &str, v: f64| {
            if (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                Err(format!("eval.{name} = {v} is not a success rate"))
            }
        };
        let length = |name: &str, v: f64| {
            if (0.0..=f64::from(MAX_MAGNITUDE)).contains(&v) {
                Ok(())
            } else {
                Err(format!("eval.{name} = {v} is not an episode length"))
            }
        };
        rate("success", self.success)?;
        length("length", self.length)?;
        match (self.unseen_success, self.unseen_length) {
            (Some(s), Some(l)) => {
                rate("unseen_success", s)?;
                length("unseen_length", l)
            }
            (None, None) => Ok(()),
            _ => Err("eval: unseen success and length come together".into()),
        }
    }
}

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
    /// The actor's curriculum state after the batch, for the learner's checkpoints.
    pub curriculum: Option<CurriculumState>,
    /// The actor's curriculum stage (0-based) after the batch.
    pub stage: u32,
    /// Evaluation result, when the weights asked for one: the environment's reach-avoid
    /// templates.
    pub eval: Option<EvalSummary>,
    /// Weights messages this actor refused since it started, per sender and reason. An actor
    /// has no run directory; the learner files these in `learner-stats.json`.
    pub weights_refused: RejectCounts,
}

impl TrajectoryBatch {
    /// Transitions in the batch (`num_steps × num_envs`, saturating: [`Self::validate`] refuses
    /// batches whose product overflows).
    pub fn len(&self) -> usize {
        self.num_steps.saturating_mul(self.num_envs)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Checks everything that does not depend on the environment: every array has the length
    /// the header promises (with checked arithmetic), every index is in range, every float is
    /// finite and within [`MAX_MAGNITUDE`], the flags agree, contexts and episode statistics are
    /// sane. A batch from the wire is not trusted; this never panics.
    pub fn validate(&self) -> Result<(), String> {
        if self.num_envs == 0 || self.num_steps == 0 {
            return Err(format!(
                "empty batch: {} steps × {} environments",
                self.num_steps, self.num_envs
            ));
        }
        let n = self.num_steps.checked_mul(self.num_envs).ok_or_else(|| {
            format!(
                "num_steps {} × num_envs {} overflows",
                self.num_steps, self.num_envs
            )
        })?;
        let times = |w: usize, name: &str| {
            n.checked_mul(w)
                .ok_or_else(|| format!("{name}: {n} transitions × width {w} overflows"))
        };
        let checks = [
            ("obs", self.obs.len(), times(self.obs_len, "obs")?),
            (
                "actions",
                self.actions.len(),
                times(self.action_width, "actions")?,
            ),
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
        if self.obs_len == 0 || self.action_width == 0 {
            return Err(format!(
                "observation length {} and action width {} must be positive",
                self.obs_len, self.action_width
            ));
        }
        if let Some((i, &c)) = self
            .context_of
            .iter()
            .enumerate()
            .find(|&(_, &c)| c as usize >= self.contexts.len())
        {
            return Err(format!(
                "context_of[{i}] = {c} out of range ({} contexts)",
                self.contexts.len()
            ));
        }
        if self.contexts.len() > n {
            return Err(format!(
                "{} contexts for {n} transitions",
                self.contexts.len()
            ));
        }
        if let Some(i) = (0..n).find(|&i| self.took_eps[i] && !self.eps_allowed[i]) {
            return Err(format!("took_eps[{i}] without eps_allowed"));
        }
        if let Some(i) = (0..n).find(|&i| self.truncated[i] && !self.dones[i]) {
            return Err(format!("truncated[{i}] without dones"));
        }
        for (name, v) in [
            ("obs", &self.obs),
            ("actions", &self.actions),
            ("log_probs", &self.log_probs),
            ("values", &self.values),
            ("rewards", &self.rewards),
            ("final_values", &self.final_values),
            ("next_values", &self.next_values),
        ] {
            check_floats(name, v)?;
        }
        for (i, c) in self.contexts.iter().enumerate() {
            check_context(c).map_err(|e| format!("contexts[{i}]: {e}"))?;
        }
        for (i, e) in self.episodes.iter().enumerate() {
            if !e.ret.is_finite() || e.ret.abs() > MAX_MAGNITUDE {
                return Err(format!("episodes[{i}].ret = {} is not a return", e.ret));
            }
            if e.length == 0 {
                return Err(format!("episodes[{i}] has length 0"));
            }
        }
        if let Some(c) = &self.curriculum {
            c.check_bounds().map_err(|e| format!("curriculum: {e}"))?;
            if c.stage != self.stage as usize {
                return Err(format!(
                    "curriculum state at stage {} but the batch says stage {}",
                    c.stage, self.stage
                ));
            }
        }
        if let Some(e) = &self.eval {
            e.validate()?;
        }
        self.weights_refused
            .check_bounds()
            .map_err(|e| format!("weights_refused: {e}"))
    }

    /// [`Self::validate`], then everything the environment fixes: the observation length, the
    /// action space (a discrete action is an index below `n`, or 0 or `n` for an ε-action),
    /// episode counts and lengths within the time limit, curriculum stages that exist, and propositions
    /// that instantiate the environment's predicates with their arity.
    pub fn validate_for(&self, limits: &BatchLimits) -> Result<(), String> {
        self.validate()?;
        if self.obs_len != limits.obs_len || self.action_width != limits.action.width() {
            return Err(format!(
                "shaped for another network: observations of {} and actions of {}, expected {} and {}",
                self.obs_len,
                self.action_width,
                limits.obs_len,
                limits.action.width()
            ));
        }
        if let ActionSpace::Discrete { n } = limits.action {
            let top = n as f32;
            for (i, (&a, &eps)) in self.actions.iter().zip(&self.took_eps).enumerate() {
                let ok = if eps {
                    a == 0.0 || a == top
                } else {
                    a >= 0.0 && a < top && a.fract() == 0.0
                };
                if !ok {
                    return Err(format!(
                        "actions[{i}] = {a} is not an action index in 0..{n}{}",
                        if eps { " (nor ε)" } else { "" }
                    ));
                }
            }
        }
        if self.stage >= limits.num_stages {
            return Err(format!(
                "curriculum stage {} of {} stages",
                self.stage, limits.num_stages
            ));
        }
        // Actors report episode ends in start order, so a batch may carry ends held back from
        // up to one episode length before it, but no more.
        let window = self
            .num_steps
            .saturating_add(limits.max_episode_length as usize)
            .saturating_mul(self.num_envs);
        if self.episodes.len() > window {
            return Err(format!(
                "{} episodes from {} environments in {} steps",
                self.episodes.len(),
                self.num_envs,
                self.num_steps
            ));
        }
        for (i, e) in self.episodes.iter().enumerate() {
            if e.length > limits.max_episode_length {
                return Err(format!(
                    "episodes[{i}] has length {}, the time limit is {}",
                    e.length, limits.max_episode_length
                ));
            }
            if e.stage >= limits.num_stages {
                return Err(format!(
                    "episodes[{i}] from curriculum stage {} of {} stages",
                    e.stage, limits.num_stages
                ));
            }
        }
        if !limits.predicates.is_empty() {
            for (i, c) in self.contexts.iter().enumerate() {
                let mut bad: Option<String> = None;
                let mut check = |p: &Proposition| {
                    if bad.is_none()
                        && !limits
                            .predicates
                            .iter()
                            .any(|s| s.name == p.name && s.arity == p.params.len())
                    {
                        bad = Some(format!(
                            "{}/{}",
                            crate::rejections::label(&p.name),
                            p.params.len()
                        ));
                    }
                };
                c.props.iter().for_each(&mut check);
                for step in &c.sequence.steps {
                    step.reach.for_each_prop(&mut check);
                    step.avoid.for_each_prop(&mut check);
                }
                if let Some(p) = bad {
                    return Err(format!(
                        "contexts[{i}]: {p} is not a predicate of the environment"
                    ));
                }
            }
        }
        Ok(())
    }
}

/// What a batch must fit beyond its own consistency: the receiving learner's environment.
#[derive(Clone, Debug, PartialEq)]
pub struct BatchLimits {
    pub obs_len: usize,
    pub action: ActionSpace,
    /// The environment's predicates (empty: any proposition).
    pub predicates: Vec<PredicateSpec>,
    /// The actors' episode time limit.
    pub max_episode_length: u32,
    /// Curriculum stages; stage indices are below.
    pub num_stages: u32,
}

/// Every value finite and within [`MAX_MAGNITUDE`]; the first offender named.
fn check_floats(name: &str, v: &[f32]) -> Result<(), String> {
    match v
        .iter()
        .enumerate()
        .find(|(_, x)| !x.is_finite() || x.abs() > MAX_MAGNITUDE)
    {
        Some((i, x)) if x.is_finite() => Err(format!(
            "{name}[{i}] = {x:e} exceeds the magnitude bound {MAX_MAGNITUDE:e}"
        )),
        Some((i, x)) => Err(format!("{name}[{i}] = {x} is not finite")),
        None => Ok(()),
    }
}

fn check_proposition(p: &Proposition) -> Result<(), String> {
    if p.name.is_empty() || p.name.len() > MAX_NAME {
        return Err(format!("proposition name of {} bytes", p.name.len()));
    }
    if p.params.len() > MAX_PARAMS {
        return Err(format!(
            "{} has {} parameters",
            crate::rejections::label(&p.name),
            p.params.len()
        ));
    }
    if let Some(v) = p
        .params
        .iter()
        .find(|v| !v.is_finite() || v.abs() > f64::from(MAX_MAGNITUDE))
    {
        return Err(format!(
            "{} has parameter {v}",
            crate::rejections::label(&p.name)
        ));
    }
    Ok(())
}

/// A context the networks can encode at a bounded cost.
fn check_context(c: &Context) -> Result<(), String> {
    if c.sequence.len() > MAX_SEQUENCE_STEPS {
        return Err(format!(
            "sequence of {} steps (at most {MAX_SEQUENCE_STEPS})",
            c.sequence.len()
        ));
    }
    if c.props.len() > MAX_CONTEXT_PROPS {
        return Err(format!(
            "{} propositions (at most {MAX_CONTEXT_PROPS})",
            c.props.len()
        ));
    }
    c.props.iter().try_for_each(check_proposition)?;
    let mut distinct: Vec<&Proposition> = Vec::new();
    for (k, step) in c.sequence.steps.iter().enumerate() {
        for f in [&step.reach, &step.avoid] {
            if f.size() > MAX_FORMULA_SIZE {
                return Err(format!(
                    "step {k}: formula of {} nodes (at most {MAX_FORMULA_SIZE})",
                    f.size()
                ));
            }
            let mut err = None;
            f.for_each_prop(&mut |p| {
                if err.is_none() {
                    err = check_proposition(p).err();
                    if !distinct.contains(&p) {
                        distinct.push(p);
                    }
                }
            });
            if let Some(e) = err {
                return Err(format!("step {k}: {e}"));
            }
            if distinct.len() > MAX_CONTEXT_PROPS {
                return Err(format!(
                    "sequence over more than {MAX_CONTEXT_PROPS} propositions"
                ));
            }
        }
    }
    Ok(())
}

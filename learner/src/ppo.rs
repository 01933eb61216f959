//! Proximal Policy Optimization: one update from trajectory batches to new, versioned weights.
//!
//! The update reads top to bottom like CleanRL's `ppo_continuous_action.py`: advantages by
//! GAE, then epochs of shuffled minibatches, each with the clipped policy loss, the (clipped)
//! value loss and the entropy bonus, a global gradient-norm clip, and an Adam step.

use std::time::Instant;

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use burn::tensor::{Int, TensorData};
use policy::burn;
use policy::distribution::{
    continuous_entropy, continuous_log_prob, discrete_entropy, discrete_log_prob, mask_logits,
};
use policy::layers::{floats, ints, to_vec};
use policy::{ActorCritic, EncodedTensors, NetConfig, TaskContext, encode, weights};
use proto::profile::{self, Phase};
use proto::{ActionSpace, Context, TrajectoryBatch};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rustc_hash::FxHashMap;

use crate::config::PpoConfig;

/// What one update did.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct UpdateStats {
    pub version: u64,
    pub samples: usize,
    pub policy_loss: f32,
    pub value_loss: f32,
    pub entropy: f32,
    pub approx_kl: f32,
    pub clip_fraction: f32,
    pub grad_norm: f32,
    pub explained_variance: f32,
    pub seconds: f32,
    /// Minibatch steps not taken because their loss, statistics or gradients were not finite
    /// (validated batches never cause one; this is the last line of defence for the weights).
    pub skipped: usize,
}

/// The learner's PPO state: network, optimizer and weights version.
pub struct Ppo {
    pub config: PpoConfig,
    pub net: NetConfig,
    pub model: ActorCritic,
    optimizer: burn::optim::ModuleOptimizer,
    pub version: u64,
    device: Device,
    rng: ChaCha8Rng,
}

/// All batches of an update, flattened, with contexts deduplicated.
struct Rollout {
    obs: Vec<f32>,
    actions: Vec<f32>,
    took_eps: Vec<bool>,
    allowed: Vec<bool>,
    log_probs: Vec<f32>,
    values: Vec<f32>,
    advantages: Vec<f32>,
    returns: Vec<f32>,
    context_of: Vec<usize>,
    contexts: Vec<Context>,
}

/// Generalised advantage estimation over one batch (step-major, `dones[t]` ends the episode
/// after step `t`). With `bootstrap_truncated`, an episode cut by the time limit bootstraps
/// from the critic's value of its last state (`final_values`) instead of counting as
/// terminal. With `violation_reward`, the reward of a step that ends its episode below 0 (a
/// violation: every task's only negative reward, `actor::tasks`) is that value instead.
/// Returns (advantages, returns).
pub fn gae(
    batch: &TrajectoryBatch,
    gamma: f32,
    lambda: f32,
    bootstrap_truncated: bool,
    violation_reward: Option<f32>,
) -> (Vec<f32>, Vec<f32>) {
    let (t_max, n) = (batch.num_steps, batch.num_envs);
    let mut adv = vec![0f32; t_max * n];
    for e in 0..n {
        let mut last = 0f32;
        for t in (0..t_max).rev() {
            let i = t * n + e;
            let next_value = if t + 1 == t_max {
                batch.next_values[e]
            } else {
                batch.values[i + n]
            };
            let nonterminal = if batch.dones[i] { 0.0 } else { 1.0 };
            let bootstrap = if bootstrap_truncated
                && batch.dones[i]
                && batch.truncated.get(i).copied().unwrap_or(false)
            {
                batch.final_values.get(i).copied().unwrap_or(0.0)
            } else {
                next_value * nonterminal
            };
            let reward = match violation_reward {
                Some(r) if batch.dones[i] && batch.rewards[i] < 0.0 => r,
                _ => batch.rewards[i],
            };
            let delta = reward + gamma * bootstrap - batch.values[i];
            last = delta + gamma * lambda * nonterminal * last;
            adv[i] = last;
        }
    }
    let returns = adv.iter().zip(&batch.values).map(|(a, v)| a + v).collect();
    (adv, returns)
}

/// Scales gradients so their global L2 norm is at most `max_norm`; returns the norm before.
fn clip_grad_norm(model: &ActorCritic, grads: &mut GradientsParams, max_norm: f32) -> f32 {
    struct Norm<'a> {
        grads: &'a GradientsParams,
        sq: f64,
    }
    impl ModuleVisitor for Norm<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            if let Some(g) = self.grads.get::<D>(param.id) {
                self.sq += f64::from(to_vec(g.powf_scalar(2.0).sum())[0]);
            }
        }
    }
    struct Scale<'a> {
        grads: &'a mut GradientsParams,
        factor: f32,
    }
    impl ModuleVisitor for Scale<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            if let Some(g) = self.grads.remove::<D>(param.id) {
                self.grads.register(param.id, g.mul_scalar(self.factor));
            }
        }
    }
    let mut n = Norm { grads, sq: 0.0 };
    model.visit(&mut n);
    let norm = n.sq.sqrt() as f32;
    if norm > max_norm {
        let factor = max_norm / (norm + 1e-6);
        model.visit(&mut Scale { grads, factor });
    }
    norm
}

impl Ppo {
    /// A new learner with freshly initialised weights (version 0). `seed` fixes the
    /// initialisation and the minibatch order.
    pub fn new(config: PpoConfig, net: NetConfig, seed: u64) -> Self {
        let device = policy::cpu_device().autodiff();
        let model = weights::build(&net, &device, seed);
        let optimizer = AdamConfig::new().with_epsilon(config.adam_eps).init();
        Ppo {
            config,
            net,
            model,
            optimizer,
            version: 0,
            device,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5eed),
        }
    }

    /// The current weights as safetensors bytes.
    pub fn weights(&self) -> Vec<u8> {
        weights::to_bytes(&self.model, &self.net, self.version).unwrap_or_default()
    }

    /// Loads weights (and their version).
    pub fn load_weights(&mut self, bytes: &[u8]) -> Result<(), weights::WeightsError> {
        self.version = weights::load(&mut self.model, bytes)?;
        Ok(())
    }

    /// The optimizer state, for checkpoints.
    pub fn optimizer_state(&self) -> Result<Vec<u8>, String> {
        self.optimizer
            .into_bytes()
            .map(|b| b.to_vec())
            .map_err(|e| e.to_string())
    }

    pub fn load_optimizer_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        let fresh = AdamConfig::new().with_epsilon(self.config.adam_eps).init();
        self.optimizer = fresh
            .from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes.to_vec()))
            .map_err(|e| e.to_string())?;
        Ok(())
    }

    /// The minibatch RNG, for checkpoints.
    pub fn rng(&self) -> &ChaCha8Rng {
        &self.rng
    }

    pub fn set_rng(&mut self, rng: ChaCha8Rng) {
        self.rng = rng;
    }

    fn flatten(&self, batches: &[TrajectoryBatch]) -> Rollout {
        let mut r = Rollout {
            obs: Vec::new(),
            actions: Vec::new(),
            took_eps: Vec::new(),
            allowed: Vec::new(),
            log_probs: Vec::new(),
            values: Vec::new(),
            advantages: Vec::new(),
            returns: Vec::new(),
            context_of: Vec::new(),
            contexts: Vec::new(),
        };
        let mut ids: FxHashMap<Context, usize> = FxHashMap::default();
        for b in batches {
            let (adv, ret) = gae(
                b,
                self.config.gamma,
                self.config.gae_lambda,
                self.config.bootstrap_truncated,
                self.config.violation_reward,
            );
            let local: Vec<usize> = b
                .contexts
                .iter()
                .map(|c| {
                    let n = ids.len();
                    *ids.entry(c.clone()).or_insert_with(|| {
                        r.contexts.push(c.clone());
                        n
                    })
                })
                .collect();
            r.obs.extend_from_slice(&b.obs);
            r.actions.extend_from_slice(&b.actions);
            r.took_eps.extend_from_slice(&b.took_eps);
            r.allowed.extend_from_slice(&b.eps_allowed);
            r.log_probs.extend_from_slice(&b.log_probs);
            r.values.extend_from_slice(&b.values);
            r.advantages.extend(adv);
            r.returns.extend(ret);
            r.context_of
                .extend(b.context_of.iter().map(|&c| local[c as usize]));
        }
        r
    }

    /// One PPO update on the given batches; returns the statistics. The new weights are
    /// [`Ppo::weights`], at version [`Ppo::version`] (incremented).
    pub fn update(&mut self, batches: &[TrajectoryBatch]) -> UpdateStats {
        let start = Instant::now();
        let c = self.config.clone();
        let data = {
            let _time = profile::span(Phase::Gae);
            self.flatten(batches)
        };
        let n = data.values.len();
        let mb = c.minibatch_size.min(n).max(1);
        let learning_rate = c.learning_rate_at(self.version);
        let ent_coef = c.ent_coef_at(self.version);
        let mut order: Vec<usize> = (0..n).collect();
        let mut sums = [0f32; 6]; // policy, value, entropy, KL, clip fraction, gradient norm
        let (mut steps, mut skipped) = (0usize, 0usize);

        for _epoch in 0..c.epochs {
            order.shuffle(&mut self.rng);
            for chunk in order.chunks(mb) {
                let forward_time = profile::span(Phase::Forward);
                let batch = self.minibatch(&data, chunk);
                let l = self.losses(batch);
                let loss = l.policy.clone() - l.entropy.clone().mul_scalar(ent_coef)
                    + l.value.clone().mul_scalar(c.vf_coef);

                // The step's statistics first: a non-finite loss (or one that overflows in a
                // statistic) is never backpropagated.
                let scalars = [
                    to_vec(loss.clone())[0],
                    to_vec(l.policy)[0],
                    to_vec(l.value)[0],
                    to_vec(l.entropy)[0],
                    to_vec(l.approx_kl)[0],
                    to_vec(l.clip_fraction)[0],
                ];
                if scalars.iter().any(|x| !x.is_finite()) {
                    skipped += 1;
                    continue;
                }
                drop(forward_time);

                // Backward, global gradient-norm clip, Adam; never with non-finite gradients.
                let backward_time = profile::span(Phase::Backward);
                let mut grads = GradientsParams::from_grads(loss.backward(), &self.model);
                let norm = clip_grad_norm(&self.model, &mut grads, c.max_grad_norm);
                drop(backward_time);
                if !norm.is_finite() {
                    skipped += 1;
                    continue;
                }
                let _time = profile::span(Phase::Optimizer);
                self.model = self
                    .optimizer
                    .step(learning_rate, self.model.clone(), grads);

                let [_, pg, v, e, kl, clip] = scalars;
                for (sum, x) in sums.iter_mut().zip([pg, v, e, kl, clip, norm]) {
                    *sum += x;
                }
                steps += 1;
            }
        }
        if skipped > 0 {
            tracing::warn!(
                skipped,
                "minibatch steps skipped: non-finite loss or gradients"
            );
        }
        self.version += 1;
        let mean = |sum: f32| if steps > 0 { sum / steps as f32 } else { 0.0 };
        let [pg, v, e, kl, clip, norm] = sums.map(mean);
        UpdateStats {
            version: self.version,
            samples: n,
            policy_loss: pg,
            value_loss: v,
            entropy: e,
            approx_kl: kl,
            clip_fraction: clip,
            grad_norm: norm,
            explained_variance: explained_variance(&data.returns, &data.values),
            seconds: start.elapsed().as_secs_f32(),
            skipped,
        }
    }

    /// The rollout's samples `chunk` as tensors; each distinct context encoded once, and
    /// advantages normalised over the minibatch with `norm_adv`.
    fn minibatch(&self, data: &Rollout, chunk: &[usize]) -> Minibatch {
        let (obs_len, width) = (self.net.obs.len(), self.net.action.width());
        let m = chunk.len();
        // A context is a task's, and the agent's cell where embeddings depend on it.
        let mut local: FxHashMap<(usize, Option<u32>), usize> = FxHashMap::default();
        let mut used: Vec<(usize, Option<u32>)> = Vec::new();
        let ctx_of: Vec<i64> = chunk
            .iter()
            .map(|&i| {
                let cell = self
                    .net
                    .agent_cell(&data.obs[i * obs_len..(i + 1) * obs_len]);
                let key = (data.context_of[i], cell);
                *local.entry(key).or_insert_with(|| {
                    used.push(key);
                    used.len() - 1
                }) as i64
            })
            .collect();
        let contexts: Vec<TaskContext<'_>> = used
            .iter()
            .map(|&(g, cell)| TaskContext {
                sequence: &data.contexts[g].sequence,
                props: &data.contexts[g].props,
                origin: cell.map(|cell| self.net.cell_origin(cell)),
            })
            .collect();
        let encoded = EncodedTensors::new(&self.net, &encode(&self.net, &contexts), &self.device);
        let mut obs = Vec::with_capacity(m * obs_len);
        let mut acts = Vec::with_capacity(m * width);
        for &i in chunk {
            obs.extend_from_slice(&data.obs[i * obs_len..(i + 1) * obs_len]);
            acts.extend_from_slice(&data.actions[i * width..(i + 1) * width]);
        }
        let pick = |v: &Vec<f32>| chunk.iter().map(|&i| v[i]).collect::<Vec<f32>>();
        let mask = |v: &Vec<bool>| chunk.iter().map(|&i| f32::from(v[i])).collect::<Vec<f32>>();
        let mut adv = pick(&data.advantages);
        if self.config.norm_adv && m > 1 {
            let mean = adv.iter().sum::<f32>() / m as f32;
            let var = adv.iter().map(|a| (a - mean).powi(2)).sum::<f32>() / (m - 1) as f32;
            let std = var.sqrt() + 1e-8;
            adv.iter_mut().for_each(|a| *a = (*a - mean) / std);
        }
        // The discrete action taken, ε as index n.
        let discrete_action = match self.net.action {
            ActionSpace::Discrete { n } => Some(
                chunk
                    .iter()
                    .map(|&i| {
                        if data.took_eps[i] {
                            n as i64
                        } else {
                            data.actions[i * width] as i64
                        }
                    })
                    .collect::<Vec<i64>>(),
            ),
            ActionSpace::Continuous { .. } => None,
        };
        let dev = &self.device;
        Minibatch {
            obs: floats(obs, [m, obs_len], dev),
            encoded,
            context_of: ints(ctx_of, dev),
            actions: floats(acts, [m, width], dev),
            discrete_action: discrete_action
                .map(|idx| Tensor::<2, Int>::from_data(TensorData::new(idx, [m, 1]), dev)),
            took_eps: floats(mask(&data.took_eps), [m, 1], dev),
            allowed: floats(mask(&data.allowed), [m, 1], dev),
            old_log_prob: floats(pick(&data.log_probs), [m], dev),
            advantages: floats(adv, [m], dev),
            returns: floats(pick(&data.returns), [m], dev),
            old_values: floats(pick(&data.values), [m], dev),
        }
    }

    /// The minibatch's losses (clipped surrogate, clipped value loss, entropy) and the
    /// statistics logged with them.
    fn losses(&self, b: Minibatch) -> Losses {
        let c = &self.config;
        // New log-probabilities, entropies and values.
        let out = self.model.forward(b.obs, &b.encoded, b.context_of);
        let (new_lp, entropy) = match b.discrete_action {
            Some(idx) => {
                let masked = mask_logits(out.head, b.allowed);
                (
                    discrete_log_prob(masked.clone(), idx),
                    discrete_entropy(masked),
                )
            }
            None => {
                let (std, eps) = match (out.std, out.eps_logit) {
                    (Some(s), Some(e)) => (s, e),
                    _ => unreachable!("continuous heads"),
                };
                (
                    continuous_log_prob(
                        out.head,
                        std.clone(),
                        eps.clone(),
                        b.actions,
                        b.took_eps,
                        b.allowed.clone(),
                    ),
                    continuous_entropy(std, eps, b.allowed),
                )
            }
        };
        let log_ratio = new_lp - b.old_log_prob;
        let ratio = log_ratio.clone().exp();

        // Clipped surrogate objective.
        let pg1 = b.advantages.clone().neg() * ratio.clone();
        let pg2 = b.advantages.neg() * ratio.clone().clamp(1.0 - c.clip_coef, 1.0 + c.clip_coef);
        let policy = pg1.max_pair(pg2).mean();

        // Value loss, clipped around the old values.
        let (new_v, ret, old_v) = (out.value, b.returns, b.old_values);
        let value = if c.clip_vloss {
            let unclipped = (new_v.clone() - ret.clone()).powf_scalar(2.0);
            let clipped_v = old_v.clone() + (new_v - old_v).clamp(-c.clip_coef, c.clip_coef);
            let clipped = (clipped_v - ret).powf_scalar(2.0);
            unclipped.max_pair(clipped).mean().mul_scalar(0.5)
        } else {
            (new_v - ret).powf_scalar(2.0).mean().mul_scalar(0.5)
        };
        let approx_kl = ((ratio.clone() - 1.0) - log_ratio).mean();
        let clip_fraction = (ratio - 1.0).abs().greater_elem(c.clip_coef).float().mean();
        Losses {
            policy,
            value,
            entropy: entropy.mean(),
            approx_kl,
            clip_fraction,
        }
    }
}

/// One minibatch of the rollout, as the networks take it.
struct Minibatch {
    obs: Tensor<2>,
    encoded: EncodedTensors,
    context_of: Tensor<1, Int>,
    /// Continuous actions (`m × width`).
    actions: Tensor<2>,
    /// Discrete actions taken, ε as index `n` (`m × 1`); `None` for continuous actions.
    discrete_action: Option<Tensor<2, Int>>,
    took_eps: Tensor<2>,
    allowed: Tensor<2>,
    old_log_prob: Tensor<1>,
    advantages: Tensor<1>,
    returns: Tensor<1>,
    old_values: Tensor<1>,
}

/// A minibatch's loss terms (each a one-element tensor) and statistics.
struct Losses {
    policy: Tensor<1>,
    value: Tensor<1>,
    entropy: Tensor<1>,
    approx_kl: Tensor<1>,
    clip_fraction: Tensor<1>,
}

/// `1 − Var(returns − values) / Var(returns)`, in f64: returns of validated batches are
/// finite, but their squares summed need not fit f32. 0 when undefined.
fn explained_variance(returns: &[f32], values: &[f32]) -> f32 {
    let var = |v: &[f64]| {
        let n = v.len().max(1) as f64;
        let mean = v.iter().sum::<f64>() / n;
        v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n
    };
    let returns: Vec<f64> = returns.iter().map(|&r| f64::from(r)).collect();
    let resid: Vec<f64> = returns
        .iter()
        .zip(values)
        .map(|(r, &v)| r - f64::from(v))
        .collect();
    let (var_ret, var_resid) = (var(&returns), var(&resid));
    let explained = if var_ret > 0.0 {
        1.0 - var_resid / var_ret
    } else {
        0.0
    };
    if explained.is_finite() {
        explained as f32
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gae_matches_a_hand_rollout() {
        // One env, three steps, episode ends after step 1.
        let b = TrajectoryBatch {
            num_envs: 1,
            num_steps: 3,
            rewards: vec![1.0, 0.0, 2.0],
            values: vec![0.5, 0.25, 1.0],
            dones: vec![false, true, false],
            truncated: vec![false, false, false],
            final_values: vec![0.0; 3],
            next_values: vec![3.0],
            ..TrajectoryBatch::default()
        };
        let (g, l) = (0.9f32, 0.8f32);
        let (adv, ret) = gae(&b, g, l, true, None);
        let d2 = 2.0 + g * 3.0 - 1.0;
        let d1 = 0.0 - 0.25; // terminal: no bootstrap
        let d0 = 1.0 + g * 0.25 - 0.5;
        let want = [d0 + g * l * d1, d1, d2];
        for i in 0..3 {
            assert!(
                (adv[i] - want[i]).abs() < 1e-6,
                "{i}: {} vs {}",
                adv[i],
                want[i]
            );
            assert!((ret[i] - (want[i] + b.values[i])).abs() < 1e-6);
        }
        // The same episode cut by the time limit after step 1 bootstraps from its last state.
        let cut = TrajectoryBatch {
            truncated: vec![false, true, false],
            final_values: vec![0.0, 0.75, 0.0],
            ..b
        };
        let (terminal, _) = gae(&cut, g, l, false, None);
        assert!(
            (terminal[1] - (0.0 - 0.25)).abs() < 1e-6,
            "without bootstrap a cut is terminal"
        );
        let (adv, _) = gae(&cut, g, l, true, None);
        let d1 = 0.0 + g * 0.75 - 0.25;
        assert!((adv[1] - d1).abs() < 1e-6);
        assert!((adv[0] - (d0 + g * l * d1)).abs() < 1e-6);
        assert!((adv[2] - d2).abs() < 1e-6);
    }

    /// `violation_reward` is the batch with its violations' rewards rewritten, and touches
    /// nothing else: a negative reward that does not end its episode, and a success, keep theirs.
    #[test]
    fn violation_reward_replaces_only_terminal_penalties() {
        let b = TrajectoryBatch {
            num_envs: 2,
            num_steps: 4,
            // env 0: a −1 mid-episode (not a violation), then a violation; env 1: a success.
            rewards: vec![-1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0],
            values: vec![0.1, -0.2, 0.3, 0.4, -0.5, 0.6, 0.7, -0.8],
            dones: vec![false, false, false, false, true, true, false, false],
            truncated: vec![false; 8],
            final_values: vec![0.0; 8],
            next_values: vec![0.9, -0.3],
            ..TrajectoryBatch::default()
        };
        let mut rewritten = b.clone();
        rewritten.rewards[4] = -2.5;
        let (g, l) = (0.98f32, 0.95f32);
        for bootstrap in [false, true] {
            let (adv, ret) = gae(&b, g, l, bootstrap, Some(-2.5));
            let (want_adv, want_ret) = gae(&rewritten, g, l, bootstrap, None);
            assert_eq!((adv, ret), (want_adv, want_ret));
            let (plain, _) = gae(&b, g, l, bootstrap, None);
            assert_ne!(plain, gae(&b, g, l, bootstrap, Some(-2.5)).0);
        }
    }

    /// The last line of defence: batches the validator accepts at its bounds, and one it would
    /// not (log-probabilities of −1e30 make the probability ratio infinite), leave the weights
    /// finite; the non-finite steps are skipped and counted.
    #[test]
    fn extreme_batches_never_make_weights_non_finite() {
        use proto::{BatchLimits, BoolFormula, Proposition, ReachAvoid, Sequence};
        let net = crate::setup::net_config(actor::EnvKind::Xyz, policy::Method::Plato, false);
        let config = PpoConfig {
            num_envs: 4,
            num_steps: 8,
            minibatch_size: 16,
            epochs: 2,
            ..PpoConfig::paper_continuous()
        };
        let mut ppo = Ppo::new(config, net.clone(), 3);
        let p = Proposition::instance("pos", vec![0.5, -0.5, 0.25]);
        let n = 32;
        let batch = |reward: f32, log_prob: f32| TrajectoryBatch {
            num_envs: 4,
            num_steps: 8,
            obs_len: 3,
            action_width: 3,
            obs: (0..n * 3)
                .map(|i| if i % 2 == 0 { 1e6 } else { -1e6 })
                .collect(),
            actions: (0..n * 3)
                .map(|i| if i % 3 == 0 { 1e6 } else { -0.5 })
                .collect(),
            took_eps: vec![false; n],
            eps_allowed: vec![true; n],
            log_probs: vec![log_prob; n],
            values: (0..n)
                .map(|i| if i % 2 == 0 { 1e6 } else { -1e6 })
                .collect(),
            rewards: vec![reward; n],
            dones: (0..n).map(|i| i % 5 == 0).collect(),
            truncated: vec![false; n],
            final_values: vec![0.0; n],
            context_of: vec![0; n],
            contexts: vec![Context {
                sequence: Sequence::new(vec![ReachAvoid {
                    reach: BoolFormula::Prop(p.clone()),
                    avoid: BoolFormula::False,
                }]),
                props: vec![p.clone()],
            }],
            next_values: vec![-1e6; 4],
            ..TrajectoryBatch::default()
        };
        let limits = BatchLimits {
            obs_len: 3,
            action: net.action,
            predicates: net.predicates.clone(),
            max_episode_length: 1000,
            num_stages: 1,
        };
        for (reward, log_prob) in [(1e6, -1e6), (-1e6, 1e6), (1e6, 0.0)] {
            let b = batch(reward, log_prob);
            assert_eq!(b.validate_for(&limits), Ok(()));
            let stats = ppo.update(std::slice::from_ref(&b));
            assert!(weights::check_finite(&ppo.weights()).is_ok(), "{stats:?}");
            for v in [stats.policy_loss, stats.value_loss, stats.grad_norm] {
                assert!(v.is_finite(), "{stats:?}");
            }
        }
        let beyond = batch(1.0, -1e30);
        assert!(beyond.validate().is_err());
        let stats = ppo.update(std::slice::from_ref(&beyond));
        assert!(stats.skipped > 0, "{stats:?}");
        assert!(weights::check_finite(&ppo.weights()).is_ok());
        assert!(stats.policy_loss.is_finite() && stats.explained_variance.is_finite());
    }
}

//! Rollouts for training: (weights, environments, sequence source) → [`TrajectoryBatch`].
//!
//! A [`Collector`] owns a [`VecEnv`], the curriculum that supplies its tasks, and an inference
//! copy of the policy. Each call to [`Collector::collect`] steps every environment `num_steps`
//! times with actions sampled from the policy, conditioned on each task's remaining
//! reach-avoid sequence, and returns the transitions tagged with the policy version.

use policy::inference::InferencePolicy;
use policy::{NetConfig, weights};
use proto::{Context, EpisodeStats, Sequence, TrajectoryBatch};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rustc_hash::FxHashMap;

use crate::curriculum::Curriculum;
use crate::env::EnvConfig;
use crate::tasks::{Status, Task, Tracker};
use crate::vec_env::VecEnv;

/// What the policy conditions on for a curriculum task: the remaining sequence (a reach-stay
/// task shows its stay step twice, as the evaluation's loop unrolling does) and the task's
/// propositions.
pub fn task_context(task: &Task) -> Context {
    match &task.tracker {
        Tracker::Sequence(t) => {
            let mut steps = t.remaining().to_vec();
            if t.spec().repeat_last > 1
                && let Some(last) = steps.last().cloned()
            {
                steps.push(last);
            }
            Context {
                sequence: Sequence::new(steps),
                props: t.propositions().to_vec(),
            }
        }
        Tracker::Ltl(t) => Context {
            sequence: Sequence::default(),
            props: t.propositions().to_vec(),
        },
    }
}

/// One actor's environments, curriculum and policy copy.
pub struct Collector {
    pub actor_id: u32,
    vec: VecEnv,
    curriculum: Curriculum,
    policy: InferencePolicy,
    rng: ChaCha8Rng,
    contexts: Vec<Context>,
    allowed: Vec<bool>,
    actions: Vec<f32>,
    eps: Vec<bool>,
}

impl Collector {
    /// `num_envs` environments of `env`, tasks from `curriculum`, the policy of `net` (fresh
    /// weights until [`Collector::load_weights`]). `seed` fixes environments and sampling.
    pub fn new(
        env: &EnvConfig,
        mut curriculum: Curriculum,
        net: NetConfig,
        num_envs: usize,
        seed: u64,
        actor_id: u32,
    ) -> Self {
        let vec = VecEnv::new(env, num_envs, seed, &mut curriculum);
        let contexts = (0..num_envs).map(|i| task_context(vec.task(i))).collect();
        let width = vec.action_space().width();
        Collector {
            actor_id,
            vec,
            curriculum,
            policy: InferencePolicy::new(net, seed),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0xac70),
            contexts,
            allowed: vec![false; num_envs],
            actions: vec![0.0; num_envs * width],
            eps: vec![false; num_envs],
        }
    }

    /// Loads versioned weights; returns the version.
    pub fn load_weights(&mut self, bytes: &[u8]) -> Result<u64, weights::WeightsError> {
        let _time = proto::profile::span(proto::profile::Phase::LoadWeights);
        self.policy.load(bytes)
    }

    /// The network the policy copy was built for.
    pub fn net(&self) -> &NetConfig {
        &self.policy.net
    }

    pub fn curriculum(&self) -> &Curriculum {
        &self.curriculum
    }

    pub fn num_envs(&self) -> usize {
        self.vec.num_envs()
    }

    /// Steps every environment `num_steps` times under the current policy.
    pub fn collect(&mut self, num_steps: usize) -> TrajectoryBatch {
        let _time = proto::profile::span(proto::profile::Phase::Collect);
        let n = self.vec.num_envs();
        let obs_len = self.vec.obs_len();
        let width = self.vec.action_space().width();
        let mut batch = TrajectoryBatch {
            actor_id: self.actor_id,
            policy_version: self.policy.version(),
            num_envs: n,
            num_steps,
            obs_len,
            action_width: width,
            obs: Vec::with_capacity(num_steps * n * obs_len),
            actions: Vec::with_capacity(num_steps * n * width),
            took_eps: Vec::with_capacity(num_steps * n),
            eps_allowed: Vec::with_capacity(num_steps * n),
            log_probs: Vec::with_capacity(num_steps * n),
            values: Vec::with_capacity(num_steps * n),
            rewards: Vec::with_capacity(num_steps * n),
            dones: Vec::with_capacity(num_steps * n),
            truncated: Vec::with_capacity(num_steps * n),
            final_values: Vec::with_capacity(num_steps * n),
            context_of: Vec::with_capacity(num_steps * n),
            ..TrajectoryBatch::default()
        };
        let mut ids: FxHashMap<Context, u32> = FxHashMap::default();
        for _ in 0..num_steps {
            self.vec.epsilon_mask(&mut self.allowed);
            let ctx_refs: Vec<&Context> = self.contexts.iter().collect();
            let choices = self.policy.act(
                self.vec.obs(),
                &ctx_refs,
                &self.allowed,
                false,
                &mut self.rng,
                &mut self.actions,
            );
            batch.obs.extend_from_slice(self.vec.obs());
            batch.actions.extend_from_slice(&self.actions);
            for (i, c) in choices.iter().enumerate() {
                self.eps[i] = c.epsilon;
                batch.took_eps.push(c.epsilon);
                batch.eps_allowed.push(self.allowed[i]);
                batch.log_probs.push(c.log_prob);
                batch.values.push(c.value);
                let len = ids.len() as u32;
                let id = *ids.entry(self.contexts[i].clone()).or_insert_with(|| {
                    batch.contexts.push(self.contexts[i].clone());
                    len
                });
                batch.context_of.push(id);
            }
            // An action width mismatch cannot happen: the buffer is sized from the space.
            if let Err(e) = self
                .vec
                .step(&self.actions, &self.eps, &mut self.curriculum)
            {
                tracing::error!(%e, "vectorised step refused its buffers");
            }
            batch.rewards.extend_from_slice(self.vec.rewards());
            // Time-limit truncations: the critic's value of the episode's last state (under
            // the context it ended with), so the learner can bootstrap through the cut.
            let cut: Vec<usize> = (0..n).filter(|&i| self.vec.truncated()[i]).collect();
            let mut finals = vec![0f32; n];
            if !cut.is_empty() {
                let obs: Vec<f32> = cut
                    .iter()
                    .flat_map(|&i| self.vec.final_obs(i).iter().copied())
                    .collect();
                let ctxs: Vec<&Context> = cut.iter().map(|&i| &self.contexts[i]).collect();
                for (k, v) in self.policy.values(&obs, &ctxs).into_iter().enumerate() {
                    finals[cut[k]] = v;
                }
            }
            for (i, &fin) in finals.iter().enumerate() {
                batch
                    .dones
                    .push(self.vec.terminated()[i] || self.vec.truncated()[i]);
                batch.truncated.push(self.vec.truncated()[i]);
                batch.final_values.push(fin);
                if self.vec.changed()[i] {
                    self.contexts[i] = task_context(self.vec.task(i));
                }
            }
            for e in self.vec.finished() {
                batch.episodes.push(EpisodeStats {
                    ret: e.ret,
                    length: e.len,
                    success: e.status == Status::Success,
                    stage: e.stage.unwrap_or(0) as u32,
                });
            }
        }
        let ctx_refs: Vec<&Context> = self.contexts.iter().collect();
        batch.next_values = self.policy.values(self.vec.obs(), &ctx_refs);
        batch.curriculum = Some(self.curriculum.state());
        batch.stage = self.curriculum.stage() as u32;
        batch
    }

    /// The policy copy (for evaluation episodes with the same weights).
    pub fn policy_mut(&mut self) -> &mut InferencePolicy {
        &mut self.policy
    }
}

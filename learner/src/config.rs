//! Training configuration: PPO hyperparameters (the paper's Table 4 as defaults) and run
//! settings, readable from TOML. `configs/<env>.toml` holds each environment's defaults.

use actor::EnvKind;
use actor::curriculum::{CurriculumConfig, CurriculumSpec};
use policy::{MeanHead, Sizes, StdHead};
use serde::{Deserialize, Serialize};

/// PPO hyperparameters (Table 4 of the paper).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpoConfig {
    /// Environments stepped in parallel ("number of processes").
    pub num_envs: usize,
    /// Steps per environment per update.
    pub num_steps: usize,
    pub epochs: usize,
    /// Minibatch size ("batch size").
    pub minibatch_size: usize,
    pub gamma: f32,
    pub gae_lambda: f32,
    pub ent_coef: f32,
    pub vf_coef: f32,
    pub max_grad_norm: f32,
    pub clip_coef: f32,
    pub learning_rate: f64,
    pub adam_eps: f32,
    /// Total environment interactions.
    pub total_steps: u64,
    pub max_episode_length: usize,
    /// Normalise advantages per minibatch (DeepLTL's PyTorch code does not).
    pub norm_adv: bool,
    /// Clip the value loss around the old values, as CleanRL does.
    pub clip_vloss: bool,
    /// Bootstrap time-limit truncations from the critic's value of the last state. The
    /// paper's code (torch_ac) treats them as terminal, and so do we by default: on our tiny
    /// smoke task bootstrapping made the policy collapse after it had learned.
    #[serde(default)]
    pub bootstrap_truncated: bool,
    /// Decay the learning rate linearly to 0 over `total_steps`, as CleanRL does (the paper's
    /// code keeps it constant).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub anneal_lr: bool,
    /// Decay the entropy coefficient linearly to 0 over `total_steps` (an entropy schedule;
    /// the paper keeps it constant).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub anneal_ent: bool,
    /// With `anneal_lr` / `anneal_ent`: hold the rates until the run's last this many steps,
    /// then decay them linearly to 0, so that a finish resumed from any step anneals alike.
    /// Absent: the decay spans all of `total_steps`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub anneal_last_steps: Option<u64>,
    /// The reward of a step that violates its task, in place of the tasks' −1 (the paper's):
    /// a larger penalty weighs safety against speed in the critic's targets. Absent: −1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub violation_reward: Option<f32>,
}

impl PpoConfig {
    /// Table 4, continuous environments (RGBZoneEnv, XYZEnv, XYXYEnv).
    pub fn paper_continuous() -> Self {
        PpoConfig {
            num_envs: 128,
            num_steps: 1024,
            epochs: 5,
            minibatch_size: 32768,
            gamma: 0.998,
            gae_lambda: 0.95,
            ent_coef: 0.003,
            vf_coef: 0.5,
            max_grad_norm: 1.0,
            clip_coef: 0.2,
            learning_rate: 5e-4,
            adam_eps: 1e-8,
            total_steps: 100_000_000,
            max_episode_length: 1000,
            norm_adv: false,
            clip_vloss: true,
            bootstrap_truncated: false,
            anneal_lr: false,
            anneal_ent: false,
            anneal_last_steps: None,
            violation_reward: None,
        }
    }

    /// Table 4, FalloutWorld, with advantages normalised per minibatch. Table 4 does not say
    /// either way; without it FalloutWorld's sparse advantages (≈ 0.01) are outweighed by the
    /// entropy bonus of 0.03 and the policy stays uniform (README, "FalloutWorld").
    pub fn paper_discrete() -> Self {
        PpoConfig {
            num_envs: 128,
            num_steps: 512,
            epochs: 4,
            minibatch_size: 4096,
            gamma: 0.993,
            ent_coef: 0.03,
            total_steps: 50_000_000,
            max_episode_length: 300,
            norm_adv: true,
            ..Self::paper_continuous()
        }
    }

    /// The paper's values for an environment.
    pub fn paper(env: &str) -> Self {
        if env == "fallout" {
            Self::paper_discrete()
        } else {
            Self::paper_continuous()
        }
    }

    /// Transitions per update.
    pub fn batch_size(&self) -> usize {
        self.num_envs * self.num_steps
    }

    /// The learning rate of update `update` (0-based): constant, or with `anneal_lr` the
    /// linear decay `lr · (1 − update / updates)` over the run's `total_steps`.
    pub fn learning_rate_at(&self, update: u64) -> f64 {
        if !self.anneal_lr {
            return self.learning_rate;
        }
        self.learning_rate * self.remaining(update)
    }

    /// The entropy coefficient of update `update`: constant, or with `anneal_ent` the same
    /// linear decay as `anneal_lr`.
    pub fn ent_coef_at(&self, update: u64) -> f32 {
        if !self.anneal_ent {
            return self.ent_coef;
        }
        (self.ent_coef as f64 * self.remaining(update)) as f32
    }

    /// The share of the rates left at `update`, in [0, 1]: `1 − update / updates` over the
    /// run's `updates`, or with `anneal_last_steps` N the steps left over N, capped at 1.
    fn remaining(&self, update: u64) -> f64 {
        let batch = self.batch_size().max(1) as f64;
        let updates = (self.total_steps as f64 / batch).ceil().max(1.0);
        match self.anneal_last_steps {
            None => (1.0 - update as f64 / updates).clamp(0.0, 1.0),
            Some(n) => {
                let left = (updates - update as f64).max(0.0) * batch;
                (left / (n.max(1) as f64)).clamp(0.0, 1.0)
            }
        }
    }

    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("num_envs", self.num_envs),
            ("num_steps", self.num_steps),
            ("epochs", self.epochs),
            ("minibatch_size", self.minibatch_size),
        ];
        for (name, v) in positive {
            if v == 0 {
                return Err(format!("ppo.{name} must be positive"));
            }
        }
        if !(0.0..=1.0).contains(&self.gamma) || !(0.0..=1.0).contains(&self.gae_lambda) {
            return Err("ppo.gamma and ppo.gae_lambda must lie in [0, 1]".into());
        }
        if self.anneal_last_steps == Some(0) {
            return Err("ppo.anneal_last_steps must be positive".into());
        }
        if let Some(r) = self.violation_reward
            && !(r.is_finite() && r < 0.0)
        {
            return Err(format!(
                "ppo.violation_reward must be a negative number, got {r}"
            ));
        }
        if !self.learning_rate.is_finite() || self.learning_rate <= 0.0 {
            return Err("ppo.learning_rate must be positive".into());
        }
        Ok(())
    }
}

/// A whole training configuration file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    pub ppo: PpoConfig,
    /// Use the paper's layer sizes (`false`: small networks, for smoke runs).
    #[serde(default = "yes")]
    pub paper_networks: bool,
    /// Actors in the embedded single-process run; environments are split among them.
    #[serde(default = "one")]
    pub num_actors: usize,
    /// Checkpoint every this many updates.
    #[serde(default = "ten")]
    pub checkpoint_every: usize,
    /// Layer sizes that replace those of `paper_networks`, by name (`policy::Sizes`' fields,
    /// e.g. `actor_critic = [128, 128]`): the CPU profiles.
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub sizes: toml::Table,
    /// Continuous actions: `bounded` (the paper's state-dependent head, default), `log_std`
    /// (state-independent learned log standard deviations) or `state_log_std` (a learned log
    /// standard deviation per state, squashed into a fixed range).
    #[serde(default, skip_serializing_if = "is_bounded")]
    pub std_head: StdHead,
    /// With `std_head = "log_std"` or `"state_log_std"`: the standard deviation actions start
    /// from (default
    /// ln 2 ≈ 0.69, the bounded head's at initialisation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_std: Option<f32>,
    /// `"linear"`: the actor's mean without the paper's `tanh` (the environment clips).
    #[serde(default, skip_serializing_if = "MeanHead::is_tanh")]
    pub mean_head: MeanHead,
    /// The embedded run's actors collect the next rollout while the learner updates (policy lag
    /// 1, deterministic; `learner::training::Pacing::Pipelined`). Off: each rollout waits for the
    /// update before it (synchronous PPO, as the paper trains).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub pipeline: bool,
    /// Grid observations (FalloutWorld): the network also reads each channel's centroid, so
    /// the agent's cell as two numbers (`policy::NetConfig::grid_coordinates`). Not the paper's.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub grid_coordinates: bool,
    /// Grid observations (FalloutWorld): the network also reads the cells within this radius
    /// of the agent, every channel (`policy::NetConfig::grid_window`; 0: none). Not the paper's.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub grid_window: usize,
    /// Grid observations (FalloutWorld): the sequence embedding scales and shifts the first
    /// convolution's channels, which also read their cells' coordinates
    /// (`policy::NetConfig::grid_task_film`). Not the paper's.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub grid_task_film: bool,
    /// PlatoLTL over grid observations (FalloutWorld): predicates whose cell parameters are
    /// also embedded as offsets from the agent's cell, e.g. `["loc"]`
    /// (`policy::NetConfig::relative_predicates`; the run's network checks them). Not the
    /// paper's.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub relative_predicates: Vec<String>,
    /// A curriculum that replaces the paper's (Table 5) for the run's environment: `window`,
    /// `metric`, `fallback` and `[[curriculum.stages]]` as in `actor/data/curricula.toml`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curriculum: Option<CurriculumSpec>,
}

fn is_zero(v: &usize) -> bool {
    *v == 0
}

fn is_bounded(h: &StdHead) -> bool {
    *h == StdHead::Bounded
}

fn yes() -> bool {
    true
}
fn one() -> usize {
    1
}
fn ten() -> usize {
    10
}

impl TrainConfig {
    pub fn paper(env: &str) -> Self {
        TrainConfig {
            ppo: PpoConfig::paper(env),
            paper_networks: true,
            num_actors: 1,
            checkpoint_every: 10,
            sizes: toml::Table::new(),
            std_head: StdHead::Bounded,
            initial_std: None,
            mean_head: MeanHead::Tanh,
            pipeline: false,
            grid_coordinates: false,
            grid_window: 0,
            grid_task_film: false,
            relative_predicates: Vec::new(),
            curriculum: None,
        }
    }

    /// The curriculum the run's actors follow on `env`: the `[curriculum]` table, or the
    /// paper's.
    pub fn curriculum(&self, env: EnvKind) -> Result<CurriculumConfig, String> {
        match &self.curriculum {
            None => Ok(CurriculumConfig::paper(env)),
            Some(spec) => spec.for_env(env).map_err(|e| format!("[curriculum]: {e}")),
        }
    }

    /// Parses TOML, naming the problem on error.
    pub fn from_toml(text: &str) -> Result<Self, String> {
        let c: TrainConfig = toml::from_str(text).map_err(|e| format!("invalid config: {e}"))?;
        c.ppo.validate()?;
        if let Some(s) = c.initial_std {
            if !c.std_head.takes_initial_std() {
                return Err("initial_std needs std_head = \"log_std\" or \"state_log_std\"".into());
            }
            if !(s.is_finite() && s > 0.0 && s <= 10.0) {
                return Err(format!("initial_std = {s} is not a deviation in (0, 10]"));
            }
            let (lo, hi) = (policy::config::LOG_STD_MIN, policy::config::LOG_STD_MAX);
            if c.std_head == StdHead::StateLogStd && !(lo < s.ln() && s.ln() < hi) {
                return Err(format!(
                    "initial_std = {s} is outside state_log_std's range (e^{lo}, e^{hi})"
                ));
            }
        }
        if c.grid_window > policy::config::MAX_GRID_WINDOW {
            return Err(format!(
                "grid_window = {} is above {}",
                c.grid_window,
                policy::config::MAX_GRID_WINDOW
            ));
        }
        for env in EnvKind::ALL {
            c.sizes(env)?;
        }
        // Which environment the table is for is only known at training; here it must fit one.
        if c.curriculum.is_some() {
            let tried: Vec<Result<CurriculumConfig, String>> =
                EnvKind::ALL.iter().map(|&env| c.curriculum(env)).collect();
            if !tried.iter().any(Result::is_ok) {
                return Err(tried.into_iter().find_map(Result::err).unwrap_or_default());
            }
        }
        Ok(c)
    }

    /// The layer sizes for `env`: the base sizes (`paper_networks`) with `[sizes]` applied.
    pub fn sizes(&self, env: EnvKind) -> Result<Sizes, String> {
        let base = crate::setup::base_sizes(env, self.paper_networks);
        if self.sizes.is_empty() {
            return Ok(base);
        }
        let mut table = toml::Table::try_from(&base).map_err(|e| format!("sizes: {e}"))?;
        for (key, value) in &self.sizes {
            if !table.contains_key(key) {
                let known: Vec<&str> = table.keys().map(String::as_str).collect();
                return Err(format!(
                    "[sizes]: unknown layer size `{key}` (known: {})",
                    known.join(", ")
                ));
            }
            table.insert(key.clone(), value.clone());
        }
        let sizes: Sizes = table
            .try_into()
            .map_err(|e| format!("[sizes]: {}", e.to_string().trim()))?;
        sizes.check_bounds().map_err(|e| format!("[sizes]: {e}"))?;
        Ok(sizes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_configs_are_the_paper_defaults() {
        for env in ["rgb_zone", "xyz", "xyxy", "fallout"] {
            let text = std::fs::read_to_string(format!(
                "{}/configs/{env}.toml",
                env!("CARGO_MANIFEST_DIR")
            ))
            .unwrap();
            assert_eq!(
                TrainConfig::from_toml(&text).unwrap(),
                TrainConfig::paper(env),
                "{env}"
            );
        }
        // The CPU configs change the rollout size and budget only.
        for env in ["xyz", "fallout"] {
            let text = std::fs::read_to_string(format!(
                "{}/configs/{env}-cpu.toml",
                env!("CARGO_MANIFEST_DIR")
            ))
            .unwrap();
            let mut cpu = TrainConfig::from_toml(&text).unwrap();
            let paper = TrainConfig::paper(env);
            assert!(cpu.ppo.batch_size() < paper.ppo.batch_size(), "{env}");
            cpu.ppo.num_envs = paper.ppo.num_envs;
            cpu.ppo.num_steps = paper.ppo.num_steps;
            cpu.ppo.minibatch_size = paper.ppo.minibatch_size;
            cpu.ppo.total_steps = paper.ppo.total_steps;
            cpu.checkpoint_every = paper.checkpoint_every;
            assert_eq!(cpu, paper, "{env}-cpu.toml");
            // The CPU profiles are those configs with smaller layers.
            let text = std::fs::read_to_string(format!(
                "{}/configs/{env}-cpu-small.toml",
                env!("CARGO_MANIFEST_DIR")
            ))
            .unwrap();
            let mut small = TrainConfig::from_toml(&text).unwrap();
            let kind: EnvKind = env.parse().unwrap();
            let (s, p) = (small.sizes(kind).unwrap(), paper.sizes(kind).unwrap());
            assert!(s.actor_critic.iter().sum::<usize>() < p.actor_critic.iter().sum::<usize>());
            small.sizes.clear();
            let text = std::fs::read_to_string(format!(
                "{}/configs/{env}-cpu.toml",
                env!("CARGO_MANIFEST_DIR")
            ))
            .unwrap();
            assert_eq!(
                small,
                TrainConfig::from_toml(&text).unwrap(),
                "{env}-cpu-small.toml"
            );
        }
        // XYZ's stable config is its CPU profile with the changes its header names.
        let read = |name: &str| {
            let path = format!("{}/configs/{name}", env!("CARGO_MANIFEST_DIR"));
            TrainConfig::from_toml(&std::fs::read_to_string(&path).unwrap()).unwrap()
        };
        let mut stable = read("xyz-cpu-stable.toml");
        let small = read("xyz-cpu-small.toml");

        assert_eq!(stable.std_head, StdHead::LogStd);
        assert_eq!(stable.mean_head, MeanHead::Linear);
        assert!(stable.ppo.anneal_lr && !stable.ppo.anneal_ent);
        assert_eq!(stable.ppo.ent_coef, 0.0);
        assert_eq!(stable.ppo.total_steps, 20_000_000);
        stable.std_head = StdHead::Bounded;
        stable.mean_head = MeanHead::Tanh;
        stable.ppo.anneal_lr = false;
        stable.ppo.ent_coef = small.ppo.ent_coef;
        stable.ppo.total_steps = small.ppo.total_steps;
        let xyz: EnvKind = "xyz".parse().unwrap();
        let (wide, narrow) = (stable.sizes(xyz).unwrap(), small.sizes(xyz).unwrap());
        assert_eq!(wide.actor_critic, vec![128, 128]);
        assert_eq!(narrow.actor_critic, vec![64, 64]);
        stable.sizes = small.sizes.clone();
        assert_eq!(stable, small);
        // RGBZoneEnv's and XYXYEnv's stable configs are XYZ's recipe with their own Table 4
        // discount and time limit, and their own widths; they keep the tanh mean their shipped
        // runs trained with.
        let xyz_stable = read("xyz-cpu-stable.toml");
        for (env, name) in [
            ("rgb_zone", "rgb_zone-cpu-stable.toml"),
            ("xyxy", "xyxy-cpu-stable.toml"),
        ] {
            let mut c = read(name);
            let paper = TrainConfig::paper(env);
            assert_eq!(
                (c.ppo.gamma, c.ppo.max_episode_length),
                (paper.ppo.gamma, paper.ppo.max_episode_length),
                "{name}"
            );
            assert_eq!(c.mean_head, MeanHead::Tanh, "{name}");
            c.mean_head = xyz_stable.mean_head;
            c.ppo.gamma = xyz_stable.ppo.gamma;
            c.ppo.max_episode_length = xyz_stable.ppo.max_episode_length;
            c.sizes = xyz_stable.sizes.clone();
            assert_eq!(c, xyz_stable, "{name}");
        }
        // RGBZoneEnv's ramp config is its stable config with the linear mean and the paper's
        // curriculum, two shorter-stay stages inserted before the fifth.
        let mut ramp = read("rgb_zone-cpu-ramp.toml");
        assert_eq!(ramp.mean_head, MeanHead::Linear);
        let rgb: EnvKind = "rgb_zone".parse().unwrap();
        let mut curriculum = ramp.curriculum(rgb).unwrap();
        let inserted: Vec<actor::curriculum::Stage> = curriculum.stages.drain(4..6).collect();
        assert_eq!(curriculum, actor::CurriculumConfig::paper(rgb));
        for (stage, stay) in inserted.iter().zip([5, 15]) {
            let mut s = stage.clone();
            let actor::curriculum::TaskShape::ReachStay(r) = &mut s.tasks[1].shape else {
                panic!("the inserted stages' second task is a reach-stay");
            };
            assert_eq!(r.stay, stay);
            r.stay = 30;
            s.kappa = Some(0.95);
            assert_eq!(
                s, curriculum.stages[4],
                "the paper's fifth stage but for stay and κ"
            );
        }
        ramp.mean_head = MeanHead::Tanh;
        ramp.curriculum = None;
        assert_eq!(ramp, read("rgb_zone-cpu-stable.toml"));
        // Its linear-mean config is the stable config with the linear mean alone.
        let mut linear = read("rgb_zone-cpu-stable-linear.toml");
        assert_eq!(linear.mean_head, MeanHead::Linear);
        linear.mean_head = MeanHead::Tanh;
        assert_eq!(
            linear,
            read("rgb_zone-cpu-stable.toml"),
            "rgb_zone-cpu-stable-linear.toml"
        );
        // Its wide config is the linear-mean config with wider networks alone.
        let mut wide = read("rgb_zone-cpu-stable-linear-wide.toml");
        let sizes = wide.sizes(EnvKind::RgbZone).expect("valid sizes");
        assert_eq!(
            (
                sizes.lidar_channels,
                sizes.lidar_proprio,
                sizes.lidar_out,
                sizes.actor_critic
            ),
            (vec![32, 64], 64, 256, vec![256, 256])
        );
        wide.sizes = read("rgb_zone-cpu-stable-linear.toml").sizes;
        assert_eq!(
            wide,
            read("rgb_zone-cpu-stable-linear.toml"),
            "rgb_zone-cpu-stable-linear-wide.toml"
        );
        // FalloutWorld's coordinates config is its CPU profile with the changes its header names.
        let mut coords = read("fallout-cpu-coords.toml");
        let small = read("fallout-cpu-small.toml");
        assert!(coords.grid_coordinates);
        assert_eq!(
            (coords.ppo.ent_coef, coords.ppo.total_steps),
            (0.01, 8_000_000)
        );
        let mut wide = read("fallout-cpu-local-wide.toml");
        let mut discounted = read("fallout-cpu-local-wide-g098.toml");
        let mut entropic = read("fallout-cpu-local-wide-g098-ent003.toml");
        // The annealed finish carries the 16M-step runs of the ent 0.03 file on to 20M.
        let mut annealed = read("fallout-cpu-local-wide-g098-ent003-anneal.toml");
        assert!(annealed.ppo.anneal_lr && annealed.ppo.anneal_ent);
        assert_eq!(annealed.ppo.total_steps, 20_000_000);
        (annealed.ppo.anneal_lr, annealed.ppo.anneal_ent) = (false, false);
        annealed.ppo.total_steps = entropic.ppo.total_steps;
        assert_eq!(
            annealed, entropic,
            "fallout-cpu-local-wide-g098-ent003-anneal.toml"
        );
        assert_eq!(entropic.ppo.ent_coef, 0.03);
        entropic.ppo.ent_coef = discounted.ppo.ent_coef;
        assert_eq!(
            entropic, discounted,
            "fallout-cpu-local-wide-g098-ent003.toml"
        );
        assert_eq!(discounted.ppo.gamma, 0.98);
        discounted.ppo.gamma = wide.ppo.gamma;
        assert_eq!(discounted, wide, "fallout-cpu-local-wide-g098.toml");
        let mut local = read("fallout-cpu-local.toml");
        let sizes = wide.sizes(EnvKind::Fallout).unwrap();
        assert_eq!((sizes.actor_critic, sizes.gru), (vec![256, 256], 64));
        wide.sizes = local.sizes.clone();
        assert_eq!(wide, local, "fallout-cpu-local-wide.toml");
        assert_eq!(local.grid_window, 3);
        local.grid_window = 0;
        assert_eq!(local, coords, "fallout-cpu-local.toml");
        coords.grid_coordinates = false;
        coords.ppo.ent_coef = small.ppo.ent_coef;
        coords.ppo.total_steps = small.ppo.total_steps;
        assert_eq!(coords, small);
        assert!(TrainConfig::from_toml("[ppo]\nnum_envs = 0").is_err());
        let mut c = TrainConfig::paper("xyz");
        c.ppo.num_envs = 0;
        let text = toml::to_string(&c).unwrap();
        assert!(
            TrainConfig::from_toml(&text)
                .unwrap_err()
                .contains("num_envs")
        );
    }

    #[test]
    fn initial_std_needs_the_log_std_head_and_a_deviation() {
        let base = toml::to_string(&TrainConfig::paper("xyz")).unwrap();
        let with = |head: &str, std: &str| {
            TrainConfig::from_toml(&format!("{head}initial_std = {std}\n{base}"))
        };
        let c = with("std_head = \"log_std\"\n", "0.3").unwrap();
        assert_eq!(c.initial_std, Some(0.3));
        assert!(with("", "0.3").unwrap_err().contains("log_std"));
        for bad in ["0.0", "-1.0", "11.0", "nan"] {
            let err = with("std_head = \"log_std\"\n", bad).unwrap_err();
            assert!(err.contains("initial_std"), "{bad}: {err}");
        }
        // The networks start there: the learned log std is ln 0.3.
        let mut net = crate::setup::net_config(EnvKind::Xyz, policy::Method::Plato, false);
        net.std_head = StdHead::LogStd;
        net.initial_std = c.initial_std;
        let model = policy::weights::build(&net, &policy::cpu_device(), 0);
        let log_std = model.log_std.expect("a log std").val().into_data();
        let v: Vec<f32> = log_std.try_to_vec::<f32>().unwrap();
        assert!(v.iter().all(|x| (x - 0.3f32.ln()).abs() < 1e-6), "{v:?}");

        // The per-state head takes it too, inside its squashing range only.
        let c = with("std_head = \"state_log_std\"\n", "0.3").unwrap();
        assert_eq!(c.initial_std, Some(0.3));
        for bad in ["0.005", "7.5"] {
            let err = with("std_head = \"state_log_std\"\n", bad).unwrap_err();
            assert!(err.contains("range"), "{bad}: {err}");
        }
        // Its networks start there in every state: the weights are small, the bias says 0.3.
        net.std_head = StdHead::StateLogStd;
        let model = policy::weights::build(&net, &policy::cpu_device(), 0);
        let bias = model
            .log_std_head
            .expect("a log std head")
            .bias
            .expect("a bias");
        let b: Vec<f32> = bias.val().into_data().try_to_vec::<f32>().unwrap();
        let std = policy::config::squashed_std;
        assert!(b.iter().all(|&z| (std(z) - 0.3).abs() < 1e-5), "{b:?}");
    }

    #[test]
    fn sizes_table_replaces_named_layers_and_rejects_the_rest() {
        let mut text = toml::to_string(&TrainConfig::paper("xyz")).unwrap();
        text.push_str("\n[sizes]\nactor_critic = [128, 96]\ngru = 48\n");
        let c = TrainConfig::from_toml(&text).unwrap();
        let s = c.sizes(EnvKind::Xyz).unwrap();
        let paper = Sizes::default();
        assert_eq!(s.actor_critic, vec![128, 96]);
        assert_eq!(s.gru, 48);
        assert_eq!(s.obs_mlp, paper.obs_mlp);
        // RGBZoneEnv's paper FiLM width stays where [sizes] does not name it.
        assert_eq!(c.sizes(EnvKind::RgbZone).unwrap().film_hidden, 512);
        // It survives the run files (JSON) unchanged.
        let json = serde_json::to_string(&c).unwrap();
        assert_eq!(serde_json::from_str::<TrainConfig>(&json).unwrap(), c);

        let base = toml::to_string(&TrainConfig::paper("xyz")).unwrap();
        assert!(!base.contains("std_head"), "the default is not written");
        let c = TrainConfig::from_toml(&format!("std_head = \"log_std\"\n{base}")).unwrap();
        assert_eq!(c.std_head, StdHead::LogStd);
        assert!(!base.contains("mean_head"), "the default is not written");
        let c = TrainConfig::from_toml(&format!("mean_head = \"linear\"\n{base}")).unwrap();
        assert_eq!(c.mean_head, MeanHead::Linear);
        let err = TrainConfig::from_toml(&format!("mean_head = \"relu\"\n{base}")).unwrap_err();
        assert!(err.contains("mean_head") || err.contains("relu"), "{err}");
        assert!(
            !base.contains("grid_coordinates"),
            "the default is not written"
        );
        let c = TrainConfig::from_toml(&format!("grid_coordinates = true\n{base}")).unwrap();
        assert!(c.grid_coordinates);
        assert!(
            toml::to_string(&c)
                .unwrap()
                .contains("grid_coordinates = true")
        );
        assert!(!base.contains("grid_window"), "the default is not written");
        let c = TrainConfig::from_toml(&format!("grid_window = 2\n{base}")).unwrap();
        assert_eq!(c.grid_window, 2);
        let err = TrainConfig::from_toml(&format!("grid_window = 11\n{base}")).unwrap_err();
        assert!(err.contains("grid_window = 11"), "{err}");
        assert!(
            !base.contains("grid_task_film"),
            "the default is not written"
        );
        let c = TrainConfig::from_toml(&format!("grid_task_film = true\n{base}")).unwrap();
        assert!(c.grid_task_film);
        let err = TrainConfig::from_toml(&format!("grid_task_film = 8\n{base}")).unwrap_err();
        assert!(err.contains("grid_task_film"), "{err}");
        assert!(
            !base.contains("relative_predicates"),
            "the default is not written"
        );
        let c =
            TrainConfig::from_toml(&format!("relative_predicates = [\"loc\"]\n{base}")).unwrap();
        assert_eq!(c.relative_predicates, vec!["loc".to_string()]);
        let back = TrainConfig::from_toml(&toml::to_string(&c).unwrap()).unwrap();
        assert_eq!(back.relative_predicates, c.relative_predicates);
        let err =
            TrainConfig::from_toml(&format!("relative_predicates = \"loc\"\n{base}")).unwrap_err();
        assert!(err.contains("relative_predicates"), "{err}");
        let err = TrainConfig::from_toml(&format!("std_head = \"free\"\n{base}")).unwrap_err();
        assert!(err.contains("std_head") || err.contains("free"), "{err}");
        for (bad, says) in [
            ("actor_crtic = [64]", "unknown layer size `actor_crtic`"),
            ("gru = 0", "gru = 0"),
            ("obs_mlp = [64, 100000]", "obs_mlp"),
            ("gru = \"wide\"", "[sizes]"),
        ] {
            let err = TrainConfig::from_toml(&format!("{base}\n[sizes]\n{bad}\n")).unwrap_err();
            assert!(err.contains(says), "{bad}: {err}");
        }
    }

    fn ten_updates_of_40_steps() -> PpoConfig {
        PpoConfig {
            num_envs: 4,
            num_steps: 10,
            total_steps: 400,
            ..PpoConfig::paper("xyz")
        }
    }

    #[test]
    fn annealed_learning_rate_falls_linearly_to_zero_over_the_run() {
        let mut c = ten_updates_of_40_steps();
        assert_eq!(c.learning_rate_at(7), c.learning_rate);
        c.anneal_lr = true;
        let lr: Vec<f64> = (0..12).map(|u| c.learning_rate_at(u)).collect();
        assert_eq!(lr[0], c.learning_rate);
        assert!((lr[5] - 0.5 * c.learning_rate).abs() < 1e-15);
        assert!(lr[9] > 0.0 && lr[9] < lr[8]);
        assert_eq!(lr[10], 0.0);
        assert_eq!(lr[11], 0.0);
        // Written only when on, so the shipped configs stay as they are.
        assert!(toml::to_string(&c).unwrap().contains("anneal_lr = true"));
        c.anneal_lr = false;
        assert!(!toml::to_string(&c).unwrap().contains("anneal_lr"));
        // The entropy schedule, the same decay, independently switched.
        assert_eq!(c.ent_coef_at(5), c.ent_coef);
        c.anneal_ent = true;
        assert!((c.ent_coef_at(5) - 0.5 * c.ent_coef).abs() < 1e-9);
        assert_eq!(c.ent_coef_at(10), 0.0);
        assert_eq!(c.learning_rate_at(5), c.learning_rate);
        assert!(toml::to_string(&c).unwrap().contains("anneal_ent = true"));
    }

    #[test]
    fn anneal_over_the_last_steps_holds_then_falls_to_zero() {
        let mut c = ten_updates_of_40_steps();
        c.anneal_lr = true;
        c.anneal_ent = true;
        c.anneal_last_steps = Some(160); // the last 4 updates
        for u in 0..=6 {
            assert_eq!(c.learning_rate_at(u), c.learning_rate, "update {u}");
        }
        for u in 6..=12u64 {
            let left = (10u64.saturating_sub(u) * 40) as f64 / 160.0;
            let want = c.learning_rate * left.min(1.0);
            assert!((c.learning_rate_at(u) - want).abs() < 1e-15, "update {u}");
            let ent = c.ent_coef as f64 * left.min(1.0);
            assert!((c.ent_coef_at(u) as f64 - ent).abs() < 1e-9, "update {u}");
        }
        // A longer run with the same window anneals its last 4 updates the same way.
        let mut longer = c.clone();
        longer.total_steps = 4000;
        for k in 0..=4u64 {
            assert_eq!(longer.learning_rate_at(96 + k), c.learning_rate_at(6 + k));
        }
        // Round-trips through TOML; written only when set; zero refused.
        let text = toml::to_string(&c).unwrap();
        assert!(text.contains("anneal_last_steps = 160"), "{text}");
        assert_eq!(toml::from_str::<PpoConfig>(&text).unwrap(), c);
        c.anneal_last_steps = None;
        assert!(!toml::to_string(&c).unwrap().contains("anneal_last_steps"));
        c.anneal_last_steps = Some(0);
        assert!(c.validate().unwrap_err().contains("anneal_last_steps"));
    }

    #[test]
    fn violation_reward_round_trips_and_must_be_a_penalty() {
        let mut c = ten_updates_of_40_steps();
        assert!(!toml::to_string(&c).unwrap().contains("violation_reward"));
        c.violation_reward = Some(-2.0);
        let text = toml::to_string(&c).unwrap();
        assert!(text.contains("violation_reward = -2.0"), "{text}");
        assert_eq!(toml::from_str::<PpoConfig>(&text).unwrap(), c);
        assert!(c.validate().is_ok());
        for bad in [0.0, 1.0, f32::NAN, f32::NEG_INFINITY] {
            c.violation_reward = Some(bad);
            let e = c.validate().unwrap_err();
            assert!(e.contains("ppo.violation_reward"), "{bad}: {e}");
        }
    }
}

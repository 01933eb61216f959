//! Training curricula (the paper's Appendix "Training Curricula", Table 5): stages of
//! increasingly hard reach-avoid and reach-stay sequences, and the rule that moves between
//! them.
//!
//! The paper's four curricula are data, `data/curricula.toml` (serde/TOML, see
//! [`CurriculumConfig`]); [`sampler`] turns a stage's task shape into a concrete sequence valid
//! on the current environment configuration.
//!
//! **Progression.** Outcomes of finished episodes enter a rolling window of the last
//! `window` (128) episodes *sampled in the current stage* (stragglers from an earlier stage are
//! ignored). Once the window is full and its metric reaches the stage's κ (`>=`), the stage
//! advances and the window is cleared. The metric is the success rate by default (the paper
//! calls κ a "success rate threshold"); `metric = "mean_return"` uses DeepLTL's mean return
//! instead (returns are +1/0/−1 here, so it is the success rate minus the violation rate).
//!
//! **Fallback.** With `fallback = { below = b, min_episodes = m }`, a stage other than the first
//! falls back one stage when it has run at least `m` episodes and its full window scores
//! below `b`; the window is cleared, so returning requires a fresh full window at κ. The
//! paper's curricula have no fallback (they only advance), so the shipped configurations
//! leave it out; it exists for runs that regress after a stage change.
//!
//! **Checkpoints.** [`Curriculum::state`] is the progress as `proto` carries it (stage, window,
//! counters, the sampler's ChaCha8 RNG position); [`Curriculum::from_state`] checks it against
//! the configuration and resumes exactly.

pub mod sampler;

use std::collections::VecDeque;
use std::sync::OnceLock;

use proto::curriculum::RngState;
pub use proto::curriculum::{CurriculumState, Outcome, StageChange};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::env::{AnyEnv, Env, EnvKind, EnvRng};
use crate::tasks::{SequenceSpec, Status, Task};
use crate::vec_env::{EpisodeEnd, TaskSource};

/// The shipped curricula (Table 5).
pub const CURRICULA_TOML: &str = include_str!("../../data/curricula.toml");

/// A count drawn uniformly from an inclusive range; serialised as `n` or `[lo, hi]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Span {
    pub lo: u32,
    pub hi: u32,
}

impl Span {
    pub fn one(n: u32) -> Span {
        Span { lo: n, hi: n }
    }

    pub fn new(lo: u32, hi: u32) -> Span {
        Span {
            lo: lo.min(hi),
            hi: lo.max(hi),
        }
    }

    pub fn draw(&self, rng: &mut EnvRng) -> u32 {
        if self.lo >= self.hi {
            self.lo
        } else {
            rng.random_range(self.lo..=self.hi)
        }
    }
}

impl Serialize for Span {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.lo == self.hi {
            s.serialize_u32(self.lo)
        } else {
            [self.lo, self.hi].serialize(s)
        }
    }
}

impl<'de> Deserialize<'de> for Span {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            One(u32),
            Two([u32; 2]),
        }
        Ok(match Raw::deserialize(d)? {
            Raw::One(n) => Span::one(n),
            Raw::Two([a, b]) => Span::new(a, b),
        })
    }
}

/// A reach-avoid task shape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReachAvoidShape {
    /// Number of steps.
    pub n: Span,
    /// Instances in disjunction in each β⁺.
    pub reach: Span,
    /// Instances in disjunction in each β⁻.
    pub avoid: Span,
    /// XYXY: conjunctions `xy_i & xy_j` in disjunction in each β⁺.
    #[serde(default)]
    pub reach_conj: Span,
    /// XYXY: conjunctions in each β⁻.
    #[serde(default)]
    pub avoid_conj: Span,
    /// Fallout: probability of a `rad` instance in each β⁻.
    #[serde(default)]
    pub p_rad: f64,
    /// Fallout: probability that a step with avoided cells draws one of them on a shortest
    /// path to its goal instead of at random, so that the agent must go around it (random
    /// cells seldom lie in the way).
    #[serde(default)]
    pub p_block: f64,
    /// Fallout: probability that a step with a `rad` instance takes, instead of its drawn
    /// threshold, one that the shortest path to its goal crosses by the least margin, so that
    /// the agent must tell cells just above a threshold from those under it.
    #[serde(default)]
    pub p_near: f64,
    /// Fallout: probability that every step with a `rad` instance avoids the first one's
    /// threshold, as ra16–ra18 do (drawn apart, two steps share one in a seventh of tasks).
    #[serde(default)]
    pub p_same_rad: f64,
    /// Fallout: probability that a step after the first avoids the previous step's cells
    /// again, as ra17 does (otherwise a cell is avoided at one step at most).
    #[serde(default)]
    pub p_keep_avoid: f64,
    /// Fallout: probability that a step's first avoided cell is the next step's goal, as in
    /// ra18 and φ23 (avoid a cell until another is reached, then reach it).
    #[serde(default)]
    pub p_avoid_next: f64,
    /// XYXY stage 3: step 1 reaches `xy_i`, step 2 reaches `xy_i & xy_j`.
    #[serde(default)]
    pub scaffold: bool,
}

impl ReachAvoidShape {
    /// `n` steps of `reach` instances in β⁺ and `avoid` in β⁻, fixed counts, no conjunctions,
    /// radiation or scaffold.
    pub fn plain(n: u32, reach: u32, avoid: u32) -> ReachAvoidShape {
        ReachAvoidShape {
            n: Span::one(n),
            reach: Span::one(reach),
            avoid: Span::one(avoid),
            reach_conj: Span::one(0),
            avoid_conj: Span::one(0),
            p_rad: 0.0,
            p_block: 0.0,
            p_near: 0.0,
            p_same_rad: 0.0,
            p_keep_avoid: 0.0,
            p_avoid_next: 0.0,
            scaffold: false,
        }
    }
}

/// A reach-stay task shape: `((ε, β⁻), (p, ¬p))`, the last step held `stay` steps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReachStayShape {
    pub stay: u32,
    /// Instances in disjunction in β⁻.
    pub avoid: Span,
}

/// Fallout's radiation reach-stay: `((ε, false), (¬rad, rad))`, held `stay` steps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RadStayShape {
    pub stay: u32,
}

/// A task shape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum TaskShape {
    ReachAvoid(ReachAvoidShape),
    ReachStay(ReachStayShape),
    RadStay(RadStayShape),
}

/// A task shape with its probability within the stage (P_seq).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageTask {
    pub p: f64,
    #[serde(flatten)]
    pub shape: TaskShape,
}

impl StageTask {
    /// The probabilities that the task's sampler draws against, by their config names (`p`
    /// is a weight within the stage, normalised over its tasks).
    fn probabilities(&self) -> Vec<(&'static str, f64)> {
        let mut ps = Vec::new();
        if let TaskShape::ReachAvoid(s) = &self.shape {
            ps.extend([
                ("p_rad", s.p_rad),
                ("p_block", s.p_block),
                ("p_near", s.p_near),
                ("p_same_rad", s.p_same_rad),
                ("p_keep_avoid", s.p_keep_avoid),
                ("p_avoid_next", s.p_avoid_next),
            ]);
        }
        ps
    }
}

/// One stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stage {
    /// Threshold for advancing; `None` on the final stage.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kappa: Option<f64>,
    pub tasks: Vec<StageTask>,
}

/// What the window measures.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    #[default]
    SuccessRate,
    MeanReturn,
}

/// The fallback rule (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fallback {
    pub below: f64,
    #[serde(default)]
    pub min_episodes: u64,
}

/// A curriculum for one environment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurriculumConfig {
    pub env: EnvKind,
    #[serde(default = "default_window")]
    pub window: usize,
    #[serde(default)]
    pub metric: Metric,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fallback: Option<Fallback>,
    pub stages: Vec<Stage>,
}

fn default_window() -> usize {
    128
}

/// A curriculum without its environment: a training configuration's `[curriculum]` table,
/// which replaces the paper's curriculum for the run's environment
/// ([`CurriculumSpec::for_env`]). Same keys as an entry of `data/curricula.toml` but `env`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurriculumSpec {
    #[serde(default = "default_window")]
    pub window: usize,
    #[serde(default)]
    pub metric: Metric,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fallback: Option<Fallback>,
    pub stages: Vec<Stage>,
}

impl CurriculumSpec {
    /// The curriculum on `env`, refused where a stage is empty or a task shape has no sampler
    /// on `env` (a reach-stay on FalloutWorld, a radiation stay elsewhere).
    pub fn for_env(&self, env: EnvKind) -> Result<CurriculumConfig, ConfigError> {
        for (stage, s) in self.stages.iter().enumerate() {
            if let Some(t) = s.tasks.iter().find(|t| !t.shape.applies_to(env)) {
                return Err(ConfigError::Shape {
                    env,
                    stage: stage + 1,
                    shape: t.shape.name(),
                });
            }
        }
        let c = CurriculumConfig {
            env,
            window: self.window,
            metric: self.metric,
            fallback: self.fallback,
            stages: self.stages.clone(),
        };
        c.validate()?;
        Ok(c)
    }
}

impl TaskShape {
    /// The shape's `type` in the TOML files.
    pub fn name(&self) -> &'static str {
        match self {
            TaskShape::ReachAvoid(_) => "reach_avoid",
            TaskShape::ReachStay(_) => "reach_stay",
            TaskShape::RadStay(_) => "rad_stay",
        }
    }

    /// Whether [`sampler::sample`] draws this shape on `env` (rather than warning and
    /// drawing a one-step reach).
    pub fn applies_to(&self, env: EnvKind) -> bool {
        match self {
            TaskShape::ReachAvoid(_) => true,
            TaskShape::ReachStay(_) => env == EnvKind::RgbZone,
            TaskShape::RadStay(_) => env == EnvKind::Fallout,
        }
    }
}

#[derive(Deserialize, Serialize)]
struct CurriculaFile {
    curriculum: Vec<CurriculumConfig>,
}

/// Errors in a curriculum configuration.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{0}")]
    Toml(#[from] toml::de::Error),
    #[error("curriculum for {0} has no stages")]
    NoStages(EnvKind),
    #[error("stage {stage} of the {env} curriculum has no task with positive probability")]
    NoTasks { env: EnvKind, stage: usize },
    #[error("window must be at least 1")]
    Window,
    #[error("no curriculum for {0}")]
    Missing(EnvKind),
    #[error(
        "stage {stage} of the {env} curriculum has a {shape} task, which {env} has no sampler for"
    )]
    Shape {
        env: EnvKind,
        stage: usize,
        shape: &'static str,
    },
    #[error("a curriculum state that does not fit its configuration: {0}")]
    State(String),
    #[error(
        "stage {stage} of the {env} curriculum: task {task}'s {name} is {value}, not in [0, 1]"
    )]
    Probability {
        env: EnvKind,
        stage: usize,
        task: usize,
        name: &'static str,
        value: f64,
    },
}

impl CurriculumConfig {
    /// Parses every curriculum of a file in the format of `data/curricula.toml`.
    pub fn parse_all(text: &str) -> Result<Vec<CurriculumConfig>, ConfigError> {
        let file: CurriculaFile = toml::from_str(text)?;
        for c in &file.curriculum {
            c.validate()?;
        }
        Ok(file.curriculum)
    }

    /// Serialises curricula to the TOML file format.
    pub fn to_toml(configs: &[CurriculumConfig]) -> Result<String, toml::ser::Error> {
        toml::to_string(&CurriculaFile {
            curriculum: configs.to_vec(),
        })
    }

    /// The paper's curriculum for `env` (Table 5).
    pub fn paper(env: EnvKind) -> CurriculumConfig {
        static ALL: OnceLock<Vec<CurriculumConfig>> = OnceLock::new();
        let all = ALL.get_or_init(|| match CurriculumConfig::parse_all(CURRICULA_TOML) {
            Ok(c) => c,
            Err(e) => {
                // Compiled in and checked by the tests.
                tracing::error!("data/curricula.toml is invalid: {e}");
                Vec::new()
            }
        });
        all.iter()
            .find(|c| c.env == env)
            .cloned()
            .unwrap_or_else(|| CurriculumConfig {
                env,
                window: 128,
                metric: Metric::SuccessRate,
                fallback: None,
                stages: vec![Stage {
                    kappa: None,
                    tasks: vec![StageTask {
                        p: 1.0,
                        shape: TaskShape::ReachAvoid(ReachAvoidShape::plain(1, 1, 0)),
                    }],
                }],
            })
    }

    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.stages.is_empty() {
            return Err(ConfigError::NoStages(self.env));
        }
        if self.window == 0 {
            return Err(ConfigError::Window);
        }
        for (i, s) in self.stages.iter().enumerate() {
            if !s.tasks.iter().any(|t| t.p > 0.0) {
                return Err(ConfigError::NoTasks {
                    env: self.env,
                    stage: i,
                });
            }
            for (k, t) in s.tasks.iter().enumerate() {
                for (name, value) in t.probabilities() {
                    if !(0.0..=1.0).contains(&value) {
                        return Err(ConfigError::Probability {
                            env: self.env,
                            stage: i,
                            task: k,
                            name,
                            value,
                        });
                    }
                }
            }
        }
        Ok(())
    }
}

/// A curriculum: configuration plus progress.
#[derive(Clone, Debug)]
pub struct Curriculum {
    config: CurriculumConfig,
    /// Current stage, 0-based.
    stage: usize,
    window: VecDeque<Outcome>,
    /// Episodes recorded (of any stage).
    episodes: u64,
    /// Episodes recorded in the current stage.
    stage_episodes: u64,
    changes: Vec<StageChange>,
    rng: EnvRng,
}

/// A ChaCha8 generator's position, as the wire and checkpoints carry it.
fn rng_state(rng: &EnvRng) -> RngState {
    RngState {
        seed: rng.get_seed(),
        stream: rng.get_stream(),
        word_pos: rng.get_word_pos(),
    }
}

/// The generator at a carried position.
fn rng_from_state(s: &RngState) -> EnvRng {
    let mut rng = EnvRng::from_seed(s.seed);
    rng.set_stream(s.stream);
    rng.set_word_pos(s.word_pos);
    rng
}

impl Curriculum {
    pub fn new(config: CurriculumConfig, seed: u64) -> Result<Curriculum, ConfigError> {
        config.validate()?;
        Ok(Curriculum::fresh(config, seed))
    }

    /// The paper's curriculum for `env`.
    pub fn paper(env: EnvKind, seed: u64) -> Curriculum {
        Curriculum::fresh(CurriculumConfig::paper(env), seed)
    }

    fn fresh(config: CurriculumConfig, seed: u64) -> Curriculum {
        Curriculum {
            config,
            stage: 0,
            window: VecDeque::new(),
            episodes: 0,
            stage_episodes: 0,
            changes: Vec::new(),
            rng: EnvRng::seed_from_u64(seed),
        }
    }

    /// Resumes from a checkpointed state, once it is checked against `config` (a state from
    /// the wire or a checkpoint file is not trusted).
    pub fn from_state(
        config: CurriculumConfig,
        state: CurriculumState,
    ) -> Result<Curriculum, ConfigError> {
        config.validate()?;
        state
            .check(config.stages.len(), config.window)
            .map_err(ConfigError::State)?;
        Ok(Curriculum {
            stage: state.stage,
            window: state.window,
            episodes: state.episodes,
            stage_episodes: state.stage_episodes,
            changes: state.changes,
            rng: rng_from_state(&state.rng),
            config,
        })
    }

    /// The progress to checkpoint: [`Curriculum::from_state`] of it continues exactly.
    pub fn state(&self) -> CurriculumState {
        CurriculumState {
            stage: self.stage,
            window: self.window.clone(),
            episodes: self.episodes,
            stage_episodes: self.stage_episodes,
            rng: rng_state(&self.rng),
            changes: self.changes.clone(),
        }
    }

    /// Episodes in the window, oldest first.
    pub fn window(&self) -> &VecDeque<Outcome> {
        &self.window
    }

    /// The stage changes so far.
    pub fn changes(&self) -> &[StageChange] {
        &self.changes
    }

    pub fn config(&self) -> &CurriculumConfig {
        &self.config
    }

    /// The current stage, 0-based (the paper's stage `stage() + 1`).
    pub fn stage(&self) -> usize {
        self.stage
    }

    pub fn num_stages(&self) -> usize {
        self.config.stages.len()
    }

    /// Jumps to a stage (clamped), clearing the window.
    pub fn set_stage(&mut self, stage: usize) {
        self.stage = stage.min(self.config.stages.len() - 1);
        self.window.clear();
        self.stage_episodes = 0;
    }

    /// The window's metric, once it holds at least one episode.
    pub fn metric(&self) -> Option<f64> {
        let w = &self.window;
        if w.is_empty() {
            return None;
        }
        let sum: f64 = match self.config.metric {
            Metric::SuccessRate => w.iter().map(|o| f64::from(u8::from(o.success))).sum(),
            Metric::MeanReturn => w.iter().map(|o| f64::from(o.ret)).sum(),
        };
        Some(sum / w.len() as f64)
    }

    /// Whether the window is full.
    pub fn window_full(&self) -> bool {
        self.window.len() >= self.config.window
    }

    /// Records a finished episode sampled in `stage` (ignored unless it is the current stage).
    /// Returns the stage change it triggered, if any.
    pub fn record(&mut self, stage: Option<usize>, ret: f32, success: bool) -> Option<StageChange> {
        if stage != Some(self.stage) {
            return None;
        }
        self.episodes += 1;
        self.stage_episodes += 1;
        self.window.push_back(Outcome { ret, success });
        while self.window.len() > self.config.window {
            self.window.pop_front();
        }
        if !self.window_full() {
            return None;
        }
        let metric = self.metric()?;
        let stage = self.stage;
        let last = self.config.stages.len() - 1;
        let target = match (self.config.stages[stage].kappa, self.config.fallback) {
            (Some(k), _) if stage < last && metric >= k => Some(stage + 1),
            (_, Some(fb))
                if stage > 0 && self.stage_episodes >= fb.min_episodes && metric < fb.below =>
            {
                Some(stage - 1)
            }
            _ => None,
        }?;
        let change = StageChange {
            from: stage,
            to: target,
            episode: self.episodes,
            metric,
        };
        tracing::info!(
            env = %self.config.env,
            from = stage + 1,
            to = target + 1,
            metric,
            episode = self.episodes,
            "curriculum stage change"
        );
        self.stage = target;
        self.window.clear();
        self.stage_episodes = 0;
        self.changes.push(change);
        Some(change)
    }

    /// Samples a task of the current stage on `env`'s current configuration (which the
    /// sampler may redraw, for FalloutWorld, to make the task feasible).
    pub fn sample(&mut self, env: &mut AnyEnv) -> Task {
        let stage = self.stage;
        let spec = self.sample_spec(env);
        Task::sequence(spec, Some(stage))
    }

    /// As [`Curriculum::sample`], returning the sequence only.
    pub fn sample_spec(&mut self, env: &mut AnyEnv) -> SequenceSpec {
        let stage = &self.config.stages[self.stage];
        let rng = &mut self.rng;
        let total: f64 = stage.tasks.iter().map(|t| t.p.max(0.0)).sum();
        let mut u = rng.random::<f64>() * total;
        let mut shape = &stage.tasks[0].shape;
        for t in &stage.tasks {
            if t.p <= 0.0 {
                continue;
            }
            shape = &t.shape;
            if u < t.p {
                break;
            }
            u -= t.p;
        }
        for _ in 0..10 {
            if let Some(spec) = sampler::sample(shape, env, rng) {
                return spec;
            }
        }
        tracing::warn!(
            env = %env.kind(),
            stage = self.stage + 1,
            "could not sample a valid task; using a trivial one"
        );
        SequenceSpec {
            sequence: proto::Sequence::new(vec![proto::ReachAvoid {
                reach: proto::BoolFormula::True,
                avoid: proto::BoolFormula::False,
            }]),
            repeat_last: 0,
        }
    }
}

impl TaskSource for Curriculum {
    fn begin(&mut self, env: &mut AnyEnv, rng: &mut EnvRng) -> Task {
        env.reset(rng, &[]);
        self.sample(env)
    }

    fn end(&mut self, episode: &EpisodeEnd) {
        self.record(
            episode.stage,
            episode.ret,
            episode.status == Status::Success,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_curricula_match_table_5() {
        let all = CurriculumConfig::parse_all(CURRICULA_TOML).unwrap();
        assert_eq!(all.len(), 4);
        for c in &all {
            assert_eq!(c.stages.len(), 7, "{}", c.env);
            assert_eq!(c.window, 128);
            assert!(c.stages[6].kappa.is_none());
            assert!(c.stages[..6].iter().all(|s| s.kappa.is_some()));
            for s in &c.stages {
                let p: f64 = s.tasks.iter().map(|t| t.p).sum();
                assert!((p - 1.0).abs() < 1e-12);
            }
        }
        let rgb = CurriculumConfig::paper(EnvKind::RgbZone);
        assert_eq!(rgb.stages[0].kappa, Some(0.9));
        let TaskShape::ReachStay(rs) = &rgb.stages[4].tasks[1].shape else {
            panic!("stage 5 reach-stay")
        };
        assert_eq!((rs.stay, rs.avoid), (30, Span::new(0, 1)));
        assert_eq!(rgb.stages[4].tasks[1].p, 0.6);
        let fo = CurriculumConfig::paper(EnvKind::Fallout);
        assert_eq!(fo.stages[0].kappa, Some(0.95));
        let TaskShape::ReachAvoid(ra) = &fo.stages[3].tasks[0].shape else {
            panic!("fallout stage 4")
        };
        assert_eq!((ra.avoid, ra.p_rad), (Span::one(1), 0.5));
        let TaskShape::RadStay(st) = &fo.stages[6].tasks[1].shape else {
            panic!("fallout stage 7 rad-stay")
        };
        assert_eq!(st.stay, 20);
        let xyxy = CurriculumConfig::paper(EnvKind::Xyxy);
        let TaskShape::ReachAvoid(ra) = &xyxy.stages[2].tasks[0].shape else {
            panic!("xyxy stage 3")
        };
        assert!(ra.scaffold);
        let TaskShape::ReachAvoid(ra) = &xyxy.stages[5].tasks[0].shape else {
            panic!("xyxy stage 6")
        };
        assert_eq!(ra.avoid_conj, Span::new(0, 1));
        let xyz = CurriculumConfig::paper(EnvKind::Xyz);
        let TaskShape::ReachAvoid(ra) = &xyz.stages[6].tasks[0].shape else {
            panic!("xyz stage 7")
        };
        assert_eq!((ra.reach, ra.avoid), (Span::new(1, 4), Span::new(0, 4)));
    }

    #[test]
    fn toml_round_trip() {
        let all = CurriculumConfig::parse_all(CURRICULA_TOML).unwrap();
        let text = CurriculumConfig::to_toml(&all).unwrap();
        let back = CurriculumConfig::parse_all(&text).unwrap();
        assert_eq!(all, back);
    }
}

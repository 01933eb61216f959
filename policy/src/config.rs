//! Network configuration: which method, which spaces, and the layer sizes of the paper's
//! Appendix "Training Hyperparameters" (the defaults).

use proto::{ActionSpace, ObsSpace, PredicateSpec, Proposition};
use serde::{Deserialize, Serialize};

use crate::observation::unit_coordinate;

/// The sequence-conditioning method: PlatoLTL or one of the paper's baselines.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Predicate token ‖ parameter embedding, fused, then GCN and GRU.
    Plato,
    /// DeepLTL: each Boolean formula as its set of satisfying assignments (assignment tokens,
    /// set network ρ), then GRU.
    Deepltl,
    /// LTL-GNN: proposition tokens, GCN and GRU.
    Ltlgnn,
    /// DeepLTL with tokens for proposition *positions* and the parameters appended to the
    /// observation.
    DeepltlNaive,
    /// LTL-GNN with position tokens and the parameters appended to the observation.
    LtlgnnNaive,
    /// SIAMS-like: position tokens, and a FiLM network on the parameters modulating the
    /// observation embedding.
    Siams,
}

impl Method {
    pub const ALL: [Method; 6] = [
        Method::Plato,
        Method::Deepltl,
        Method::Ltlgnn,
        Method::DeepltlNaive,
        Method::LtlgnnNaive,
        Method::Siams,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Method::Plato => "plato",
            Method::Deepltl => "deepltl",
            Method::Ltlgnn => "ltlgnn",
            Method::DeepltlNaive => "deepltl-naive",
            Method::LtlgnnNaive => "ltlgnn-naive",
            Method::Siams => "siams",
        }
    }

    pub fn parse(s: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == s)
    }

    /// Whether the sequence module reads assignment sets (DeepLTL) rather than formula trees.
    pub fn uses_assignments(self) -> bool {
        matches!(self, Method::Deepltl | Method::DeepltlNaive)
    }

    /// Whether propositions are tokens for their position in the task (the naive baselines and
    /// SIAMS), so that the parameters must reach the network another way.
    pub fn uses_position_tokens(self) -> bool {
        matches!(
            self,
            Method::DeepltlNaive | Method::LtlgnnNaive | Method::Siams
        )
    }

    /// Whether the task's parameters are appended to the observation.
    pub fn appends_params(self) -> bool {
        matches!(self, Method::DeepltlNaive | Method::LtlgnnNaive)
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Layer sizes. The defaults are the paper's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sizes {
    /// Predicate token embedding (PlatoLTL).
    pub predicate_token: usize,
    /// Predicate-specific linear parameter embedding (PlatoLTL).
    pub param_embedding: usize,
    /// Proposition embedding: PlatoLTL's fusion output, and the token size of the baselines.
    pub proposition: usize,
    /// GCN hidden layers.
    pub gcn_hidden: Vec<usize>,
    /// GCN output: the root embedding of a formula.
    pub gcn_out: usize,
    /// DeepLTL's set network ρ.
    pub rho: Vec<usize>,
    /// GRU hidden size: the sequence embedding.
    pub gru: usize,
    /// Observation MLP for vector observations: hidden layers then output.
    pub obs_mlp: Vec<usize>,
    /// LiDAR 1-D CNN channels (kernel 5, circular padding, average-pool 2 after each).
    pub lidar_channels: Vec<usize>,
    /// LiDAR proprioception linear layer.
    pub lidar_proprio: usize,
    /// LiDAR observation embedding.
    pub lidar_out: usize,
    /// Grid 2-D CNN channels (5×5 stride 2 first, then 3×3, no padding).
    pub grid_channels: Vec<usize>,
    /// Actor and critic hidden layers.
    pub actor_critic: Vec<usize>,
    /// SIAMS FiLM hidden layer (512 for RGBZoneEnv, 256 otherwise in the paper).
    pub film_hidden: usize,
}

impl Default for Sizes {
    fn default() -> Self {
        Sizes {
            predicate_token: 16,
            param_embedding: 16,
            proposition: 32,
            gcn_hidden: vec![64, 64],
            gcn_out: 32,
            rho: vec![64, 64],
            gru: 64,
            obs_mlp: vec![256, 256, 256],
            lidar_channels: vec![32, 64],
            lidar_proprio: 64,
            lidar_out: 512,
            grid_channels: vec![16, 32, 32, 64],
            actor_critic: vec![512, 512],
            film_hidden: 256,
        }
    }
}

impl Sizes {
    /// Small networks for smoke runs: fast, yet able to learn the first curriculum stages.
    pub fn small() -> Self {
        Sizes {
            predicate_token: 8,
            param_embedding: 8,
            proposition: 16,
            gcn_hidden: vec![32],
            gcn_out: 16,
            rho: vec![32],
            gru: 32,
            obs_mlp: vec![64, 64],
            lidar_channels: vec![8, 16],
            lidar_proprio: 16,
            lidar_out: 64,
            grid_channels: vec![8, 16],
            actor_critic: vec![64, 64],
            film_hidden: 32,
        }
    }

    /// Tiny networks for gradient checks and unit tests.
    pub fn tiny() -> Self {
        Sizes {
            predicate_token: 4,
            param_embedding: 4,
            proposition: 8,
            gcn_hidden: vec![8],
            gcn_out: 8,
            rho: vec![8],
            gru: 8,
            obs_mlp: vec![16, 16],
            lidar_channels: vec![4, 4],
            lidar_proprio: 8,
            lidar_out: 16,
            grid_channels: vec![4, 4],
            actor_critic: vec![16, 16],
            film_hidden: 8,
        }
    }
}

/// Widest layer a network configuration may ask for. An actor builds the network that a weights
/// message describes, so this bounds what a forged one can make it allocate (the paper's layers
/// are at most 512 wide).
pub const MAX_WIDTH: usize = 2048;
/// Most layers in one of the configuration's layer lists (the paper's have at most 4).
pub const MAX_LAYERS: usize = 6;
/// Largest token vocabulary (RGBZoneEnv's training grid has 1331 propositions).
pub const MAX_VOCAB: usize = 1 << 16;
/// Most propositions per task for position tokens (the templates have at most 9).
pub const MAX_PROPS: usize = 256;
/// Most propositions DeepLTL takes as true at once: it enumerates every such assignment.
pub const MAX_TRUE: usize = 3;

impl Sizes {
    /// Every size positive and at most [`MAX_WIDTH`], every list at most [`MAX_LAYERS`] long.
    pub fn check_bounds(&self) -> Result<(), String> {
        let scalars = [
            ("predicate_token", self.predicate_token),
            ("param_embedding", self.param_embedding),
            ("proposition", self.proposition),
            ("gcn_out", self.gcn_out),
            ("gru", self.gru),
            ("lidar_proprio", self.lidar_proprio),
            ("lidar_out", self.lidar_out),
            ("film_hidden", self.film_hidden),
        ];
        for (name, v) in scalars {
            if v == 0 || v > MAX_WIDTH {
                return Err(format!("{name} = {v} is not in 1..={MAX_WIDTH}"));
            }
        }
        let lists = [
            ("gcn_hidden", &self.gcn_hidden),
            ("rho", &self.rho),
            ("obs_mlp", &self.obs_mlp),
            ("lidar_channels", &self.lidar_channels),
            ("grid_channels", &self.grid_channels),
            ("actor_critic", &self.actor_critic),
        ];
        for (name, v) in lists {
            if v.len() > MAX_LAYERS || v.iter().any(|&w| w == 0 || w > MAX_WIDTH) {
                return Err(format!(
                    "{name} = {v:?}: at most {MAX_LAYERS} layers of 1..={MAX_WIDTH}"
                ));
            }
        }
        Ok(())
    }
}

/// How the continuous actor gives its standard deviation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StdHead {
    /// The paper's: `softplus(tanh(W·h + b))` per state, within (0.31, 1.31).
    #[default]
    Bounded,
    /// One learned log standard deviation per action dimension, the same in every state
    /// (CleanRL's), unbounded; it starts at the bounded head's initial `softplus(0)`.
    LogStd,
    /// A log standard deviation per state: `W·h + b` squashed by `tanh` into
    /// [`LOG_STD_MIN`, `LOG_STD_MAX`] (CleanRL's SAC actor), so the policy can be precise in
    /// some states and explore in others; it starts at `initial_std` in every state.
    StateLogStd,
}

/// How the continuous actor gives its mean action.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeanHead {
    /// The paper's: `tanh(W·h + b)`, inside the action box, so full speed needs saturation.
    #[default]
    Tanh,
    /// `W·h + b` unbounded (CleanRL's PPO); the environment clips the action to the box, so a
    /// mean beyond it acts at full speed whatever the noise.
    Linear,
}

impl MeanHead {
    pub fn is_tanh(&self) -> bool {
        *self == MeanHead::Tanh
    }
}

/// [`StdHead::StateLogStd`]: the smallest log standard deviation (σ ≈ 0.0067).
pub const LOG_STD_MIN: f32 = -5.0;
/// [`StdHead::StateLogStd`]: the largest log standard deviation (σ ≈ 7.4).
pub const LOG_STD_MAX: f32 = 2.0;

/// [`StdHead::StateLogStd`]: the standard deviation of a head output `z`,
/// `exp(LOG_STD_MIN + (tanh z + 1)·(LOG_STD_MAX − LOG_STD_MIN)/2)` (CleanRL's SAC squashing).
pub fn squashed_std(z: f32) -> f32 {
    ((z.tanh() + 1.0) * 0.5 * (LOG_STD_MAX - LOG_STD_MIN) + LOG_STD_MIN).exp()
}

/// [`StdHead::StateLogStd`]: the head output whose squashed log deviation is `log_std`, the
/// inverse of [`squashed_std`]'s logarithm (clamped just inside the range, where `atanh` is
/// finite).
pub fn squashed_log_std_inverse(log_std: f32) -> f32 {
    let unit = 2.0 * (log_std - LOG_STD_MIN) / (LOG_STD_MAX - LOG_STD_MIN) - 1.0;
    unit.clamp(-0.999, 0.999).atanh()
}

impl StdHead {
    /// Whether `initial_std` applies: the heads that start from a chosen deviation.
    pub fn takes_initial_std(self) -> bool {
        matches!(self, StdHead::LogStd | StdHead::StateLogStd)
    }
}

/// Everything that shapes a policy network.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetConfig {
    pub method: Method,
    pub obs: ObsSpace,
    pub action: ActionSpace,
    /// The predicates propositions instantiate (PlatoLTL embeds each with its own layers).
    pub predicates: Vec<PredicateSpec>,
    /// Token vocabulary of LTL-GNN and DeepLTL: the training propositions. Others map to an
    /// out-of-vocabulary token.
    pub vocab: Vec<Proposition>,
    /// Position tokens and appended parameters cover this many distinct propositions per task.
    pub max_props: usize,
    /// DeepLTL: at most this many propositions are true at once (the assignments enumerated).
    pub max_true: usize,
    pub sizes: Sizes,
    /// Continuous actions: how the standard deviation is parameterised.
    #[serde(default)]
    pub std_head: StdHead,
    /// Continuous actions: whether the mean goes through `tanh`.
    #[serde(default, skip_serializing_if = "MeanHead::is_tanh")]
    pub mean_head: MeanHead,
    /// `log_std` and `state_log_std` heads: the standard deviation they start from (default
    /// `softplus(0)` = ln 2).
    /// Only fresh networks use it; loaded weights carry their own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_std: Option<f32>,
    /// Grid observations: append each channel's centroid, `(x, y)` in `[-1, 1]`, to the
    /// flattened convolution output (FalloutWorld: the agent's cell, exactly). Not the paper's.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub grid_coordinates: bool,
    /// Grid observations: append every channel's `(2r+1)²` cells around the agent (channel
    /// 0's brightest cell, FalloutWorld's one-hot) and whether each lies inside the grid, for
    /// this radius `r` (0: none). Not the paper's.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub grid_window: usize,
    /// Grid observations: the sequence embedding scales and shifts each channel of the first
    /// convolution before its ReLU (FiLM), and that convolution also reads its cells' `(x, y)`:
    /// the map seen through the task, e.g. the radiation above the threshold to avoid or the
    /// side of the goal a cell lies on. Not the paper's.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub grid_task_film: bool,
    /// Grid observations, PlatoLTL: predicates whose two parameters name a cell (FalloutWorld's
    /// `loc`); each instance's parameter embedding also reads the cell's offset from the
    /// agent's (both normalised as the grid coordinates are), so `loc(x,y)` embeds as "this
    /// cell, that far from me" and a step towards or onto it is a comparison the sequence
    /// embedding already made. The embedding then depends on the agent's cell, so sequences
    /// are embedded per (context, cell) ([`crate::encode::TaskContext::origin`]). Not the
    /// paper's.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub relative_predicates: Vec<String>,
}

fn is_zero(v: &usize) -> bool {
    *v == 0
}

/// Largest [`NetConfig::grid_window`] radius.
pub const MAX_GRID_WINDOW: usize = 10;

impl NetConfig {
    /// A network for `method` over these spaces and predicates with the paper's sizes, no
    /// token vocabulary, one proposition slot, and every option that is not the paper's off;
    /// callers set the rest with struct-update syntax.
    pub fn new(
        method: Method,
        obs: ObsSpace,
        action: ActionSpace,
        predicates: Vec<PredicateSpec>,
    ) -> NetConfig {
        NetConfig {
            method,
            obs,
            action,
            predicates,
            vocab: Vec::new(),
            max_props: 1,
            max_true: 1,
            sizes: Sizes::default(),
            std_head: StdHead::default(),
            mean_head: MeanHead::default(),
            initial_std: None,
            grid_coordinates: false,
            grid_window: 0,
            grid_task_film: false,
            relative_predicates: Vec::new(),
        }
    }

    /// Whether this network can act in an environment of these spaces and predicates, at a
    /// bounded size. Actors check the configuration weights arrive with before building it.
    /// A predicate's domain may be absent (networks saved before domains existed) but not
    /// different.
    pub fn check_fits(
        &self,
        obs: ObsSpace,
        action: ActionSpace,
        predicates: &[PredicateSpec],
    ) -> Result<(), String> {
        if self.obs != obs {
            return Err(format!(
                "network for observations {:?}, the environment has {obs:?}",
                self.obs
            ));
        }
        if self.action != action {
            return Err(format!(
                "network for actions {:?}, the environment has {action:?}",
                self.action
            ));
        }
        let same = self.predicates.len() == predicates.len()
            && self.predicates.iter().zip(predicates).all(|(a, b)| {
                a.name == b.name
                    && a.arity == b.arity
                    && (a.ranges.is_empty() || a.ranges == b.ranges)
            });
        if !same {
            let names = |ps: &[PredicateSpec]| {
                ps.iter()
                    .map(|p| format!("{}/{}", proto::rejections::label(&p.name), p.arity))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            return Err(format!(
                "network for predicates [{}], the environment has [{}]",
                names(&self.predicates),
                names(predicates)
            ));
        }
        if self.vocab.len() > MAX_VOCAB
            || self.max_props == 0
            || self.max_props > MAX_PROPS
            || self.max_true > MAX_TRUE
        {
            return Err(format!(
                "vocabulary of {} (at most {MAX_VOCAB}), {} propositions per task (1..={MAX_PROPS}), {} true at once (at most {MAX_TRUE})",
                self.vocab.len(),
                self.max_props,
                self.max_true
            ));
        }
        if (self.grid_coordinates || self.grid_window > 0 || self.grid_task_film)
            && !matches!(self.obs, ObsSpace::Grid { .. })
        {
            return Err(format!(
                "grid_coordinates, grid_window and grid_task_film need grid observations, the network has {:?}",
                self.obs
            ));
        }
        if self.grid_window > MAX_GRID_WINDOW {
            return Err(format!(
                "grid_window = {} is above {MAX_GRID_WINDOW}",
                self.grid_window
            ));
        }
        self.check_relative_predicates()?;
        self.sizes.check_bounds()
    }

    /// [`NetConfig::relative_predicates`] name predicates of arity 2 of a PlatoLTL network
    /// over grid observations, each once.
    fn check_relative_predicates(&self) -> Result<(), String> {
        if self.relative_predicates.is_empty() {
            return Ok(());
        }
        if self.method != Method::Plato || !matches!(self.obs, ObsSpace::Grid { .. }) {
            return Err(format!(
                "relative_predicates need a PlatoLTL network over grid observations, this is {:?} over {:?}",
                self.method, self.obs
            ));
        }
        for (i, name) in self.relative_predicates.iter().enumerate() {
            if self.relative_predicates[..i].contains(name) {
                return Err(format!("relative_predicates names '{name}' twice"));
            }
            match self.predicates.iter().find(|p| &p.name == name) {
                None => {
                    return Err(format!(
                        "relative_predicates names '{name}', which the network has no predicate for"
                    ));
                }
                Some(p) if p.arity != 2 => {
                    return Err(format!(
                        "relative_predicates names '{name}', whose {} parameters are no cell (x, y)",
                        p.arity
                    ));
                }
                Some(_) => {}
            }
        }
        Ok(())
    }

    /// Whether predicate `g` (an index into [`NetConfig::predicates`]) also embeds its offset
    /// from the agent ([`NetConfig::relative_predicates`]).
    pub fn is_relative(&self, g: usize) -> bool {
        self.predicates
            .get(g)
            .is_some_and(|p| self.relative_predicates.contains(&p.name))
    }

    /// Whether sequence embeddings depend on the agent's cell.
    pub fn embeds_relative(&self) -> bool {
        !self.relative_predicates.is_empty()
    }

    /// Inputs of predicate `g`'s parameter embedding: its parameters, then for a relative
    /// predicate their offsets from the agent.
    pub fn param_input_width(&self, g: usize) -> usize {
        let arity = self.predicates.get(g).map_or(0, |p| p.arity);
        if self.is_relative(g) {
            2 * arity
        } else {
            arity
        }
    }

    /// The agent's cell in a grid observation row (channel 0's first largest value, as
    /// [`crate::observation::ObservationModule::grid_window`] finds it), as an index
    /// `y · width + x`; `None` without [`NetConfig::relative_predicates`] or grid observations.
    pub fn agent_cell(&self, obs_row: &[f32]) -> Option<u32> {
        let ObsSpace::Grid { height, width, .. } = self.obs else {
            return None;
        };
        if !self.embeds_relative() {
            return None;
        }
        let plane = &obs_row[..(height * width).min(obs_row.len())];
        if plane.is_empty() {
            return None;
        }
        let mut best = 0usize;
        for (i, &v) in plane.iter().enumerate() {
            if v > plane[best] {
                best = i;
            }
        }
        Some(best as u32)
    }

    /// Cell `cell` (`y · width + x`) as the normalised `(x, y)` the offsets of relative
    /// predicates start from: `2i/(n−1) − 1` on each axis, which is where a `loc` parameter
    /// over `[0, n−1]` normalises to.
    pub fn cell_origin(&self, cell: u32) -> [f32; 2] {
        let ObsSpace::Grid { height, width, .. } = self.obs else {
            return [0.0, 0.0];
        };
        let c = cell as usize;
        let w = width.max(1);
        [
            unit_coordinate(c % w, width),
            unit_coordinate(c / w, height),
        ]
    }

    /// Width of one proposition's parameter slot: the largest arity.
    pub fn param_width(&self) -> usize {
        self.predicates.iter().map(|p| p.arity).max().unwrap_or(0)
    }

    /// Length of the appended parameter vector (naive baselines, SIAMS).
    pub fn task_params_len(&self) -> usize {
        self.max_props * self.param_width()
    }

    /// Number of proposition tokens (the last is the out-of-vocabulary token).
    pub fn num_tokens(&self) -> usize {
        if self.method.uses_position_tokens() {
            self.max_props + 1
        } else {
            self.vocab.len() + 1
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The bias that starts a state-dependent head at `initial_std` gives that deviation
        /// back through the forward pass's squashing, anywhere inside the range.
        #[test]
        fn squashed_std_inverts_its_inverse(log_std in (LOG_STD_MIN + 0.01)..(LOG_STD_MAX - 0.01)) {
            let std = squashed_std(squashed_log_std_inverse(log_std));
            prop_assert!((std.ln() - log_std).abs() < 1e-3, "{} vs {}", std.ln(), log_std);
        }

        /// Every head output, however large, maps into the range.
        #[test]
        fn squashed_std_stays_in_range(z in -1e6f32..1e6) {
            let s = squashed_std(z);
            prop_assert!(LOG_STD_MIN.exp() * 0.999 <= s && s <= LOG_STD_MAX.exp() * 1.001, "{z} -> {s}");
        }
    }
}

//! Network configuration: which method, which spaces, and the layer sizes of the paper's
//! Appendix "Training Hyperparameters" (the defaults).

use proto::{ActionSpace, ObsSpace, PredicateSpec, Proposition};
use serde::{Deserialize, Serialize};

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
}

impl NetConfig {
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

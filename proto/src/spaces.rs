//! What a policy sees and does: observation and action spaces, and the predicates an
//! environment's propositions instantiate. Environments (actor) describe themselves with these;
//! networks (policy) are shaped by them.

use serde::{Deserialize, Serialize};

/// The layout of a flat `f32` observation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum ObsSpace {
    /// A plain vector (XYZEnv, XYXYEnv).
    Vector { dim: usize },
    /// `channels × bins` LiDAR readings, channel-major, followed by `proprio` values
    /// (RGBZoneEnv).
    Lidar {
        bins: usize,
        channels: usize,
        proprio: usize,
    },
    /// A `channels × height × width` image, channel-major (FalloutWorld).
    Grid {
        channels: usize,
        height: usize,
        width: usize,
    },
}

impl ObsSpace {
    /// Length of the flat observation.
    pub fn len(&self) -> usize {
        match *self {
            ObsSpace::Vector { dim } => dim,
            ObsSpace::Lidar {
                bins,
                channels,
                proprio,
            } => bins * channels + proprio,
            ObsSpace::Grid {
                channels,
                height,
                width,
            } => channels * height * width,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The action space, without the ε-action (which every policy adds).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum ActionSpace {
    /// Actions in `[-1, 1]^dim`.
    Continuous { dim: usize },
    /// One of `n` actions.
    Discrete { n: usize },
}

impl ActionSpace {
    /// Floats per action in a trajectory (a discrete action is stored as its index).
    pub fn width(&self) -> usize {
        match *self {
            ActionSpace::Continuous { dim } => dim,
            ActionSpace::Discrete { .. } => 1,
        }
    }
}

/// A predicate: its name and number of parameters, e.g. `pos/3`, `rad/1`.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct PredicateSpec {
    pub name: String,
    pub arity: usize,
}

impl PredicateSpec {
    pub fn new(name: impl Into<String>, arity: usize) -> Self {
        PredicateSpec {
            name: name.into(),
            arity,
        }
    }
}

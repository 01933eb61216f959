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

/// A predicate: its name, number of parameters and their domains, e.g. `pos/3` on [−1, 1]³,
/// `loc/2` on [0, 20]².
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PredicateSpec {
    pub name: String,
    pub arity: usize,
    /// Each parameter's domain `[lo, hi]`. Networks see parameters mapped linearly from it onto
    /// [−1, 1], as they see observations, so a grid coordinate up to 20 does not saturate the
    /// sequence module. Empty: parameters as given (networks saved before domains existed).
    #[serde(default)]
    pub ranges: Vec<[f64; 2]>,
}

impl PredicateSpec {
    /// A predicate whose parameters the networks see as given.
    pub fn new(name: impl Into<String>, arity: usize) -> Self {
        PredicateSpec {
            name: name.into(),
            arity,
            ranges: Vec::new(),
        }
    }

    /// A predicate whose every parameter lies in `[lo, hi]`.
    pub fn on(name: impl Into<String>, arity: usize, lo: f64, hi: f64) -> Self {
        PredicateSpec {
            ranges: vec![[lo, hi]; arity],
            ..PredicateSpec::new(name, arity)
        }
    }

    /// Parameter `i`'s value as networks see it: mapped from its domain onto [−1, 1] (values
    /// outside the domain map outside, linearly; unseen parameters may lie there).
    pub fn normalise(&self, i: usize, v: f64) -> f64 {
        match self.ranges.get(i) {
            Some(&[lo, hi]) if hi > lo => 2.0 * (v - lo) / (hi - lo) - 1.0,
            _ => v,
        }
    }
}

//! The PPO learner: configuration, the update, and (in later modules) training, evaluation
//! and checkpoints.

pub mod config;
pub mod ppo;

pub use config::{PpoConfig, TrainConfig};
pub use ppo::{Ppo, UpdateStats};

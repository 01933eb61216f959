//! The PPO learner: configuration, the update, training, evaluation, metrics and checkpoints.
//!
//! - [`config`]: PPO hyperparameters (Table 4) and run settings, as TOML;
//! - [`setup`]: network configuration per environment and method;
//! - [`ppo`]: the update, CleanRL-style;
//! - [`train`]: the loop that wires actors and the learner;
//! - [`eval`]: the paper's evaluation tables;
//! - [`metrics`]: CSV, TensorBoard events and learning-curve PNGs;
//! - [`checkpoint`]: exact resumption.

pub mod checkpoint;
pub mod config;
pub mod eval;
pub mod metrics;
pub mod ppo;
pub mod setup;
pub mod train;

pub use config::{PpoConfig, TrainConfig};
pub use ppo::{Ppo, UpdateStats};

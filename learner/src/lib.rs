//! The PPO learner: configuration, the update, training, evaluation, metrics and checkpoints.
//!
//! - [`config`]: PPO hyperparameters (Table 4) and run settings, as TOML;
//! - [`setup`]: network configuration per environment and method;
//! - [`ppo`]: the update, CleanRL-style;
//! - [`service`]: the learner over zenoh: trajectories in, versioned weights out;
//! - [`train`]: the embedded default: service, learner and actors in one process;
//! - [`signals`]: SIGTERM/SIGINT → checkpoint and stop;
//! - [`eval`]: the paper's evaluation tables;
//! - [`probe`]: goal-conditioning probes on FalloutWorld;
//! - [`metrics`]: CSV, TensorBoard events and learning-curve PNGs;
//! - [`report`]: several seeds and methods as the paper's tables and shaded curves;
//! - [`checkpoint`]: exact resumption;
//! - [`stats`]: `learner-stats.json`, refusals per sender.

pub mod checkpoint;
pub mod config;
pub mod eval;
pub mod metrics;
pub mod ppo;
pub mod probe;
pub mod report;
pub mod service;
pub mod setup;
pub mod signals;
pub mod stats;
pub mod train;

pub use config::{PpoConfig, TrainConfig};
pub use ppo::{Ppo, UpdateStats};

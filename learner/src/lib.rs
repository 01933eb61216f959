//! The PPO learner: configuration, the update, training, evaluation, metrics and checkpoints.
//!
//! - [`config`]: PPO hyperparameters (Table 4) and run settings, as TOML;
//! - [`setup`]: network configuration per environment and method;
//! - [`ppo`]: the update, CleanRL-style;
//! - [`training`]: the training loop, the learner over zenoh: trajectories in, versioned weights out;
//! - [`embedded`]: the embedded default: automaton service, learner and actors in one process;
//! - [`signals`]: SIGTERM/SIGINT → checkpoint and stop;
//! - [`error`]: [`LearnerError`], why a run could not start or go on;
//! - [`eval`]: the paper's evaluation tables;
//! - [`analysis`]: principal components of the proposition embeddings (`learner analyze`);
//! - [`probe`]: goal-conditioning probes on FalloutWorld;
//! - [`metrics`]: CSV, TensorBoard events and learning-curve PNGs;
//! - [`report`]: several seeds and methods as the paper's tables and shaded curves;
//! - [`props_report`]: the number-of-training-propositions ablation (RGB n³ grids);
//! - [`checkpoint`]: exact resumption;
//! - [`run_dir`]: a run's `run.json`, what it trained on;
//! - [`stats`]: `learner-stats.json`, refusals per sender.
//!
//! # One training step, file by file
//! 1. `actor/src/collector.rs`: `Collector::collect` steps the environments under the current
//!    weights into a `proto::TrajectoryBatch`;
//! 2. `actor/src/service.rs`: the actor publishes it on `P/trajectories/ID` (`proto::wire`);
//! 3. `learner/src/training.rs`: `gather_batches` checks and collects one batch per actor;
//! 4. `learner/src/ppo.rs`: `Ppo::update`, GAE then minibatch epochs of the PPO loss;
//! 5. `policy/src/model.rs`: the actor-critic the loss runs through;
//! 6. `learner/src/training.rs` publishes the new weights, which `actor/src/service.rs` loads.

pub mod analysis;
pub mod checkpoint;
pub mod config;
pub mod embedded;
pub mod error;
pub mod eval;
pub mod metrics;
pub mod ppo;
pub mod probe;
pub mod props_report;
pub mod report;
pub mod run_dir;
pub mod setup;
pub mod signals;
pub mod stats;
pub mod training;

pub use config::{PpoConfig, TrainConfig};
pub use error::LearnerError;
pub use ppo::{Ppo, UpdateStats};

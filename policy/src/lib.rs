//! PlatoLTL's networks and the paper's baselines, on burn's CPU backend (flex).
//!
//! Shared by actors (inference) and the learner (training):
//! - [`config`]: methods and layer sizes (the paper's defaults);
//! - [`encode`]: reach-avoid sequences → index arrays, each distinct context once;
//! - [`sequence`]: the sequence modules (PlatoLTL, LTL-GNN, DeepLTL, position tokens);
//! - [`observation`]: the observation modules (MLP, LiDAR CNN, grid CNN);
//! - [`model`]: the actor-critic;
//! - [`distribution`]: the mixed continuous/ε and categorical/ε distributions;
//! - [`layers`]: orthogonally initialised linear layers, ReLU MLPs, tensor helpers;
//! - [`inference`]: the policy as actors run it (no gradients, cached sequence embeddings);
//! - [`dense`]: the fused f32 forward pass actors use for MLP observation embeddings;
//! - [`weights`]: versioned safetensors weights, atomic and finite-checked loading;
//! - [`heap`]: allocator settings for processes that run the networks.
//!
//! # In one training step
//! Actors act with [`inference`]; the learner's PPO loss runs through [`model`] (step 5 of the
//! path in the `learner` crate's documentation), and [`weights`] carries the result back.

pub mod config;
pub mod dense;
pub mod distribution;
pub mod encode;
pub mod heap;
pub mod inference;
pub mod layers;
pub mod model;
pub mod observation;
pub mod sequence;
pub mod weights;

pub use burn;
pub use config::{MeanHead, Method, NetConfig, Sizes, StdHead};
pub use encode::{Encoded, TaskContext, encode};
pub use model::{ActorCritic, PolicyOutput};
pub use sequence::EncodedTensors;

/// The CPU device every network runs on: burn-flex, or with the `openblas` feature burn-ndarray,
/// whose matrix products are OpenBLAS's sgemm.
pub fn cpu_device() -> burn::prelude::Device {
    #[cfg(feature = "openblas")]
    #[allow(deprecated)]
    // burn-ndarray is deprecated in burn 0.22; measured here as a candidate
    let device = burn::prelude::Device::ndarray();
    #[cfg(not(feature = "openblas"))]
    let device = burn::prelude::Device::flex();
    device
}

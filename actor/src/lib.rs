//! The actor side of PlatoLTL: environments, proposition sets, curricula, tasks, rendering.
//!
//! Modules, from the simulator up:
//! - [`env`]: the four predicate-based environments (RGBZoneEnv, XYZEnv, XYXYEnv,
//!   FalloutWorld) behind one [`env::Env`] interface, with their labeling functions and
//!   alphabet constraints;
//! - [`propsets`]: training, unseen and continuous proposition sets, and the ablation's fixed
//!   sets;
//! - [`tasks`]: reach-avoid sequence tasks (training rewards), LTL formula tasks tracked
//!   through their LDBA (evaluation), and the paper's evaluation templates;
//! - [`curriculum`]: the paper's Table 5 curricula as data, stage progression and fallback,
//!   and the samplers that make tasks valid on a configuration;
//! - [`vec_env`]: N environments stepped together into contiguous buffers;
//! - [`collector`]: policy rollouts into trajectory batches for the learner;
//! - [`evaluate`]: policies on LTL specifications, re-planning on LDBA state changes;
//! - [`feasibility`]: whether a FalloutWorld episode's specification can be met at all, and
//!   in how few steps (the exact ceiling of an evaluation);
//! - [`pursuit`]: a controller that sees RGBZoneEnv's layout and drives to each next zone,
//!   the yardstick for learnt policies' episode lengths;
//! - [`random_episodes`]: random-policy episodes as JSON lines (the `rollout` command) and
//!   the `--task` syntax;
//! - [`service`]: the actor over zenoh: weights in, trajectories out;
//! - [`render`]: trajectory pictures (PNG);
//! - [`bench`]: environment throughput.
//!
//! # In one training step
//! Steps 1 and 2 of the path in the `learner` crate's documentation: [`collector`] steps the
//! environments into a batch, [`service`] publishes it and loads the weights that come back.

pub mod bench;
pub mod collector;
pub mod curriculum;
pub mod env;
pub mod evaluate;
pub mod feasibility;
pub mod propsets;
pub mod pursuit;
pub mod random_episodes;
pub mod render;
pub mod service;
pub mod tasks;
pub mod vec_env;

pub use curriculum::{Curriculum, CurriculumConfig, CurriculumState};
pub use env::{ActionSpace, AnyEnv, Env, EnvConfig, EnvKind, EnvRng, ObsSpace, Probe, RawState};
pub use propsets::{PropSet, PropSetConfig, PropSetKind};
pub use tasks::{LtlTask, Progress, SequenceSpec, SequenceTask, Status, Task};
pub use vec_env::{EpisodeEnd, TaskSource, VecEnv};

#[cfg(test)]
mod tests {
    /// Actors step environments on worker threads.
    #[test]
    fn thread_safe() {
        fn send<T: Send>() {}
        send::<crate::VecEnv>();
        send::<crate::Curriculum>();
        send::<crate::AnyEnv>();
        send::<crate::Task>();
    }
}

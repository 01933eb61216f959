//! Fixtures shared by the learner's integration tests: scratch directories that clean up
//! after themselves, small XYZEnv training configurations, and the options of an embedded run.

#![allow(dead_code)] // each test binary uses its own part of the fixtures

use std::path::{Path, PathBuf};

use actor::{EnvKind, PropSetKind};
use learner::TrainConfig;
use learner::embedded::TrainOptions;
use policy::Method;

/// burn's CPU device has one process-wide RNG: tests that build networks run one at a time so
/// each stays deterministic.
pub static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Holds [`SERIAL`] for the rest of a test, even after another test panicked holding it.
pub fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// A fresh, empty directory under the system's temporary directory, named for the test and
/// this process; removed when dropped (kept when the test panics, for a look at its files).
pub struct Scratch(PathBuf);

impl Scratch {
    pub fn new(name: &str) -> Scratch {
        let dir = std::env::temp_dir().join(format!("plato-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("a scratch directory");
        Scratch(dir)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }

    pub fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// XYZEnv's paper configuration with small networks, `envs` × `steps` transitions per update
/// and `updates` updates in all; no checkpoints unless a test asks.
pub fn small_xyz(envs: usize, steps: usize, updates: u64) -> TrainConfig {
    let mut c = TrainConfig::paper("xyz");
    c.paper_networks = false;
    c.checkpoint_every = 0;
    c.ppo.num_envs = envs;
    c.ppo.num_steps = steps;
    c.ppo.total_steps = updates * (envs * steps) as u64;
    c
}

/// An embedded PlatoLTL run on XYZEnv's continuous propositions, without progress output or
/// in-training evaluation.
pub fn xyz_run(out: &Path, seed: u64, config: TrainConfig, resume: bool) -> TrainOptions {
    TrainOptions {
        env: EnvKind::Xyz,
        method: Method::Plato,
        seed,
        out: out.to_path_buf(),
        config,
        resume,
        init_weights: None,
        props: PropSetKind::Continuous,
        progress: false,
        eval_every: 0,
        eval_episodes: 0,
        eval_unseen: false,
        eval_rules: Default::default(),
        rgb_grid: None,
    }
}

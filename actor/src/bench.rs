//! Environment throughput: steps per second on one thread with random actions.
//!
//! [`raw`] measures the simulator alone — step plus full observation (LiDAR included), with a
//! reset whenever an episode hits its cap or a violation — on the concrete environment type.
//! [`with_tasks`] measures what an actor runs: a [`VecEnv`] with the paper's stage-1
//! curriculum, i.e. labeling, task progress, episode ends and task sampling on top.
//! Random actions come from a ChaCha8 generator inside the timed loop.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use serde::Serialize;

use crate::curriculum::Curriculum;
use crate::env::{
    ActionSpace, AnyEnv, Env, EnvConfig, EnvKind, EnvRng, FalloutWorld, RgbZoneEnv, XyxyEnv, XyzEnv,
};
use crate::vec_env::VecEnv;

/// One measurement.
#[derive(Clone, Debug, Serialize)]
pub struct BenchResult {
    pub env: EnvKind,
    pub what: &'static str,
    pub steps: u64,
    pub seconds: f64,
    pub steps_per_second: f64,
}

impl std::fmt::Display for BenchResult {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:<9} {:<22} {:>8.2} M steps/s  ({} steps in {:.2} s, 1 thread)",
            self.env.name(),
            self.what,
            self.steps_per_second / 1e6,
            self.steps,
            self.seconds
        )
    }
}

fn run<E: Env>(env: &mut E, seconds: f64, seed: u64) -> (u64, f64) {
    let mut rng = EnvRng::seed_from_u64(seed);
    env.reset(&mut rng, &[]);
    let mut obs = vec![0.0f32; env.obs_shape().len()];
    env.write_obs(&mut obs);
    let space = env.action_space();
    let mut action = vec![0.0f32; space.width()];
    let max = env.max_steps();
    let mut t = 0usize;
    let mut steps = 0u64;
    let start = Instant::now();
    loop {
        for _ in 0..65_536 {
            match space {
                ActionSpace::Continuous { .. } => {
                    for a in action.iter_mut() {
                        *a = rng.random::<f32>() * 2.0 - 1.0;
                    }
                }
                ActionSpace::Discrete { n } => action[0] = rng.random_range(0..n as u32) as f32,
            }
            let info = env.step(&action, &mut obs);
            t += 1;
            if info.violation || t >= max {
                env.reset(&mut rng, &[]);
                env.write_obs(&mut obs);
                t = 0;
            }
        }
        steps += 65_536;
        let el = start.elapsed().as_secs_f64();
        if el >= seconds {
            std::hint::black_box(&obs);
            return (steps, el);
        }
    }
}

/// Raw simulator throughput of `kind` for at least `seconds`.
pub fn raw(kind: EnvKind, seconds: f64, seed: u64) -> BenchResult {
    let (steps, el) = match AnyEnv::by_kind(kind) {
        AnyEnv::RgbZone(mut e) => run::<RgbZoneEnv>(&mut e, seconds, seed),
        AnyEnv::Xyz(mut e) => run::<XyzEnv>(&mut e, seconds, seed),
        AnyEnv::Xyxy(mut e) => run::<XyxyEnv>(&mut e, seconds, seed),
        AnyEnv::Fallout(mut e) => run::<FalloutWorld>(&mut e, seconds, seed),
    };
    BenchResult {
        env: kind,
        what: "env step + obs",
        steps,
        seconds: el,
        steps_per_second: steps as f64 / el,
    }
}

/// Throughput of a `VecEnv` of `n` slots with stage-1 curriculum tasks.
pub fn with_tasks(kind: EnvKind, n: usize, seconds: f64, seed: u64) -> BenchResult {
    let mut cur = Curriculum::paper(kind, seed);
    let mut v = VecEnv::new(&EnvConfig::new(kind), n, seed, &mut cur);
    let mut rng = EnvRng::seed_from_u64(seed ^ 1);
    let space = v.action_space();
    let mut actions = vec![0.0f32; n * space.width()];
    let eps = vec![false; n];
    let mut steps = 0u64;
    let start = Instant::now();
    loop {
        for _ in 0..1024 {
            match space {
                ActionSpace::Continuous { .. } => {
                    for a in actions.iter_mut() {
                        *a = rng.random::<f32>() * 2.0 - 1.0;
                    }
                }
                ActionSpace::Discrete { n: k } => {
                    for a in actions.iter_mut() {
                        *a = rng.random_range(0..k as u32) as f32;
                    }
                }
            }
            if v.step(&actions, &eps, &mut cur).is_err() {
                break;
            }
        }
        steps += 1024 * n as u64;
        let el = start.elapsed().as_secs_f64();
        if el >= seconds {
            return BenchResult {
                env: kind,
                what: "vec env + tasks",
                steps,
                seconds: el,
                steps_per_second: steps as f64 / el,
            };
        }
    }
}

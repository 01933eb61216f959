//! Simulator behaviour: determinism, observation ranges, LiDAR against a reference
//! implementation, dynamics, vectorised stepping and the ε-action.

use std::f64::consts::PI;

use actor::env::fallout::{CELLS, cell_index};
use actor::env::rgb_zone::{BINS, ZONES};
use actor::env::{ActionSpace, AnyEnv, Env, EnvConfig, EnvKind, EnvRng, RawState};
use actor::tasks::{Status, Task};
use actor::vec_env::{EpisodeEnd, TaskSource, VecEnv, step_slot};
use actor::{Curriculum, Probe};
use nalgebra::Vector2;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};

fn random_action(space: ActionSpace, rng: &mut EnvRng, out: &mut [f32]) {
    match space {
        ActionSpace::Continuous { .. } => out
            .iter_mut()
            .for_each(|a| *a = rng.random_range(-1.0..=1.0)),
        ActionSpace::Discrete { n } => out[0] = rng.random_range(0..n) as f32,
    }
}

/// (obs bits, raw states) of `steps` random steps with resets at episode ends.
fn trajectory(kind: EnvKind, seed: u64, steps: usize) -> (Vec<u32>, Vec<RawState>) {
    let mut env = AnyEnv::by_kind(kind);
    let mut rng = EnvRng::seed_from_u64(seed);
    env.reset(&mut rng, &[]);
    let mut obs = vec![0.0f32; env.obs_shape().len()];
    env.write_obs(&mut obs);
    let mut action = vec![0.0f32; env.action_space().width()];
    let (mut bits, mut states) = (Vec::new(), Vec::new());
    let mut t = 0;
    for _ in 0..steps {
        random_action(env.action_space(), &mut rng, &mut action);
        let info = env.step(&action, &mut obs);
        t += 1;
        if info.violation || t >= env.max_steps() {
            env.reset(&mut rng, &[]);
            env.write_obs(&mut obs);
            t = 0;
        }
        bits.extend(obs.iter().map(|x| x.to_bits()));
        states.push(env.raw_state());
    }
    (bits, states)
}

#[test]
fn same_seed_same_trajectory() {
    for kind in EnvKind::ALL {
        let a = trajectory(kind, 11, 2500);
        let b = trajectory(kind, 11, 2500);
        assert!(a == b, "{kind}: same seed diverged");
        let c = trajectory(kind, 12, 2500);
        assert!(
            a.1 != c.1,
            "{kind}: different seeds gave the same trajectory"
        );
    }
}

#[test]
fn observations_in_range() {
    for kind in EnvKind::ALL {
        let mut env = AnyEnv::by_kind(kind);
        let mut rng = EnvRng::seed_from_u64(5);
        let shape = env.obs_shape();
        let mut obs = vec![0.0f32; shape.len()];
        let mut action = vec![0.0f32; env.action_space().width()];
        for _ in 0..40 {
            env.reset(&mut rng, &[]);
            env.write_obs(&mut obs);
            for _ in 0..env.max_steps() {
                random_action(env.action_space(), &mut rng, &mut action);
                // Out-of-range actions are clipped, not trusted.
                if rng.random::<f64>() < 0.1 {
                    action[0] *= 50.0;
                }
                let info = env.step(&action, &mut obs);
                assert!(
                    obs.iter()
                        .all(|x| x.is_finite() && (-1.0..=1.0).contains(x)),
                    "{kind}: {obs:?}"
                );
                match kind {
                    EnvKind::RgbZone => {
                        let flags = &obs[4 * BINS..5 * BINS];
                        assert!(flags.iter().all(|f| *f == 0.0 || *f == 1.0));
                        // Every zone is visible somewhere (no range limit).
                        assert!(flags.contains(&1.0));
                        // Empty bins are all zero; detected bins have positive intensity.
                        for b in 0..BINS {
                            if flags[b] == 0.0 {
                                assert!((0..4).all(|c| obs[c * BINS + b] == 0.0));
                            } else {
                                assert!(obs[3 * BINS + b] > 0.0);
                            }
                        }
                    }
                    EnvKind::Fallout => {
                        let ones = obs[..CELLS].iter().filter(|x| **x == 1.0).count();
                        let zeros = obs[..CELLS].iter().filter(|x| **x == 0.0).count();
                        assert_eq!((ones, zeros), (1, CELLS - 1));
                        assert!(obs[CELLS..].iter().all(|x| (0.0..=1.0).contains(x)));
                        // The incremental update equals a full rewrite.
                        let mut full = vec![0.0f32; shape.len()];
                        env.write_obs(&mut full);
                        assert_eq!(full, obs);
                    }
                    _ => {}
                }
                if info.violation {
                    break;
                }
            }
        }
    }
}

/// Reference LiDAR with trigonometry: bins covered by the disc's angular interval.
fn reference_lidar(e: &actor::env::RgbZoneEnv) -> (Vec<Option<usize>>, Vec<bool>) {
    let w = 2.0 * PI / BINS as f64;
    let p = e.position();
    let th = e.heading();
    let r = e.config().zone_radius;
    let mut best = vec![(f64::INFINITY, None); BINS];
    let mut ambiguous = vec![false; BINS];
    for z in 0..ZONES {
        let rel = e.centres()[z] - p;
        let d = rel.norm();
        let covered: Vec<usize> = if d <= r {
            (0..BINS).collect()
        } else {
            let phi = (rel.y.atan2(rel.x) - th).rem_euclid(2.0 * PI);
            let a = (r / d).asin();
            let (lo, hi) = (phi - a, phi + a);
            for edge in [lo, hi] {
                let f = (edge.rem_euclid(2.0 * PI) / w).fract();
                if !(1e-7..=1.0 - 1e-7).contains(&f) {
                    let b = ((edge.rem_euclid(2.0 * PI) / w).round() as usize) % BINS;
                    ambiguous[b] = true;
                    ambiguous[(b + BINS - 1) % BINS] = true;
                }
            }
            (0..BINS)
                .filter(|&b| {
                    // Bin [b w, (b+1) w) overlaps [lo, hi] modulo 2π.
                    (-1..=1).any(|k: i32| {
                        let s = b as f64 * w + f64::from(k) * 2.0 * PI;
                        s < hi && s + w > lo
                    })
                })
                .collect()
        };
        for b in covered {
            if d < best[b].0 {
                best[b] = (d, Some(z));
            }
        }
    }
    (best.into_iter().map(|(_, z)| z).collect(), ambiguous)
}

#[test]
fn lidar_matches_reference() {
    let mut env = AnyEnv::by_kind(EnvKind::RgbZone);
    let mut rng = EnvRng::seed_from_u64(9);
    let mut obs = vec![0.0f32; env.obs_shape().len()];
    let mut checked = 0;
    for _ in 0..400 {
        env.reset(&mut rng, &[]);
        let AnyEnv::RgbZone(e) = &mut env else {
            unreachable!()
        };
        let p = Vector2::new(rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0));
        e.set_agent(p, rng.random_range(-PI..PI));
        e.write_obs(&mut obs);
        let (want, ambiguous) = reference_lidar(e);
        for b in 0..BINS {
            if ambiguous[b] {
                continue;
            }
            checked += 1;
            match want[b] {
                None => assert_eq!(obs[4 * BINS + b], 0.0, "bin {b} should be empty"),
                Some(z) => {
                    assert_eq!(obs[4 * BINS + b], 1.0, "bin {b} should see zone {z}");
                    let c = e.zone_colour(z);
                    for k in 0..3 {
                        assert_eq!(obs[k * BINS + b], c[k] as f32);
                    }
                    let d = (e.centres()[z] - p).norm();
                    assert!((f64::from(obs[3 * BINS + b]) - (-0.5 * d).exp()).abs() < 1e-6);
                }
            }
        }
    }
    assert!(checked > 10_000);
}

#[test]
fn rgb_dynamics_follow_zone_env() {
    let mut env = AnyEnv::by_kind(EnvKind::RgbZone);
    env.reset(&mut EnvRng::seed_from_u64(1), &[]);
    let AnyEnv::RgbZone(e) = &mut env else {
        unreachable!()
    };
    e.set_agent(Vector2::new(0.0, 0.0), 0.0);
    let mut obs = vec![0.0f32; 165];
    // Full forward force: v = (0 + 2·0.05)·0.92 along x.
    e.step(&[1.0, 0.0], &mut obs);
    assert!((e.velocity().x - 0.092).abs() < 1e-12);
    assert!((e.position().x - 0.092 * 0.05).abs() < 1e-12);
    // Forward velocity and acceleration in the agent frame, normalised.
    assert!((f64::from(obs[160]) - 0.092 / 3.0).abs() < 1e-6);
    assert!((f64::from(obs[162]) - (0.092 / 0.05) / 6.64).abs() < 1e-6);
    // Turning: θ += 3·0.05 per step at full turn rate.
    e.step(&[0.0, 1.0], &mut obs);
    assert!((e.heading() - 0.15).abs() < 1e-12);
    assert!((f64::from(obs[164]) - 1.0).abs() < 1e-6);
    // Speed saturates at 3.
    for _ in 0..2000 {
        e.step(&[1.0, 0.0], &mut obs);
        assert!(e.velocity().norm() <= 3.0 + 1e-12);
    }
    // Leaving the plane is a violation.
    let mut v = false;
    for _ in 0..400 {
        v |= e.step(&[1.0, 0.0], &mut obs).violation;
    }
    assert!(v);
}

#[test]
fn resets_respect_spacing() {
    let mut env = AnyEnv::by_kind(EnvKind::RgbZone);
    let mut rng = EnvRng::seed_from_u64(4);
    for _ in 0..500 {
        env.reset(&mut rng, &[]);
        let AnyEnv::RgbZone(e) = &env else {
            unreachable!()
        };
        for i in 0..ZONES {
            assert!((e.centres()[i] - e.position()).norm() >= 0.8);
            assert!(e.centres()[i].x.abs() <= 2.7 && e.centres()[i].y.abs() <= 2.7);
            for j in i + 1..ZONES {
                assert!((e.centres()[i] - e.centres()[j]).norm() >= 1.0);
            }
        }
        let c = e.colours();
        for i in 0..4 {
            for j in i + 1..4 {
                let d: f64 = (0..3).map(|k| (c[i][k] - c[j][k]).powi(2)).sum();
                assert!(d.sqrt() >= 0.3 - 1e-12);
            }
        }
    }
}

#[test]
fn reset_honours_task_colours() {
    let mut env = AnyEnv::by_kind(EnvKind::RgbZone);
    let mut rng = EnvRng::seed_from_u64(2);
    let props = vec![
        proto::Proposition::instance("at", vec![0.123, 0.5, 0.9]),
        proto::Proposition::instance("at", vec![0.9, 0.1, 0.1]),
    ];
    for _ in 0..50 {
        env.reset(&mut rng, &props);
        for p in &props {
            assert!(matches!(env.compile(p), Probe::Zones(m) if m.count_ones() == 2));
        }
    }
}

/// A source that hands out stage-1 curriculum tasks, for stepping tests.
fn curriculum(kind: EnvKind) -> Curriculum {
    Curriculum::paper(kind, 77)
}

#[test]
fn vec_env_matches_single_env() {
    for kind in EnvKind::ALL {
        let n = 3;
        let mut src = curriculum(kind);
        let mut v = VecEnv::new(&EnvConfig::new(kind), n, 42, &mut src);
        // Replay slot by slot with the same seeds and the same task order.
        let mut src2 = curriculum(kind);
        let mut envs: Vec<AnyEnv> = Vec::new();
        let mut rngs: Vec<EnvRng> = Vec::new();
        let mut tasks: Vec<Task> = Vec::new();
        for i in 0..n {
            let mut r = EnvRng::seed_from_u64(42);
            r.set_stream(i as u64);
            let mut e = AnyEnv::by_kind(kind);
            tasks.push(src2.begin(&mut e, &mut r));
            envs.push(e);
            rngs.push(r);
        }
        let len = v.obs_len();
        let mut obs: Vec<Vec<f32>> = envs
            .iter()
            .map(|e| {
                let mut o = vec![0.0; len];
                e.write_obs(&mut o);
                o
            })
            .collect();
        let mut probes: Vec<Vec<Probe>> = (0..n)
            .map(|i| {
                tasks[i]
                    .propositions()
                    .iter()
                    .map(|p| envs[i].compile(p))
                    .collect()
            })
            .collect();
        let mut truth: Vec<Vec<bool>> = probes.iter().map(|p| vec![false; p.len()]).collect();
        let mut steps = vec![0usize; n];
        let mut rets = vec![0.0f32; n];
        let mut arng = EnvRng::seed_from_u64(3);
        let w = v.action_space().width();
        let mut actions = vec![0.0f32; n * w];
        let mut eps = vec![false; n];
        let mut ended = 0;
        for _ in 0..3000 {
            for i in 0..n {
                random_action(
                    v.action_space(),
                    &mut arng,
                    &mut actions[i * w..(i + 1) * w],
                );
                eps[i] = arng.random::<f64>() < 0.02;
            }
            v.step(&actions, &eps, &mut src).unwrap();
            for i in 0..n {
                let p = step_slot(
                    &mut envs[i],
                    &mut tasks[i],
                    &probes[i],
                    &mut truth[i],
                    &mut obs[i],
                    &actions[i * w..(i + 1) * w],
                    eps[i],
                );
                steps[i] += 1;
                rets[i] += p.reward;
                assert_eq!(v.rewards()[i], p.reward, "{kind} slot {i}");
                let done = p.is_done() || steps[i] >= envs[i].max_steps();
                assert_eq!(v.terminated()[i] || v.truncated()[i], done);
                if done {
                    assert_eq!(v.final_obs(i), &obs[i][..]);
                    ended += 1;
                    src2.end(&EpisodeEnd {
                        env: i,
                        stage: tasks[i].stage,
                        ret: rets[i],
                        len: steps[i] as u32,
                        status: p.status,
                    });
                    rets[i] = 0.0;
                    tasks[i] = src2.begin(&mut envs[i], &mut rngs[i]);
                    probes[i] = tasks[i]
                        .propositions()
                        .iter()
                        .map(|p| envs[i].compile(p))
                        .collect();
                    truth[i] = vec![false; probes[i].len()];
                    envs[i].label(&probes[i], &mut truth[i]);
                    envs[i].write_obs(&mut obs[i]);
                    steps[i] = 0;
                }
                assert_eq!(v.obs_of(i), &obs[i][..], "{kind} slot {i}");
                assert_eq!(v.truth(i), &truth[i][..]);
                assert_eq!(v.env(i).raw_state(), envs[i].raw_state());
            }
        }
        assert!(ended > 0, "{kind}: no episode ended");
    }
}

#[test]
fn epsilon_does_not_move_the_simulator() {
    for kind in EnvKind::ALL {
        let mut src = curriculum(kind);
        let mut v = VecEnv::new(&EnvConfig::new(kind), 2, 5, &mut src);
        let w = v.action_space().width();
        let mut rng = EnvRng::seed_from_u64(8);
        let mut actions = vec![0.0f32; 2 * w];
        // Move a little first, so velocities are non-zero.
        for _ in 0..5 {
            random_action(v.action_space(), &mut rng, &mut actions);
            v.step(&actions, &[false, false], &mut src).unwrap();
        }
        let before_state = v.env(0).raw_state();
        let before_obs = v.obs_of(0).to_vec();
        let before_truth = v.truth(0).to_vec();
        let before_steps = v.episode_steps(0);
        for _ in 0..3 {
            random_action(v.action_space(), &mut rng, &mut actions);
            v.step(&actions, &[true, false], &mut src).unwrap();
            if v.terminated()[0] || v.truncated()[0] {
                break;
            }
            assert_eq!(v.env(0).raw_state(), before_state, "{kind}");
            assert_eq!(v.obs_of(0), &before_obs[..]);
            assert_eq!(v.truth(0), &before_truth[..]);
            assert_eq!(v.rewards()[0], 0.0);
        }
        // ε steps count toward the time limit.
        assert_eq!(v.episode_steps(0), before_steps + 3);
    }
}

#[test]
fn episodes_are_capped() {
    for kind in EnvKind::ALL {
        // A task nobody meets: the episode runs to the cap.
        struct Never;
        impl TaskSource for Never {
            fn begin(&mut self, env: &mut AnyEnv, rng: &mut EnvRng) -> Task {
                env.reset(rng, &[]);
                Task::sequence(
                    actor::SequenceSpec {
                        sequence: proto::Sequence::new(vec![proto::ReachAvoid {
                            reach: proto::BoolFormula::False,
                            avoid: proto::BoolFormula::False,
                        }]),
                        repeat_last: 0,
                    },
                    None,
                )
            }
        }
        let mut src = Never;
        let mut v = VecEnv::new(&EnvConfig::new(kind), 1, 1, &mut src);
        let w = v.action_space().width();
        // Stay still (RGB: no force, so no violation; Fallout: action 4).
        let a = if kind == EnvKind::Fallout { 4.0 } else { 0.0 };
        let actions = vec![a; w];
        let cap = kind.max_steps();
        for t in 1..=cap {
            v.step(&actions, &[], &mut src).unwrap();
            assert_eq!(v.truncated()[0], t == cap, "{kind} step {t}");
            assert!(!v.terminated()[0]);
        }
        assert_eq!(v.finished().len(), 1);
        assert_eq!(v.finished()[0].status, Status::Running);
        assert_eq!(v.finished()[0].len as usize, cap);
        assert_eq!(v.episode_steps(0), 0);
    }
}

#[test]
fn step_rejects_bad_shapes() {
    let mut src = curriculum(EnvKind::Xyz);
    let mut v = VecEnv::new(&EnvConfig::new(EnvKind::Xyz), 2, 1, &mut src);
    assert!(v.step(&[0.0; 5], &[], &mut src).is_err());
    assert!(v.step(&[0.0; 6], &[false], &mut src).is_err());
    assert!(v.step(&[0.0; 6], &[false, false], &mut src).is_ok());
}

#[test]
fn fallout_moves_and_walls() {
    let mut env = AnyEnv::by_kind(EnvKind::Fallout);
    env.reset(&mut EnvRng::seed_from_u64(0), &[]);
    let AnyEnv::Fallout(w) = &mut env else {
        unreachable!()
    };
    w.set_agent(cell_index(0, 0));
    let mut obs = vec![0.0; 882];
    w.write_obs(&mut obs);
    for (a, want) in [
        (1.0, (0, 0)),
        (2.0, (0, 0)),
        (0.0, (0, 1)),
        (3.0, (1, 1)),
        (4.0, (1, 1)),
    ] {
        w.step(&[a], &mut obs);
        assert_eq!(w.agent(), cell_index(want.0, want.1));
    }
    // Out-of-range and NaN actions are clamped / ignored.
    w.step(&[f32::NAN], &mut obs);
    assert_eq!(w.agent(), cell_index(1, 1));
    w.step(&[99.0], &mut obs);
    assert_eq!(w.agent(), cell_index(1, 1));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn point_envs_stay_in_box(seed in 0u64..1000, scale in 0.5f32..20.0) {
        for kind in [EnvKind::Xyz, EnvKind::Xyxy] {
            let mut env = AnyEnv::by_kind(kind);
            let mut rng = EnvRng::seed_from_u64(seed);
            env.reset(&mut rng, &[]);
            let mut obs = vec![0.0; env.obs_shape().len()];
            let mut a = vec![0.0f32; env.action_space().width()];
            for _ in 0..200 {
                for x in a.iter_mut() {
                    *x = rng.random_range(-1.0..=1.0) * scale;
                }
                let before = obs.clone();
                env.step(&a, &mut obs);
                prop_assert!(obs.iter().all(|x| (-1.0..=1.0).contains(x)));
                // At most 0.1 per axis per step (actions clipped to [-1, 1]).
                if before.iter().any(|x| *x != 0.0) {
                    prop_assert!(obs.iter().zip(&before).all(|(a, b)| (a - b).abs() <= 0.1000001));
                }
            }
        }
    }
}

/// Episode ends are reported in start order: a long first episode holds back the quick ones
/// that started after it, so the curriculum never sees the short successes of a fresh start
/// before the time-outs that began with them.
#[test]
fn episodes_are_reported_in_start_order() {
    /// The first task is never met (it runs to the cap); every later one is met at once.
    struct FirstSlow {
        begun: usize,
        ended: Vec<(usize, Status)>,
    }
    impl TaskSource for FirstSlow {
        fn begin(&mut self, env: &mut AnyEnv, rng: &mut EnvRng) -> Task {
            env.reset(rng, &[]);
            let reach = if self.begun == 0 {
                proto::BoolFormula::False
            } else {
                proto::BoolFormula::True
            };
            self.begun += 1;
            Task::sequence(
                actor::SequenceSpec {
                    sequence: proto::Sequence::new(vec![proto::ReachAvoid {
                        reach,
                        avoid: proto::BoolFormula::False,
                    }]),
                    repeat_last: 0,
                },
                None,
            )
        }
        fn end(&mut self, e: &EpisodeEnd) {
            self.ended.push((e.env, e.status));
        }
    }
    let mut config = EnvConfig::new(EnvKind::Xyz);
    config.max_steps = Some(5);
    let mut src = FirstSlow {
        begun: 0,
        ended: Vec::new(),
    };
    let mut v = VecEnv::new(&config, 2, 1, &mut src);
    let actions = vec![0.0; 2 * v.action_space().width()];
    // Slot 1 meets a task every step, but slot 0's first episode started before all of them.
    for _ in 0..4 {
        v.step(&actions, &[], &mut src).unwrap();
        assert!(v.finished().is_empty());
    }
    assert!(src.ended.is_empty());
    v.step(&actions, &[], &mut src).unwrap();
    // Slot 0's time-out first, then slot 1's five successes, each reported once.
    let reported: Vec<(usize, Status)> = v.finished().iter().map(|e| (e.env, e.status)).collect();
    let mut want = vec![(0, Status::Running)];
    want.extend(std::iter::repeat_n((1, Status::Success), 5));
    assert_eq!(reported, want);
    assert_eq!(src.ended, want);
    // From then on every episode is met at once and reported the step it ends.
    v.step(&actions, &[], &mut src).unwrap();
    assert_eq!(v.finished().len(), 2);
    assert_eq!(src.ended.len(), 8);
}

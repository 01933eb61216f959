//! Every evaluation template of `data/formulas.toml` instantiates on 1000 random resets of its
//! environment, binds valid predicate instances, and translates under the environment's
//! constraints to an automaton whose initial state is not the sink. A few instances are also
//! run with a random policy to check that the constraints hold on real trajectories.

use std::collections::VecDeque;

use actor::env::fallout::{CELLS, SIDE};
use actor::env::{ActionSpace, AnyEnv, Env, EnvKind, EnvRng};
use actor::tasks::templates::templates_for;
use actor::tasks::{Instance, LtlTask, Status, Task};
use proto::{Proposition, parse_ltl};
use rand::{Rng, SeedableRng};

const RESETS: u64 = 1000;

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

fn check_binding(env: &AnyEnv, inst: &Instance, name: &str) {
    let bound: Vec<&Proposition> = inst.bindings.values().collect();
    // Every placeholder is bound, and no placeholder survives.
    let ltl = parse_ltl(&inst.formula).unwrap();
    for p in ltl.propositions() {
        assert!(
            !p.params.is_empty(),
            "{name}: unbound {p} in {}",
            inst.formula
        );
    }
    for (i, p) in bound.iter().enumerate() {
        for q in &bound[i + 1..] {
            assert_ne!(p, q, "{name}: two placeholders bound to {p}");
        }
        // Nothing holds at the start.
        assert!(!env.holds(p), "{name}: {p} holds at reset");
    }
    match env {
        AnyEnv::RgbZone(e) => {
            for p in &bound {
                assert!(
                    e.colours().iter().any(|c| c.to_vec() == p.params),
                    "{name}: {p} is no zone colour"
                );
            }
        }
        AnyEnv::Xyz(e) => {
            for (i, p) in bound.iter().enumerate() {
                assert!(dist(&p.params, e.position().as_slice()) >= 0.5 - 1e-9);
                for q in &bound[i + 1..] {
                    let d = dist(&p.params, &q.params);
                    // Conjoined placeholders overlap (share a point), others keep 0.5.
                    assert!(
                        d >= 0.5 - 1e-9 || d <= 0.2 + 0.003,
                        "{name}: {p} {q} at {d}"
                    );
                }
            }
        }
        AnyEnv::Xyxy(e) => {
            for (i, p) in bound.iter().enumerate() {
                for a in e.points() {
                    assert!(dist(&p.params, a.as_slice()) >= 0.35 - 1e-9);
                }
                for q in &bound[i + 1..] {
                    assert!(dist(&p.params, &q.params) >= 0.35 - 1e-9);
                }
            }
        }
        AnyEnv::Fallout(w) => {
            // The paper's validity check, by an independent search: start and goal cells at
            // or under the threshold, goals reachable from the start under it.
            let tol = bound
                .iter()
                .filter(|p| p.name == "rad")
                .map(|p| p.params[0])
                .fold(f64::INFINITY, f64::min);
            let safe = |c: usize| w.radiation()[c] <= tol as f32;
            let start = w.agent();
            assert!(safe(start), "{name}: start above {tol}");
            let mut seen = vec![false; CELLS];
            let mut q = VecDeque::from([start]);
            seen[start] = true;
            while let Some(c) = q.pop_front() {
                let (x, y) = (c % SIDE, c / SIDE);
                let mut n = Vec::new();
                if x > 0 {
                    n.push(c - 1);
                }
                if x + 1 < SIDE {
                    n.push(c + 1);
                }
                if y > 0 {
                    n.push(c - SIDE);
                }
                if y + 1 < SIDE {
                    n.push(c + SIDE);
                }
                for m in n {
                    if !seen[m] && safe(m) {
                        seen[m] = true;
                        q.push_back(m);
                    }
                }
            }
            for p in bound.iter().filter(|p| p.name == "loc") {
                let c = p.params[1] as usize * SIDE + p.params[0] as usize;
                assert!(c != start, "{name}: goal on the start");
                assert!(safe(c) && seen[c], "{name}: {p} unsafe or unreachable");
                // Bound from the training checkerboard.
                assert_eq!((p.params[0] + p.params[1]) as usize % 2, 0);
            }
        }
    }
}

fn run_env(kind: EnvKind) {
    let ts: Vec<_> = templates_for(kind).collect();
    assert!(!ts.is_empty());
    let mut env = AnyEnv::by_kind(kind);
    let mut arng = EnvRng::seed_from_u64(17);
    for t in ts {
        let mut rng = EnvRng::seed_from_u64(1234);
        for k in 0..RESETS {
            env.reset(&mut rng, &[]);
            let inst = t
                .instantiate(&mut env, &mut rng)
                .unwrap_or_else(|e| panic!("{} reset {k}: {e}", t.name));
            check_binding(&env, &inst, &t.name);
            let ldba = inst
                .translate()
                .unwrap_or_else(|e| panic!("{}: {} does not translate: {e}", t.name, inst.formula));
            assert!(
                !ldba.is_sink(ldba.initial),
                "{}: {} is unsatisfiable under {:?}",
                t.name,
                inst.formula,
                inst.constraints
            );
            if k < 5 {
                // The constraints hold on a random trajectory.
                let mut task = Task::ltl(LtlTask::new(ldba));
                let probes: Vec<_> = task.propositions().iter().map(|p| env.compile(p)).collect();
                let mut truth = vec![false; probes.len()];
                let mut obs = vec![0.0; env.obs_shape().len()];
                env.write_obs(&mut obs);
                let mut a = vec![0.0f32; env.action_space().width()];
                let mut e2 = env.clone();
                for _ in 0..500 {
                    match e2.action_space() {
                        ActionSpace::Continuous { .. } => a
                            .iter_mut()
                            .for_each(|x| *x = arng.random_range(-1.0..=1.0)),
                        ActionSpace::Discrete { n } => a[0] = arng.random_range(0..n) as f32,
                    }
                    let eps = task.epsilon_allowed(&truth) && arng.random::<f64>() < 0.05;
                    let p = actor::vec_env::step_slot(
                        &mut e2, &mut task, &probes, &mut truth, &mut obs, &a, eps,
                    );
                    assert_ne!(p.status, Status::Invalid, "{}: {}", t.name, inst.formula);
                    if p.is_done() {
                        break;
                    }
                }
            }
        }
    }
}

#[test]
fn rgb_zone_templates() {
    run_env(EnvKind::RgbZone);
}

#[test]
fn xyz_templates() {
    run_env(EnvKind::Xyz);
}

#[test]
fn xyxy_templates() {
    run_env(EnvKind::Xyxy);
}

#[test]
fn fallout_templates() {
    run_env(EnvKind::Fallout);
}

#[test]
fn wrong_env_and_unknown_names() {
    let mut env = AnyEnv::by_kind(EnvKind::Xyz);
    let mut rng = EnvRng::seed_from_u64(0);
    env.reset(&mut rng, &[]);
    let t = actor::tasks::template("phi1").unwrap();
    assert!(t.instantiate(&mut env, &mut rng).is_err());
    assert!(actor::tasks::instantiate("F at0", &mut env, &mut rng).is_err());
    assert!(actor::tasks::instantiate("F (", &mut env, &mut rng).is_err());
    // Concrete instances are kept and constrain the placeholders.
    let inst =
        actor::tasks::instantiate("F pos(0.9,0.9,0.9) & F pos0", &mut env, &mut rng).unwrap();
    let p0 = &inst.bindings["pos0"];
    assert!(dist(&p0.params, &[0.9, 0.9, 0.9]) >= 0.5);
    assert!(inst.formula.contains("pos(0.9,0.9,0.9)"));
    // RGB has four colours.
    let mut rgb = AnyEnv::by_kind(EnvKind::RgbZone);
    rgb.reset(&mut rng, &[]);
    assert!(
        actor::tasks::instantiate(
            "F (at0 & F (at1 & F (at2 & F (at3 & F at4))))",
            &mut rgb,
            &mut rng
        )
        .is_err()
    );
}

//! A pursuit controller for RGBZoneEnv: how many steps an agent that sees the whole layout
//! needs when it turns toward the nearest zone that meets its next reach and drives at full
//! force, going round the zones it must avoid. The yardstick for learnt policies' episode
//! lengths (README "RGBZoneEnv"): it is not an optimum (it plans one reach at a time and by
//! straight lines) and it takes no ε-actions, so it suits finite specifications.
//!
//! The controller reads the same automaton as an evaluation ([`crate::evaluate`]): at every
//! automaton state it takes the reach-avoid sequences of [`local_candidates`], and at every
//! step the (sequence, zone) pair whose first reach holds inside the zone, whose first avoid
//! does not, and whose zone is nearest.

use proto::{BoolFormula, Proposition};
use rand::SeedableRng;
use rustc_hash::FxHashMap;
use serde::Serialize;

use crate::env::rgb_zone::{RgbZoneEnv, ZONES};
use crate::env::{AnyEnv, Env, EnvConfig, EnvKind, EnvRng, Probe};
use crate::evaluate::{Candidate, local_candidates};
use crate::tasks::templates::{SpecKind, Template};
use crate::tasks::{LtlTask, Status, Task};
use crate::vec_env::step_slot;

/// Clearance kept from the edge of an avoided zone when going round it.
const CLEARANCE: f64 = 0.25;
/// Full force only when the heading is within this angle (radians) of the target.
const DRIVE_CONE: f64 = 0.5;

/// One specification's pursuit episodes.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct PursuitResult {
    pub name: String,
    pub episodes: usize,
    pub successes: usize,
    pub violations: usize,
    pub success_rate: f64,
    /// Mean episode length of the successful episodes.
    pub mean_steps_success: Option<f64>,
    /// Templates that could not be bound on a configuration (not counted as episodes).
    pub skipped: usize,
}

/// Errors of [`pursue`].
#[derive(Debug, thiserror::Error)]
pub enum PursuitError {
    #[error("the pursuit controller drives RGBZoneEnv only, not {0}")]
    WrongEnv(EnvKind),
    #[error("template {name} is for {env}, not RGBZoneEnv")]
    WrongTemplate { name: String, env: EnvKind },
    #[error(
        "template {0} is infinite; the pursuit controller takes no ε-actions and meets finite specifications only"
    )]
    Infinite(String),
}

/// The zones (bit mask) inside which `p` holds.
fn zones_of(probe: &Probe) -> u16 {
    match probe {
        Probe::Zones(mask) => *mask,
        _ => 0,
    }
}

/// Whether `f` holds inside zone `z` (the agent is in at most one zone; zones never overlap).
fn holds_in(f: &BoolFormula, z: usize, masks: &FxHashMap<Proposition, u16>) -> bool {
    f.eval(&mut |p| masks.get(p).is_some_and(|m| m & (1 << z) != 0))
}

/// The zone to head for: the nearest zone where some candidate's first reach holds and its
/// first avoid does not, with the avoid of that candidate.
fn choose_target<'a>(
    env: &RgbZoneEnv,
    candidates: &'a [Candidate],
    masks: &FxHashMap<Proposition, u16>,
) -> Option<(usize, &'a BoolFormula)> {
    let pos = env.position();
    let mut best: Option<(f64, usize, &BoolFormula)> = None;
    for c in candidates.iter().filter(|c| c.epsilon_target.is_none()) {
        let Some(step) = c.sequence.steps.first() else {
            continue;
        };
        for z in 0..ZONES {
            if holds_in(&step.reach, z, masks) && !holds_in(&step.avoid, z, masks) {
                let d = (env.centres()[z] - pos).norm();
                if best.is_none_or(|(bd, _, _)| d < bd) {
                    best = Some((d, z, &step.avoid));
                }
            }
        }
    }
    best.map(|(_, z, avoid)| (z, avoid))
}

/// The point to steer at on the way to zone `target`: its centre, or a point beside the
/// nearest avoided zone that blocks the straight line to it.
fn waypoint(
    env: &RgbZoneEnv,
    target: usize,
    avoid: &BoolFormula,
    masks: &FxHashMap<Proposition, u16>,
) -> nalgebra::Vector2<f64> {
    let pos = env.position();
    let goal = env.centres()[target];
    let to_goal = goal - pos;
    let len = to_goal.norm();
    if len < 1e-9 {
        return goal;
    }
    let dir = to_goal / len;
    let keep = env.config().zone_radius + CLEARANCE;
    let mut blocking: Option<(f64, usize)> = None;
    for z in (0..ZONES).filter(|&z| z != target && holds_in(avoid, z, masks)) {
        let rel = env.centres()[z] - pos;
        let along = rel.dot(&dir);
        let across = rel.x * dir.y - rel.y * dir.x;
        if along > 0.0
            && along < len
            && across.abs() < keep
            && blocking.is_none_or(|(a, _)| along < a)
        {
            blocking = Some((along, z));
        }
    }
    match blocking {
        None => goal,
        Some((_, z)) => {
            let c = env.centres()[z];
            let rel = c - pos;
            let across = rel.x * dir.y - rel.y * dir.x;
            // Pass on the side the centre is not on (the right of the path when dead ahead).
            let normal = nalgebra::Vector2::new(-dir.y, dir.x);
            let side = if across > 0.0 { 1.0 } else { -1.0 };
            c + normal * (side * (keep + 0.1))
        }
    }
}

/// The action that turns toward `point` and drives when facing it.
fn steer(env: &RgbZoneEnv, point: nalgebra::Vector2<f64>) -> [f32; 2] {
    let cfg = env.config();
    let rel = point - env.position();
    let mut err = rel.y.atan2(rel.x) - env.heading();
    err =
        (err + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
    // ω = 3·a1 turns by err in one step where it can.
    let turn = (err / (cfg.max_turn * cfg.dt)).clamp(-1.0, 1.0);
    let force = if err.abs() < DRIVE_CONE { 1.0 } else { 0.0 };
    [force as f32, turn as f32]
}

/// Runs the pursuit controller on `episodes` episodes of `template`, seeded like an
/// evaluation's environments (`learner eval --seed`: its first episodes see the same layouts
/// and bindings).
pub fn pursue(
    template: &Template,
    env_cfg: &EnvConfig,
    episodes: usize,
    seed: u64,
) -> Result<PursuitResult, PursuitError> {
    if env_cfg.kind != EnvKind::RgbZone {
        return Err(PursuitError::WrongEnv(env_cfg.kind));
    }
    if template.env != EnvKind::RgbZone {
        return Err(PursuitError::WrongTemplate {
            name: template.name.clone(),
            env: template.env,
        });
    }
    if template.kind == SpecKind::Infinite {
        return Err(PursuitError::Infinite(template.name.clone()));
    }
    let mut env_rng = EnvRng::seed_from_u64(seed ^ 0xe7a1);
    let max_steps = env_cfg.episode_steps();
    let mut result = PursuitResult {
        name: template.name.clone(),
        episodes: 0,
        successes: 0,
        violations: 0,
        success_rate: 0.0,
        mean_steps_success: None,
        skipped: 0,
    };
    let mut success_steps = 0usize;
    let mut attempts = 0;
    while result.episodes < episodes && attempts < episodes * 4 {
        attempts += 1;
        let mut env = AnyEnv::new(env_cfg);
        env.reset(&mut env_rng, &[]);
        let Ok(inst) = template.instantiate(&mut env, &mut env_rng) else {
            result.skipped += 1;
            continue;
        };
        let Ok(ldba) = inst.translate() else {
            result.skipped += 1;
            continue;
        };
        let probes: Vec<Probe> = ldba.atoms.iter().map(|p| env.compile(p)).collect();
        let masks: FxHashMap<Proposition, u16> = ldba
            .atoms
            .iter()
            .zip(&probes)
            .map(|(p, pr)| (p.clone(), zones_of(pr)))
            .collect();
        let mut task = Task::ltl(LtlTask::new(ldba));
        let mut truth = vec![false; probes.len()];
        env.label(&probes, &mut truth);
        let mut obs = vec![0.0; env.obs_shape().len()];
        let mut plans: FxHashMap<usize, Vec<Candidate>> = FxHashMap::default();
        let mut steps = 0;
        let status = loop {
            let Some(ltl) = task.as_ltl_mut() else {
                break Status::Running;
            };
            let state = ltl.state();
            let candidates = plans
                .entry(state)
                .or_insert_with(|| local_candidates(ltl.ldba_mut(), state));
            let AnyEnv::RgbZone(rgb) = &env else {
                break Status::Running;
            };
            let action = match choose_target(rgb, candidates, &masks) {
                Some((z, avoid)) => steer(rgb, waypoint(rgb, z, avoid, &masks)),
                None => [0.0, 0.0],
            };
            let p = step_slot(
                &mut env, &mut task, &probes, &mut truth, &mut obs, &action, false,
            );
            steps += 1;
            if p.is_done() {
                break p.status;
            }
            if steps >= max_steps {
                break Status::Running;
            }
        };
        result.episodes += 1;
        match status {
            Status::Success => {
                result.successes += 1;
                success_steps += steps;
            }
            Status::Violation => result.violations += 1,
            _ => {}
        }
    }
    let n = result.episodes.max(1) as f64;
    result.success_rate = result.successes as f64 / n;
    result.mean_steps_success =
        (result.successes > 0).then(|| success_steps as f64 / result.successes as f64);
    Ok(result)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tasks::templates::template;
    use nalgebra::Vector2;

    fn template_named(name: &str) -> &'static Template {
        template(name).expect("shipped template")
    }

    /// A pure reach sequence: the controller meets it, and no faster than straight lines at
    /// the top speed allow (the agent's terminal speed is `2·dt·(1−drag)/drag` per second).
    #[test]
    fn meets_reach_sequences_within_physical_bounds() {
        let cfg = EnvConfig::new(EnvKind::RgbZone);
        let r = pursue(template_named("ra1"), &cfg, 64, 3).expect("rgb");
        assert_eq!(r.episodes, 64);
        assert!(r.success_rate > 0.95, "{r:?}");
        assert_eq!(r.violations, 0, "{r:?}");
        // Three reaches; between zones at least 1.0 − 2·0.4 apart in the worst case, and
        // at most 0.0575 per step: 3 · 0.2 / 0.0575 > 10 steps even for a lucky layout.
        let steps = r.mean_steps_success.expect("successes");
        assert!(steps > 10.0 && steps < 400.0, "{r:?}");
    }

    /// The same seed gives the same episodes.
    #[test]
    fn deterministic_given_a_seed() {
        let cfg = EnvConfig::new(EnvKind::RgbZone);
        let a = pursue(template_named("phi4"), &cfg, 16, 9).expect("rgb");
        let b = pursue(template_named("phi4"), &cfg, 16, 9).expect("rgb");
        assert_eq!(a, b);
    }

    /// The waypoint leaves the straight line when an avoided zone sits on it, and passes
    /// outside that zone's disc.
    #[test]
    fn goes_round_an_avoided_zone() {
        let mut env = RgbZoneEnv::new(
            Default::default(),
            crate::propsets::PropSet::build(EnvKind::RgbZone, &Default::default()),
        );
        let mut centres = [Vector2::new(-2.5, -2.5); ZONES];
        for (i, c) in centres.iter_mut().enumerate() {
            *c = Vector2::new(-2.5 + 0.7 * i as f64, -2.5);
        }
        centres[0] = Vector2::new(2.0, 0.0); // the goal
        centres[1] = Vector2::new(0.0, 0.05); // on the way
        env.set_layout(
            centres,
            [0, 1, 2, 2, 3, 3, 3, 3],
            [
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
                [1.0, 1.0, 0.0],
            ],
        );
        env.set_agent(Vector2::new(-2.0, 0.0), 0.0);
        let goal = Proposition::instance("at", [1.0, 0.0, 0.0]);
        let bad = Proposition::instance("at", [0.0, 1.0, 0.0]);
        let masks: FxHashMap<Proposition, u16> =
            [(goal.clone(), 1), (bad.clone(), 2)].into_iter().collect();
        let w = waypoint(&env, 0, &BoolFormula::prop(bad), &masks);
        assert!(
            (w - centres[1]).norm() > env.config().zone_radius + CLEARANCE,
            "{w}"
        );
        let free = waypoint(&env, 0, &BoolFormula::False, &masks);
        assert_eq!(free, centres[0]);
    }

    #[test]
    fn other_environments_are_refused() {
        let cfg = EnvConfig::new(EnvKind::Xyz);
        assert!(matches!(
            pursue(template_named("ra1"), &cfg, 1, 0),
            Err(PursuitError::WrongEnv(EnvKind::Xyz))
        ));
        let rgb = EnvConfig::new(EnvKind::RgbZone);
        assert!(matches!(
            pursue(template_named("psi1"), &rgb, 1, 0),
            Err(PursuitError::Infinite(_))
        ));
        assert!(matches!(
            pursue(template_named("phi9"), &rgb, 1, 0),
            Err(PursuitError::WrongTemplate { .. })
        ));
    }
}

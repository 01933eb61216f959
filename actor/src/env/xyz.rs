//! XYZEnv: a point in `[−1, 1]³` (the paper's Appendix "Environments", after FlatWorld).
//!
//! Observation: the position (3 floats). Action: the velocity (3 floats in `[−1, 1]`), applied
//! as `p ← clip(p + 0.1·a, −1, 1)`. `pos(x,y,z)` holds when `‖p − (x,y,z)‖ ≤ d = 0.2`.
//!
//! Constants the paper leaves open: the step 0.1 per unit action (the diagonal takes 35
//! full-speed steps against a 1000-step cap, and a random walk covers the cube within an
//! episode, so sparse rewards are found early; 0.1 is half the goal radius, so goals can still
//! be entered and held precisely); the
//! box is a wall (position clipped), not a violation, since the paper names none; the start is
//! uniform in the cube, at least 0.5 from every position of the task when one is given.

use nalgebra::Vector3;
use proto::Constraint;
use proto::Proposition;
use rand::Rng;

use super::{
    ActionSpace, Env, EnvKind, EnvRng, ObsSpace, Probe, RawState, StepInfo, ball_exclusions,
    check_predicate, clip_unit, unknown_predicate,
};
use crate::propsets::{PropSet, dist2};

/// Constants of the environment.
#[derive(Clone, Debug, PartialEq)]
pub struct XyzConfig {
    /// `pos` threshold distance d.
    pub radius: f64,
    /// Displacement per unit action.
    pub step: f64,
    /// Minimum start distance from the task's positions.
    pub start_clearance: f64,
}

impl Default for XyzConfig {
    fn default() -> Self {
        XyzConfig {
            radius: 0.2,
            step: 0.1,
            start_clearance: 0.5,
        }
    }
}

/// XYZEnv.
#[derive(Clone, Debug)]
pub struct XyzEnv {
    cfg: XyzConfig,
    props: PropSet,
    pos: Vector3<f64>,
}

impl XyzEnv {
    pub fn new(cfg: XyzConfig, props: PropSet) -> Self {
        XyzEnv {
            cfg,
            props,
            pos: Vector3::zeros(),
        }
    }

    pub fn config(&self) -> &XyzConfig {
        &self.cfg
    }

    pub fn position(&self) -> Vector3<f64> {
        self.pos
    }

    /// Places the point (tests and tools); clipped to the cube.
    pub fn set_position(&mut self, p: Vector3<f64>) {
        self.pos = p.map(|x| x.clamp(-1.0, 1.0));
    }

    fn centre(&self, p: &Proposition) -> Option<Vec<f64>> {
        check_predicate(EnvKind::Xyz, p, "pos", 3).map(<[f64]>::to_vec)
    }
}

impl Env for XyzEnv {
    fn kind(&self) -> EnvKind {
        EnvKind::Xyz
    }

    fn obs_shape(&self) -> ObsSpace {
        ObsSpace::Vector { dim: 3 }
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Continuous { dim: 3 }
    }

    fn propset(&self) -> &PropSet {
        &self.props
    }

    fn reset(&mut self, rng: &mut EnvRng, task_props: &[Proposition]) {
        let goals: Vec<Vec<f64>> = task_props.iter().filter_map(|p| self.centre(p)).collect();
        let clear2 = self.cfg.start_clearance * self.cfg.start_clearance;
        let mut best = (Vector3::zeros(), f64::NEG_INFINITY);
        for _ in 0..1000 {
            let p = Vector3::new(
                rng.random_range(-1.0..=1.0),
                rng.random_range(-1.0..=1.0),
                rng.random_range(-1.0..=1.0),
            );
            let d = goals
                .iter()
                .map(|g| dist2(p.as_slice(), g))
                .fold(f64::INFINITY, f64::min);
            if d >= clear2 {
                best = (p, d);
                break;
            }
            if d > best.1 {
                best = (p, d);
            }
        }
        self.pos = best.0;
    }

    fn write_obs(&self, obs: &mut [f32]) {
        obs[0] = self.pos.x as f32;
        obs[1] = self.pos.y as f32;
        obs[2] = self.pos.z as f32;
    }

    #[inline]
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> StepInfo {
        let s = self.cfg.step;
        for i in 0..3 {
            let a = action.get(i).map_or(0.0, |&a| clip_unit(a));
            self.pos[i] = (self.pos[i] + s * a).clamp(-1.0, 1.0);
        }
        self.write_obs(obs);
        StepInfo::default()
    }

    fn compile(&self, p: &Proposition) -> Probe {
        match check_predicate(EnvKind::Xyz, p, "pos", 3) {
            Some(c) => Probe::Ball {
                centre: [c[0], c[1], c[2]],
                r2: self.cfg.radius * self.cfg.radius,
            },
            None => unknown_predicate(EnvKind::Xyz, p),
        }
    }

    #[inline]
    fn probe(&self, probe: &Probe) -> bool {
        match *probe {
            Probe::Ball { centre, r2 } => {
                let dx = self.pos.x - centre[0];
                let dy = self.pos.y - centre[1];
                let dz = self.pos.z - centre[2];
                dx * dx + dy * dy + dz * dz <= r2
            }
            _ => false,
        }
    }

    fn constraints(&self, props: &[Proposition]) -> Vec<Constraint> {
        // One point: two balls more than 2d apart never hold together.
        let centres: Vec<Option<Vec<f64>>> = props.iter().map(|p| self.centre(p)).collect();
        let (group, pairs) = ball_exclusions(props, &centres, self.cfg.radius);
        let mut out = Vec::new();
        if group.len() >= 2 {
            out.push(Constraint::Exclusive(
                group.iter().map(|&i| props[i].clone()).collect(),
            ));
        }
        for (i, j) in pairs {
            out.push(Constraint::Exclusive(vec![
                props[i].clone(),
                props[j].clone(),
            ]));
        }
        out
    }

    fn raw_state(&self) -> RawState {
        RawState::Xyz {
            position: [self.pos.x, self.pos.y, self.pos.z],
        }
    }
}

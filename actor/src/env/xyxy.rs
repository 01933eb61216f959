//! XYXYEnv: two points in `[−1, 1]²` controlled at once (the paper's Appendix "Environments",
//! an abstraction of bimanual manipulation).
//!
//! Observation: both positions `[x₁, y₁, x₂, y₂]`. Action: both velocities, applied as
//! `pᵢ ← clip(pᵢ + 0.1·aᵢ, −1, 1)`. `xy(x,y)` holds when either point is within
//! `d = 0.14` of `(x, y)`, so two instances can hold together (conjunctions), three far-apart
//! ones never.
//!
//! Constants the paper leaves open: as XYZEnv (step 0.1, walls, start at least 0.35 — the
//! proposition spacing — from every position of the task when one is given).

use nalgebra::Vector2;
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
pub struct XyxyConfig {
    /// `xy` threshold distance d.
    pub radius: f64,
    /// Displacement per unit action.
    pub step: f64,
    /// Minimum start distance of either point from the task's positions.
    pub start_clearance: f64,
}

impl Default for XyxyConfig {
    fn default() -> Self {
        XyxyConfig {
            radius: 0.14,
            step: 0.1,
            start_clearance: 0.35,
        }
    }
}

/// XYXYEnv.
#[derive(Clone, Debug)]
pub struct XyxyEnv {
    cfg: XyxyConfig,
    props: PropSet,
    points: [Vector2<f64>; 2],
}

impl XyxyEnv {
    pub fn new(cfg: XyxyConfig, props: PropSet) -> Self {
        XyxyEnv {
            cfg,
            props,
            points: [Vector2::new(-0.5, 0.0), Vector2::new(0.5, 0.0)],
        }
    }

    pub fn config(&self) -> &XyxyConfig {
        &self.cfg
    }

    pub fn points(&self) -> [Vector2<f64>; 2] {
        self.points
    }

    /// Places both points (tests and tools); clipped to the square.
    pub fn set_points(&mut self, a: Vector2<f64>, b: Vector2<f64>) {
        let c = |p: Vector2<f64>| p.map(|x| x.clamp(-1.0, 1.0));
        self.points = [c(a), c(b)];
    }

    fn centre(&self, p: &Proposition) -> Option<Vec<f64>> {
        check_predicate(EnvKind::Xyxy, p, "xy", 2).map(<[f64]>::to_vec)
    }
}

impl Env for XyxyEnv {
    fn kind(&self) -> EnvKind {
        EnvKind::Xyxy
    }

    fn obs_shape(&self) -> ObsSpace {
        ObsSpace::Vector { dim: 4 }
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Continuous { dim: 4 }
    }

    fn propset(&self) -> &PropSet {
        &self.props
    }

    fn reset(&mut self, rng: &mut EnvRng, task_props: &[Proposition]) {
        let goals: Vec<Vec<f64>> = task_props.iter().filter_map(|p| self.centre(p)).collect();
        let clear2 = self.cfg.start_clearance * self.cfg.start_clearance;
        for k in 0..2 {
            let mut best = (Vector2::zeros(), f64::NEG_INFINITY);
            for _ in 0..1000 {
                let p = Vector2::new(rng.random_range(-1.0..=1.0), rng.random_range(-1.0..=1.0));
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
            self.points[k] = best.0;
        }
    }

    fn write_obs(&self, obs: &mut [f32]) {
        obs[0] = self.points[0].x as f32;
        obs[1] = self.points[0].y as f32;
        obs[2] = self.points[1].x as f32;
        obs[3] = self.points[1].y as f32;
    }

    #[inline]
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> StepInfo {
        let s = self.cfg.step;
        for k in 0..2 {
            for i in 0..2 {
                let a = action.get(2 * k + i).map_or(0.0, |&a| clip_unit(a));
                self.points[k][i] = (self.points[k][i] + s * a).clamp(-1.0, 1.0);
            }
        }
        self.write_obs(obs);
        StepInfo::default()
    }

    fn compile(&self, p: &Proposition) -> Probe {
        match check_predicate(EnvKind::Xyxy, p, "xy", 2) {
            Some(c) => Probe::Disc {
                centre: [c[0], c[1]],
                r2: self.cfg.radius * self.cfg.radius,
            },
            None => unknown_predicate(EnvKind::Xyxy, p),
        }
    }

    #[inline]
    fn probe(&self, probe: &Probe) -> bool {
        match *probe {
            Probe::Disc { centre, r2 } => self.points.iter().any(|q| {
                let dx = q.x - centre[0];
                let dy = q.y - centre[1];
                dx * dx + dy * dy <= r2
            }),
            _ => false,
        }
    }

    fn constraints(&self, props: &[Proposition]) -> Vec<Constraint> {
        // Each point is in at most one disc of a pairwise-far group, so at most two of the
        // group hold at once.
        let centres: Vec<Option<Vec<f64>>> = props.iter().map(|p| self.centre(p)).collect();
        let (group, _) = ball_exclusions(props, &centres, self.cfg.radius);
        if group.len() >= 3 {
            vec![Constraint::AtMost(
                2,
                group.iter().map(|&i| props[i].clone()).collect(),
            )]
        } else {
            Vec::new()
        }
    }

    fn raw_state(&self) -> RawState {
        RawState::Xyxy {
            points: [
                [self.points[0].x, self.points[0].y],
                [self.points[1].x, self.points[1].y],
            ],
        }
    }
}

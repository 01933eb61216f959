//! RGBZoneEnv: a point agent on a 6.6 × 6.6 plane with 8 zones in 4 colour pairs, seen through
//! a 32-bin RGB LiDAR (the paper's Appendix "Environments").
//!
//! Dynamics are those of the JAX ZoneEnv: `F = clip(2·a0, ±2)`, `ω = clip(3·a1, ±3)`,
//! `v ← (v + F·heading·dt)·(1 − 0.08)` with `|v| ≤ 3`, `p ← p + v·dt`, `θ ← θ + ω·dt`,
//! `dt = 0.05`. Leaving the plane (`|x|` or `|y|` > 3.3) ends the episode as a violation.
//!
//! Observation (165 floats, [`ObsSpace::Lidar`]): 5 channels × 32 bins, channel-major —
//! red, green, blue of the closest zone in the bin, intensity `e^{−0.5·d}` (d: distance to that
//! zone's centre), detected flag — then 5 proprioceptive values: forward and lateral velocity
//! / 3, forward and lateral acceleration / 6.64, angular velocity / 3. Bin `b` covers the
//! agent-frame angles `[b, b+1)·2π/32`, counter-clockwise from the heading; a zone is in every
//! bin its disc overlaps (no range limit). The bins a disc overlaps follow from its two
//! tangent directions, and a direction's bin from 7 comparisons against `tan(kπ/16)` after
//! folding into the first quadrant, so the LiDAR needs no trigonometry and no ray marching.
//!
//! Constants the paper leaves open (documented in README "Environments"): zone centres are
//! uniform in `[−2.7, 2.7]²` (the disc stays 0.2 inside the plane) at least 1.0 apart (> 2r, so
//! zones never overlap and the agent is in at most one zone); the agent starts uniform in the
//! same square at least 0.8 from every centre, heading uniform; colours are drawn from the
//! proposition set at least 0.3 apart; 6.64 bounds `|Δv/dt|` (`1.6·3 + 0.92·2`).

use nalgebra::Vector2;
use proto::Constraint;
use proto::Proposition;
use rand::Rng;
use std::f64::consts::PI;

use super::{
    ActionSpace, Env, EnvKind, EnvRng, ObsSpace, Probe, RawState, StepInfo, ZoneState,
    check_predicate, clip_unit, unknown_predicate,
};
use crate::propsets::{PropSet, dist2};

/// Number of zones.
pub const ZONES: usize = 8;
/// Number of colours (zones come in pairs).
pub const COLOURS: usize = 4;
/// LiDAR bins.
pub const BINS: usize = 32;
/// LiDAR channels.
pub const CHANNELS: usize = 5;
/// Proprioceptive values.
pub const PROPRIO: usize = 5;
/// Observation length.
pub const OBS_LEN: usize = BINS * CHANNELS + PROPRIO;

/// Constants of the environment.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbZoneConfig {
    /// Half the side of the plane (6.6 / 2).
    pub half_extent: f64,
    pub zone_radius: f64,
    pub dt: f64,
    pub drag: f64,
    pub max_speed: f64,
    pub max_force: f64,
    pub max_turn: f64,
    /// LiDAR intensity gain α in `e^{−α d}`.
    pub lidar_gain: f64,
    /// Zone centres and the agent start lie in `[−placement, placement]²`.
    pub placement: f64,
    /// Minimum distance between zone centres.
    pub zone_spacing: f64,
    /// Minimum distance between the agent's start and any zone centre.
    pub agent_spacing: f64,
}

impl Default for RgbZoneConfig {
    fn default() -> Self {
        RgbZoneConfig {
            half_extent: 3.3,
            zone_radius: 0.4,
            dt: 0.05,
            drag: 0.08,
            max_speed: 3.0,
            max_force: 2.0,
            max_turn: 3.0,
            lidar_gain: 0.5,
            placement: 2.7,
            zone_spacing: 1.0,
            agent_spacing: 0.8,
        }
    }
}

/// `tan(kπ/16)` for `k = 1..=7`: the bin edges within a quadrant.
const TAN_EDGES: [f64; 7] = [
    0.198_912_367_379_658,
    0.414_213_562_373_095_1,
    0.668_178_637_919_298_9,
    1.0,
    1.496_605_762_665_489_2,
    2.414_213_562_373_095,
    5.027_339_492_125_848,
];

/// The LiDAR bin (of 32) of a non-zero direction in the agent frame.
///
/// Branch-free: the direction is folded into the first quadrant by two conditional rotations
/// (compiled to selects; the quadrant of a zone is unpredictable, so branches would miss),
/// then compared against the 7 bin edges of a quadrant.
#[inline]
pub fn direction_bin(x: f64, y: f64) -> usize {
    // Lower half-plane (the negative x axis included): rotate by π.
    let lower = y < 0.0 || (y == 0.0 && x < 0.0);
    let s = if lower { -1.0 } else { 1.0 };
    let (x, y) = (x * s, y * s);
    // Now y ≥ 0, and x > 0 where y = 0. Second quadrant (the positive y axis included):
    // rotate by −π/2.
    let left = x <= 0.0;
    let (u, v) = if left { (y, -x) } else { (x, y) };
    let mut k = 0;
    for t in TAN_EDGES {
        k += usize::from(v >= u * t);
    }
    16 * usize::from(lower) + 8 * usize::from(left) + k
}

/// `e^x` for `x ∈ [−50, 0]`, to better than 1e−12 relative: `2^k · e^ρ` with `k` the integer
/// nearest `x / ln 2` and a degree-10 Taylor polynomial for `e^ρ`, `|ρ| ≤ ln 2 / 2`. Inlined
/// and branch-free (unlike libm's `exp`), so the LiDAR's per-zone pass vectorises.
#[inline(always)]
pub fn exp_neg(x: f64) -> f64 {
    let x = x.clamp(-50.0, 0.0);
    // Truncation towards zero of a value ≤ −0.5 rounds `x / ln 2` to the nearest integer.
    let k = (x * std::f64::consts::LOG2_E - 0.5) as i64;
    let rho = x - k as f64 * std::f64::consts::LN_2;
    let mut p = 1.0 / 3_628_800.0;
    for d in [
        362_880.0, 40_320.0, 5_040.0, 720.0, 120.0, 24.0, 6.0, 2.0, 1.0, 1.0,
    ] {
        p = p * rho + 1.0 / d;
    }
    p * f64::from_bits(((k + 1023) as u64) << 52)
}

/// RGBZoneEnv.
#[derive(Clone, Debug)]
pub struct RgbZoneEnv {
    cfg: RgbZoneConfig,
    props: PropSet,
    pos: Vector2<f64>,
    vel: Vector2<f64>,
    acc: Vector2<f64>,
    theta: f64,
    /// `(sin θ, cos θ)`, kept with θ: the step, the LiDAR and the proprioception all need it.
    heading_sc: (f64, f64),
    omega: f64,
    centres: [Vector2<f64>; ZONES],
    /// Colour index (pair) of each zone.
    zone_colour: [u8; ZONES],
    colours: [[f64; 3]; COLOURS],
}

impl RgbZoneEnv {
    pub fn new(cfg: RgbZoneConfig, props: PropSet) -> Self {
        let mut env = RgbZoneEnv {
            cfg,
            props,
            pos: Vector2::zeros(),
            vel: Vector2::zeros(),
            acc: Vector2::zeros(),
            theta: 0.0,
            heading_sc: (0.0, 1.0),
            omega: 0.0,
            centres: [Vector2::zeros(); ZONES],
            zone_colour: [0, 0, 1, 1, 2, 2, 3, 3],
            colours: [[0.0; 3]; COLOURS],
        };
        // A valid layout before the first reset, so every method is usable.
        for (i, c) in env.centres.iter_mut().enumerate() {
            let a = i as f64 * PI / 4.0;
            *c = Vector2::new(2.0 * a.cos(), 2.0 * a.sin());
        }
        env.colours = [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 1.0, 0.0],
        ];
        env
    }

    pub fn config(&self) -> &RgbZoneConfig {
        &self.cfg
    }

    /// The agent position.
    pub fn position(&self) -> Vector2<f64> {
        self.pos
    }

    pub fn heading(&self) -> f64 {
        self.theta
    }

    pub fn velocity(&self) -> Vector2<f64> {
        self.vel
    }

    /// Zone centres.
    pub fn centres(&self) -> &[Vector2<f64>; ZONES] {
        &self.centres
    }

    /// The colour of zone `i`.
    pub fn zone_colour(&self, i: usize) -> [f64; 3] {
        self.colours[self.zone_colour[i] as usize]
    }

    /// The four colours of this configuration.
    pub fn colours(&self) -> &[[f64; 3]; COLOURS] {
        &self.colours
    }

    /// Places the agent (tests and tools); velocity and acceleration are zeroed.
    pub fn set_agent(&mut self, pos: Vector2<f64>, theta: f64) {
        self.pos = pos;
        self.theta = theta;
        self.heading_sc = theta.sin_cos();
        self.vel = Vector2::zeros();
        self.acc = Vector2::zeros();
        self.omega = 0.0;
    }

    /// Sets the layout (tests and tools): zone centres, zone→colour-pair map, colours.
    pub fn set_layout(
        &mut self,
        centres: [Vector2<f64>; ZONES],
        zone_colour: [u8; ZONES],
        colours: [[f64; 3]; COLOURS],
    ) {
        self.centres = centres;
        self.zone_colour = zone_colour.map(|c| c.min(COLOURS as u8 - 1));
        self.colours = colours;
    }

    fn place(&mut self, rng: &mut EnvRng) {
        let p = self.cfg.placement;
        let spacing2 = self.cfg.zone_spacing * self.cfg.zone_spacing;
        let agent2 = self.cfg.agent_spacing * self.cfg.agent_spacing;
        // Rejection sampling; the density is low (8 exclusion discs of radius 0.5 in a 5.4²
        // square), so a restart is rare and the outer loop terminates quickly.
        'restart: loop {
            let mut n = 0;
            let mut tries = 0;
            while n < ZONES {
                tries += 1;
                if tries > 10_000 {
                    continue 'restart;
                }
                let c = Vector2::new(rng.random_range(-p..=p), rng.random_range(-p..=p));
                if self.centres[..n]
                    .iter()
                    .all(|o| (o - c).norm_squared() >= spacing2)
                {
                    self.centres[n] = c;
                    n += 1;
                }
            }
            for _ in 0..10_000 {
                let a = Vector2::new(rng.random_range(-p..=p), rng.random_range(-p..=p));
                if self
                    .centres
                    .iter()
                    .all(|o| (o - a).norm_squared() >= agent2)
                {
                    self.pos = a;
                    break 'restart;
                }
            }
        }
        self.theta = rng.random_range(-PI..PI);
        self.heading_sc = self.theta.sin_cos();
        self.vel = Vector2::zeros();
        self.acc = Vector2::zeros();
        self.omega = 0.0;
    }

    fn write_lidar(&self, obs: &mut [f32]) {
        let (s, c) = self.heading_sc;
        let r = self.cfg.zone_radius;
        let gain = self.cfg.lidar_gain;
        // Pass 1, structure of arrays and free of branches so it vectorises: distance,
        // intensity and the two tangent directions of every zone, in the agent frame.
        let mut dist = [0f64; ZONES];
        let mut intensity = [0f64; ZONES];
        let mut tangents = [[0f64; 4]; ZONES];
        for z in 0..ZONES {
            let rx = self.centres[z].x - self.pos.x;
            let ry = self.centres[z].y - self.pos.y;
            let d = (rx * rx + ry * ry).sqrt();
            dist[z] = d;
            intensity[z] = exp_neg(-gain * d);
            let lx = c * rx + s * ry;
            let ly = -s * rx + c * ry;
            let inv = 1.0 / d.max(1e-12);
            let (ux, uy) = (lx * inv, ly * inv);
            let sa = (r * inv).min(1.0);
            let ca = (1.0 - sa * sa).sqrt();
            tangents[z] = [
                ca * ux + sa * uy,
                -sa * ux + ca * uy,
                ca * ux - sa * uy,
                sa * ux + ca * uy,
            ];
        }
        // Pass 2: the closest zone of every bin.
        let mut best = [f64::INFINITY; BINS];
        let mut who = [u8::MAX; BINS];
        for z in 0..ZONES {
            let d = dist[z];
            let (lo, hi) = if d <= r {
                // Inside the zone: it fills the whole field of view.
                (0, BINS - 1)
            } else {
                let t = &tangents[z];
                (direction_bin(t[0], t[1]), direction_bin(t[2], t[3]))
            };
            let mut b = lo;
            loop {
                if d < best[b] {
                    best[b] = d;
                    who[b] = z as u8;
                }
                if b == hi {
                    break;
                }
                b = (b + 1) & (BINS - 1);
            }
        }
        // Pass 3: channel rows, through a per-zone table whose entry ZONES is "no zone", so
        // the fill has no branches.
        let mut table = [[0f32; CHANNELS]; ZONES + 1];
        for z in 0..ZONES {
            let col = &self.colours[self.zone_colour[z] as usize];
            table[z] = [
                col[0] as f32,
                col[1] as f32,
                col[2] as f32,
                intensity[z] as f32,
                1.0,
            ];
        }
        for (ch, row) in obs[..CHANNELS * BINS].chunks_exact_mut(BINS).enumerate() {
            for (o, &z) in row.iter_mut().zip(&who) {
                *o = table[usize::from(z).min(ZONES)][ch];
            }
        }
    }

    fn write_proprio(&self, out: &mut [f32]) {
        let (s, c) = self.heading_sc;
        let to_local = |v: &Vector2<f64>| (c * v.x + s * v.y, -s * v.x + c * v.y);
        let (vf, vl) = to_local(&self.vel);
        let (af, al) = to_local(&self.acc);
        let acc_bound = (self.cfg.drag / self.cfg.dt) * self.cfg.max_speed
            + (1.0 - self.cfg.drag) * self.cfg.max_force;
        let n = |x: f64, m: f64| (x / m).clamp(-1.0, 1.0) as f32;
        out[0] = n(vf, self.cfg.max_speed);
        out[1] = n(vl, self.cfg.max_speed);
        out[2] = n(af, acc_bound);
        out[3] = n(al, acc_bound);
        out[4] = n(self.omega, self.cfg.max_turn);
    }

    fn colour_mask(&self, colour: &[f64]) -> u16 {
        let mut mask = 0u16;
        for (z, &ci) in self.zone_colour.iter().enumerate() {
            let c = &self.colours[ci as usize];
            if c.iter().zip(colour).all(|(a, b)| (a - b).abs() <= 1e-9) {
                mask |= 1 << z;
            }
        }
        mask
    }
}

impl Env for RgbZoneEnv {
    fn kind(&self) -> EnvKind {
        EnvKind::RgbZone
    }

    fn obs_shape(&self) -> ObsSpace {
        ObsSpace::Lidar {
            bins: BINS,
            channels: CHANNELS,
            proprio: PROPRIO,
        }
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Continuous { dim: 2 }
    }

    fn propset(&self) -> &PropSet {
        &self.props
    }

    fn reset(&mut self, rng: &mut EnvRng, task_props: &[Proposition]) {
        // The task's colours first (in order of appearance), then colours from the set.
        let mut wanted: Vec<[f64; 3]> = Vec::new();
        for p in task_props {
            if let Some(c) = check_predicate(EnvKind::RgbZone, p, "at", 3) {
                let c = [c[0], c[1], c[2]];
                if !wanted.iter().any(|w| dist2(w, &c) <= 1e-18) {
                    wanted.push(c);
                }
            }
        }
        if wanted.len() > COLOURS {
            super::warn_once(
                format!("rgb_zone:too_many_colours:{}", wanted.len()),
                || {
                    format!(
                        "rgb_zone: a task names {} colours but a configuration has {COLOURS}; the \
                     extra ones never hold",
                        wanted.len()
                    )
                },
            );
            wanted.truncate(COLOURS);
        }
        let extra = self
            .props
            .sample_colours(COLOURS - wanted.len(), &wanted, rng);
        wanted.extend(extra);
        // Which pair gets which colour is random, so task order carries no layout information.
        for i in (1..COLOURS).rev() {
            let j = rng.random_range(0..=i);
            wanted.swap(i, j);
        }
        for (dst, src) in self.colours.iter_mut().zip(&wanted) {
            *dst = *src;
        }
        self.zone_colour = [0, 0, 1, 1, 2, 2, 3, 3];
        self.place(rng);
    }

    fn write_obs(&self, obs: &mut [f32]) {
        self.write_lidar(&mut obs[..BINS * CHANNELS]);
        self.write_proprio(&mut obs[BINS * CHANNELS..OBS_LEN]);
    }

    #[inline]
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> StepInfo {
        let cfg = &self.cfg;
        let a0 = action.first().map_or(0.0, |&a| clip_unit(a));
        let a1 = action.get(1).map_or(0.0, |&a| clip_unit(a));
        let force = (2.0 * a0).clamp(-cfg.max_force, cfg.max_force);
        let omega = (3.0 * a1).clamp(-cfg.max_turn, cfg.max_turn);
        let (s, c) = self.heading_sc;
        let old = self.vel;
        let mut v = (old + Vector2::new(c, s) * (force * cfg.dt)) * (1.0 - cfg.drag);
        let speed2 = v.norm_squared();
        if speed2 > cfg.max_speed * cfg.max_speed {
            v *= cfg.max_speed / speed2.sqrt();
        }
        self.acc = (v - old) / cfg.dt;
        self.vel = v;
        self.pos += v * cfg.dt;
        self.omega = omega;
        self.theta += omega * cfg.dt;
        // Keep θ in [−π, π) so its sine and cosine stay accurate over long episodes.
        if self.theta >= PI {
            self.theta -= 2.0 * PI;
        } else if self.theta < -PI {
            self.theta += 2.0 * PI;
        }
        self.heading_sc = self.theta.sin_cos();
        self.write_obs(obs);
        let h = self.cfg.half_extent;
        StepInfo {
            violation: self.pos.x.abs() > h || self.pos.y.abs() > h,
        }
    }

    fn compile(&self, p: &Proposition) -> Probe {
        match check_predicate(EnvKind::RgbZone, p, "at", 3) {
            Some(colour) => match self.colour_mask(colour) {
                0 => Probe::Never,
                m => Probe::Zones(m),
            },
            None => unknown_predicate(EnvKind::RgbZone, p),
        }
    }

    #[inline]
    fn probe(&self, probe: &Probe) -> bool {
        match *probe {
            Probe::Zones(mask) => {
                let r2 = self.cfg.zone_radius * self.cfg.zone_radius;
                let mut m = mask;
                while m != 0 {
                    let z = m.trailing_zeros() as usize;
                    m &= m - 1;
                    if z < ZONES && (self.centres[z] - self.pos).norm_squared() <= r2 {
                        return true;
                    }
                }
                false
            }
            _ => false,
        }
    }

    fn constraints(&self, props: &[Proposition]) -> Vec<Constraint> {
        // Zones never overlap, so the agent is in at most one zone, and distinct colours are
        // distinct zones: all `at` instances exclude each other.
        let at: Vec<Proposition> = props.iter().filter(|p| p.name == "at").cloned().collect();
        if at.len() < 2 {
            return Vec::new();
        }
        vec![Constraint::Exclusive(at)]
    }

    fn raw_state(&self) -> RawState {
        RawState::RgbZone {
            agent: [self.pos.x, self.pos.y],
            heading: self.theta,
            velocity: [self.vel.x, self.vel.y],
            angular_velocity: self.omega,
            zones: (0..ZONES)
                .map(|z| ZoneState {
                    colour: self.zone_colour(z),
                    centre: [self.centres[z].x, self.centres[z].y],
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_match_atan2() {
        let w = 2.0 * PI / BINS as f64;
        for i in 0..100_000 {
            let a = i as f64 * 2.0 * PI / 100_000.0 + 1e-7;
            let (y, x) = a.sin_cos();
            let expect = ((a.rem_euclid(2.0 * PI)) / w).floor() as usize % BINS;
            // Skip directions within 1e-9 rad of an edge.
            let frac = (a / w).fract();
            if !(1e-9..=1.0 - 1e-9).contains(&frac) {
                continue;
            }
            assert_eq!(direction_bin(3.0 * x, 3.0 * y), expect, "angle {a}");
        }
        assert_eq!(direction_bin(1.0, 0.0), 0);
        assert_eq!(direction_bin(0.0, 1.0), 8);
        assert_eq!(direction_bin(-1.0, 0.0), 16);
        assert_eq!(direction_bin(0.0, -1.0), 24);
    }

    #[test]
    fn exp_matches_std() {
        for i in 0..=100_000 {
            let x = -50.0 * i as f64 / 100_000.0;
            let (a, b) = (exp_neg(x), x.exp());
            assert!(((a - b) / b).abs() < 1e-12, "x = {x}: {a} vs {b}");
        }
        assert_eq!(exp_neg(0.0), 1.0);
        assert!((exp_neg(-1e-300) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn tan_edges() {
        for (k, t) in TAN_EDGES.iter().enumerate() {
            assert!((t - ((k + 1) as f64 * PI / 16.0).tan()).abs() < 1e-12);
        }
    }
}

//! The four predicate-based environments and the interface they share.
//!
//! Every environment is a plain struct ([`RgbZoneEnv`], [`XyzEnv`], [`XyxyEnv`],
//! [`FalloutWorld`]) implementing [`Env`]; [`AnyEnv`] dispatches over them without dynamic
//! calls, and is what the vectorised stepper, the task samplers and the CLI hold.
//!
//! Conventions common to all four:
//! - **Observations** are flat `f32` buffers described by an [`ObsSpace`]; every value lies in
//!   `[-1, 1]` (flags and one-hot channels take `{0, 1}`).
//! - **Actions** are flat `f32` buffers: `dim` values in `[-1, 1]` for
//!   [`ActionSpace::Continuous`] (values outside are clipped), one value holding the action index
//!   for [`ActionSpace::Discrete`].
//! - **Determinism**: all randomness comes from the [`EnvRng`] passed to [`Env::reset`]; stepping
//!   is a pure function of state and action.
//! - **Labeling**: a predicate instance ([`Proposition`]) is compiled once per episode into a
//!   [`Probe`] and then evaluated per step in a tight loop ([`Env::label`]). Unknown predicates
//!   and wrong arities compile to [`Probe::Never`] with a one-time warning; nothing panics.
//! - **ε-actions** never reach an environment: the caller (see [`crate::vec_env`]) skips the
//!   simulator step, as DeepLTL does.

pub mod fallout;
pub mod rgb_zone;
pub mod xyxy;
pub mod xyz;

use std::collections::BTreeSet;
use std::fmt;
use std::str::FromStr;
use std::sync::{Mutex, OnceLock};

use proto::Constraint;
use proto::Proposition;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

pub use fallout::{FalloutConfig, FalloutWorld};
pub use rgb_zone::{RgbZoneConfig, RgbZoneEnv};
pub use xyxy::{XyxyConfig, XyxyEnv};
pub use xyz::{XyzConfig, XyzEnv};

use crate::propsets::{PropSet, PropSetConfig};

/// The random number generator every environment and sampler uses.
pub type EnvRng = ChaCha8Rng;

/// Which environment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EnvKind {
    RgbZone,
    Xyz,
    Xyxy,
    Fallout,
}

impl EnvKind {
    pub const ALL: [EnvKind; 4] = [
        EnvKind::RgbZone,
        EnvKind::Xyz,
        EnvKind::Xyxy,
        EnvKind::Fallout,
    ];

    /// The canonical name, as used by `formulas.toml` and the CLI.
    pub fn name(self) -> &'static str {
        match self {
            EnvKind::RgbZone => "rgb_zone",
            EnvKind::Xyz => "xyz",
            EnvKind::Xyxy => "xyxy",
            EnvKind::Fallout => "fallout",
        }
    }

    /// The predicates of the environment with their arities.
    pub fn predicates(self) -> &'static [(&'static str, usize)] {
        match self {
            EnvKind::RgbZone => &[("at", 3)],
            EnvKind::Xyz => &[("pos", 3)],
            EnvKind::Xyxy => &[("xy", 2)],
            EnvKind::Fallout => &[("loc", 2), ("rad", 1)],
        }
    }

    /// The domain `[lo, hi]` of every parameter of predicate `name`: RGB colours in [0, 1],
    /// positions in [−1, 1], grid coordinates in [0, 20], radiation thresholds in [0, 1].
    pub fn parameter_domain(self, name: &str) -> Option<(f64, f64)> {
        match (self, name) {
            (EnvKind::RgbZone, "at") | (EnvKind::Fallout, "rad") => Some((0.0, 1.0)),
            (EnvKind::Xyz, "pos") | (EnvKind::Xyxy, "xy") => Some((-1.0, 1.0)),
            (EnvKind::Fallout, "loc") => Some((0.0, (fallout::SIDE - 1) as f64)),
            _ => None,
        }
    }

    /// The predicates as networks are configured for them: each with its parameter domain.
    pub fn predicate_specs(self) -> Vec<proto::PredicateSpec> {
        self.predicates()
            .iter()
            .map(|&(name, arity)| match self.parameter_domain(name) {
                Some((lo, hi)) => proto::PredicateSpec::on(name, arity, lo, hi),
                None => proto::PredicateSpec::new(name, arity),
            })
            .collect()
    }

    /// Episode length cap: 1000 steps for the continuous environments, 300 for FalloutWorld
    /// (the paper's Table 4, "Maximum episode length").
    pub fn max_steps(self) -> usize {
        match self {
            EnvKind::Fallout => 300,
            _ => 1000,
        }
    }
}

impl fmt::Display for EnvKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for EnvKind {
    type Err = String;

    /// Accepts the canonical names and the paper's class names, case-insensitively.
    fn from_str(s: &str) -> Result<Self, String> {
        let k = s.to_ascii_lowercase().replace(['-', ' '], "_");
        Ok(match k.as_str() {
            "rgb_zone" | "rgb" | "rgbzone" | "rgbzoneenv" | "rgb_zone_env" => EnvKind::RgbZone,
            "xyz" | "xyzenv" | "xyz_env" => EnvKind::Xyz,
            "xyxy" | "xyxyenv" | "xyxy_env" => EnvKind::Xyxy,
            "fallout" | "falloutworld" | "fallout_world" => EnvKind::Fallout,
            _ => {
                return Err(format!(
                    "unknown environment '{s}' (expected rgb_zone, xyz, xyxy or fallout)"
                ));
            }
        })
    }
}

pub use proto::{ActionSpace, ObsSpace};

/// What one simulator step reports besides the observation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepInfo {
    /// The episode ends as a violation (RGBZoneEnv: the agent left the plane).
    pub violation: bool,
}

/// A predicate instance compiled against the current episode's configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Probe {
    /// Never holds: unknown predicate, wrong arity, or (RGB) a colour no zone has.
    Never,
    /// RGBZoneEnv: the agent is inside one of the zones in the bit mask.
    Zones(u16),
    /// XYZEnv: the point is within `sqrt(r2)` of `centre`.
    Ball { centre: [f64; 3], r2: f64 },
    /// XYXYEnv: either point is within `sqrt(r2)` of `centre`.
    Disc { centre: [f64; 2], r2: f64 },
    /// FalloutWorld: the agent is in cell `y * 21 + x`.
    Cell(u16),
    /// FalloutWorld: the radiation at the agent's cell exceeds the threshold.
    RadAbove(f32),
}

/// Raw simulator state, for JSON inspection (`actor rollout`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "env", rename_all = "snake_case")]
pub enum RawState {
    RgbZone {
        agent: [f64; 2],
        heading: f64,
        velocity: [f64; 2],
        angular_velocity: f64,
        zones: Vec<ZoneState>,
    },
    Xyz {
        position: [f64; 3],
    },
    Xyxy {
        points: [[f64; 2]; 2],
    },
    Fallout {
        cell: [u8; 2],
        radiation: f32,
    },
}

/// One RGB zone.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ZoneState {
    pub colour: [f64; 3],
    pub centre: [f64; 2],
}

/// The interface every environment implements.
pub trait Env {
    fn kind(&self) -> EnvKind;
    fn obs_shape(&self) -> ObsSpace;
    fn action_space(&self) -> ActionSpace;
    /// Episode length cap (ε steps count too).
    fn max_steps(&self) -> usize {
        self.kind().max_steps()
    }
    /// The proposition set the environment (and its task samplers) draw from.
    fn propset(&self) -> &PropSet;
    /// Draws a new configuration. Where the configuration can honour a task, it does:
    /// RGB zones take the colours of the task's `at` propositions, points start away from the
    /// task's positions, and FalloutWorld redraws its map until the task is feasible.
    fn reset(&mut self, rng: &mut EnvRng, task_props: &[Proposition]);
    /// Writes the full observation of the current state.
    fn write_obs(&self, obs: &mut [f32]);
    /// Advances the simulator by one step and updates `obs`. `obs` must hold this
    /// environment's current observation (as written by [`Env::write_obs`] or the previous
    /// step): FalloutWorld only rewrites the cells that change.
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> StepInfo;
    /// Compiles a predicate instance against the current configuration.
    fn compile(&self, p: &Proposition) -> Probe;
    /// Evaluates a compiled probe on the current state.
    fn probe(&self, probe: &Probe) -> bool;
    /// Evaluates many probes: `out[i] = probe(probes[i])`.
    fn label(&self, probes: &[Probe], out: &mut [bool]) {
        for (o, p) in out.iter_mut().zip(probes) {
            *o = self.probe(p);
        }
    }
    /// Whether a predicate instance holds now (compiles on every call: for tests and tools).
    fn holds(&self, p: &Proposition) -> bool {
        self.probe(&self.compile(p))
    }
    /// Sound alphabet constraints for a formula over `props`: facts every reachable state
    /// satisfies until the next reset (FalloutWorld's map facts hold for the current map only,
    /// so an automaton built with them belongs to this episode).
    fn constraints(&self, props: &[Proposition]) -> Vec<Constraint>;
    fn raw_state(&self) -> RawState;
}

/// Configuration of any environment: which one, and where its propositions come from.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EnvConfig {
    pub kind: EnvKind,
    #[serde(default)]
    pub props: PropSetConfig,
    /// Episode step cap, if not the environment's default (1000, or 300 for FalloutWorld).
    #[serde(default)]
    pub max_steps: Option<usize>,
    /// FalloutWorld: add the current map's facts to the alphabet constraints (which `loc`
    /// cells lie above which `rad` thresholds; [`FalloutConfig::map_constraints`]).
    #[serde(default)]
    pub map_constraints: bool,
}

impl EnvConfig {
    pub fn new(kind: EnvKind) -> Self {
        EnvConfig {
            kind,
            props: PropSetConfig::default(),
            max_steps: None,
            map_constraints: false,
        }
    }

    /// The episode step cap.
    pub fn episode_steps(&self) -> usize {
        self.max_steps.unwrap_or_else(|| self.kind.max_steps())
    }
}

/// Static dispatch over the four environments.
// Inline on purpose: a slot's state sits next to its neighbours in `VecEnv`, one indirection
// less per step; all slots hold the same variant, so no space is wasted in practice.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum AnyEnv {
    RgbZone(RgbZoneEnv),
    Xyz(XyzEnv),
    Xyxy(XyxyEnv),
    Fallout(FalloutWorld),
}

impl AnyEnv {
    /// Builds an environment with the paper's constants and the given proposition set.
    pub fn new(config: &EnvConfig) -> AnyEnv {
        let props = PropSet::build(config.kind, &config.props);
        match config.kind {
            EnvKind::RgbZone => AnyEnv::RgbZone(RgbZoneEnv::new(RgbZoneConfig::default(), props)),
            EnvKind::Xyz => AnyEnv::Xyz(XyzEnv::new(XyzConfig::default(), props)),
            EnvKind::Xyxy => AnyEnv::Xyxy(XyxyEnv::new(XyxyConfig::default(), props)),
            EnvKind::Fallout => AnyEnv::Fallout(FalloutWorld::new(
                FalloutConfig {
                    map_constraints: config.map_constraints,
                    ..FalloutConfig::default()
                },
                props,
            )),
        }
    }

    /// The environment with the default (training) proposition set.
    pub fn by_kind(kind: EnvKind) -> AnyEnv {
        AnyEnv::new(&EnvConfig::new(kind))
    }

    /// Builds an environment by name (`rgb_zone`, `xyz`, `xyxy`, `fallout`).
    pub fn by_name(name: &str) -> Result<AnyEnv, String> {
        Ok(AnyEnv::by_kind(name.parse()?))
    }

    pub fn as_rgb_zone(&self) -> Option<&RgbZoneEnv> {
        match self {
            AnyEnv::RgbZone(e) => Some(e),
            _ => None,
        }
    }
    pub fn as_xyz(&self) -> Option<&XyzEnv> {
        match self {
            AnyEnv::Xyz(e) => Some(e),
            _ => None,
        }
    }
    pub fn as_xyxy(&self) -> Option<&XyxyEnv> {
        match self {
            AnyEnv::Xyxy(e) => Some(e),
            _ => None,
        }
    }
    pub fn as_fallout(&self) -> Option<&FalloutWorld> {
        match self {
            AnyEnv::Fallout(e) => Some(e),
            _ => None,
        }
    }
    pub fn as_fallout_mut(&mut self) -> Option<&mut FalloutWorld> {
        match self {
            AnyEnv::Fallout(e) => Some(e),
            _ => None,
        }
    }
}

macro_rules! dispatch {
    ($self:ident, $e:ident => $body:expr) => {
        match $self {
            AnyEnv::RgbZone($e) => $body,
            AnyEnv::Xyz($e) => $body,
            AnyEnv::Xyxy($e) => $body,
            AnyEnv::Fallout($e) => $body,
        }
    };
}

impl Env for AnyEnv {
    fn kind(&self) -> EnvKind {
        dispatch!(self, e => e.kind())
    }
    fn obs_shape(&self) -> ObsSpace {
        dispatch!(self, e => e.obs_shape())
    }
    fn action_space(&self) -> ActionSpace {
        dispatch!(self, e => e.action_space())
    }
    fn max_steps(&self) -> usize {
        dispatch!(self, e => e.max_steps())
    }
    fn propset(&self) -> &PropSet {
        dispatch!(self, e => e.propset())
    }
    fn reset(&mut self, rng: &mut EnvRng, task_props: &[Proposition]) {
        dispatch!(self, e => e.reset(rng, task_props))
    }
    fn write_obs(&self, obs: &mut [f32]) {
        dispatch!(self, e => e.write_obs(obs))
    }
    #[inline]
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> StepInfo {
        dispatch!(self, e => e.step(action, obs))
    }
    fn compile(&self, p: &Proposition) -> Probe {
        dispatch!(self, e => e.compile(p))
    }
    #[inline]
    fn probe(&self, probe: &Probe) -> bool {
        dispatch!(self, e => e.probe(probe))
    }
    #[inline]
    fn label(&self, probes: &[Probe], out: &mut [bool]) {
        dispatch!(self, e => e.label(probes, out))
    }
    fn constraints(&self, props: &[Proposition]) -> Vec<Constraint> {
        dispatch!(self, e => e.constraints(props))
    }
    fn raw_state(&self) -> RawState {
        dispatch!(self, e => e.raw_state())
    }
}

/// Logs a warning once per distinct `key` for the whole process.
pub(crate) fn warn_once(key: String, message: impl FnOnce() -> String) {
    static SEEN: OnceLock<Mutex<BTreeSet<String>>> = OnceLock::new();
    let seen = SEEN.get_or_init(|| Mutex::new(BTreeSet::new()));
    let fresh = match seen.lock() {
        Ok(mut s) => s.insert(key),
        Err(_) => true,
    };
    if fresh {
        tracing::warn!("{}", message());
    }
}

/// Checks that `p` is an instance of predicate `name` with `arity` parameters, warning once
/// otherwise. Returns the parameters on success.
pub(crate) fn check_predicate<'a>(
    env: EnvKind,
    p: &'a Proposition,
    name: &str,
    arity: usize,
) -> Option<&'a [f64]> {
    if p.name != name {
        return None;
    }
    if p.params.len() != arity {
        warn_once(format!("{env}:{}:{}", p.name, p.params.len()), || {
            format!(
                "{env}: predicate '{}' takes {arity} parameters, got {} in '{p}'; it never holds",
                p.name,
                p.params.len()
            )
        });
        return None;
    }
    if p.params.iter().any(|x| !x.is_finite()) {
        warn_once(format!("{env}:{p}:nonfinite"), || {
            format!("{env}: '{p}' has a non-finite parameter; it never holds")
        });
        return None;
    }
    Some(&p.params)
}

/// Warns once about a predicate the environment does not know.
pub(crate) fn unknown_predicate(env: EnvKind, p: &Proposition) -> Probe {
    let known = env.predicates();
    if !known.iter().any(|(n, _)| *n == p.name) {
        warn_once(format!("{env}:unknown:{}", p.name), || {
            let names: Vec<&str> = known.iter().map(|(n, _)| *n).collect();
            format!(
                "{env}: unknown predicate '{}' (known: {}); it never holds",
                p.name,
                names.join(", ")
            )
        });
    }
    Probe::Never
}

/// Sound exclusivity constraints for point-membership predicates: `centres[i]` with radius
/// `d`; two balls whose centres are more than `2d` apart can never hold together. Returns one
/// `Exclusive` over a greedy pairwise-far subset (the common case covers all), plus pairwise
/// exclusions among the remaining far pairs.
pub(crate) fn ball_exclusions(
    props: &[Proposition],
    centres: &[Option<Vec<f64>>],
    d: f64,
) -> (Vec<usize>, Vec<(usize, usize)>) {
    let far = |i: usize, j: usize| -> bool {
        match (&centres[i], &centres[j]) {
            (Some(a), Some(b)) => {
                let d2: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
                d2 > 4.0 * d * d
            }
            // A proposition that never holds excludes everything.
            _ => true,
        }
    };
    let mut group: Vec<usize> = Vec::new();
    for i in 0..props.len() {
        if group.iter().all(|&j| far(i, j)) {
            group.push(i);
        }
    }
    let mut pairs = Vec::new();
    for i in 0..props.len() {
        for j in i + 1..props.len() {
            let both_in_group = group.contains(&i) && group.contains(&j);
            if !both_in_group && far(i, j) {
                pairs.push((i, j));
            }
        }
    }
    (group, pairs)
}

/// Clips an action component to `[-1, 1]`, mapping NaN to 0.
#[inline]
pub(crate) fn clip_unit(x: f32) -> f64 {
    if x.is_nan() {
        0.0
    } else {
        f64::from(x.clamp(-1.0, 1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for k in EnvKind::ALL {
            assert_eq!(k.name().parse::<EnvKind>().unwrap(), k);
        }
        assert_eq!("RGBZoneEnv".parse::<EnvKind>().unwrap(), EnvKind::RgbZone);
        assert_eq!("FalloutWorld".parse::<EnvKind>().unwrap(), EnvKind::Fallout);
        assert!("nope".parse::<EnvKind>().is_err());
    }

    #[test]
    fn shapes() {
        let s = ObsSpace::Lidar {
            bins: 32,
            channels: 5,
            proprio: 5,
        };
        assert_eq!(s.len(), 165);
        let g = ObsSpace::Grid {
            channels: 2,
            height: 21,
            width: 21,
        };
        assert_eq!(g.len(), 882);
        assert_eq!(ActionSpace::Discrete { n: 5 }.width(), 1);
        assert_eq!(ActionSpace::Continuous { dim: 4 }.width(), 4);
    }
}

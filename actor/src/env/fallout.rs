//! FalloutWorld: a 21 × 21 grid with a radiation field (the paper's Appendix "Environments",
//! after LetterWorld).
//!
//! Observation ([`ObsSpace::Grid`], 2 × 21 × 21, `obs[(c·21 + y)·21 + x]`): channel 0 is the
//! agent one-hot, channel 1 the radiation intensity in `[0, 1]`. Actions (discrete, 5):
//! 0 up (`y+1`), 1 down (`y−1`), 2 left (`x−1`), 3 right (`x+1`), 4 stay; moving into the
//! border stays. `loc(x,y)` holds in cell `(x, y)`; `rad(tol)` holds where the intensity is
//! strictly greater than `tol`.
//!
//! The radiation field is a clipped, truncated sum of anisotropic Gaussians. Constants the
//! paper leaves open: 3–6 Gaussians, centres uniform over the grid (continuous), standard
//! deviations uniform in [1, 3] cells along each principal axis, rotation uniform in [0, π),
//! amplitude uniform in [0.4, 1]; each Gaussian is truncated to zero beyond Mahalanobis
//! distance 2.5, and the sum clipped to [0, 1]. With these, a threshold of 0.2 typically
//! blocks a fifth to a half of the grid, leaving most goal pairs connected.
//!
//! Validity ([`FalloutWorld::task_feasible`], applied by [`Env::reset`] for the task's
//! propositions): the start cell and every goal cell lie at or under every threshold of the
//! task, and every goal is reachable from the start through cells at or under it. The map and
//! start are redrawn until that holds.

use proto::{BoolFormula, Constraint, Proposition};
use rand::Rng;
use std::f64::consts::PI;

use super::{
    ActionSpace, Env, EnvKind, EnvRng, ObsSpace, Probe, RawState, StepInfo, check_predicate,
    unknown_predicate, warn_once,
};
use crate::propsets::PropSet;

/// Grid side.
pub const SIDE: usize = 21;
/// Number of cells.
pub const CELLS: usize = SIDE * SIDE;
/// Number of actions.
pub const ACTIONS: usize = 5;

/// Constants of the environment.
#[derive(Clone, Debug, PartialEq)]
pub struct FalloutConfig {
    /// Inclusive range of the number of Gaussians.
    pub gaussians: (usize, usize),
    /// Range of the standard deviations (cells).
    pub sigma: (f64, f64),
    /// Range of the amplitudes.
    pub amplitude: (f64, f64),
    /// Mahalanobis distance beyond which a Gaussian is zero.
    pub truncate: f64,
    /// Redraws of map and start before a reset gives up on a task's validity.
    pub max_redraws: usize,
    /// Whether [`Env::constraints`] adds the current map's facts: for each `loc` cell and
    /// `rad` threshold of the formula, whether the cell lies above the threshold. The map does
    /// not change within an episode, so they are sound until the next reset; they let the
    /// automaton drop assignments this map cannot produce (`loc0 & !rad0` is `loc0` where the
    /// goal is below the threshold, as validity makes every goal).
    pub map_constraints: bool,
}

impl Default for FalloutConfig {
    fn default() -> Self {
        FalloutConfig {
            gaussians: (3, 6),
            sigma: (1.0, 3.0),
            amplitude: (0.4, 1.0),
            truncate: 2.5,
            max_redraws: 2000,
            map_constraints: false,
        }
    }
}

/// Cell index of `(x, y)`.
#[inline]
pub fn cell_index(x: usize, y: usize) -> usize {
    y * SIDE + x
}

/// `(x, y)` of a cell index.
#[inline]
pub fn cell_xy(i: usize) -> (usize, usize) {
    (i % SIDE, i / SIDE)
}

/// The cell a move leads to (the border blocks).
#[inline]
pub fn moved(cell: usize, action: usize) -> usize {
    let (x, y) = cell_xy(cell);
    match action {
        0 if y + 1 < SIDE => cell + SIDE,
        1 if y > 0 => cell - SIDE,
        2 if x > 0 => cell - 1,
        3 if x + 1 < SIDE => cell + 1,
        _ => cell,
    }
}

/// Breadth-first search over the 4-neighbourhood from `sources` through `passable` cells
/// (sources that are not passable are not expanded). Returns which cells are reached.
pub fn reachable(sources: &[usize], passable: impl Fn(usize) -> bool) -> [bool; CELLS] {
    let mut seen = [false; CELLS];
    let mut queue = [0u16; CELLS];
    let (mut head, mut tail) = (0, 0);
    for &s in sources {
        if s < CELLS && passable(s) && !seen[s] {
            seen[s] = true;
            queue[tail] = s as u16;
            tail += 1;
        }
    }
    while head < tail {
        let c = queue[head] as usize;
        head += 1;
        for a in 0..4 {
            let n = moved(c, a);
            if n != c && !seen[n] && passable(n) {
                seen[n] = true;
                queue[tail] = n as u16;
                tail += 1;
            }
        }
    }
    seen
}

/// A shortest 4-neighbourhood path from any of `sources` to `target` through `passable`
/// cells, both ends included (breadth-first search with parents); `None` when unreachable.
pub fn shortest_path(
    sources: &[usize],
    target: usize,
    passable: impl Fn(usize) -> bool,
) -> Option<Vec<usize>> {
    const NONE: u16 = u16::MAX;
    let mut parent = [NONE; CELLS];
    let mut queue = [0u16; CELLS];
    let (mut head, mut tail) = (0, 0);
    for &s in sources {
        if s < CELLS && passable(s) && parent[s] == NONE {
            parent[s] = s as u16;
            queue[tail] = s as u16;
            tail += 1;
        }
    }
    while head < tail {
        let c = queue[head] as usize;
        head += 1;
        if c == target {
            let mut path = vec![c];
            let mut at = c;
            while parent[at] as usize != at {
                at = parent[at] as usize;
                path.push(at);
            }
            path.reverse();
            return Some(path);
        }
        for a in 0..4 {
            let n = moved(c, a);
            if n != c && parent[n] == NONE && passable(n) {
                parent[n] = c as u16;
                queue[tail] = n as u16;
                tail += 1;
            }
        }
    }
    None
}

/// The cell of a `loc(x,y)` instance, if its parameters are grid coordinates.
pub fn loc_cell(p: &Proposition) -> Option<usize> {
    let params = check_predicate(EnvKind::Fallout, p, "loc", 2)?;
    let (x, y) = (params[0], params[1]);
    let ok = |v: f64| v.fract() == 0.0 && (0.0..SIDE as f64).contains(&v);
    if ok(x) && ok(y) {
        Some(cell_index(x as usize, y as usize))
    } else {
        warn_once(format!("fallout:loc:{p}"), || {
            format!("fallout: '{p}' is not a grid cell (x, y in 0..=20); it never holds")
        });
        None
    }
}

/// The threshold of a `rad(tol)` instance.
pub fn rad_tol(p: &Proposition) -> Option<f64> {
    check_predicate(EnvKind::Fallout, p, "rad", 1).map(|t| t[0])
}

/// The `loc(x,y)` proposition of a cell.
pub fn loc_prop(cell: usize) -> Proposition {
    let (x, y) = cell_xy(cell);
    Proposition::instance("loc", vec![x as f64, y as f64])
}

/// The `rad(tol)` proposition.
pub fn rad_prop(tol: f64) -> Proposition {
    Proposition::instance("rad", vec![tol])
}

/// FalloutWorld.
#[derive(Clone, Debug)]
pub struct FalloutWorld {
    cfg: FalloutConfig,
    props: PropSet,
    rad: Box<[f32; CELLS]>,
    agent: usize,
}

impl FalloutWorld {
    pub fn new(cfg: FalloutConfig, props: PropSet) -> Self {
        FalloutWorld {
            cfg,
            props,
            rad: Box::new([0.0; CELLS]),
            agent: cell_index(SIDE / 2, SIDE / 2),
        }
    }

    pub fn config(&self) -> &FalloutConfig {
        &self.cfg
    }

    /// The radiation field, row-major (`rad[y * 21 + x]`).
    pub fn radiation(&self) -> &[f32; CELLS] {
        &self.rad
    }

    /// The agent's cell index.
    pub fn agent(&self) -> usize {
        self.agent
    }

    /// Moves the agent (tests and tools).
    pub fn set_agent(&mut self, cell: usize) {
        self.agent = cell.min(CELLS - 1);
    }

    /// Replaces the radiation field (tests and tools); values are clipped to [0, 1].
    pub fn set_radiation(&mut self, rad: &[f32; CELLS]) {
        for (d, s) in self.rad.iter_mut().zip(rad.iter()) {
            *d = s.clamp(0.0, 1.0);
        }
    }

    /// Whether the radiation in `cell` exceeds `tol` (the `rad(tol)` predicate there).
    #[inline]
    pub fn exceeds(&self, cell: usize, tol: f64) -> bool {
        self.rad[cell] > tol as f32
    }

    /// Cells at or under `tol` (all cells for `None`).
    pub fn safe(&self, tol: Option<f64>, cell: usize) -> bool {
        tol.is_none_or(|t| !self.exceeds(cell, t))
    }

    /// Draws a new radiation field.
    pub fn draw_radiation(&mut self, rng: &mut EnvRng) {
        let cfg = &self.cfg;
        let mut field = [0f64; CELLS];
        let k = rng.random_range(cfg.gaussians.0..=cfg.gaussians.1.max(cfg.gaussians.0));
        let t2 = cfg.truncate * cfg.truncate;
        for _ in 0..k {
            let cx = rng.random_range(0.0..=(SIDE - 1) as f64);
            let cy = rng.random_range(0.0..=(SIDE - 1) as f64);
            let s1 = rng.random_range(cfg.sigma.0..=cfg.sigma.1);
            let s2 = rng.random_range(cfg.sigma.0..=cfg.sigma.1);
            let phi = rng.random_range(0.0..PI);
            let amp = rng.random_range(cfg.amplitude.0..=cfg.amplitude.1);
            let (sn, cs) = phi.sin_cos();
            // Only cells in the truncation ellipse's bounding box can be non-zero.
            let ext = cfg.truncate * s1.max(s2);
            let x0 = (cx - ext).floor().max(0.0) as usize;
            let x1 = ((cx + ext).ceil() as usize).min(SIDE - 1);
            let y0 = (cy - ext).floor().max(0.0) as usize;
            let y1 = ((cy + ext).ceil() as usize).min(SIDE - 1);
            let (i1, i2) = (1.0 / (s1 * s1), 1.0 / (s2 * s2));
            for y in y0..=y1 {
                let dy = y as f64 - cy;
                for x in x0..=x1 {
                    let dx = x as f64 - cx;
                    let u = cs * dx + sn * dy;
                    let v = -sn * dx + cs * dy;
                    let m2 = u * u * i1 + v * v * i2;
                    if m2 <= t2 {
                        field[cell_index(x, y)] += amp * (-0.5 * m2).exp();
                    }
                }
            }
        }
        for (d, s) in self.rad.iter_mut().zip(field) {
            *d = s.clamp(0.0, 1.0) as f32;
        }
    }

    /// The paper's validity check for a task with goal cells `locs` and thresholds `tols`:
    /// start and goals at or under the lowest threshold, goals reachable from the start through
    /// such cells, and the start on no goal.
    pub fn task_feasible(&self, locs: &[usize], tols: &[f64]) -> bool {
        let tol = tols.iter().copied().reduce(f64::min);
        if !self.safe(tol, self.agent) || locs.contains(&self.agent) {
            return false;
        }
        if locs.iter().any(|&c| c >= CELLS || !self.safe(tol, c)) {
            return false;
        }
        let seen = reachable(&[self.agent], |c| self.safe(tol, c));
        locs.iter().all(|&c| seen[c])
    }

    /// Redraws map and start until `accept` holds, at most `max_redraws` times; returns
    /// whether it did.
    pub fn redraw_until(
        &mut self,
        rng: &mut EnvRng,
        mut accept: impl FnMut(&FalloutWorld) -> bool,
    ) -> bool {
        for _ in 0..self.cfg.max_redraws.max(1) {
            self.draw_radiation(rng);
            self.agent = rng.random_range(0..CELLS);
            if accept(self) {
                return true;
            }
        }
        false
    }
}

impl Env for FalloutWorld {
    fn kind(&self) -> EnvKind {
        EnvKind::Fallout
    }

    fn obs_shape(&self) -> ObsSpace {
        ObsSpace::Grid {
            channels: 2,
            height: SIDE,
            width: SIDE,
        }
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete { n: ACTIONS }
    }

    fn propset(&self) -> &PropSet {
        &self.props
    }

    fn reset(&mut self, rng: &mut EnvRng, task_props: &[Proposition]) {
        let locs: Vec<usize> = task_props.iter().filter_map(loc_cell).collect();
        let tols: Vec<f64> = task_props.iter().filter_map(rad_tol).collect();
        if !self.redraw_until(rng, |w| w.task_feasible(&locs, &tols)) {
            warn_once(format!("fallout:infeasible:{locs:?}:{tols:?}"), || {
                format!(
                    "fallout: no feasible map in {} redraws for goals {locs:?} under \
                     thresholds {tols:?}; keeping the last one",
                    self.cfg.max_redraws
                )
            });
        }
    }

    fn write_obs(&self, obs: &mut [f32]) {
        let (agent, rad) = obs.split_at_mut(CELLS);
        agent.fill(0.0);
        agent[self.agent] = 1.0;
        rad[..CELLS].copy_from_slice(&self.rad[..]);
    }

    #[inline]
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> StepInfo {
        let a = action.first().copied().unwrap_or(4.0);
        let a = if a.is_nan() {
            4
        } else {
            a.round().clamp(0.0, (ACTIONS - 1) as f32) as usize
        };
        let next = moved(self.agent, a);
        if next != self.agent {
            obs[self.agent] = 0.0;
            obs[next] = 1.0;
            self.agent = next;
        }
        StepInfo::default()
    }

    fn compile(&self, p: &Proposition) -> Probe {
        match p.name.as_str() {
            "loc" => loc_cell(p).map_or(Probe::Never, |c| Probe::Cell(c as u16)),
            "rad" => rad_tol(p).map_or(Probe::Never, |t| Probe::RadAbove(t as f32)),
            _ => unknown_predicate(EnvKind::Fallout, p),
        }
    }

    #[inline]
    fn probe(&self, probe: &Probe) -> bool {
        match *probe {
            Probe::Cell(c) => self.agent == c as usize,
            Probe::RadAbove(t) => self.rad[self.agent] > t,
            _ => false,
        }
    }

    fn constraints(&self, props: &[Proposition]) -> Vec<Constraint> {
        let mut out = Vec::new();
        // The agent is in one cell.
        let locs: Vec<Proposition> = props.iter().filter(|p| p.name == "loc").cloned().collect();
        if locs.len() >= 2 {
            out.push(Constraint::Exclusive(locs.clone()));
        }
        // Exceeding a higher threshold exceeds every lower one.
        let mut rads: Vec<(f64, &Proposition)> = props
            .iter()
            .filter_map(|p| rad_tol(p).map(|t| (t, p)))
            .collect();
        rads.sort_by(|a, b| a.0.total_cmp(&b.0));
        for w in rads.windows(2) {
            if w[1].0 > w[0].0 {
                out.push(Constraint::Implies(w[1].1.clone(), w[0].1.clone()));
            }
        }
        if self.cfg.map_constraints {
            // In cell c, rad(t) holds iff the map's intensity there exceeds t, as `probe` has it.
            for l in &locs {
                let Some(cell) = loc_cell(l) else { continue };
                for &(t, r) in &rads {
                    out.push(if self.rad[cell] > t as f32 {
                        Constraint::Implies(l.clone(), r.clone())
                    } else {
                        let both = [l, r].map(|p| BoolFormula::Prop(p.clone()));
                        Constraint::Formula(BoolFormula::Not(Box::new(BoolFormula::and(both))))
                    });
                }
            }
        }
        out
    }

    fn raw_state(&self) -> RawState {
        let (x, y) = cell_xy(self.agent);
        RawState::Fallout {
            cell: [x as u8, y as u8],
            radiation: self.rad[self.agent],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moves() {
        let c = cell_index(0, 0);
        assert_eq!(moved(c, 1), c);
        assert_eq!(moved(c, 2), c);
        assert_eq!(moved(c, 0), cell_index(0, 1));
        assert_eq!(moved(c, 3), cell_index(1, 0));
        let e = cell_index(20, 20);
        assert_eq!(moved(e, 0), e);
        assert_eq!(moved(e, 3), e);
        assert_eq!(moved(e, 4), e);
    }

    #[test]
    fn bfs_walls() {
        // A vertical wall at x = 10 with no gap separates the halves.
        let wall = |c: usize| cell_xy(c).0 != 10;
        let seen = reachable(&[cell_index(0, 0)], wall);
        assert!(seen[cell_index(9, 20)]);
        assert!(!seen[cell_index(11, 0)]);
        assert!(!seen[cell_index(10, 5)]);
    }
}

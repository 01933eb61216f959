//! Proposition sets: where predicate parameters come from (the paper's Appendix "Training and
//! Evaluation Atomic Propositions").
//!
//! | env | `train` | `unseen` | `continuous` | `fixed = n` (ablation) |
//! |---|---|---|---|---|
//! | RGBZoneEnv | 11³ grid, step 0.1 from 0 (1331) | 10³ grid, step 0.1 from 0.05 (1000) | uniform in [0,1]³ | n colours by noisy farthest-point sampling |
//! | FalloutWorld | checkerboard cells `(x+y)` even (221) + rad {0.2,…,0.8} | the other 220 cells + rad {0.25,…,0.75} | all cells + rad uniform in [0.2,0.8] | n cells uniform without replacement + rad uniform in [0.2,0.8] |
//! | XYZEnv, XYXYEnv | continuous | continuous | continuous | — |
//!
//! Continuous parameters are rounded to 3 decimals, so that propositions print short and
//! re-parse to the identical value; at that resolution (10⁻³, against radii of 0.14–0.4 and
//! colour distances of 0.3) the set is continuous for every purpose of the paper.
//! Minimum distances between sampled parameters (chosen here, the paper leaves them open):
//! colours 0.3 in RGB space, XYZ positions 0.5 (> 2d = 0.4, so two balls never overlap), XYXY
//! positions 0.35 (> 2d = 0.28).

use rand::Rng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

use crate::env::{EnvKind, EnvRng};

/// Minimum Euclidean distance in RGB space between the colours of one configuration.
pub const MIN_COLOUR_DISTANCE: f64 = 0.3;
/// Minimum distance between sampled `pos` parameters (XYZEnv).
pub const XYZ_MIN_DISTANCE: f64 = 0.5;
/// Minimum distance between sampled `xy` parameters (XYXYEnv).
pub const XYXY_MIN_DISTANCE: f64 = 0.35;
/// Range of continuous `rad` thresholds: the span of the discrete training thresholds.
pub const RAD_RANGE: (f64, f64) = (0.2, 0.8);
/// Grid side of FalloutWorld.
pub const GRID: usize = 21;

/// Which set of propositions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PropSetKind {
    /// The discrete training set (continuous for XYZ/XYXY).
    #[default]
    Train,
    /// The discrete unseen evaluation set (continuous for XYZ/XYXY).
    Unseen,
    /// The full continuous set.
    Continuous,
}

impl PropSetKind {
    /// The set an environment trains and evaluates on unless told otherwise: the continuous
    /// set for XYZ/XYXY (the paper trains them on continuous positions), the discrete
    /// training set for RGBZone and FalloutWorld.
    pub fn default_for(env: crate::EnvKind) -> PropSetKind {
        match env {
            crate::EnvKind::Xyz | crate::EnvKind::Xyxy => PropSetKind::Continuous,
            _ => PropSetKind::Train,
        }
    }
}

impl std::str::FromStr for PropSetKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "train" => Ok(PropSetKind::Train),
            "unseen" | "eval" => Ok(PropSetKind::Unseen),
            "continuous" | "full" => Ok(PropSetKind::Continuous),
            _ => Err(format!(
                "unknown proposition set '{s}' (expected train, unseen or continuous)"
            )),
        }
    }
}

/// Configuration of a proposition set.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PropSetConfig {
    #[serde(default)]
    pub kind: PropSetKind,
    /// Ablation: train on this many fixed propositions (RGB colours by farthest-point
    /// sampling, Fallout cells uniformly), overriding `kind`.
    #[serde(default)]
    pub fixed: Option<usize>,
    /// Seed of the fixed set.
    #[serde(default)]
    pub seed: u64,
    /// RGBZoneEnv ablation: the `n × n × n` training grid ([`rgb_grid`]) instead of 11³, and
    /// its interleaved unseen grid ([`rgb_interleaved_grid`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grid: Option<usize>,
}

/// Where `rad` thresholds come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RadSet {
    Discrete(Vec<f64>),
    Continuous { lo: f64, hi: f64 },
}

/// A materialised proposition set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum PropSet {
    /// RGB colours: a finite list, or `None` for the continuous cube.
    Colours {
        colours: Option<Vec<[f64; 3]>>,
        min_distance: f64,
    },
    /// Continuous positions in `[-1, 1]^dim`.
    Positions { dim: usize, min_distance: f64 },
    /// FalloutWorld: cells (`None` for all 441) and thresholds.
    Fallout {
        locs: Option<Vec<[u8; 2]>>,
        rads: RadSet,
    },
}

/// Rounds to 3 decimals (see the module documentation).
pub fn round3(x: f64) -> f64 {
    let r = (x * 1000.0).round() / 1000.0;
    if r == 0.0 { 0.0 } else { r }
}

/// The 11³ training grid: every `(i, j, k) / 10`.
pub fn rgb_train_grid() -> Vec<[f64; 3]> {
    rgb_grid(11)
}

/// The 10³ unseen grid interleaved within the training grid: every `(2i+1, 2j+1, 2k+1) / 20`.
pub fn rgb_unseen_grid() -> Vec<[f64; 3]> {
    rgb_interleaved_grid(11)
}

/// Smallest and largest side of an `n × n × n` training grid ([`PropSetConfig::grid`]).
pub const RGB_GRID_SIDES: (usize, usize) = (2, 21);

/// The `n × n × n` grid spanning the colour cube: every `(i, j, k) / (n − 1)`, rounded to
/// 3 decimals (the number-of-propositions ablation's training sets).
pub fn rgb_grid(n: usize) -> Vec<[f64; 3]> {
    let n = n.max(2);
    cube(
        &(0..n)
            .map(|i| round3(i as f64 / (n - 1) as f64))
            .collect::<Vec<_>>(),
    )
}

/// The unseen grid interleaved within [`rgb_grid`]`(n)`: the `(n − 1)³` cell centres, or for
/// `n ≤ 3` the 4³ grid `(2i + 1) / 8` (the paper's Appendix on the number of training
/// propositions).
pub fn rgb_interleaved_grid(n: usize) -> Vec<[f64; 3]> {
    let n = n.max(2);
    let (m, step) = if n <= 3 {
        (4, 0.25)
    } else {
        (n - 1, 1.0 / (n - 1) as f64)
    };
    cube(
        &(0..m)
            .map(|i| round3((i as f64 + 0.5) * step))
            .collect::<Vec<_>>(),
    )
}

/// Every `(a, b, c)` of `values`, `c` fastest.
fn cube(values: &[f64]) -> Vec<[f64; 3]> {
    let mut out = Vec::with_capacity(values.len().pow(3));
    for &a in values {
        for &b in values {
            for &c in values {
                out.push([a, b, c]);
            }
        }
    }
    out
}

/// `n` colours by noisy farthest-point sampling: the first uniform, each next one the farthest
/// (from those chosen) of 64 uniform candidates.
pub fn farthest_point_colours(n: usize, rng: &mut EnvRng) -> Vec<[f64; 3]> {
    let mut out: Vec<[f64; 3]> = Vec::with_capacity(n);
    let uniform = |rng: &mut EnvRng| {
        [
            round3(rng.random::<f64>()),
            round3(rng.random::<f64>()),
            round3(rng.random::<f64>()),
        ]
    };
    if n == 0 {
        return out;
    }
    out.push(uniform(rng));
    while out.len() < n {
        let mut best = uniform(rng);
        let mut best_d = min_dist2(&best, &out);
        for _ in 1..64 {
            let c = uniform(rng);
            let d = min_dist2(&c, &out);
            if d > best_d {
                best = c;
                best_d = d;
            }
        }
        out.push(best);
    }
    out
}

fn min_dist2(c: &[f64; 3], set: &[[f64; 3]]) -> f64 {
    set.iter()
        .map(|s| dist2(c, s))
        .fold(f64::INFINITY, f64::min)
}

/// Squared Euclidean distance.
pub fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Cells of the checkerboard: `(x + y) % 2 == parity`.
pub fn checkerboard(parity: usize) -> Vec<[u8; 2]> {
    let mut out = Vec::new();
    for y in 0..GRID {
        for x in 0..GRID {
            if (x + y) % 2 == parity {
                out.push([x as u8, y as u8]);
            }
        }
    }
    out
}

/// The 7 training thresholds 0.2, …, 0.8.
pub fn train_rads() -> Vec<f64> {
    (2..=8).map(|i| f64::from(i) / 10.0).collect()
}

/// The 6 unseen thresholds 0.25, …, 0.75.
pub fn unseen_rads() -> Vec<f64> {
    (2..=7).map(|i| f64::from(2 * i + 1) / 20.0).collect()
}

impl PropSet {
    /// Materialises the set configured for an environment.
    pub fn build(env: EnvKind, config: &PropSetConfig) -> PropSet {
        let mut rng = <EnvRng as rand::SeedableRng>::seed_from_u64(config.seed);
        match env {
            EnvKind::RgbZone => {
                let colours = match (config.fixed, config.kind) {
                    (Some(n), _) => {
                        if n < 4 {
                            tracing::warn!(
                                "a fixed RGB set of {n} colours cannot colour 4 zone pairs \
                                 distinctly; pairs will share colours"
                            );
                        }
                        Some(farthest_point_colours(n.max(1), &mut rng))
                    }
                    (None, PropSetKind::Train) => Some(rgb_grid(config.grid.unwrap_or(11))),
                    (None, PropSetKind::Unseen) => {
                        Some(rgb_interleaved_grid(config.grid.unwrap_or(11)))
                    }
                    (None, PropSetKind::Continuous) => None,
                };
                PropSet::Colours {
                    colours,
                    min_distance: MIN_COLOUR_DISTANCE,
                }
            }
            EnvKind::Xyz => PropSet::Positions {
                dim: 3,
                min_distance: XYZ_MIN_DISTANCE,
            },
            EnvKind::Xyxy => PropSet::Positions {
                dim: 2,
                min_distance: XYXY_MIN_DISTANCE,
            },
            EnvKind::Fallout => {
                let continuous = RadSet::Continuous {
                    lo: RAD_RANGE.0,
                    hi: RAD_RANGE.1,
                };
                match (config.fixed, config.kind) {
                    (Some(n), _) => {
                        let mut all = checkerboard(0);
                        all.extend(checkerboard(1));
                        all.sort_unstable_by_key(|c| (c[1], c[0]));
                        all.shuffle(&mut rng);
                        all.truncate(n.max(1));
                        PropSet::Fallout {
                            locs: Some(all),
                            rads: continuous,
                        }
                    }
                    (None, PropSetKind::Train) => PropSet::Fallout {
                        locs: Some(checkerboard(0)),
                        rads: RadSet::Discrete(train_rads()),
                    },
                    (None, PropSetKind::Unseen) => PropSet::Fallout {
                        locs: Some(checkerboard(1)),
                        rads: RadSet::Discrete(unseen_rads()),
                    },
                    (None, PropSetKind::Continuous) => PropSet::Fallout {
                        locs: None,
                        rads: continuous,
                    },
                }
            }
        }
    }

    /// Number of distinct propositions, where finite.
    pub fn count(&self) -> Option<usize> {
        match self {
            PropSet::Colours {
                colours: Some(c), ..
            } => Some(c.len()),
            PropSet::Fallout {
                locs: Some(l),
                rads: RadSet::Discrete(r),
            } => Some(l.len() + r.len()),
            _ => None,
        }
    }

    /// One colour of the set.
    pub fn sample_colour(&self, rng: &mut EnvRng) -> [f64; 3] {
        match self {
            PropSet::Colours {
                colours: Some(c), ..
            } if !c.is_empty() => c[rng.random_range(0..c.len())],
            _ => [
                round3(rng.random::<f64>()),
                round3(rng.random::<f64>()),
                round3(rng.random::<f64>()),
            ],
        }
    }

    /// `k` colours at least the set's minimum distance from each other and from `taken`.
    /// Falls back to the best candidates found when the set cannot supply that many (a tiny
    /// fixed set), so a configuration always gets `k` colours; never returns a colour
    /// equal to one in `taken` while another exists.
    pub fn sample_colours(&self, k: usize, taken: &[[f64; 3]], rng: &mut EnvRng) -> Vec<[f64; 3]> {
        let min_d = match self {
            PropSet::Colours { min_distance, .. } => *min_distance,
            _ => MIN_COLOUR_DISTANCE,
        };
        let mut chosen: Vec<[f64; 3]> = Vec::with_capacity(k);
        for _ in 0..k {
            let mut best: Option<([f64; 3], f64)> = None;
            for _ in 0..256 {
                let c = self.sample_colour(rng);
                let d2 = taken
                    .iter()
                    .chain(chosen.iter())
                    .map(|t| dist2(&c, t))
                    .fold(f64::INFINITY, f64::min);
                if d2 >= min_d * min_d {
                    best = Some((c, d2));
                    break;
                }
                if best.is_none_or(|(_, bd)| d2 > bd) {
                    best = Some((c, d2));
                }
            }
            if let Some((c, _)) = best {
                chosen.push(c);
            }
        }
        chosen
    }

    /// A FalloutWorld cell of the set.
    pub fn sample_loc(&self, rng: &mut EnvRng) -> [u8; 2] {
        match self {
            PropSet::Fallout { locs: Some(l), .. } if !l.is_empty() => {
                l[rng.random_range(0..l.len())]
            }
            _ => [
                rng.random_range(0..GRID as u8),
                rng.random_range(0..GRID as u8),
            ],
        }
    }

    /// Whether a FalloutWorld cell belongs to the set.
    pub fn contains_loc(&self, cell: [u8; 2]) -> bool {
        match self {
            PropSet::Fallout { locs: Some(l), .. } => l.contains(&cell),
            _ => (cell[0] as usize) < GRID && (cell[1] as usize) < GRID,
        }
    }

    /// The cells of the set (all 441 for the continuous set).
    pub fn locs(&self) -> Vec<[u8; 2]> {
        match self {
            PropSet::Fallout { locs: Some(l), .. } => l.clone(),
            _ => {
                let mut all = Vec::with_capacity(GRID * GRID);
                for y in 0..GRID as u8 {
                    for x in 0..GRID as u8 {
                        all.push([x, y]);
                    }
                }
                all
            }
        }
    }

    /// A `rad` threshold of the set.
    pub fn sample_rad(&self, rng: &mut EnvRng) -> f64 {
        match self {
            PropSet::Fallout {
                rads: RadSet::Discrete(r),
                ..
            } if !r.is_empty() => r[rng.random_range(0..r.len())],
            PropSet::Fallout {
                rads: RadSet::Continuous { lo, hi },
                ..
            } => round3(rng.random_range(*lo..=*hi)),
            _ => round3(rng.random_range(RAD_RANGE.0..=RAD_RANGE.1)),
        }
    }

    /// Minimum distance between sampled positions (XYZ/XYXY).
    pub fn min_distance(&self) -> f64 {
        match self {
            PropSet::Positions { min_distance, .. } | PropSet::Colours { min_distance, .. } => {
                *min_distance
            }
            PropSet::Fallout { .. } => 0.0,
        }
    }
}

/// Samples `k` points uniformly in `[-1, 1]^dim` (rounded to 3 decimals), each at least
/// `min_d` from the others, from `taken` and from `keep_away`. Returns `None` when rejection
/// sampling fails (the space is too crowded).
pub fn sample_positions(
    dim: usize,
    k: usize,
    min_d: f64,
    taken: &[Vec<f64>],
    keep_away: &[Vec<f64>],
    rng: &mut EnvRng,
) -> Option<Vec<Vec<f64>>> {
    let mut out: Vec<Vec<f64>> = Vec::with_capacity(k);
    let min2 = min_d * min_d;
    for _ in 0..k {
        let mut found = None;
        for _ in 0..2000 {
            let p: Vec<f64> = (0..dim)
                .map(|_| round3(rng.random_range(-1.0..=1.0)))
                .collect();
            let ok = taken
                .iter()
                .chain(keep_away)
                .chain(out.iter())
                .all(|q| dist2(&p, q) >= min2);
            if ok {
                found = Some(p);
                break;
            }
        }
        out.push(found?);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn paper_counts() {
        assert_eq!(rgb_train_grid().len(), 1331);
        assert_eq!(rgb_unseen_grid().len(), 1000);
        let t = PropSet::build(EnvKind::Fallout, &PropSetConfig::default());
        assert_eq!(t.count(), Some(228));
        let u = PropSet::build(
            EnvKind::Fallout,
            &PropSetConfig {
                kind: PropSetKind::Unseen,
                ..Default::default()
            },
        );
        assert_eq!(u.count(), Some(226));
        // Train and unseen cells partition the grid.
        let (PropSet::Fallout { locs: Some(a), .. }, PropSet::Fallout { locs: Some(b), .. }) =
            (&t, &u)
        else {
            panic!("fallout sets")
        };
        assert!(a.iter().all(|c| !b.contains(c)));
        assert_eq!(a.len() + b.len(), 441);
        // Grid values print as their decimal.
        let p = proto::Proposition::instance("at", rgb_train_grid()[1331 - 2].to_vec());
        assert_eq!(p.to_string(), "at(1,1,0.9)");
        let p = proto::Proposition::instance("at", rgb_unseen_grid()[0].to_vec());
        assert_eq!(p.to_string(), "at(0.05,0.05,0.05)");
        assert_eq!(unseen_rads(), vec![0.25, 0.35, 0.45, 0.55, 0.65, 0.75]);
    }

    #[test]
    fn unseen_grid_interleaves() {
        let train = rgb_train_grid();
        for c in rgb_unseen_grid() {
            let nearest = train
                .iter()
                .map(|t| dist2(&c, t))
                .fold(f64::INFINITY, f64::min)
                .sqrt();
            assert!((nearest - (3.0f64 * 0.05 * 0.05).sqrt()).abs() < 1e-9);
        }
    }

    #[test]
    fn ablation_grids_interleave_like_the_paper_says() {
        // 11 is the paper's pair of grids, exactly.
        let direct: Vec<[f64; 3]> = (0..1331u32)
            .map(|i| [i / 121, i / 11 % 11, i % 11].map(|v| f64::from(v) / 10.0))
            .collect();
        assert_eq!(rgb_grid(11), direct);
        let direct: Vec<[f64; 3]> = (0..1000u32)
            .map(|i| [i / 100, i / 10 % 10, i % 10].map(|v| f64::from(2 * v + 1) / 20.0))
            .collect();
        assert_eq!(rgb_interleaved_grid(11), direct);
        for n in [2usize, 3, 4, 6, 11] {
            let train = rgb_grid(n);
            let unseen = rgb_interleaved_grid(n);
            assert_eq!(train.len(), n.pow(3));
            assert_eq!(unseen.len(), if n <= 3 { 64 } else { (n - 1).pow(3) });
            // The training grid spans the cube, corners included.
            assert!(train.contains(&[0.0, 0.0, 0.0]) && train.contains(&[1.0, 1.0, 1.0]));
            // Each unseen colour lies strictly inside, off the training grid, and no farther
            // from it than a training cell's centre.
            let cell = 1.0 / (n - 1) as f64;
            for c in &unseen {
                assert!(c.iter().all(|&v| v > 0.0 && v < 1.0), "{c:?}");
                let nearest = train
                    .iter()
                    .map(|t| dist2(c, t))
                    .fold(f64::INFINITY, f64::min)
                    .sqrt();
                assert!(nearest > 1e-3, "n = {n}: {c:?} is a training colour");
                assert!(
                    nearest <= (3.0f64).sqrt() * cell / 2.0 + 1e-3,
                    "n = {n}: {c:?}"
                );
            }
            let config = PropSetConfig {
                grid: Some(n),
                ..PropSetConfig::default()
            };
            let built = PropSet::build(EnvKind::RgbZone, &config);
            assert_eq!(built.count(), Some(n.pow(3)));
            let built = PropSet::build(
                EnvKind::RgbZone,
                &PropSetConfig {
                    kind: PropSetKind::Unseen,
                    ..config
                },
            );
            assert_eq!(built.count(), Some(unseen.len()));
        }
    }

    #[test]
    fn farthest_point_spreads() {
        let mut rng = EnvRng::seed_from_u64(3);
        let c = farthest_point_colours(8, &mut rng);
        assert_eq!(c.len(), 8);
        let mut min = f64::INFINITY;
        for i in 0..8 {
            for j in i + 1..8 {
                min = min.min(dist2(&c[i], &c[j]).sqrt());
            }
        }
        // 8 well-spread points in the unit cube are about 0.5–1 apart; uniform ones are not.
        assert!(min > 0.35, "min distance {min}");
    }

    #[test]
    fn colours_keep_distance() {
        let mut rng = EnvRng::seed_from_u64(1);
        for kind in [
            PropSetKind::Train,
            PropSetKind::Unseen,
            PropSetKind::Continuous,
        ] {
            let set = PropSet::build(
                EnvKind::RgbZone,
                &PropSetConfig {
                    kind,
                    ..Default::default()
                },
            );
            for _ in 0..200 {
                let c = set.sample_colours(4, &[], &mut rng);
                for i in 0..4 {
                    for j in i + 1..4 {
                        assert!(dist2(&c[i], &c[j]) >= MIN_COLOUR_DISTANCE.powi(2));
                    }
                }
            }
        }
    }

    #[test]
    fn fixed_sets() {
        let set = PropSet::build(
            EnvKind::Fallout,
            &PropSetConfig {
                fixed: Some(64),
                seed: 9,
                ..Default::default()
            },
        );
        let mut locs = set.locs();
        assert_eq!(locs.len(), 64);
        locs.sort_unstable();
        locs.dedup();
        assert_eq!(locs.len(), 64);
        let mut rng = EnvRng::seed_from_u64(0);
        for _ in 0..100 {
            let r = set.sample_rad(&mut rng);
            assert!((0.2..=0.8).contains(&r));
        }
        let rgb = PropSet::build(
            EnvKind::RgbZone,
            &PropSetConfig {
                fixed: Some(6),
                seed: 2,
                ..Default::default()
            },
        );
        assert_eq!(rgb.count(), Some(6));
    }

    #[test]
    fn positions_keep_distance() {
        let mut rng = EnvRng::seed_from_u64(5);
        for _ in 0..100 {
            let agent = vec![vec![0.0, 0.0, 0.0]];
            let p = sample_positions(3, 9, XYZ_MIN_DISTANCE, &[], &agent, &mut rng).unwrap();
            for i in 0..p.len() {
                assert!(dist2(&p[i], &agent[0]) >= 0.25);
                assert!(p[i].iter().all(|x| (-1.0..=1.0).contains(x)));
                for j in i + 1..p.len() {
                    assert!(dist2(&p[i], &p[j]) >= 0.25);
                }
            }
        }
    }
}

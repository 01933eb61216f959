//! Analyses of trained runs: the principal components of the proposition embeddings (the
//! paper's Appendix PCA figures, `learner analyze --pca`).
//!
//! A network embeds a proposition before the formula graph sees it (PlatoLTL: the fusion of
//! predicate token and parameter embedding; LTL-GNN and DeepLTL: a vocabulary token). Here
//! every predicate of the environment is instantiated on a grid of its parameters (the
//! discrete training and unseen sets where the environment has them, a regular grid of the
//! domain otherwise), embedded, and projected onto its principal components: each predicate
//! gets its own panel, its own components and their explained variance. A PCA over all
//! predicates together gives the paper's "explained variance of 3 components" figure.

use std::fmt::Write as _;
use std::path::Path;

use actor::EnvKind;
use actor::propsets::{checkerboard, rgb_grid, rgb_interleaved_grid, train_rads, unseen_rads};
use nalgebra::DMatrix;
use policy::inference::InferencePolicy;
use proto::Proposition;
use serde::Serialize;

/// Which set an embedded proposition comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PointSet {
    /// The environment's discrete training set.
    Train,
    /// Its discrete unseen evaluation set.
    Unseen,
    /// A regular grid of a continuous domain (XYZ, XYXY).
    Grid,
}

impl PointSet {
    pub fn name(self) -> &'static str {
        match self {
            PointSet::Train => "train",
            PointSet::Unseen => "unseen",
            PointSet::Grid => "grid",
        }
    }
}

/// Points per dimension of the regular grid of a continuous domain, by arity: 51 thresholds,
/// 21 × 21 positions, 9 × 9 × 9 positions.
fn grid_side(arity: usize) -> usize {
    match arity {
        0 | 1 => 51,
        2 => 21,
        _ => 9,
    }
}

/// The propositions the analysis embeds for `env`: per predicate, its discrete training and
/// unseen sets where the environment has them (RGB colours, FalloutWorld cells and
/// thresholds; an RGB run of the number-of-propositions ablation its `rgb_grid` and the grid
/// interleaved within it), a regular grid of its domain otherwise.
pub fn parameter_grid(env: EnvKind, rgb_grid_side: Option<usize>) -> Vec<(Proposition, PointSet)> {
    let mut out = Vec::new();
    for &(name, arity) in env.predicates() {
        let mut push = |params: Vec<f64>, set| out.push((Proposition::instance(name, params), set));
        match (env, name) {
            (EnvKind::RgbZone, "at") => {
                let n = rgb_grid_side.unwrap_or(11);
                rgb_grid(n)
                    .into_iter()
                    .for_each(|c| push(c.to_vec(), PointSet::Train));
                rgb_interleaved_grid(n)
                    .into_iter()
                    .for_each(|c| push(c.to_vec(), PointSet::Unseen));
            }
            (EnvKind::Fallout, "loc") => {
                for (parity, set) in [(0, PointSet::Train), (1, PointSet::Unseen)] {
                    for [x, y] in checkerboard(parity) {
                        push(vec![f64::from(x), f64::from(y)], set);
                    }
                }
            }
            (EnvKind::Fallout, "rad") => {
                train_rads()
                    .into_iter()
                    .for_each(|t| push(vec![t], PointSet::Train));
                unseen_rads()
                    .into_iter()
                    .for_each(|t| push(vec![t], PointSet::Unseen));
            }
            _ => {
                let (lo, hi) = env.parameter_domain(name).unwrap_or((0.0, 1.0));
                let n = grid_side(arity);
                let value = |i: usize| lo + (hi - lo) * i as f64 / (n - 1) as f64;
                let total = n.pow(arity as u32);
                for mut k in 0..total {
                    let mut params = Vec::with_capacity(arity);
                    for _ in 0..arity {
                        params.push(value(k % n));
                        k /= n;
                    }
                    push(params, PointSet::Grid);
                }
            }
        }
    }
    out
}

/// A principal component analysis: the mean, the components (unit rows, largest variance
/// first) and the variance along every component.
#[derive(Clone, Debug)]
pub struct Pca {
    pub mean: Vec<f64>,
    /// `components[i]`: the i-th principal axis, a unit vector of the embedding space. Its sign
    /// is fixed so that its largest-magnitude entry is positive.
    pub components: Vec<Vec<f64>>,
    /// Variance along each component (sample variance, divisor n − 1), descending; as many as
    /// the rank allows, at most `min(n, d)`.
    pub variances: Vec<f64>,
    /// Total variance of the data (the trace of its covariance).
    pub total_variance: f64,
}

impl Pca {
    /// PCA of `rows` (each one observation) by the singular value decomposition of the
    /// centred data matrix: its right singular vectors are the principal axes and
    /// `σ² / (n − 1)` the variances along them.
    pub fn fit(rows: &[Vec<f64>]) -> Result<Pca, String> {
        let n = rows.len();
        let d = rows.first().map_or(0, Vec::len);
        if n < 2 || d == 0 {
            return Err(format!(
                "a principal component analysis needs at least 2 points of dimension ≥ 1 (got {n} of {d})"
            ));
        }
        if let Some(bad) = rows.iter().position(|r| r.len() != d) {
            return Err(format!(
                "point {bad} has {} coordinates, the first has {d}",
                rows[bad].len()
            ));
        }
        if rows.iter().flatten().any(|v| !v.is_finite()) {
            return Err("the embeddings contain a non-finite value".into());
        }
        let mut mean = vec![0.0; d];
        for r in rows {
            for (m, v) in mean.iter_mut().zip(r) {
                *m += v / n as f64;
            }
        }
        let centred = DMatrix::from_fn(n, d, |i, j| rows[i][j] - mean[j]);
        let total_variance = centred.iter().map(|v| v * v).sum::<f64>() / (n - 1) as f64;
        let svd = centred.svd(false, true);
        let v_t = svd
            .v_t
            .ok_or("the singular value decomposition gave no right singular vectors")?;
        let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
        order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
        let mut components = Vec::with_capacity(order.len());
        let mut variances = Vec::with_capacity(order.len());
        for &k in &order {
            let mut axis: Vec<f64> = v_t.row(k).iter().copied().collect();
            let largest = axis
                .iter()
                .copied()
                .max_by(|a, b| a.abs().total_cmp(&b.abs()))
                .unwrap_or(0.0);
            if largest < 0.0 {
                axis.iter_mut().for_each(|v| *v = -*v);
            }
            components.push(axis);
            let s = svd.singular_values[k];
            variances.push(s * s / (n - 1) as f64);
        }
        Ok(Pca {
            mean,
            components,
            variances,
            total_variance,
        })
    }

    /// The coordinates of `row` on the first `k` components.
    pub fn project(&self, row: &[f64], k: usize) -> Vec<f64> {
        self.components
            .iter()
            .take(k)
            .map(|axis| {
                axis.iter()
                    .zip(row.iter().zip(&self.mean))
                    .map(|(a, (v, m))| a * (v - m))
                    .sum()
            })
            .collect()
    }

    /// Fraction of the total variance along component `i` (0 where there is none).
    pub fn explained(&self, i: usize) -> f64 {
        if self.total_variance <= 0.0 {
            return 0.0;
        }
        self.variances.get(i).copied().unwrap_or(0.0) / self.total_variance
    }

    /// Fraction of the total variance along the first `k` components together.
    pub fn explained_first(&self, k: usize) -> f64 {
        (0..k).map(|i| self.explained(i)).sum()
    }
}

/// One embedded proposition, projected onto its predicate's first two components.
#[derive(Clone, Debug, Serialize)]
pub struct EmbeddedPoint {
    pub proposition: String,
    pub predicate: String,
    pub params: Vec<f64>,
    pub set: PointSet,
    pub pc: [f64; 2],
    pub embedding: Vec<f32>,
}

/// One predicate's panel.
#[derive(Clone, Debug, Serialize)]
pub struct PredicatePca {
    pub predicate: String,
    pub points: usize,
    /// Explained variance of the predicate's first three components.
    pub explained: [f64; 3],
}

/// The analysis of one run.
#[derive(Clone, Debug, Serialize)]
pub struct PcaReport {
    pub env: String,
    pub method: String,
    pub predicates: Vec<PredicatePca>,
    /// Explained variance of the first three components of a PCA over every predicate's
    /// embeddings together (the paper reports this figure: 89.2% for FalloutWorld).
    pub joint_explained_3: f64,
    #[serde(skip)]
    pub points: Vec<EmbeddedPoint>,
}

/// Embeds `env`'s parameter grid with `policy` and runs the PCAs.
pub fn embedding_pca(
    policy: &InferencePolicy,
    env: EnvKind,
    rgb_grid_side: Option<usize>,
) -> Result<PcaReport, String> {
    let grid = parameter_grid(env, rgb_grid_side);
    let props: Vec<Proposition> = grid.iter().map(|(p, _)| p.clone()).collect();
    let embeddings = policy.proposition_embeddings(&props)?;
    let as_f64 = |e: &Vec<f32>| e.iter().map(|&v| f64::from(v)).collect::<Vec<f64>>();
    let joint = Pca::fit(&embeddings.iter().map(as_f64).collect::<Vec<_>>())?;
    let mut predicates = Vec::new();
    let mut points = Vec::with_capacity(grid.len());
    for &(name, _) in env.predicates() {
        let members: Vec<usize> = (0..grid.len())
            .filter(|&i| grid[i].0.name == name)
            .collect();
        let rows: Vec<Vec<f64>> = members.iter().map(|&i| as_f64(&embeddings[i])).collect();
        let pca = Pca::fit(&rows).map_err(|e| format!("predicate '{name}': {e}"))?;
        for (&i, row) in members.iter().zip(&rows) {
            let pc = pca.project(row, 2);
            let (p, set) = &grid[i];
            points.push(EmbeddedPoint {
                proposition: p.to_string(),
                predicate: name.to_string(),
                params: p.params.clone(),
                set: *set,
                pc: [
                    pc.first().copied().unwrap_or(0.0),
                    pc.get(1).copied().unwrap_or(0.0),
                ],
                embedding: embeddings[i].clone(),
            });
        }
        predicates.push(PredicatePca {
            predicate: name.to_string(),
            points: members.len(),
            explained: [pca.explained(0), pca.explained(1), pca.explained(2)],
        });
    }
    Ok(PcaReport {
        env: env.name().to_string(),
        method: format!("{:?}", policy.net.method),
        predicates,
        joint_explained_3: joint.explained_first(3),
        points,
    })
}

/// A point's colour: its parameters mapped from their domain onto [0, 1] as RGB (one
/// parameter: blue to red; two: red x, green y).
pub fn point_colour(env: EnvKind, p: &EmbeddedPoint) -> (u8, u8, u8) {
    let (lo, hi) = env.parameter_domain(&p.predicate).unwrap_or((0.0, 1.0));
    let u = |i: usize| {
        p.params
            .get(i)
            .map_or(0.5, |v| ((v - lo) / (hi - lo).max(1e-12)).clamp(0.0, 1.0))
    };
    let byte = |v: f64| (v * 255.0).round() as u8;
    match p.params.len() {
        0 => (90, 90, 90),
        1 => (byte(u(0)), 40, byte(1.0 - u(0))),
        2 => (byte(u(0)), byte(u(1)), 128),
        _ => (byte(u(0)), byte(u(1)), byte(u(2))),
    }
}

/// The panels: one scatter plot per predicate on its first two components, training points
/// as dots, unseen ones as rings.
pub fn plot_pca(report: &PcaReport, env: EnvKind, path: &Path) -> Result<(), String> {
    use plotters::prelude::*;
    let text = actor::render::fonts_available();
    let panels = report.predicates.len().max(1);
    let root = BitMapBackend::new(path, (520 * panels as u32, 540)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    for (area, pred) in root
        .split_evenly((1, panels))
        .iter()
        .zip(&report.predicates)
    {
        let pts: Vec<&EmbeddedPoint> = report
            .points
            .iter()
            .filter(|p| p.predicate == pred.predicate)
            .collect();
        let range = |k: usize| {
            let (lo, hi) = pts.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
                (lo.min(p.pc[k]), hi.max(p.pc[k]))
            });
            let pad = ((hi - lo) * 0.06).max(1e-6);
            (lo - pad)..(hi + pad)
        };
        let mut builder = ChartBuilder::on(area);
        builder.margin(12);
        if text {
            builder
                .caption(
                    format!(
                        "{}: PC1 {:.1}%, PC2 {:.1}% ({} points{})",
                        pred.predicate,
                        100.0 * pred.explained[0],
                        100.0 * pred.explained[1],
                        pred.points,
                        if pts.iter().any(|p| p.set == PointSet::Unseen) {
                            "; ● training, ○ unseen"
                        } else {
                            ""
                        }
                    ),
                    // Two panels side by side must fit their captions.
                    ("sans-serif", if panels > 1 { 15 } else { 20 }),
                )
                .x_label_area_size(34)
                .y_label_area_size(48);
        }
        let mut chart = builder
            .build_cartesian_2d(range(0), range(1))
            .map_err(|e| e.to_string())?;
        let mut mesh = chart.configure_mesh();
        if text {
            mesh.x_desc("PC1").y_desc("PC2");
        } else {
            mesh.disable_x_mesh().disable_y_mesh();
        }
        mesh.draw().map_err(|e| e.to_string())?;
        for p in &pts {
            let (r, g, b) = point_colour(env, p);
            let c = RGBColor(r, g, b);
            let at = (p.pc[0], p.pc[1]);
            match p.set {
                PointSet::Unseen => chart
                    .draw_series(std::iter::once(Circle::new(at, 4, c.stroke_width(2))))
                    .map(|_| ()),
                _ => chart
                    .draw_series(std::iter::once(Circle::new(at, 3, c.filled())))
                    .map(|_| ()),
            }
            .map_err(|e| e.to_string())?;
        }
    }
    root.present().map_err(|e| e.to_string())
}

/// The raw numbers, one row per proposition: predicate, set, parameters, the two coordinates
/// plotted, then the embedding.
pub fn pca_csv(report: &PcaReport) -> String {
    let arity = report
        .points
        .iter()
        .map(|p| p.params.len())
        .max()
        .unwrap_or(0);
    let dim = report.points.first().map_or(0, |p| p.embedding.len());
    let mut s = String::from("predicate,set");
    (0..arity).for_each(|i| {
        let _ = write!(s, ",param{i}");
    });
    s.push_str(",pc1,pc2");
    (0..dim).for_each(|i| {
        let _ = write!(s, ",e{i}");
    });
    s.push('\n');
    for p in &report.points {
        let _ = write!(s, "{},{}", p.predicate, p.set.name());
        for i in 0..arity {
            match p.params.get(i) {
                Some(v) => {
                    let _ = write!(s, ",{v}");
                }
                None => s.push(','),
            }
        }
        let _ = write!(s, ",{},{}", p.pc[0], p.pc[1]);
        for v in &p.embedding {
            let _ = write!(s, ",{v}");
        }
        s.push('\n');
    }
    s
}

/// The summary as markdown: explained variance per predicate and jointly.
pub fn pca_markdown(report: &PcaReport) -> String {
    let mut s = format!(
        "Proposition embeddings, {} ({}):\n\n| predicate | points | PC1 | PC2 | PC3 | PC1–3 |\n|---|---|---|---|---|---|\n",
        report.env, report.method
    );
    for p in &report.predicates {
        let _ = writeln!(
            s,
            "| {} | {} | {:.1}% | {:.1}% | {:.1}% | {:.1}% |",
            p.predicate,
            p.points,
            100.0 * p.explained[0],
            100.0 * p.explained[1],
            100.0 * p.explained[2],
            100.0 * p.explained.iter().sum::<f64>()
        );
    }
    let _ = writeln!(
        s,
        "\nAll predicates together, first three components: {:.1}% of the variance.",
        100.0 * report.joint_explained_3
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn explained_variance_of_points_on_a_line_is_one() {
        let rows: Vec<Vec<f64>> = (0..10)
            .map(|i| {
                let t = i as f64;
                vec![t, 2.0 * t, -t]
            })
            .collect();
        let pca = Pca::fit(&rows).unwrap();
        assert!((pca.explained(0) - 1.0).abs() < 1e-12);
        assert!(pca.explained(1).abs() < 1e-12);
        // The axis is (1, 2, −1)/√6, its largest entry made positive.
        let s = 6f64.sqrt();
        for (a, b) in pca.components[0].iter().zip([1.0 / s, 2.0 / s, -1.0 / s]) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(Pca::fit(&[vec![1.0]]).is_err());
        assert!(Pca::fit(&[vec![1.0, 2.0], vec![1.0]]).is_err());
        assert!(Pca::fit(&[vec![f64::NAN], vec![1.0]]).is_err());
    }

    #[test]
    fn grids_cover_each_environments_sets() {
        let count = |env, set| {
            parameter_grid(env, None)
                .iter()
                .filter(|(_, s)| *s == set)
                .count()
        };
        // FalloutWorld: 221 + 7 training, 220 + 6 unseen propositions (the paper's 228 and 226).
        assert_eq!(count(EnvKind::Fallout, PointSet::Train), 228);
        assert_eq!(count(EnvKind::Fallout, PointSet::Unseen), 226);
        assert_eq!(count(EnvKind::RgbZone, PointSet::Train), 1331);
        assert_eq!(count(EnvKind::RgbZone, PointSet::Unseen), 1000);
        // An ablation run's own grid and the one interleaved within it.
        let ablation = parameter_grid(EnvKind::RgbZone, Some(3));
        let sets = |set| ablation.iter().filter(|(_, s)| *s == set).count();
        assert_eq!((sets(PointSet::Train), sets(PointSet::Unseen)), (27, 64));
        assert_eq!(count(EnvKind::Xyz, PointSet::Grid), 729);
        assert_eq!(count(EnvKind::Xyxy, PointSet::Grid), 441);
        // Grid corners are the domain's.
        let xyz = parameter_grid(EnvKind::Xyz, None);
        assert_eq!(xyz[0].0.params, vec![-1.0, -1.0, -1.0]);
        assert_eq!(xyz[728].0.params, vec![1.0, 1.0, 1.0]);
    }

    #[test]
    fn a_fresh_fallout_network_gives_one_panel_per_predicate() {
        let net = crate::setup::net_config(EnvKind::Fallout, policy::Method::Plato, false);
        let policy = InferencePolicy::new(net, 3);
        let report = embedding_pca(&policy, EnvKind::Fallout, None).unwrap();
        let names: Vec<&str> = report
            .predicates
            .iter()
            .map(|p| p.predicate.as_str())
            .collect();
        assert_eq!(names, ["loc", "rad"]);
        assert_eq!(report.points.len(), 228 + 226);
        for p in &report.predicates {
            let total: f64 = p.explained.iter().sum();
            assert!(p.explained[0] >= p.explained[1] && p.explained[1] >= p.explained[2]);
            assert!(total > 0.0 && total <= 1.0 + 1e-9, "{total}");
        }
        // rad has one parameter: its embeddings lie on a curve; loc on a surface.
        let csv = pca_csv(&report);
        assert_eq!(csv.lines().count(), 1 + 454);
        assert!(csv.starts_with("predicate,set,param0,param1,pc1,pc2,e0,"));
    }

    #[test]
    fn position_token_methods_have_no_proposition_embeddings() {
        let net = crate::setup::net_config(EnvKind::Xyz, policy::Method::DeepltlNaive, false);
        let policy = InferencePolicy::new(net, 1);
        let err = embedding_pca(&policy, EnvKind::Xyz, None).unwrap_err();
        assert!(err.contains("no proposition embeddings"), "{err}");
    }
}

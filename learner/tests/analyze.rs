//! `learner analyze --pca` on a tiny trained network: the coordinates it writes are the
//! centred embeddings' projections onto the leading eigenvectors of their covariance, computed
//! here directly from the CSV's raw embeddings, and its explained variances are those
//! eigenvalues' shares of the trace. And `Pca::fit` (SVD) against the same reference on
//! random data.

mod common;

use common::{Scratch, small_xyz, xyz_run};
use learner::analysis::Pca;
use nalgebra::{DMatrix, SymmetricEigen};
use proptest::prelude::*;

#[test]
fn analyze_projects_onto_the_covariance_eigenvectors() {
    let scratch = Scratch::new("analyze");
    let run = scratch.join("run");
    let mut config = small_xyz(4, 16, 3);
    config.ppo.minibatch_size = 32;
    config.ppo.max_episode_length = 50;
    learner::embedded::train(&xyz_run(&run, 2, config, false)).expect("a tiny run trains");
    let png = scratch.join("pca/xyz.png");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_learner"))
        .arg("analyze")
        .arg("--run")
        .arg(&run)
        .arg("--pca")
        .arg(&png)
        .env("RAYON_NUM_THREADS", "1")
        .status()
        .expect("learner analyze runs");
    assert!(status.success(), "learner analyze failed: {status}");
    assert!(std::fs::metadata(&png).unwrap().len() > 1000, "no picture");

    let csv = std::fs::read_to_string(png.with_extension("csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (pc1, pc2, e0) = (col("pc1"), col("pc2"), col("e0"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').skip(2).map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 9 * 9 * 9, "XYZ's grid is 9 per coordinate");
    let emb: Vec<&[f64]> = rows.iter().map(|r| &r[e0 - 2..]).collect();
    let rows_f: Vec<Vec<f64>> = emb.iter().map(|r| r.to_vec()).collect();
    let (values, vectors) = eigen(&rows_f);
    let d = rows_f[0].len();
    let mean: Vec<f64> = (0..d)
        .map(|j| rows_f.iter().map(|r| r[j]).sum::<f64>() / rows_f.len() as f64)
        .collect();
    let trace: f64 = values.iter().sum();
    for (k, col_k) in [pc1, pc2].into_iter().enumerate() {
        let v = &vectors[k];
        let direct: Vec<f64> = emb
            .iter()
            .map(|r| (0..d).map(|j| v[j] * (r[j] - mean[j])).sum())
            .collect();
        let written: Vec<f64> = rows.iter().map(|r| r[col_k - 2]).collect();
        // Same axis up to sign: the CSV's embeddings are printed in full f32 precision.
        let sign = if direct.iter().zip(&written).map(|(a, b)| a * b).sum::<f64>() < 0.0 {
            -1.0
        } else {
            1.0
        };
        let scale = direct.iter().fold(0f64, |m, v| m.max(v.abs()));
        for (a, b) in direct.iter().zip(&written) {
            assert!(
                (sign * a - b).abs() <= 1e-4 * scale.max(1e-6),
                "PC{}: {b} written, {} from the covariance",
                k + 1,
                sign * a
            );
        }
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(png.with_extension("json")).unwrap())
            .unwrap();
    let explained = &summary["predicates"][0]["explained"];
    for k in 0..3 {
        let want = values[k] / trace;
        let got = explained[k].as_f64().unwrap();
        assert!((got - want).abs() < 1e-6, "PC{}: {got} vs {want}", k + 1);
    }
}

/// The sample covariance and its eigen-decomposition, descending.
fn eigen(rows: &[Vec<f64>]) -> (Vec<f64>, Vec<Vec<f64>>) {
    let (n, d) = (rows.len(), rows[0].len());
    let mean: Vec<f64> = (0..d)
        .map(|j| rows.iter().map(|r| r[j]).sum::<f64>() / n as f64)
        .collect();
    let cov = DMatrix::from_fn(d, d, |a, b| {
        rows.iter()
            .map(|r| (r[a] - mean[a]) * (r[b] - mean[b]))
            .sum::<f64>()
            / (n - 1) as f64
    });
    let e = SymmetricEigen::new(cov);
    let mut order: Vec<usize> = (0..d).collect();
    order.sort_by(|&a, &b| e.eigenvalues[b].total_cmp(&e.eigenvalues[a]));
    let values = order.iter().map(|&k| e.eigenvalues[k]).collect();
    let vectors = order
        .iter()
        .map(|&k| e.eigenvectors.column(k).iter().copied().collect())
        .collect();
    (values, vectors)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// The SVD route agrees with the covariance's eigen-decomposition: the same variances,
    /// the same axes up to sign (where the eigenvalues are distinct), and projections that
    /// are the centred points' dot products with those axes.
    #[test]
    fn pca_matches_the_covariance_eigendecomposition(
        n in 3usize..40,
        d in 1usize..7,
        seed in any::<u64>(),
    ) {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        // Anisotropic data so that the leading eigenvalues are well separated.
        let rows: Vec<Vec<f64>> = (0..n)
            .map(|_| (0..d).map(|j| rng.random_range(-1.0..1.0) * 3f64.powi(j as i32)).collect())
            .collect();
        let pca = Pca::fit(&rows).unwrap();
        let (values, vectors) = eigen(&rows);
        let scale = values[0].abs().max(1e-12);
        for (k, v) in pca.variances.iter().enumerate() {
            prop_assert!((v - values[k]).abs() <= 1e-9 * scale, "variance {k}: {v} vs {}", values[k]);
        }
        let trace: f64 = values.iter().sum();
        prop_assert!((pca.total_variance - trace).abs() <= 1e-9 * scale.max(trace));
        let k_max = pca.components.len().min(2);
        for k in 0..k_max {
            let gap_ok = k + 1 >= values.len() || values[k] - values[k + 1] > 1e-6 * scale;
            let gap_prev = k == 0 || values[k - 1] - values[k] > 1e-6 * scale;
            if !(gap_ok && gap_prev) || values[k] <= 1e-9 * scale {
                continue;
            }
            let dot: f64 = pca.components[k].iter().zip(&vectors[k]).map(|(a, b)| a * b).sum();
            prop_assert!((dot.abs() - 1.0).abs() < 1e-6, "axis {k}: |cos| = {}", dot.abs());
            for r in &rows {
                let mean: Vec<f64> = pca.mean.clone();
                let direct: f64 = vectors[k].iter().zip(r.iter().zip(&mean)).map(|(a, (x, m))| a * (x - m)).sum();
                let ours = pca.project(r, k + 1)[k];
                prop_assert!((ours - dot.signum() * direct).abs() < 1e-6 * (1.0 + direct.abs()));
            }
        }
    }
}

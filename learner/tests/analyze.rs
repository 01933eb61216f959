//! `learner analyze --pca` on a tiny trained network: the coordinates it writes are the
//! centred embeddings' projections onto the leading eigenvectors of their covariance, computed
//! here directly from the CSV's raw embeddings, and its explained variances are those
//! eigenvalues' shares of the trace.

mod common;

use common::{Scratch, small_xyz, xyz_run};
use nalgebra::{DMatrix, SymmetricEigen};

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
    let (n, d) = (emb.len(), emb[0].len());
    let mean: Vec<f64> = (0..d)
        .map(|j| emb.iter().map(|r| r[j]).sum::<f64>() / n as f64)
        .collect();
    let cov = DMatrix::from_fn(d, d, |a, b| {
        emb.iter()
            .map(|r| (r[a] - mean[a]) * (r[b] - mean[b]))
            .sum::<f64>()
            / (n - 1) as f64
    });
    let eig = SymmetricEigen::new(cov);
    let mut order: Vec<usize> = (0..d).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let trace: f64 = eig.eigenvalues.iter().sum();
    for (k, col_k) in [pc1, pc2].into_iter().enumerate() {
        let v = eig.eigenvectors.column(order[k]);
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
        let want = eig.eigenvalues[order[k]] / trace;
        let got = explained[k].as_f64().unwrap();
        assert!((got - want).abs() < 1e-6, "PC{}: {got} vs {want}", k + 1);
    }
}

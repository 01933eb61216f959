//! `learner report` on synthetic runs: every cell and curve point against a direct
//! computation from the files it read, and its refusals when runs do not fit together.

use std::path::{Path, PathBuf};

use actor::evaluate::SpecResult;
use actor::tasks::SpecKind;
use learner::metrics::{MetricsLog, Row};
use learner::report::{self, Group};
use rand::{Rng, SeedableRng};

mod common;
use common::Scratch;

fn result(name: &str, kind: SpecKind, rng: &mut rand::rngs::StdRng) -> SpecResult {
    let episodes = 64;
    let successes = rng.random_range(0..=episodes);
    SpecResult {
        name: name.into(),
        kind,
        episodes,
        successes,
        violations: episodes - successes,
        success_rate: successes as f64 / episodes as f64,
        mean_steps_success: (successes > 0).then(|| rng.random_range(50.0..400.0)),
        mean_steps: rng.random_range(50.0..1000.0),
        mean_accepting_visits: rng.random_range(0.0..20.0),
        skipped: 0,
        infeasible: Some(rng.random_range(0..=episodes - successes).min(episodes - 1)),
        mean_shortest_success: None,
        trace: None,
    }
}

/// A run directory with `eval-finite.json` (and the same as `eval-finite-unseen.json`) and a
/// metrics.csv evaluated every 3rd update, on the training and the unseen propositions.
fn fake_run(dir: &Path, seed: u64, updates: u64) -> Vec<SpecResult> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    std::fs::create_dir_all(dir).unwrap();
    let results: Vec<SpecResult> = ["phi9", "phi10", "phi11"]
        .iter()
        .map(|n| result(n, SpecKind::Finite, &mut rng))
        .collect();
    for unseen in [false, true] {
        let which = report::Which {
            unseen,
            ..report::Which::default()
        };
        std::fs::write(
            dir.join(report::eval_file_name("finite", &which)),
            serde_json::to_string(&results).unwrap(),
        )
        .unwrap();
    }
    let mut log = MetricsLog::open(dir, None).unwrap();
    for u in 1..=updates {
        log.push(Row {
            update: u,
            step: u * 1000,
            eval_success: (u % 3 == 0).then(|| rng.random_range(0.0..1.0)),
            eval_length: (u % 3 == 0).then(|| rng.random_range(50.0..1000.0)),
            eval_success_unseen: (u % 3 == 0).then(|| rng.random_range(0.0..1.0)),
            eval_length_unseen: (u % 3 == 0).then(|| rng.random_range(50.0..1000.0)),
            ..Row::default()
        })
        .unwrap();
    }
    results
}

fn mean_std(xs: &[f64]) -> (f64, f64) {
    let m = xs.iter().sum::<f64>() / xs.len() as f64;
    let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (xs.len() - 1) as f64;
    (m, v.sqrt())
}

#[test]
fn cells_and_curves_are_the_runs_figures() {
    let scratch = Scratch::new("report-cells");
    let root = scratch.path();
    let dirs: Vec<PathBuf> = (0..3).map(|i| root.join(format!("s{i}"))).collect();
    // The third run trained longer: only the steps all three evaluated at are on the curve.
    let runs: Vec<Vec<SpecResult>> = dirs
        .iter()
        .enumerate()
        .map(|(i, d)| fake_run(d, i as u64 + 7, if i == 2 { 15 } else { 12 }))
        .collect();
    let group = Group {
        label: "PlatoLTL".into(),
        runs: dirs.clone(),
        which: report::Which::default(),
    };
    let rep = report::build(std::slice::from_ref(&group), "finite").unwrap();
    let g = &rep.groups[0];
    assert_eq!(g.specs.len(), 3);
    for (k, row) in g.specs.iter().enumerate() {
        let xs: Vec<f64> = runs.iter().map(|r| r[k].success_rate).collect();
        let (m, s) = mean_std(&xs);
        assert!((row.success.mean - m).abs() < 1e-12, "{}", row.name);
        assert!((row.success.std.unwrap() - s).abs() < 1e-12, "{}", row.name);
        let steps: Vec<f64> = runs
            .iter()
            .filter_map(|r| r[k].mean_steps_success)
            .collect();
        assert_eq!(
            row.steps_on_success.map(|s| s.n),
            Some(steps.len()).filter(|&n| n > 0)
        );
        // Success on the feasible episodes: successes over episodes less the infeasible.
        let xs: Vec<f64> = runs
            .iter()
            .map(|r| r[k].successes as f64 / (r[k].episodes - r[k].infeasible.unwrap()) as f64)
            .collect();
        let (m, s) = mean_std(&xs);
        let on = row
            .success_on_feasible
            .expect("every run has the feasibility counts");
        assert!(
            (on.mean - m).abs() < 1e-12 && (on.std.unwrap() - s).abs() < 1e-12,
            "{}",
            row.name
        );
    }
    let per_run: Vec<f64> = runs
        .iter()
        .map(|r| r.iter().map(|x| x.success_rate).sum::<f64>() / 3.0)
        .collect();
    assert!((g.mean_success.mean - mean_std(&per_run).0).abs() < 1e-12);

    // The training and the unseen curves, success and episode length, against the CSVs.
    let unseen = Group {
        label: "PlatoLTL (unseen)".into(),
        which: report::Which {
            unseen: true,
            ..report::Which::default()
        },
        ..group.clone()
    };
    let both = report::build(&[group.clone(), unseen], "finite").unwrap();
    assert_eq!(both.curves.len(), 2, "one curve per proposition set");
    type Column = fn(&Row) -> Option<f64>;
    let columns: [(usize, Column, Column); 2] = [
        (0, |r| r.eval_success, |r| r.eval_length),
        (1, |r| r.eval_success_unseen, |r| r.eval_length_unseen),
    ];
    for (c, success_of, length_of) in columns {
        let curve = &both.curves[c];
        assert_eq!(curve.steps, vec![3000, 6000, 9000, 12000]);
        let length = curve.length.as_ref().expect("every run recorded lengths");
        for (i, &step) in curve.steps.iter().enumerate() {
            let at = |f: Column| -> Vec<f64> {
                dirs.iter()
                    .map(|d| {
                        Row::read_csv(&d.join("metrics.csv"))
                            .unwrap()
                            .iter()
                            .find(|r| r.step == step)
                            .and_then(f)
                            .unwrap()
                    })
                    .collect()
            };
            let (m, s) = mean_std(&at(success_of));
            assert!((curve.mean[i] - m).abs() < 1e-9);
            assert!((curve.std[i] - s).abs() < 1e-9);
            // t(0.975; 2) = 4.303
            assert!((curve.ci95[i] - 4.303 * s / 3f64.sqrt()).abs() < 1e-6);
            let (m, s) = mean_std(&at(length_of));
            assert!((length.mean[i] - m).abs() < 1e-6);
            assert!((length.std[i] - s).abs() < 1e-6);
            assert!((length.ci95[i] - 4.303 * s / 3f64.sqrt()).abs() < 1e-5);
        }
    }
    assert_eq!(rep.curves[0].mean, both.curves[0].mean);
    let png = root.join("curves-length.png");
    report::plot_curves(&both.curves, report::Band::Ci95, "test", &png).unwrap();
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
    // A run from before the length columns: the curve has success only.
    let csv = dirs[0].join("metrics.csv");
    let old: String = std::fs::read_to_string(&csv)
        .unwrap()
        .lines()
        .map(|l| l.split(',').take(17).collect::<Vec<_>>().join(",") + "\n")
        .collect();
    let saved = std::fs::read_to_string(&csv).unwrap();
    std::fs::write(&csv, old).unwrap();
    let partial = report::build(std::slice::from_ref(&group), "finite").unwrap();
    assert_eq!(partial.curves[0].mean, rep.curves[0].mean);
    assert!(partial.curves[0].length.is_none());
    std::fs::write(&csv, saved).unwrap();

    // The table names every spec with "mean ± std" in percent.
    let md = report::markdown(&rep);
    let row = &g.specs[1];
    let cell = format!(
        "{:.1} ± {:.1}",
        row.success.mean * 100.0,
        row.success.std.unwrap() * 100.0
    );
    assert!(md.contains(&format!("| phi10 | {cell} |")), "{md}");
    assert!(md.contains("success on feasible, %: PlatoLTL"), "{md}");
    let on = row.success_on_feasible.unwrap();
    let on_cell = format!("{:.1} ± {:.1} |", on.mean * 100.0, on.std.unwrap() * 100.0);
    let line = md.lines().find(|l| l.starts_with("| phi10 |")).unwrap();
    assert!(line.ends_with(&format!(" {on_cell}")), "{line}");
    // Two groups of the same runs (say final and best weights): one curve, two columns.
    let twice = [
        group.clone(),
        Group {
            label: "again".into(),
            ..group.clone()
        },
    ];
    let rep2 = report::build(&twice, "finite").unwrap();
    assert_eq!((rep2.groups.len(), rep2.curves.len()), (2, 1));
    let png = root.join("curves.png");
    report::plot_curves(&rep.curves, report::Band::Ci95, "test", &png).unwrap();
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
}

#[test]
fn runs_that_do_not_fit_together_are_refused_with_the_reason() {
    let scratch = Scratch::new("report-refused");
    let root = scratch.path();
    let (a, b) = (root.join("a"), root.join("b"));
    fake_run(&a, 1, 6);
    fake_run(&b, 2, 6);
    let group = |runs: Vec<PathBuf>| Group {
        label: "G".into(),
        runs,
        which: report::Which::default(),
    };
    // No evaluation file for these weights.
    let err = report::build(
        &[Group {
            which: report::Which {
                weights: "best".into(),
                ..report::Which::default()
            },
            ..group(vec![a.clone()])
        }],
        "finite",
    )
    .unwrap_err();
    assert!(
        err.contains("eval-finite-best.json") && err.contains("learner eval"),
        "{err}"
    );
    // A run without one of the first run's specifications.
    let mut short: Vec<SpecResult> =
        serde_json::from_str(&std::fs::read_to_string(b.join("eval-finite.json")).unwrap())
            .unwrap();
    short.pop();
    std::fs::write(
        b.join("eval-finite.json"),
        serde_json::to_string(&short).unwrap(),
    )
    .unwrap();
    let err = report::build(&[group(vec![a.clone(), b.clone()])], "finite").unwrap_err();
    assert!(err.contains("phi11"), "{err}");
    // Runs evaluated at different steps.
    let c = root.join("c");
    fake_run(&c, 3, 2);
    let err = report::build(&[group(vec![a.clone(), c])], "finite").unwrap_err();
    assert!(err.contains("no evaluation step in common"), "{err}");
    // A corrupt file.
    std::fs::write(a.join("eval-finite.json"), "[{").unwrap();
    let err = report::build(&[group(vec![a])], "finite").unwrap_err();
    assert!(err.contains("eval-finite.json"), "{err}");
}

//! `learner report-props` on synthetic RGBZoneEnv runs: each point against a direct
//! computation from the evaluations the runs wrote, and its refusals of runs that do not fit.

use std::path::{Path, PathBuf};

use learner::metrics::{MetricsLog, Row};
use learner::props_report;
use learner::report::{Group, Which};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};

mod common;
use common::Scratch;

/// What a fake run evaluated: (step, success, length, unseen success, unseen length).
type Evals = Vec<(u64, f64, f64, f64, f64)>;

/// A run directory: `run.json` for `env` and `grid` (none: the paper's 11³), and `updates`
/// rows of 1,000 steps evaluated every `every` updates. Figures are multiples of 1/16 and
/// whole steps, so the CSV holds them exactly.
fn fake_run(
    dir: &Path,
    env: &str,
    grid: Option<usize>,
    updates: u64,
    every: u64,
    seed: u64,
) -> Evals {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    std::fs::create_dir_all(dir).unwrap();
    let mut info = serde_json::json!({"env": env, "method": "plato", "props": "train", "seed": 1});
    if let Some(n) = grid {
        info["rgb_grid"] = n.into();
    }
    std::fs::write(dir.join("run.json"), info.to_string()).unwrap();
    let mut log = MetricsLog::open(dir, None).unwrap();
    let mut evals = Vec::new();
    for u in 1..=updates {
        let e = (u % every == 0).then(|| {
            (
                u * 1000,
                rng.random_range(0..=16) as f64 / 16.0,
                rng.random_range(50..1000) as f64,
                rng.random_range(0..=16) as f64 / 16.0,
                rng.random_range(50..1000) as f64,
            )
        });
        log.push(Row {
            update: u,
            step: u * 1000,
            eval_success: e.map(|e| e.1),
            eval_length: e.map(|e| e.2),
            eval_success_unseen: e.map(|e| e.3),
            eval_length_unseen: e.map(|e| e.4),
            ..Row::default()
        })
        .unwrap();
        evals.extend(e);
    }
    evals
}

/// The mean success and length of the last `window` evaluations at or before `budget`.
fn direct(evals: &Evals, budget: u64, window: usize, unseen: bool) -> (f64, f64) {
    let before: Vec<_> = evals.iter().filter(|e| e.0 <= budget).collect();
    let last = &before[before.len().saturating_sub(window)..];
    let n = last.len() as f64;
    let pick = |e: &&(u64, f64, f64, f64, f64)| if unseen { (e.3, e.4) } else { (e.1, e.2) };
    (
        last.iter().map(|e| pick(e).0).sum::<f64>() / n,
        last.iter().map(|e| pick(e).1).sum::<f64>() / n,
    )
}

fn group(label: &str, runs: &[PathBuf], unseen: bool) -> Group {
    Group {
        label: label.into(),
        runs: runs.to_vec(),
        which: Which {
            unseen,
            ..Which::default()
        },
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Every point, on the training and the unseen colours, is the mean of the last `window`
    /// evaluations at or before its budget; two seeds of one grid are one point, mean and
    /// sample std; grids come in increasing order with n³ propositions.
    #[test]
    fn points_are_the_runs_last_evaluations(
        every in 1u64..5,
        window in 1usize..5,
        b1 in 5u64..30,
        b2 in 30u64..40,
        seed in 0u64..1000,
    ) {
        let scratch = Scratch::new(&format!("props-points-{seed}-{every}-{window}-{b1}"));
        let root = scratch.path();
        // Given out of order; the paper's grid has no rgb_grid in run.json.
        let grids = [(Some(4), "n4"), (Some(2), "n2"), (None, "n11"), (Some(2), "n2b")];
        let dirs: Vec<PathBuf> = grids.iter().map(|(_, n)| root.join(n)).collect();
        let evals: Vec<Evals> = grids
            .iter()
            .zip(&dirs)
            .enumerate()
            .map(|(i, ((g, _), d))| fake_run(d, "rgb_zone", *g, 40, every, seed * 10 + i as u64))
            .collect();
        let budgets = [b1 * 1000, b2 * 1000];
        let groups = [group("PlatoLTL", &dirs, false), group("PlatoLTL", &dirs, true)];
        let rep = props_report::build(&groups, &budgets, window).unwrap();
        prop_assert_eq!(rep.lines.len(), 2);
        for line in &rep.lines {
            prop_assert_eq!(line.points.len(), 2 * 3);
            for (k, p) in line.points.iter().enumerate() {
                prop_assert_eq!(p.budget, budgets[k / 3]);
                prop_assert_eq!(p.grid, [2, 4, 11][k % 3]);
                prop_assert_eq!(p.propositions, p.grid.pow(3));
                let members: Vec<usize> = match p.grid {
                    2 => vec![1, 3],
                    4 => vec![0],
                    _ => vec![2],
                };
                prop_assert_eq!(p.runs.len(), members.len());
                let want: Vec<(f64, f64)> = members
                    .iter()
                    .map(|&m| direct(&evals[m], p.budget, window, line.unseen))
                    .collect();
                let mean = want.iter().map(|w| w.0).sum::<f64>() / want.len() as f64;
                prop_assert!((p.success.mean - mean).abs() < 1e-12);
                let len = want.iter().map(|w| w.1).sum::<f64>() / want.len() as f64;
                prop_assert!((p.length.unwrap().mean - len).abs() < 1e-9);
                match p.success.std {
                    None => prop_assert_eq!(want.len(), 1),
                    Some(sd) => {
                        let d = want[0].0 - want[1].0;
                        prop_assert!((sd - d.abs() / 2f64.sqrt()).abs() < 1e-12);
                    }
                }
                let expect_steps: Vec<u64> = {
                    let before: Vec<u64> = evals[members[0]]
                        .iter()
                        .map(|e| e.0)
                        .filter(|&s| s <= p.budget)
                        .collect();
                    before[before.len().saturating_sub(window)..].to_vec()
                };
                prop_assert_eq!(&p.eval_steps, &expect_steps);
            }
        }
        let md = props_report::markdown(&rep);
        prop_assert!(md.contains("| 2³ | 8 |") && md.contains("| 11³ | 1331 |"), "{}", md);
        prop_assert!(md.contains("success, % (↑): PlatoLTL (unseen) |"), "{}", md);
    }
}

#[test]
fn refuses_runs_that_do_not_fit() {
    let scratch = Scratch::new("props-refusals");
    let root = scratch.path();
    let rgb = root.join("rgb");
    fake_run(&rgb, "rgb_zone", Some(3), 20, 5, 1);
    let xyz = root.join("xyz");
    fake_run(&xyz, "xyz", None, 20, 5, 2);
    let never = root.join("never");
    fake_run(&never, "rgb_zone", Some(2), 20, 100, 3);
    let cases: [(Group, u64, &str); 5] = [
        (
            group("A", std::slice::from_ref(&rgb), false),
            25_000,
            "short of the budget",
        ),
        (
            group("A", std::slice::from_ref(&rgb), false),
            4_000,
            "no evaluation at or before",
        ),
        (
            group("A", std::slice::from_ref(&xyz), false),
            10_000,
            "RGBZoneEnv",
        ),
        (
            group("A", std::slice::from_ref(&never), true),
            10_000,
            "--eval-unseen",
        ),
        (
            Group::parse(&format!("A={}@best", rgb.display())).unwrap(),
            10_000,
            "@best",
        ),
    ];
    for (g, budget, why) in cases {
        let e = props_report::build(std::slice::from_ref(&g), &[budget], 3).unwrap_err();
        assert!(e.contains(why), "budget {budget}: {e}");
    }
    let missing = group("A", &[root.join("absent")], false);
    let e = props_report::build(&[missing], &[1000], 3).unwrap_err();
    assert!(e.contains("run.json"), "{e}");
    assert!(props_report::build(&[], &[1000], 3).is_err());
    let ok = group("A", std::slice::from_ref(&rgb), false);
    assert!(props_report::build(&[ok], &[], 3).is_err());
}

#[test]
fn plot_writes_a_png() {
    let scratch = Scratch::new("props-plot");
    let root = scratch.path();
    let dirs: Vec<PathBuf> = [2, 3, 6]
        .iter()
        .map(|n| root.join(format!("n{n}")))
        .collect();
    for (d, n) in dirs.iter().zip([2, 3, 6]) {
        fake_run(d, "rgb_zone", Some(n), 20, 2, n as u64);
    }
    let groups = [
        group("PlatoLTL", &dirs, false),
        group("PlatoLTL", &dirs, true),
    ];
    let rep = props_report::build(&groups, &[10_000, 20_000], 2).unwrap();
    let png = root.join("props.png");
    props_report::plot(&rep, &png).unwrap();
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    // IHDR: width and height, big-endian, after the signature and the chunk's length and type.
    let dim = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
    assert_eq!(dim(16), 2 * 560, "one 560-pixel column per budget");
    // Two groups fit one legend row, drawn below the 900-pixel panels where text can be drawn.
    let legend = if actor::render::fonts_available() {
        16 + 24
    } else {
        0
    };
    assert_eq!(dim(20), 900 + legend);
}

//! `learner report`: several runs (seeds) of one or more methods, reported as the paper does:
//! each specification's mean ± standard deviation across seeds (success rate, steps on success,
//! accepting visits) and the in-training evaluation curves across seeds with a 95% confidence
//! band (the paper's figures).
//!
//! A report reads what the runs already hold: the evaluation files that `learner eval` writes
//! ([`eval_file_name`]) and `metrics.csv`; it evaluates nothing itself, so the committed
//! `results/` regenerate README's tables without a policy being run.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use actor::evaluate::SpecResult;
use actor::tasks::SpecKind;
use serde::Serialize;

use crate::metrics::Row;

/// Which evaluation of a run: on unseen propositions or not, of which weights, sampling
/// actions or taking the mean action, choosing among disjuncts or not.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Which {
    pub unseen: bool,
    /// `latest`, `best` or a weights file, as for `learner eval --weights`.
    pub weights: String,
    pub deterministic: bool,
    /// Disjunctive first reaches split into their disjuncts (`learner eval
    /// --split-disjunctions`).
    pub split: bool,
    /// FalloutWorld's map facts in the alphabet constraints (`learner eval
    /// --map-constraints`).
    pub map: bool,
    /// Plans among sequences whose reaches the curriculum trains (`learner eval
    /// --trained-reaches`).
    pub trained: bool,
}

impl Default for Which {
    fn default() -> Self {
        Which {
            unseen: false,
            weights: "latest".into(),
            deterministic: false,
            split: false,
            map: false,
            trained: false,
        }
    }
}

/// The file `learner eval` writes its results to, inside the run directory: `eval-KIND.json`
/// for the final (latest) weights on the training propositions, sampling actions; with
/// `-unseen` for unseen propositions, `-best` (or `-STEM` for a weights file) for other weights,
/// `-deterministic` for mean actions, `-split` for disjunctions split into their disjuncts and
/// `-map` for FalloutWorld's map facts in the constraints, `-trained` for plans among trained
/// reaches.
/// `kind` is `reach_avoid`, `finite`, `infinite` or `custom`.
pub fn eval_file_name(kind: &str, which: &Which) -> String {
    let weights = match which.weights.as_str() {
        "latest" => String::new(),
        "best" => "-best".to_string(),
        file => format!(
            "-{}",
            Path::new(file)
                .file_stem()
                .map_or("weights".into(), |s| s.to_string_lossy())
        ),
    };
    format!(
        "eval-{kind}{}{weights}{}{}{}{}.json",
        if which.unseen { "-unseen" } else { "" },
        if which.deterministic {
            "-deterministic"
        } else {
            ""
        },
        if which.split { "-split" } else { "" },
        if which.map { "-map" } else { "" },
        if which.trained { "-trained" } else { "" }
    )
}

/// The name of a specification kind in file names and on the command line.
pub fn kind_name(k: SpecKind) -> &'static str {
    k.name()
}

/// One column of a report: runs of one method (its seeds) and which of their evaluations.
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    pub label: String,
    pub runs: Vec<PathBuf>,
    pub which: Which,
}

impl Group {
    /// Parses `LABEL=DIR[,DIR…][@unseen][@best][@deterministic][@split][@map][@trained]` (the `--group` argument).
    pub fn parse(arg: &str) -> Result<Group, String> {
        let (label, rest) = arg.split_once('=').ok_or_else(|| {
            format!(
                "group '{arg}': expected LABEL=DIR[,DIR…][@unseen][@best][@deterministic][@split][@map][@trained]"
            )
        })?;
        let label = label.trim();
        if label.is_empty() {
            return Err(format!("group '{arg}': the label before '=' is empty"));
        }
        let mut parts = rest.split('@');
        let dirs = parts.next().unwrap_or_default();
        let mut which = Which::default();
        for m in parts {
            match m {
                "unseen" => which.unseen = true,
                "best" => which.weights = "best".into(),
                "deterministic" => which.deterministic = true,
                "split" => which.split = true,
                "map" => which.map = true,
                "trained" => which.trained = true,
                other => {
                    return Err(format!(
                        "group '{label}': unknown modifier '@{other}' (use @unseen, @best, \
                         @deterministic, @split, @map, @trained)"
                    ));
                }
            }
        }
        let runs: Vec<PathBuf> = dirs
            .split(',')
            .map(str::trim)
            .filter(|d| !d.is_empty())
            .map(PathBuf::from)
            .collect();
        if runs.is_empty() {
            return Err(format!("group '{label}': no run directories after '='"));
        }
        Ok(Group {
            label: label.to_string(),
            runs,
            which,
        })
    }
}

/// Mean and sample standard deviation of one figure across seeds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Stat {
    pub mean: f64,
    /// Sample standard deviation (n − 1); `None` for a single run.
    pub std: Option<f64>,
    pub n: usize,
}

/// The statistic of `xs`; `None` when empty.
pub fn stat(xs: &[f64]) -> Option<Stat> {
    let n = xs.len();
    if n == 0 {
        return None;
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    let std = (n > 1).then(|| {
        let ss: f64 = xs.iter().map(|x| (x - mean).powi(2)).sum();
        (ss / (n - 1) as f64).sqrt()
    });
    Some(Stat { mean, std, n })
}

/// Student's t quantile t(0.975; df): two-sided 95%. Exact to three decimals for df ≤ 30
/// (the usual table); above, 1.96 + 2.5/df, within 0.003 of the exact value.
pub fn t975(df: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::INFINITY,
        1..=30 => TABLE[df - 1],
        _ => 1.96 + 2.5 / df as f64,
    }
}

/// Half width of the 95% confidence interval of the mean; 0 for a single run.
pub fn ci95(s: &Stat) -> f64 {
    match s.std {
        Some(sd) => t975(s.n - 1) * sd / (s.n as f64).sqrt(),
        None => 0.0,
    }
}

/// One specification across a group's runs.
#[derive(Clone, Debug, Serialize)]
pub struct SpecRow {
    pub name: String,
    pub kind: SpecKind,
    /// Success rate (finite, reach-avoid) or share of episodes with an accepting visit.
    pub success: Stat,
    /// Mean steps of successful episodes, over the runs that had a success.
    pub steps_on_success: Option<Stat>,
    /// Success among the episodes some agent could have met (FalloutWorld's exact ceiling,
    /// `SpecResult::success_on_feasible`), over the runs whose files have it.
    pub success_on_feasible: Option<Stat>,
    /// Mean accepting visits per episode (infinite specifications).
    pub accepting_visits: Stat,
    /// Episodes per run (the smallest, if they differ).
    pub episodes: usize,
}

/// One group's figures.
#[derive(Clone, Debug, Serialize)]
pub struct GroupReport {
    pub label: String,
    pub runs: Vec<String>,
    pub eval_file: String,
    pub specs: Vec<SpecRow>,
    /// Each run's mean success over the specifications, across runs.
    pub mean_success: Stat,
    /// The same of success on feasible episodes, where every specification has it.
    pub mean_success_on_feasible: Option<Stat>,
}

/// A group's in-training evaluation curve: at each step every run evaluated at.
#[derive(Clone, Debug, Serialize)]
pub struct Curve {
    pub label: String,
    pub steps: Vec<u64>,
    pub mean: Vec<f64>,
    /// Sample standard deviation across runs at each step (0 for one run).
    pub std: Vec<f64>,
    /// Half width of the 95% confidence interval of the mean at each step.
    pub ci95: Vec<f64>,
    pub runs: usize,
    /// Mean episode length at the same steps, where every run recorded it (runs trained
    /// before `metrics.csv` had the column have none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub length: Option<Series>,
}

/// A figure across runs at each step of a curve.
#[derive(Clone, Debug, Serialize)]
pub struct Series {
    pub mean: Vec<f64>,
    /// Sample standard deviation across runs (0 for one run).
    pub std: Vec<f64>,
    /// Half width of the 95% confidence interval of the mean.
    pub ci95: Vec<f64>,
}

impl Series {
    /// The statistics of `at_steps[i]`, the runs' values at step `i`.
    fn of(at_steps: &[Vec<f64>]) -> Result<Series, String> {
        let mut s = Series {
            mean: Vec::new(),
            std: Vec::new(),
            ci95: Vec::new(),
        };
        for xs in at_steps {
            let st = stat(xs).ok_or("no runs")?;
            s.mean.push(st.mean);
            s.std.push(st.std.unwrap_or(0.0));
            s.ci95.push(ci95(&st));
        }
        Ok(s)
    }
}

/// What a curve's shaded band shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Band {
    /// The 95% confidence interval of the mean across seeds (the paper's figures).
    Ci95,
    /// ± one standard deviation across seeds.
    Std,
    /// No band.
    None,
}

/// What `learner report` prints and writes.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub kind: String,
    pub groups: Vec<GroupReport>,
    pub curves: Vec<Curve>,
}

fn read_results(path: &Path) -> Result<Vec<SpecResult>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        format!(
            "reading {}: {e} (make it with `learner eval --run {}`)",
            path.display(),
            path.parent()
                .map_or(".".into(), |p| p.display().to_string())
        )
    })?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// A group's table rows from its runs' evaluation files of `kind`.
pub fn group_report(group: &Group, kind: &str) -> Result<GroupReport, String> {
    let file = eval_file_name(kind, &group.which);
    let per_run: Vec<Vec<SpecResult>> = group
        .runs
        .iter()
        .map(|r| read_results(&r.join(&file)))
        .collect::<Result<_, _>>()?;
    // Rows in the order the first run lists them; every run must have evaluated each.
    let names: Vec<&SpecResult> = per_run.first().map_or(Vec::new(), |rs| rs.iter().collect());
    let mut specs = Vec::new();
    for first in names {
        let mut found = Vec::new();
        for (run, rs) in group.runs.iter().zip(&per_run) {
            let r = rs.iter().find(|r| r.name == first.name).ok_or_else(|| {
                format!(
                    "group '{}': {} has no result for '{}' in {file}",
                    group.label,
                    run.display(),
                    first.name
                )
            })?;
            found.push(r);
        }
        let col = |f: &dyn Fn(&SpecResult) -> Option<f64>| -> Vec<f64> {
            found.iter().filter_map(|r| f(r)).collect()
        };
        let success = col(&|r| Some(r.success_rate));
        let steps = col(&|r| r.mean_steps_success);
        let on_feasible = col(&|r| r.success_on_feasible());
        let visits = col(&|r| Some(r.mean_accepting_visits));
        specs.push(SpecRow {
            name: first.name.clone(),
            kind: first.kind,
            success: stat(&success).ok_or("no runs")?,
            steps_on_success: stat(&steps),
            success_on_feasible: stat(&on_feasible),
            accepting_visits: stat(&visits).ok_or("no runs")?,
            episodes: found.iter().map(|r| r.episodes).min().unwrap_or(0),
        });
    }
    if specs.is_empty() {
        return Err(format!(
            "group '{}': {file} lists no specifications",
            group.label
        ));
    }
    let run_means: Vec<f64> = per_run
        .iter()
        .map(|rs| {
            let of: Vec<f64> = specs
                .iter()
                .filter_map(|s| rs.iter().find(|r| r.name == s.name))
                .map(|r| r.success_rate)
                .collect();
            of.iter().sum::<f64>() / of.len().max(1) as f64
        })
        .collect();
    let run_means_on_feasible: Option<Vec<f64>> = per_run
        .iter()
        .map(|rs| {
            let of: Option<Vec<f64>> = specs
                .iter()
                .map(|s| rs.iter().find(|r| r.name == s.name)?.success_on_feasible())
                .collect();
            of.map(|v| v.iter().sum::<f64>() / v.len().max(1) as f64)
        })
        .collect();
    Ok(GroupReport {
        label: group.label.clone(),
        runs: group.runs.iter().map(|r| r.display().to_string()).collect(),
        eval_file: file,
        specs,
        mean_success: stat(&run_means).ok_or("no runs")?,
        mean_success_on_feasible: run_means_on_feasible.as_deref().and_then(stat),
    })
}

/// A group's evaluation curve from its runs' `metrics.csv`: the steps at which every run
/// evaluated (runs of one configuration evaluate at the same steps), on the unseen
/// propositions for an `@unseen` group (runs trained with `--eval-unseen`). `None` when the
/// runs never evaluated so during training.
pub fn group_curve(group: &Group) -> Result<Option<Curve>, String> {
    // (step, success, episode length) per evaluation of each run.
    let mut per_run: Vec<Vec<(u64, f64, Option<f64>)>> = Vec::new();
    for run in &group.runs {
        let path = run.join("metrics.csv");
        let rows: Vec<Row> =
            Row::read_csv(&path).map_err(|e| format!("reading {}: {e}", path.display()))?;
        per_run.push(
            rows.iter()
                .filter_map(|r| {
                    if group.which.unseen {
                        r.eval_success_unseen
                            .map(|e| (r.step, e, r.eval_length_unseen))
                    } else {
                        r.eval_success.map(|e| (r.step, e, r.eval_length))
                    }
                })
                .collect(),
        );
    }
    if per_run.iter().all(Vec::is_empty) {
        return Ok(None);
    }
    let first = per_run.first().cloned().unwrap_or_default();
    let common: Vec<u64> = first
        .iter()
        .map(|&(s, _, _)| s)
        .filter(|s| per_run.iter().all(|r| r.iter().any(|&(t, _, _)| t == *s)))
        .collect();
    if common.is_empty() {
        return Err(format!(
            "group '{}': its runs have no evaluation step in common (different --eval-every \
             or rollout sizes?)",
            group.label
        ));
    }
    let at = |s: u64| -> Vec<(f64, Option<f64>)> {
        per_run
            .iter()
            .filter_map(|r| r.iter().find(|&&(t, _, _)| t == s).map(|&(_, e, l)| (e, l)))
            .collect()
    };
    let successes: Vec<Vec<f64>> = common
        .iter()
        .map(|&s| at(s).iter().map(|&(e, _)| e).collect())
        .collect();
    let lengths: Option<Vec<Vec<f64>>> = common
        .iter()
        .map(|&s| at(s).iter().map(|&(_, l)| l).collect::<Option<Vec<f64>>>())
        .collect();
    let success = Series::of(&successes)?;
    Ok(Some(Curve {
        label: group.label.clone(),
        steps: common,
        mean: success.mean,
        std: success.std,
        ci95: success.ci95,
        runs: group.runs.len(),
        length: lengths.map(|l| Series::of(&l)).transpose()?,
    }))
}

/// The report of `groups` on the specifications of `kind`.
pub fn build(groups: &[Group], kind: &str) -> Result<Report, String> {
    if groups.is_empty() {
        return Err("nothing to report: give --run DIR (repeatable) or --group".into());
    }
    let mut reports = Vec::new();
    let mut curves = Vec::new();
    let mut plotted: Vec<(&[PathBuf], bool)> = Vec::new();
    for g in groups {
        reports.push(group_report(g, kind)?);
        // The curve is the runs' own evaluation during training: once per set of runs and
        // proposition set, however many groups report other evaluations of them.
        let key = (g.runs.as_slice(), g.which.unseen);
        if plotted.contains(&key) {
            continue;
        }
        plotted.push(key);
        if let Some(c) = group_curve(g)? {
            curves.push(c);
        }
    }
    Ok(Report {
        kind: kind.to_string(),
        groups: reports,
        curves,
    })
}

/// A statistic as `mean ± std` (`mean` alone for one run, `—` for none), times `scale`.
pub(crate) fn cell(s: Option<&Stat>, scale: f64, digits: usize) -> String {
    match s {
        None => "—".into(),
        Some(s) => match s.std {
            Some(sd) => format!("{:.digits$} ± {:.digits$}", s.mean * scale, sd * scale),
            None => format!("{:.digits$}", s.mean * scale),
        },
    }
}

/// The paper's table form: a block of columns per figure, one column per group, one row per
/// specification; cells `mean ± std` across seeds (success in percent).
pub fn markdown(report: &Report) -> String {
    let mut s = String::new();
    let labels: Vec<&str> = report.groups.iter().map(|g| g.label.as_str()).collect();
    let infinite = report
        .groups
        .iter()
        .flat_map(|g| &g.specs)
        .all(|r| r.kind == SpecKind::Infinite);
    let feasibility = report
        .groups
        .iter()
        .flat_map(|g| &g.specs)
        .any(|r| r.success_on_feasible.is_some());
    let blocks: Vec<&str> = if infinite {
        vec![
            "accepting visits (↑)",
            "episodes with a visit and no violation, %",
        ]
    } else if feasibility {
        vec![
            "success, % (↑)",
            "steps on success (↓)",
            "success on feasible, %",
        ]
    } else {
        vec!["success, % (↑)", "steps on success (↓)"]
    };
    let _ = write!(s, "| spec |");
    for b in &blocks {
        for l in &labels {
            let _ = write!(s, " {b}: {l} |");
        }
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "|---|{}", "---|".repeat(blocks.len() * labels.len()));
    let mut names: Vec<&str> = Vec::new();
    for g in &report.groups {
        for r in &g.specs {
            if !names.contains(&r.name.as_str()) {
                names.push(&r.name);
            }
        }
    }
    for name in names {
        let _ = write!(s, "| {name} |");
        let rows: Vec<Option<&SpecRow>> = report
            .groups
            .iter()
            .map(|g| g.specs.iter().find(|r| r.name == name))
            .collect();
        for b in 0..blocks.len() {
            for r in &rows {
                let text = match (infinite, b, r) {
                    (_, _, None) => "—".into(),
                    (true, 0, Some(r)) => cell(Some(&r.accepting_visits), 1.0, 1),
                    (true, _, Some(r)) => cell(Some(&r.success), 100.0, 1),
                    (false, 0, Some(r)) => cell(Some(&r.success), 100.0, 1),
                    (false, 1, Some(r)) => cell(r.steps_on_success.as_ref(), 1.0, 1),
                    (false, _, Some(r)) => cell(r.success_on_feasible.as_ref(), 100.0, 1),
                };
                let _ = write!(s, " {text} |");
            }
        }
        let _ = writeln!(s);
    }
    let _ = write!(s, "| mean |");
    for b in 0..blocks.len() {
        for g in &report.groups {
            let text = match (infinite, b) {
                (false, 0) | (true, 1) => cell(Some(&g.mean_success), 100.0, 1),
                (false, 2) => cell(g.mean_success_on_feasible.as_ref(), 100.0, 1),
                _ => String::new(),
            };
            let _ = write!(s, " {text} |");
        }
    }
    let _ = writeln!(s);
    let _ = writeln!(s);
    for g in &report.groups {
        let _ = writeln!(
            s,
            "{}: {} run(s), {} ({} episodes per specification): {}",
            g.label,
            g.runs.len(),
            g.eval_file,
            g.specs.first().map_or(0, |r| r.episodes),
            g.runs.join(", ")
        );
    }
    s
}

/// Distinct line colours (Tableau's ten).
pub(crate) const COLORS: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

/// Evaluation success against steps, one line per group, the chosen band shaded; beside it
/// the mean episode length where the runs recorded it (the paper's Figure 3).
pub fn plot_curves(curves: &[Curve], band: Band, title: &str, path: &Path) -> Result<(), String> {
    use plotters::prelude::*;
    if curves.is_empty() {
        return Err("no evaluation curves to plot (did the runs evaluate during training?)".into());
    }
    let text = actor::render::fonts_available();
    let with_length = curves.iter().any(|c| c.length.is_some());
    let width = if with_length { 1500 } else { 900 };
    let root = BitMapBackend::new(path, (width, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let max_step = curves
        .iter()
        .flat_map(|c| c.steps.last().copied())
        .max()
        .unwrap_or(1)
        .max(1) as f64;
    let across = match band {
        Band::Ci95 => "mean, 95% CI across seeds",
        Band::Std => "mean ± std across seeds",
        Band::None => "mean across seeds",
    };
    let half_of = |s: &Series| -> Option<Vec<f64>> {
        match band {
            Band::Ci95 => Some(s.ci95.clone()),
            Band::Std => Some(s.std.clone()),
            Band::None => None,
        }
    };
    let panels = if with_length {
        let (left, right) = root.split_horizontally(width * 3 / 5);
        vec![left, right]
    } else {
        vec![root.clone()]
    };
    // Success, then episode length.
    for (p, area) in panels.iter().enumerate() {
        let series: Vec<(usize, &Curve, Series)> = curves
            .iter()
            .enumerate()
            .filter_map(|(i, c)| {
                if p == 0 {
                    Some((
                        i,
                        c,
                        Series {
                            mean: c.mean.clone(),
                            std: c.std.clone(),
                            ci95: c.ci95.clone(),
                        },
                    ))
                } else {
                    c.length.clone().map(|l| (i, c, l))
                }
            })
            .collect();
        let y_max = if p == 0 {
            1.0
        } else {
            series
                .iter()
                .flat_map(|(_, c, s)| {
                    let h = half_of(s).unwrap_or_default();
                    s.mean
                        .iter()
                        .enumerate()
                        .map(move |(k, m)| {
                            m + if c.runs > 1 {
                                h.get(k).copied().unwrap_or(0.0)
                            } else {
                                0.0
                            }
                        })
                        .collect::<Vec<_>>()
                })
                .fold(1.0f64, f64::max)
                * 1.05
        };
        let (caption, y_desc) = if p == 0 {
            (title.to_string(), format!("success ({across})"))
        } else {
            (
                "episode length".to_string(),
                format!("steps per episode ({across})"),
            )
        };
        let mut chart =
            crate::metrics::step_axes(area, &caption, max_step, y_max, Some(&y_desc), text)?;
        for (i, c, s) in &series {
            let (r, g, b) = COLORS[i % COLORS.len()];
            let color = RGBColor(r, g, b);
            if let Some(half) = half_of(s).filter(|_| c.runs > 1) {
                let upper = c.steps.iter().zip(s.mean.iter().zip(&half));
                let lower = upper.clone().rev();
                let area: Vec<(f64, f64)> = upper
                    .map(|(&st, (&m, &h))| (st as f64, (m + h).min(y_max)))
                    .chain(lower.map(|(&st, (&m, &h))| (st as f64, (m - h).max(0.0))))
                    .collect();
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        area,
                        color.mix(0.18).filled(),
                    )))
                    .map_err(|e| e.to_string())?;
            }
            let line = chart
                .draw_series(LineSeries::new(
                    c.steps.iter().zip(&s.mean).map(|(&st, &m)| (st as f64, m)),
                    color.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?;
            if text {
                line.label(format!("{} ({} runs)", c.label, c.runs))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
            }
        }
        if text {
            chart
                .configure_series_labels()
                .position(if p == 0 {
                    SeriesLabelPosition::LowerRight
                } else {
                    SeriesLabelPosition::UpperRight
                })
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| e.to_string())?;
        }
    }
    root.present().map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Student's t density for `df` degrees of freedom; the Gamma ratio by its recurrence
    /// Γ((ν+1)/2)/Γ(ν/2) from ν = 1 (1/√π) and ν = 2 (√π/2).
    fn t_pdf(t: f64, df: usize) -> f64 {
        let pi = std::f64::consts::PI;
        let mut ratio = if df % 2 == 1 {
            1.0 / pi.sqrt()
        } else {
            pi.sqrt() / 2.0
        };
        let mut nu = if df % 2 == 1 { 1 } else { 2 };
        while nu < df {
            // Γ((ν+3)/2)/Γ((ν+2)/2) = Γ((ν+1)/2)/Γ(ν/2) · ((ν+1)/2)/(ν/2)
            ratio *= (nu as f64 + 1.0) / nu as f64;
            nu += 2;
        }
        let nu = df as f64;
        ratio / (nu * pi).sqrt() * (1.0 + t * t / nu).powf(-(nu + 1.0) / 2.0)
    }

    /// P(T ≤ t) by Simpson's rule on [0, t].
    fn t_cdf(t: f64, df: usize) -> f64 {
        let n = 20_000;
        let h = t / n as f64;
        let mut s = t_pdf(0.0, df) + t_pdf(t, df);
        for i in 1..n {
            s += t_pdf(i as f64 * h, df) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        0.5 + s * h / 3.0
    }

    #[test]
    fn t_quantiles_are_the_975th_percentile() {
        for df in (1..=40).chain([50, 60, 80, 120, 500]) {
            let p = t_cdf(t975(df), df);
            assert!(
                (p - 0.975).abs() < 2e-4,
                "df {df}: P(T ≤ {}) = {p}",
                t975(df)
            );
        }
    }

    proptest! {
        /// Mean and sample std against the one-pass (Welford) formulas; order does not matter.
        #[test]
        fn stat_matches_welford(xs in prop::collection::vec(-1e3f64..1e3, 1..40), k in 0usize..40) {
            let s = stat(&xs).unwrap();
            let (mut m, mut m2) = (0.0, 0.0);
            for (i, &x) in xs.iter().enumerate() {
                let d = x - m;
                m += d / (i + 1) as f64;
                m2 += d * (x - m);
            }
            prop_assert!((s.mean - m).abs() < 1e-9);
            prop_assert_eq!(s.n, xs.len());
            match s.std {
                None => prop_assert_eq!(xs.len(), 1),
                Some(sd) => prop_assert!((sd - (m2 / (xs.len() - 1) as f64).sqrt()).abs() < 1e-7),
            }
            let mut rotated = xs.clone();
            rotated.rotate_left(k % xs.len());
            let r = stat(&rotated).unwrap();
            prop_assert!((r.mean - s.mean).abs() < 1e-9);
        }
    }

    #[test]
    fn group_arguments_parse_or_say_why() {
        let g = Group::parse("PlatoLTL (Unseen)=results/a, results/b@unseen@best").unwrap();
        assert_eq!(g.label, "PlatoLTL (Unseen)");
        assert_eq!(
            g.runs,
            vec![PathBuf::from("results/a"), PathBuf::from("results/b")]
        );
        assert!(g.which.unseen && !g.which.deterministic);
        assert_eq!(g.which.weights, "best");
        assert_eq!(
            eval_file_name("finite", &g.which),
            "eval-finite-unseen-best.json"
        );
        assert_eq!(
            eval_file_name("reach_avoid", &Which::default()),
            "eval-reach_avoid.json"
        );
        let mean = Group::parse("A=x@deterministic").unwrap();
        assert_eq!(
            eval_file_name("reach_avoid", &mean.which),
            "eval-reach_avoid-deterministic.json"
        );
        let split = Group::parse("A=x@unseen@split@map").unwrap();
        assert!(split.which.split && split.which.map && split.which.unseen);
        assert_eq!(
            eval_file_name("custom", &split.which),
            "eval-custom-unseen-split-map.json"
        );
        let trained = Group::parse("A=x@unseen@split@map@trained").unwrap();
        assert!(trained.which.trained && !split.which.trained);
        assert_eq!(
            eval_file_name("finite", &trained.which),
            "eval-finite-unseen-split-map-trained.json"
        );
        let file = Which {
            weights: "runs/x/ckpt-40.safetensors".into(),
            ..Which::default()
        };
        assert_eq!(
            eval_file_name("infinite", &file),
            "eval-infinite-ckpt-40.json"
        );
        for bad in ["results/a", "=results/a", "A=", "A=x@seen"] {
            assert!(Group::parse(bad).is_err(), "{bad}");
        }
    }
}

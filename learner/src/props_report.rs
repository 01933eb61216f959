//! `learner report-props`: the number-of-training-propositions ablation (the paper's Appendix
//! "Rate of Convergence over an Increasing Number of Training Propositions"). Each group is one
//! method's RGBZoneEnv runs on `n × n × n` colour grids (`learner train --rgb-grid n`); the
//! report gives its reach-avoid success and episode length against n³ after each budget of
//! environment steps, with PlatoLTL's unseen colours as an `@unseen` group.
//!
//! Like `learner report` it reads only what the runs hold: their in-training evaluations
//! (`metrics.csv`'s `eval_*` columns, written with `--eval-unseen` for the unseen colours).
//! One evaluation is 16 episodes per template, so a budget's figure is the mean of the last
//! `window` evaluations at or before it.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use actor::EnvKind;
use serde::Serialize;

use crate::metrics::Row;
use crate::report::{COLORS, Group, Stat, cell, stat};

/// One grid of one group at one budget: across the group's runs (seeds) on that grid.
#[derive(Clone, Debug, Serialize)]
pub struct PropsPoint {
    /// The grid side n.
    pub grid: usize,
    /// Training propositions, n³.
    pub propositions: usize,
    pub budget: u64,
    pub runs: Vec<String>,
    /// Steps of the evaluations averaged, of the first run (runs of one configuration
    /// evaluate at the same steps).
    pub eval_steps: Vec<u64>,
    pub success: Stat,
    /// `None` where a run's metrics have no episode-length column.
    pub length: Option<Stat>,
}

/// One group's points, by budget then grid.
#[derive(Clone, Debug, Serialize)]
pub struct PropsLine {
    pub label: String,
    pub unseen: bool,
    pub points: Vec<PropsPoint>,
}

impl PropsLine {
    /// The group's label, marked when it is the unseen propositions'.
    pub fn title(&self) -> String {
        if self.unseen {
            format!("{} (unseen)", self.label)
        } else {
            self.label.clone()
        }
    }
}

/// What `learner report-props` prints and writes.
#[derive(Clone, Debug, Serialize)]
pub struct PropsReport {
    pub budgets: Vec<u64>,
    pub window: usize,
    pub lines: Vec<PropsLine>,
}

/// The grid side a run trained on, from its `run.json`: its `rgb_grid`, or the paper's 11 for
/// an RGBZoneEnv run without one; other environments have no colour grid.
pub fn run_grid(run: &Path) -> Result<usize, String> {
    let env = crate::run_dir::run_env(run)?;
    if env != EnvKind::RgbZone {
        return Err(format!(
            "{}: a {env} run; the number-of-propositions ablation is RGBZoneEnv's",
            run.display()
        ));
    }
    Ok(crate::run_dir::run_rgb_grid(run)?.unwrap_or(11))
}

/// A run's evaluation at `budget`: the mean success and episode length of its last `window`
/// evaluations at or before `budget` (on the unseen propositions if `unseen`), and their steps.
/// An error when the run stopped before `budget` or never evaluated by then.
pub fn at_budget(
    rows: &[Row],
    budget: u64,
    window: usize,
    unseen: bool,
) -> Result<(f64, Option<f64>, Vec<u64>), String> {
    let reached = rows.last().map_or(0, |r| r.step);
    if reached < budget {
        return Err(format!(
            "it trained {reached} steps, short of the budget {budget}"
        ));
    }
    let evals: Vec<(u64, f64, Option<f64>)> = rows
        .iter()
        .filter(|r| r.step <= budget)
        .filter_map(|r| {
            if unseen {
                r.eval_success_unseen
                    .map(|e| (r.step, e, r.eval_length_unseen))
            } else {
                r.eval_success.map(|e| (r.step, e, r.eval_length))
            }
        })
        .collect();
    let last = &evals[evals.len().saturating_sub(window.max(1))..];
    if last.is_empty() {
        return Err(format!(
            "no {}evaluation at or before step {budget} (train with --eval-every{})",
            if unseen { "unseen-proposition " } else { "" },
            if unseen { " and --eval-unseen" } else { "" }
        ));
    }
    let n = last.len() as f64;
    let success = last.iter().map(|e| e.1).sum::<f64>() / n;
    let length = last.iter().map(|e| e.2).sum::<Option<f64>>().map(|s| s / n);
    Ok((success, length, last.iter().map(|e| e.0).collect()))
}

/// The report of `groups` at each of `budgets`.
pub fn build(groups: &[Group], budgets: &[u64], window: usize) -> Result<PropsReport, String> {
    if groups.is_empty() {
        return Err("nothing to report: give --group LABEL=DIR,DIR… (one run per grid)".into());
    }
    if budgets.is_empty() {
        return Err("give at least one --budget STEPS".into());
    }
    let mut lines = Vec::new();
    for g in groups {
        if g.which.weights != "latest" || g.which.deterministic {
            return Err(format!(
                "group '{}': the ablation reads in-training evaluations; @best and \
                 @deterministic do not apply (use @unseen or nothing)",
                g.label
            ));
        }
        // Runs by grid, each with its metrics.
        let mut by_grid: BTreeMap<usize, Vec<(&PathBuf, Vec<Row>)>> = BTreeMap::new();
        for run in &g.runs {
            let grid = run_grid(run).map_err(|e| format!("group '{}': {e}", g.label))?;
            let path = run.join("metrics.csv");
            let rows = Row::read_csv(&path)
                .map_err(|e| format!("group '{}': reading {}: {e}", g.label, path.display()))?;
            by_grid.entry(grid).or_default().push((run, rows));
        }
        let mut points = Vec::new();
        for &budget in budgets {
            for (&grid, runs) in &by_grid {
                let mut successes = Vec::new();
                let mut lengths = Vec::new();
                let mut eval_steps = None;
                for (run, rows) in runs {
                    let (s, l, steps) = at_budget(rows, budget, window, g.which.unseen)
                        .map_err(|e| format!("group '{}': {}: {e}", g.label, run.display()))?;
                    successes.push(s);
                    lengths.push(l);
                    eval_steps.get_or_insert(steps);
                }
                let lengths: Option<Vec<f64>> = lengths.into_iter().collect();
                points.push(PropsPoint {
                    grid,
                    propositions: grid.pow(3),
                    budget,
                    runs: runs.iter().map(|(r, _)| r.display().to_string()).collect(),
                    eval_steps: eval_steps.unwrap_or_default(),
                    success: stat(&successes).ok_or("no runs")?,
                    length: lengths.as_deref().and_then(stat),
                });
            }
        }
        lines.push(PropsLine {
            label: g.label.clone(),
            unseen: g.which.unseen,
            points,
        });
    }
    Ok(PropsReport {
        budgets: budgets.to_vec(),
        window,
        lines,
    })
}

fn millions(steps: u64) -> String {
    format!("{}M", steps as f64 / 1e6)
}

/// One table per budget: a row per grid, success and episode length per group.
pub fn markdown(rep: &PropsReport) -> String {
    let mut grids: Vec<usize> = rep
        .lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.grid))
        .collect();
    grids.sort_unstable();
    grids.dedup();
    let mut s = String::new();
    for &budget in &rep.budgets {
        let _ = writeln!(
            s,
            "After {} steps (mean of the last {} reach-avoid evaluations at or before it):\n",
            millions(budget),
            rep.window
        );
        s.push_str("| grid | propositions |");
        for l in &rep.lines {
            let _ = write!(s, " success, % (↑): {} |", l.title());
        }
        for l in &rep.lines {
            let _ = write!(s, " episode length (↓): {} |", l.title());
        }
        s.push_str("\n|---|---|");
        s.push_str(&"---|".repeat(2 * rep.lines.len()));
        s.push('\n');
        for &grid in &grids {
            let _ = write!(s, "| {grid}³ | {} |", grid.pow(3));
            let point = |l: &PropsLine| {
                l.points
                    .iter()
                    .find(|p| p.grid == grid && p.budget == budget)
                    .cloned()
            };
            for l in &rep.lines {
                let _ = write!(
                    s,
                    " {} |",
                    cell(point(l).as_ref().map(|p| &p.success), 100.0, 1)
                );
            }
            for l in &rep.lines {
                let p = point(l);
                let _ = write!(
                    s,
                    " {} |",
                    cell(p.as_ref().and_then(|p| p.length.as_ref()), 1.0, 1)
                );
            }
            s.push('\n');
        }
        s.push('\n');
    }
    for l in &rep.lines {
        let runs: Vec<&str> = l
            .points
            .iter()
            .filter(|p| Some(&p.budget) == rep.budgets.first())
            .flat_map(|p| p.runs.iter().map(String::as_str))
            .collect();
        let _ = writeln!(s, "- {}: {}", l.title(), runs.join(", "));
    }
    s
}

/// Success (top) and episode length (bottom) against the number of training propositions on a
/// log axis, one column per budget, one line per group (`@unseen` groups dashed, in the colour
/// of the group with the same label), and one legend for all panels in a strip below them, so
/// no legend hides a line.
pub fn plot(rep: &PropsReport, path: &Path) -> Result<(), String> {
    use plotters::prelude::*;
    // The axes' ranges, in one pass over every point.
    let (mut min_props, mut max_props, mut max_len) = (usize::MAX, 0usize, 1.0f64);
    for p in rep.lines.iter().flat_map(|l| &l.points) {
        min_props = min_props.min(p.propositions);
        max_props = max_props.max(p.propositions);
        if let Some(s) = &p.length {
            max_len = max_len.max(s.mean);
        }
    }
    if max_props == 0 {
        return Err("no points to plot".into());
    }
    let (min_props, max_props, max_len) = (min_props as f64, max_props as f64, max_len * 1.1);
    // One colour per label, so a method's unseen line is its training line's, dashed.
    let mut labels: Vec<&str> = Vec::new();
    for l in &rep.lines {
        if !labels.contains(&l.label.as_str()) {
            labels.push(&l.label);
        }
    }
    let color_of = |l: &PropsLine| {
        let i = labels.iter().position(|&m| m == l.label).unwrap_or(0);
        let (r, g, b) = COLORS[i % COLORS.len()];
        RGBColor(r, g, b)
    };
    let text = actor::render::fonts_available();
    let cols = rep.budgets.len();
    let width = 560 * cols as u32;
    let per_row = (width as usize / LEGEND_ENTRY_WIDTH).max(1);
    let legend_rows = if text {
        rep.lines.len().div_ceil(per_row) as u32
    } else {
        0
    };
    let legend_height = if legend_rows > 0 {
        16 + 24 * legend_rows
    } else {
        0
    };
    let root = BitMapBackend::new(path, (width, 900 + legend_height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (panels, legend) = root.split_vertically(900);
    let areas = panels.split_evenly((2, cols));
    for (k, area) in areas.iter().enumerate() {
        let (row, col) = (k / cols, k % cols);
        let budget = rep.budgets[col];
        let (caption, y_desc, y_max) = if row == 0 {
            (
                format!("reach-avoid success after {} steps", millions(budget)),
                "success",
                1.0,
            )
        } else {
            (
                format!("episode length after {} steps", millions(budget)),
                "steps per episode",
                max_len,
            )
        };
        let mut builder = ChartBuilder::on(area);
        builder.margin(12);
        if text {
            builder
                .caption(caption, ("sans-serif", 20))
                .x_label_area_size(40)
                .y_label_area_size(55);
        }
        let mut chart = builder
            .build_cartesian_2d(
                ((min_props * 0.8)..(max_props * 1.25)).log_scale(),
                0f64..y_max,
            )
            .map_err(|e| e.to_string())?;
        if text {
            chart
                .configure_mesh()
                .x_desc("training propositions (n³, log scale)")
                .y_desc(y_desc)
                .x_label_formatter(&|x| format!("{x:.0}"))
                .y_label_formatter(&|y| {
                    if row == 0 {
                        format!("{y:.1}")
                    } else {
                        format!("{y:.0}")
                    }
                })
                .draw()
                .map_err(|e| e.to_string())?;
        }
        for l in &rep.lines {
            let color = color_of(l);
            let pts: Vec<(f64, f64)> = l
                .points
                .iter()
                .filter(|p| p.budget == budget)
                .filter_map(|p| {
                    let y = if row == 0 {
                        Some(p.success.mean)
                    } else {
                        p.length.map(|s| s.mean)
                    };
                    y.map(|y| (p.propositions as f64, y))
                })
                .collect();
            let style = color.stroke_width(2);
            if l.unseen {
                chart
                    .draw_series(DashedLineSeries::new(pts.clone(), 8, 5, style))
                    .map_err(|e| e.to_string())?;
            } else {
                chart
                    .draw_series(LineSeries::new(pts.clone(), style))
                    .map_err(|e| e.to_string())?;
            }
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))
                .map_err(|e| e.to_string())?;
        }
    }
    if legend_rows > 0 {
        for (i, l) in rep.lines.iter().enumerate() {
            let color = color_of(l);
            let x = 70 + (i % per_row * LEGEND_ENTRY_WIDTH) as i32;
            let y = 16 + (i / per_row * 24) as i32;
            // The sample is dashed like the line it names (8 on, 5 off, as DashedLineSeries).
            let segments: &[(i32, i32)] = if l.unseen {
                &[(0, 8), (13, 21), (26, 34)]
            } else {
                &[(0, 34)]
            };
            for &(a, b) in segments {
                legend
                    .draw(&PathElement::new(
                        vec![(x + a, y), (x + b, y)],
                        color.stroke_width(2),
                    ))
                    .map_err(|e| e.to_string())?;
            }
            legend
                .draw(&Circle::new((x + 17, y), 4, color.filled()))
                .map_err(|e| e.to_string())?;
            legend
                .draw(&Text::new(
                    l.title(),
                    (x + 44, y - 8),
                    ("sans-serif", 16).into_font().color(&BLACK),
                ))
                .map_err(|e| e.to_string())?;
        }
    }
    root.present().map_err(|e| e.to_string())
}

/// The legend strip's width per entry, in pixels.
const LEGEND_ENTRY_WIDTH: usize = 260;

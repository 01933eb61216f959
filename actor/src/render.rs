//! Trajectory pictures (PNG, plotters' bitmap backend), like the paper's Appendix
//! "Trajectory Visualizations".
//!
//! - RGBZoneEnv: the plane with its zones as discs in their colours, the agent's path (blue,
//!   start dot, end cross) and the task's goals labelled on their zones;
//! - XYZEnv: two projections (x–y and x–z) with the task's positions as circles of radius d;
//! - XYXYEnv: both points' paths (blue, orange) and the task's positions as circles;
//! - FalloutWorld: the radiation field as a white→red heat map, hatched where the task's
//!   `rad` instances hold, goal cells lettered, and the path through cell centres.
//!
//! Reach propositions are drawn green, avoid ones red (formula tasks: orange). Labels are the
//! placeholder names of a formula task (`loc0`) or letters `A, B, …` with a legend.
//!
//! Text needs a TrueType font, read at run time from `PLATOLTL_FONT` or the usual system
//! locations (DejaVu Sans, Liberation Sans, any `.ttf` under `/usr/share/fonts`). Without one
//! the picture is drawn without text, and a warning says so.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use proto::{BoolFormula, Proposition};

use crate::env::fallout::{CELLS, SIDE, cell_xy, loc_cell, rad_tol};
use crate::env::{AnyEnv, Env, EnvKind, RawState};
use crate::random_episodes::EpisodeTrace;
use crate::tasks::{Status, Tracker};

/// A drawing failure.
#[derive(Debug, thiserror::Error)]
#[error("rendering failed: {0}")]
pub struct RenderError(pub String);

fn err<E: std::fmt::Display>(e: E) -> RenderError {
    RenderError(e.to_string())
}

/// Registers a system TrueType font with plotters, once. Returns whether text can be drawn.
pub fn fonts_available() -> bool {
    static OK: OnceLock<bool> = OnceLock::new();
    *OK.get_or_init(|| {
        let mut candidates: Vec<PathBuf> = Vec::new();
        if let Ok(p) = std::env::var("PLATOLTL_FONT") {
            candidates.push(p.into());
        }
        for p in [
            "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/TTF/DejaVuSans.ttf",
            "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
            "/usr/share/fonts/liberation/LiberationSans-Regular.ttf",
            "/System/Library/Fonts/Supplemental/Arial.ttf",
        ] {
            candidates.push(p.into());
        }
        candidates.extend(find_ttf(Path::new("/usr/share/fonts"), 4));
        for path in candidates {
            let Ok(bytes) = std::fs::read(&path) else {
                continue;
            };
            // plotters keeps fonts for the life of the process.
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                tracing::debug!("render font: {}", path.display());
                return true;
            }
        }
        tracing::warn!("no TrueType font found (set PLATOLTL_FONT); pictures will have no text");
        false
    })
}

fn find_ttf(dir: &Path, depth: usize) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(rd) = std::fs::read_dir(dir) else {
        return out;
    };
    let mut entries: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() && depth > 0 {
            out.extend(find_ttf(&p, depth - 1));
        } else if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("ttf")) {
            out.push(p);
        }
    }
    out
}

/// How a proposition is drawn.
#[derive(Clone, Debug)]
struct Goal {
    prop: Proposition,
    label: String,
    colour: RGBColor,
}

const REACH: RGBColor = RGBColor(0, 150, 60);
const AVOID: RGBColor = RGBColor(210, 30, 30);
const NEUTRAL: RGBColor = RGBColor(230, 120, 0);
const PATH: RGBColor = RGBColor(30, 90, 220);
const PATH2: RGBColor = RGBColor(240, 150, 0);

fn goals(trace: &EpisodeTrace) -> Vec<Goal> {
    let props = trace.task.propositions();
    let (reach, avoid): (Vec<Proposition>, Vec<Proposition>) = match &trace.task.tracker {
        Tracker::Sequence(s) => {
            let mut r = Vec::new();
            for st in &s.spec().sequence.steps {
                collect_positive(&st.reach, &mut r);
            }
            let a = props.iter().filter(|p| !r.contains(p)).cloned().collect();
            (r, a)
        }
        Tracker::Ltl(_) => (Vec::new(), Vec::new()),
    };
    let mut letter = 0u8;
    props
        .iter()
        .map(|p| {
            let label = trace
                .names
                .iter()
                .find(|(q, _)| q == p)
                .map(|(_, n)| n.clone())
                .unwrap_or_else(|| {
                    let l = format!("{}", (b'A' + letter % 26) as char);
                    letter += 1;
                    l
                });
            let colour = if reach.contains(p) {
                REACH
            } else if avoid.contains(p) {
                AVOID
            } else {
                NEUTRAL
            };
            Goal {
                prop: p.clone(),
                label,
                colour,
            }
        })
        .collect()
}

/// Propositions occurring positively (under an even number of negations).
fn collect_positive(f: &BoolFormula, out: &mut Vec<Proposition>) {
    fn go(f: &BoolFormula, neg: bool, out: &mut Vec<Proposition>) {
        match f {
            BoolFormula::Prop(p) if !neg && !out.contains(p) => out.push(p.clone()),
            BoolFormula::Not(g) => go(g, !neg, out),
            BoolFormula::And(xs) | BoolFormula::Or(xs) => xs.iter().for_each(|x| go(x, neg, out)),
            _ => {}
        }
    }
    go(f, false, out)
}

fn status_text(s: Status) -> &'static str {
    match s {
        Status::Running => "step limit",
        Status::Success => "success",
        Status::Violation => "violation",
        Status::Invalid => "invalid",
    }
}

fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split(' ') {
        let cur = lines.last_mut().map_or(0, |l| l.len());
        if cur > 0 && cur + word.len() + 1 > width {
            lines.push(String::new());
        }
        if let Some(l) = lines.last_mut() {
            if !l.is_empty() {
                l.push(' ');
            }
            l.push_str(word);
        }
    }
    lines.truncate(3);
    lines
}

fn font(size: u32) -> TextStyle<'static> {
    ("sans-serif", size).into_font().color(&BLACK)
}

/// Draws `trace` to a PNG at `out`.
pub fn render(trace: &EpisodeTrace, out: &Path) -> Result<(), RenderError> {
    let text = fonts_available();
    let kind = trace.start.kind();
    let (w, h) = match kind {
        EnvKind::Xyz => (1240, 760),
        _ => (760, 820),
    };
    let root = BitMapBackend::new(out, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (header, rest) = root.split_vertically(80);
    let (body, footer) = rest.split_vertically(h - 80 - 60);
    let gs = goals(trace);
    if text {
        let title = format!(
            "{}: {} after {} steps (return {})",
            kind.name(),
            status_text(trace.status),
            trace.states.len() - 1,
            trace.ret
        );
        header
            .draw(&Text::new(title, (12, 8), font(22)))
            .map_err(err)?;
        for (i, line) in wrap(&trace.task.describe(), (w as usize) / 9)
            .iter()
            .enumerate()
        {
            header
                .draw(&Text::new(line.clone(), (12, 36 + 16 * i as i32), font(14)))
                .map_err(err)?;
        }
        let legend: Vec<String> = gs
            .iter()
            .map(|g| format!("{} = {}", g.label, g.prop))
            .collect();
        for (i, line) in wrap(&legend.join("   "), (w as usize) / 8)
            .iter()
            .enumerate()
        {
            footer
                .draw(&Text::new(line.clone(), (12, 6 + 16 * i as i32), font(14)))
                .map_err(err)?;
        }
    }
    match &trace.start {
        AnyEnv::RgbZone(e) => draw_rgb(&body, e, trace, &gs, text)?,
        AnyEnv::Xyz(_) => {
            let (left, right) = body.split_horizontally(w / 2);
            draw_points(&left, trace, &gs, text, (0, 1), "x", "y")?;
            draw_points(&right, trace, &gs, text, (0, 2), "x", "z")?;
        }
        AnyEnv::Xyxy(_) => draw_points(&body, trace, &gs, text, (0, 1), "x", "y")?,
        AnyEnv::Fallout(world) => draw_fallout(&body, world.radiation(), trace, &gs, text)?,
    }
    root.present().map_err(err)?;
    Ok(())
}

type Chart<'a> = ChartContext<
    'a,
    BitMapBackend<'a>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn square_chart<'a>(
    area: &DrawingArea<BitMapBackend<'a>, Shift>,
    lo: f64,
    hi: f64,
    text: bool,
    xl: &str,
    yl: &str,
) -> Result<Chart<'a>, RenderError> {
    // Keep the plot square whatever the area's aspect.
    let (aw, ah) = area.dim_in_pixel();
    let side = aw.min(ah);
    let area = area.margin(
        (ah - side) / 2 + 4,
        (ah - side) / 2 + 4,
        (aw - side) / 2 + 4,
        (aw - side) / 2 + 4,
    );
    let mut b = ChartBuilder::on(&area);
    if text {
        b.x_label_area_size(34).y_label_area_size(48);
    }
    let mut chart = b.build_cartesian_2d(lo..hi, lo..hi).map_err(err)?;
    if text {
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(xl)
            .y_desc(yl)
            .label_style(font(13))
            .draw()
            .map_err(err)?;
    } else {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(lo, lo), (hi, hi)],
                BLACK.stroke_width(1),
            )))
            .map_err(err)?;
    }
    Ok(chart)
}

fn disc(c: (f64, f64), r: f64) -> Vec<(f64, f64)> {
    (0..64)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 64.0;
            (c.0 + r * a.cos(), c.1 + r * a.sin())
        })
        .collect()
}

fn ring(
    chart: &mut Chart<'_>,
    c: (f64, f64),
    r: f64,
    style: ShapeStyle,
) -> Result<(), RenderError> {
    let mut pts = disc(c, r);
    pts.push(pts[0]);
    chart
        .draw_series(std::iter::once(PathElement::new(pts, style)))
        .map_err(err)?;
    Ok(())
}

fn path_markers(
    chart: &mut Chart<'_>,
    pts: &[(f64, f64)],
    colour: RGBColor,
) -> Result<(), RenderError> {
    // Separate segments: plotters' thick polylines spike at sharp joins, and the random
    // walks are all sharp joins. Repeated points (standing still) are dropped.
    let mut dedup: Vec<(f64, f64)> = Vec::with_capacity(pts.len());
    for &p in pts {
        if dedup.last() != Some(&p) {
            dedup.push(p);
        }
    }
    chart
        .draw_series(
            dedup
                .windows(2)
                .map(|w| PathElement::new(vec![w[0], w[1]], colour.stroke_width(2))),
        )
        .map_err(err)?;
    if let (Some(&s), Some(&e)) = (pts.first(), pts.last()) {
        chart
            .draw_series(std::iter::once(Circle::new(s, 6, colour.filled())))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Cross::new(e, 7, colour.stroke_width(3))))
            .map_err(err)?;
    }
    Ok(())
}

fn label(chart: &mut Chart<'_>, at: (f64, f64), s: &str, size: u32) -> Result<(), RenderError> {
    chart
        .draw_series(std::iter::once(Text::new(s.to_string(), at, font(size))))
        .map_err(err)?;
    Ok(())
}

fn draw_rgb(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    e: &crate::env::RgbZoneEnv,
    trace: &EpisodeTrace,
    gs: &[Goal],
    text: bool,
) -> Result<(), RenderError> {
    let h = e.config().half_extent;
    let r = e.config().zone_radius;
    let mut chart = square_chart(area, -h, h, text, "x", "y")?;
    for z in 0..crate::env::rgb_zone::ZONES {
        let c = e.centres()[z];
        let col = e.zone_colour(z);
        let rgb = RGBColor(
            (col[0] * 255.0).round() as u8,
            (col[1] * 255.0).round() as u8,
            (col[2] * 255.0).round() as u8,
        );
        chart
            .draw_series(std::iter::once(Polygon::new(
                disc((c.x, c.y), r),
                rgb.filled(),
            )))
            .map_err(err)?;
        ring(&mut chart, (c.x, c.y), r, BLACK.stroke_width(1))?;
        for g in gs {
            let crate::env::Probe::Zones(mask) = e.compile(&g.prop) else {
                continue;
            };
            if mask & (1 << z) != 0 {
                ring(&mut chart, (c.x, c.y), r + 0.06, g.colour.stroke_width(3))?;
                if text {
                    label(&mut chart, (c.x + r + 0.05, c.y + r + 0.05), &g.label, 18)?;
                }
            }
        }
    }
    let pts: Vec<(f64, f64)> = trace
        .states
        .iter()
        .filter_map(|s| match s {
            RawState::RgbZone { agent, .. } => Some((agent[0], agent[1])),
            _ => None,
        })
        .collect();
    path_markers(&mut chart, &pts, PATH)?;
    Ok(())
}

fn draw_points(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    trace: &EpisodeTrace,
    gs: &[Goal],
    text: bool,
    axes: (usize, usize),
    xl: &str,
    yl: &str,
) -> Result<(), RenderError> {
    let mut chart = square_chart(area, -1.0, 1.0, text, xl, yl)?;
    let radius = match &trace.start {
        AnyEnv::Xyz(e) => e.config().radius,
        AnyEnv::Xyxy(e) => e.config().radius,
        _ => 0.2,
    };
    for g in gs {
        let p = &g.prop.params;
        if p.len() <= axes.1 {
            continue;
        }
        let c = (p[axes.0], p[axes.1]);
        let fill = RGBColor(g.colour.0, g.colour.1, g.colour.2).mix(0.18);
        chart
            .draw_series(std::iter::once(Polygon::new(
                disc(c, radius),
                fill.filled(),
            )))
            .map_err(err)?;
        ring(&mut chart, c, radius, g.colour.stroke_width(2))?;
        if text {
            label(
                &mut chart,
                (c.0 + radius * 0.75, c.1 + radius * 0.75),
                &g.label,
                16,
            )?;
        }
    }
    let mut paths: Vec<Vec<(f64, f64)>> = vec![Vec::new(), Vec::new()];
    for s in &trace.states {
        match s {
            RawState::Xyz { position } => paths[0].push((position[axes.0], position[axes.1])),
            RawState::Xyxy { points } => {
                paths[0].push((points[0][0], points[0][1]));
                paths[1].push((points[1][0], points[1][1]));
            }
            _ => {}
        }
    }
    path_markers(&mut chart, &paths[0], PATH)?;
    if !paths[1].is_empty() {
        path_markers(&mut chart, &paths[1], PATH2)?;
    }
    Ok(())
}

fn draw_fallout(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    rad: &[f32; CELLS],
    trace: &EpisodeTrace,
    gs: &[Goal],
    text: bool,
) -> Result<(), RenderError> {
    let n = SIDE as f64;
    let mut chart = square_chart(area, -0.5, n - 0.5, text, "x", "y")?;
    let tols: Vec<f64> = gs.iter().filter_map(|g| rad_tol(&g.prop)).collect();
    for (c, &v) in rad.iter().enumerate() {
        let (x, y) = cell_xy(c);
        let (x, y) = (x as f64, y as f64);
        let fade = (255.0 * (1.0 - f64::from(v))).round() as u8;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)],
                RGBColor(255, fade, fade).filled(),
            )))
            .map_err(err)?;
        // Hatching where a rad instance of the task holds.
        if tols.iter().any(|&t| f64::from(v) > t as f32 as f64) {
            let segments = [
                [(x - 0.5, y), (x, y + 0.5)],
                [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)],
                [(x, y - 0.5), (x + 0.5, y)],
            ];
            for seg in segments {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        seg.to_vec(),
                        RGBColor(90, 0, 0).stroke_width(1),
                    )))
                    .map_err(err)?;
            }
        }
    }
    for g in gs {
        let Some(c) = loc_cell(&g.prop) else { continue };
        let (x, y) = cell_xy(c);
        let (x, y) = (x as f64, y as f64);
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x - 0.45, y - 0.45), (x + 0.45, y + 0.45)],
                g.colour.stroke_width(3),
            )))
            .map_err(err)?;
        if text {
            label(&mut chart, (x - 0.3, y + 0.35), &g.label, 18)?;
        }
    }
    let pts: Vec<(f64, f64)> = trace
        .states
        .iter()
        .filter_map(|s| match s {
            RawState::Fallout { cell, .. } => Some((f64::from(cell[0]), f64::from(cell[1]))),
            _ => None,
        })
        .collect();
    path_markers(&mut chart, &pts, PATH)?;
    Ok(())
}

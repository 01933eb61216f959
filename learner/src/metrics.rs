//! Training metrics: one CSV row per update, the same scalars as TensorBoard events, and a PNG
//! of the learning curves.
//!
//! The TensorBoard writer emits the `events.out.tfevents.*` record format directly: each
//! record is `len (u64) · masked-crc32c(len) · Event protobuf · masked-crc32c(data)`, each
//! Event a wall time, a step and a Summary of `(tag, simple_value)` pairs.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use serde::{Deserialize, Serialize};

/// One update's worth of metrics.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub update: u64,
    pub step: u64,
    pub seconds: f64,
    pub steps_per_second: f64,
    pub episodes: usize,
    /// Success rate of the episodes that finished during this update.
    pub success_rate: f64,
    pub mean_return: f64,
    pub mean_length: f64,
    /// Curriculum stage (1-based), the lowest over actors.
    pub stage: usize,
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    pub approx_kl: f64,
    pub clip_fraction: f64,
    pub grad_norm: f64,
    pub explained_variance: f64,
    /// Success on the environment's reach-avoid templates, when evaluated this update.
    pub eval_success: Option<f64>,
    /// Mean episode length of that evaluation.
    pub eval_length: Option<f64>,
    /// The same two on the unseen propositions (`--eval-unseen`).
    pub eval_success_unseen: Option<f64>,
    pub eval_length_unseen: Option<f64>,
    /// Fraction of the update's transitions on which the ε-action was allowed (`None` in
    /// rows from before the column).
    pub eps_allowed: Option<f64>,
    /// Fraction of those on which the policy took it (`None` where none was allowed).
    pub eps_taken: Option<f64>,
}

impl Row {
    const HEADER: &'static str = "update,step,seconds,steps_per_second,episodes,success_rate,mean_return,mean_length,stage,policy_loss,value_loss,entropy,approx_kl,clip_fraction,grad_norm,explained_variance,eval_success,eval_length,eval_success_unseen,eval_length_unseen,eps_allowed,eps_taken";

    fn csv(&self) -> String {
        format!(
            "{},{},{:.3},{:.1},{},{:.4},{:.4},{:.2},{},{:.5},{:.5},{:.5},{:.5},{:.4},{:.4},{:.4},{},{},{},{},{},{}",
            self.update,
            self.step,
            self.seconds,
            self.steps_per_second,
            self.episodes,
            self.success_rate,
            self.mean_return,
            self.mean_length,
            self.stage,
            self.policy_loss,
            self.value_loss,
            self.entropy,
            self.approx_kl,
            self.clip_fraction,
            self.grad_norm,
            self.explained_variance,
            opt(self.eval_success, 4),
            opt(self.eval_length, 2),
            opt(self.eval_success_unseen, 4),
            opt(self.eval_length_unseen, 2),
            opt(self.eps_allowed, 5),
            opt(self.eps_taken, 5),
        )
    }

    fn scalars(&self) -> Vec<(&'static str, f32)> {
        let mut s = vec![
            ("train/success_rate", self.success_rate as f32),
            ("train/mean_return", self.mean_return as f32),
            ("train/mean_length", self.mean_length as f32),
            ("train/stage", self.stage as f32),
            ("perf/steps_per_second", self.steps_per_second as f32),
            ("loss/policy", self.policy_loss as f32),
            ("loss/value", self.value_loss as f32),
            ("loss/entropy", self.entropy as f32),
            ("loss/approx_kl", self.approx_kl as f32),
            ("loss/clip_fraction", self.clip_fraction as f32),
            ("loss/grad_norm", self.grad_norm as f32),
            ("loss/explained_variance", self.explained_variance as f32),
        ];
        let evals = [
            ("eval/reach_avoid_success", self.eval_success),
            ("eval/reach_avoid_length", self.eval_length),
            ("eval/reach_avoid_success_unseen", self.eval_success_unseen),
            ("eval/reach_avoid_length_unseen", self.eval_length_unseen),
            ("train/eps_allowed", self.eps_allowed),
            ("train/eps_taken", self.eps_taken),
        ];
        for (name, v) in evals {
            if let Some(v) = v {
                s.push((name, v as f32));
            }
        }
        s
    }

    /// Reads a metrics CSV back.
    pub fn read_csv(path: &Path) -> std::io::Result<Vec<Row>> {
        let text = std::fs::read_to_string(path)?;
        let mut rows = Vec::new();
        for line in text.lines().skip(1) {
            let f: Vec<&str> = line.split(',').collect();
            if f.len() < 17 {
                continue;
            }
            let num = |i: usize| f[i].parse::<f64>().unwrap_or(0.0);
            rows.push(Row {
                update: num(0) as u64,
                step: num(1) as u64,
                seconds: num(2),
                steps_per_second: num(3),
                episodes: num(4) as usize,
                success_rate: num(5),
                mean_return: num(6),
                mean_length: num(7),
                stage: num(8) as usize,
                policy_loss: num(9),
                value_loss: num(10),
                entropy: num(11),
                approx_kl: num(12),
                clip_fraction: num(13),
                grad_norm: num(14),
                explained_variance: num(15),
                eval_success: f[16].parse().ok(),
                // Runs from before these columns have 17.
                eval_length: f.get(17).and_then(|v| v.parse().ok()),
                eval_success_unseen: f.get(18).and_then(|v| v.parse().ok()),
                eval_length_unseen: f.get(19).and_then(|v| v.parse().ok()),
                // And before these, 20.
                eps_allowed: f.get(20).and_then(|v| v.parse().ok()),
                eps_taken: f.get(21).and_then(|v| v.parse().ok()),
            });
        }
        Ok(rows)
    }
}

/// An optional figure with `digits` decimals, empty when absent.
fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or(String::new(), |v| format!("{v:.digits$}"))
}

fn masked_crc(data: &[u8]) -> u32 {
    let crc = crc32c::crc32c(data);
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

fn varint(mut v: u64, out: &mut Vec<u8>) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn event(wall_time: f64, step: i64, body: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
    let mut e = Vec::new();
    e.push(0x09); // field 1, fixed64: wall_time
    e.extend_from_slice(&wall_time.to_le_bytes());
    e.push(0x10); // field 2, varint: step
    varint(step as u64, &mut e);
    body(&mut e);
    e
}

/// Writes TensorBoard scalar events.
pub struct EventWriter {
    out: BufWriter<File>,
}

impl EventWriter {
    pub fn create(dir: &Path) -> std::io::Result<Self> {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0);
        let file = File::create(dir.join(format!("events.out.tfevents.{now}.platoltl")))?;
        let mut w = EventWriter {
            out: BufWriter::new(file),
        };
        let first = event(now as f64, 0, |e| {
            let v = b"brain.Event:2";
            e.push(0x1a); // field 3, bytes: file_version
            varint(v.len() as u64, e);
            e.extend_from_slice(v);
        });
        w.record(&first)?;
        Ok(w)
    }

    /// Continues an event file after its last record at or before `step`, dropping the rest.
    pub fn resume(file: &Path, step: u64) -> std::io::Result<Self> {
        let bytes = std::fs::read(file)?;
        let keep = records_up_to(&bytes, step);
        let f = std::fs::OpenOptions::new().write(true).open(file)?;
        f.set_len(keep as u64)?;
        drop(f);
        let out = std::fs::OpenOptions::new().append(true).open(file)?;
        Ok(EventWriter {
            out: BufWriter::new(out),
        })
    }

    fn record(&mut self, data: &[u8]) -> std::io::Result<()> {
        let len = (data.len() as u64).to_le_bytes();
        self.out.write_all(&len)?;
        self.out.write_all(&masked_crc(&len).to_le_bytes())?;
        self.out.write_all(data)?;
        self.out.write_all(&masked_crc(data).to_le_bytes())
    }

    /// One event holding several scalars at `step`.
    pub fn scalars(&mut self, step: i64, values: &[(&str, f32)]) -> std::io::Result<()> {
        let wall = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs_f64())
            .unwrap_or(0.0);
        let data = event(wall, step, |e| {
            let mut summary = Vec::new();
            for (tag, v) in values {
                let mut value = Vec::new();
                value.push(0x0a); // field 1, bytes: tag
                varint(tag.len() as u64, &mut value);
                value.extend_from_slice(tag.as_bytes());
                value.push(0x15); // field 2, fixed32: simple_value
                value.extend_from_slice(&v.to_le_bytes());
                summary.push(0x0a); // Summary field 1: value
                varint(value.len() as u64, &mut summary);
                summary.extend(value);
            }
            e.push(0x2a); // field 5, bytes: summary
            varint(summary.len() as u64, e);
            e.extend(summary);
        });
        self.record(&data)?;
        self.out.flush()
    }
}

/// Where a resumed run continues: its checkpoint's update and environment step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ResumePoint {
    pub update: u64,
    pub step: u64,
}

/// The run's TensorBoard event file: the first `events.out.tfevents.*.platoltl` by name.
fn event_file(dir: &Path) -> Option<std::path::PathBuf> {
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("events.out.tfevents.") && n.ends_with(".platoltl"))
        })
        .collect();
    files.sort();
    files.into_iter().next()
}

/// The byte length of the records of `bytes` up to the last whose step is at most `step`: a
/// record that fails its checksums, is cut short (a crash mid-write) or lies beyond `step`
/// ends the kept prefix. The file-version record (step 0) is always kept.
fn records_up_to(bytes: &[u8], step: u64) -> usize {
    let mut i = 0usize;
    while let Some(header) = bytes.get(i..i + 12) {
        let (len_bytes, crc) = header.split_at(8);
        let len = u64::from_le_bytes(len_bytes.try_into().unwrap_or([0xff; 8]));
        if u32::from_le_bytes(crc.try_into().unwrap_or([0; 4])) != masked_crc(len_bytes) {
            break;
        }
        let Some(end) = usize::try_from(len)
            .ok()
            .and_then(|l| (i + 12).checked_add(l))
            .filter(|&e| e + 4 <= bytes.len())
        else {
            break;
        };
        let data = &bytes[i + 12..end];
        if u32::from_le_bytes(bytes[end..end + 4].try_into().unwrap_or([0; 4])) != masked_crc(data)
        {
            break;
        }
        if event_step(data).is_none_or(|s| s > step) {
            break;
        }
        i = end + 4;
    }
    i
}

/// The step of an Event as [`event`] writes it: wall time (field 1, fixed64), then the step
/// (field 2, varint).
fn event_step(data: &[u8]) -> Option<u64> {
    if data.first() != Some(&0x09) || data.get(9) != Some(&0x10) {
        return None;
    }
    let mut v = 0u64;
    for (k, &b) in data.get(10..)?.iter().take(10).enumerate() {
        v |= u64::from(b & 0x7f) << (7 * k);
        if b & 0x80 == 0 {
            return Some(v);
        }
    }
    None
}

/// CSV + TensorBoard + in-memory history.
pub struct MetricsLog {
    csv: BufWriter<File>,
    tb: EventWriter,
    pub history: Vec<Row>,
}

impl MetricsLog {
    /// Opens `dir/metrics.csv` and the TensorBoard event file: new ones, or on resume the run's
    /// own, cut back to the checkpoint. Updates logged after it (a crash loses them, and the
    /// resumed run does them again) are dropped from both, so neither repeats an update.
    pub fn open(dir: &Path, resume: Option<ResumePoint>) -> std::io::Result<Self> {
        let path = dir.join("metrics.csv");
        let history = match resume {
            Some(at) if path.exists() => {
                let mut rows = Row::read_csv(&path)?;
                rows.retain(|r| r.update <= at.update);
                rows
            }
            _ => Vec::new(),
        };
        // The kept rows go to a new file that replaces the old, so a crash now loses nothing.
        let tmp = dir.join("metrics.csv.tmp");
        {
            let mut w = BufWriter::new(File::create(&tmp)?);
            writeln!(w, "{}", Row::HEADER)?;
            for r in &history {
                writeln!(w, "{}", r.csv())?;
            }
            w.flush()?;
        }
        std::fs::rename(&tmp, &path)?;
        let csv = BufWriter::new(std::fs::OpenOptions::new().append(true).open(&path)?);
        let tb = match (resume, event_file(dir)) {
            (Some(at), Some(file)) => EventWriter::resume(&file, at.step)?,
            _ => EventWriter::create(dir)?,
        };
        Ok(MetricsLog { csv, tb, history })
    }

    pub fn push(&mut self, row: Row) -> std::io::Result<()> {
        writeln!(self.csv, "{}", row.csv())?;
        self.csv.flush()?;
        self.tb.scalars(row.step as i64, &row.scalars())?;
        self.history.push(row);
        Ok(())
    }
}

/// A chart of a figure in `[0, y_max]` against environment steps up to `max_step`, with its
/// caption, axis descriptions and mesh when fonts are available (`text`).
pub(crate) fn step_axes<'a, 'b>(
    area: &'a plotters::drawing::DrawingArea<
        plotters::prelude::BitMapBackend<'b>,
        plotters::coord::Shift,
    >,
    caption: &str,
    max_step: f64,
    y_max: f64,
    y_desc: Option<&str>,
    text: bool,
) -> Result<
    plotters::prelude::ChartContext<
        'a,
        plotters::prelude::BitMapBackend<'b>,
        plotters::prelude::Cartesian2d<
            plotters::coord::types::RangedCoordf64,
            plotters::coord::types::RangedCoordf64,
        >,
    >,
    String,
> {
    use plotters::prelude::*;
    let mut builder = ChartBuilder::on(area);
    builder.margin(10);
    if text {
        builder
            .caption(caption, ("sans-serif", 20))
            .x_label_area_size(35)
            .y_label_area_size(50);
    }
    let mut chart = builder
        .build_cartesian_2d(0f64..max_step, 0f64..y_max)
        .map_err(|e| e.to_string())?;
    if text {
        chart
            .configure_mesh()
            .x_desc("environment steps")
            .y_desc(y_desc.unwrap_or(""))
            .x_label_formatter(&|x| format!("{:.1}M", x / 1e6))
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(chart)
}

/// Learning curves (training success rate, evaluation success, return and stage against
/// environment steps) as a PNG.
pub fn plot(rows: &[Row], title: &str, path: &Path) -> Result<(), String> {
    use plotters::prelude::*;
    if rows.is_empty() {
        return Err("no metrics to plot".into());
    }
    // Without a TrueType font the curves are drawn without text.
    let text = actor::render::fonts_available();
    let root = BitMapBackend::new(path, (1000, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (top, bottom) = root.split_vertically(380);
    let max_step = rows.last().map_or(1, |r| r.step).max(1) as f64;
    let mut chart = step_axes(
        &top,
        &format!("{title}: success rate (blue: training, red: templates)"),
        max_step,
        1.0,
        None,
        text,
    )?;
    chart
        .draw_series(LineSeries::new(
            rows.iter().map(|r| (r.step as f64, r.success_rate)),
            &BLUE,
        ))
        .map_err(|e| e.to_string())?;
    let evals: Vec<(f64, f64)> = rows
        .iter()
        .filter_map(|r| r.eval_success.map(|e| (r.step as f64, e)))
        .collect();
    if !evals.is_empty() {
        chart
            .draw_series(LineSeries::new(evals.clone(), &RED))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(evals.iter().map(|&p| Circle::new(p, 3, RED.filled())))
            .map_err(|e| e.to_string())?;
    }
    let max_stage = rows.iter().map(|r| r.stage).max().unwrap_or(1).max(1) as f64;
    let (min_ret, max_ret) = rows.iter().fold((0f64, 0f64), |(lo, hi), r| {
        (lo.min(r.mean_return), hi.max(r.mean_return))
    });
    let mut builder = ChartBuilder::on(&bottom);
    builder.margin(10);
    if text {
        builder
            .caption(
                "mean return (blue) and curriculum stage / max (green)",
                ("sans-serif", 18),
            )
            .x_label_area_size(30)
            .y_label_area_size(45);
    }
    let mut chart2 = builder
        .build_cartesian_2d(0f64..max_step, (min_ret.min(-0.05))..(max_ret.max(1.0)))
        .map_err(|e| e.to_string())?;
    if text {
        chart2.configure_mesh().draw().map_err(|e| e.to_string())?;
    }
    chart2
        .draw_series(LineSeries::new(
            rows.iter().map(|r| (r.step as f64, r.mean_return)),
            &BLUE,
        ))
        .map_err(|e| e.to_string())?;
    chart2
        .draw_series(LineSeries::new(
            rows.iter()
                .map(|r| (r.step as f64, r.stage as f64 / max_stage)),
            &GREEN,
        ))
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reads records back, checking both CRCs, and finds the scalar tags.
    #[test]
    fn tensorboard_records_are_well_formed() {
        let dir = std::env::temp_dir().join(format!("plato-tb-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        {
            let mut w = EventWriter::create(&dir).unwrap();
            w.scalars(7, &[("train/success_rate", 0.5), ("loss/value", 1.25)])
                .unwrap();
        }
        let file = std::fs::read_dir(&dir)
            .unwrap()
            .next()
            .unwrap()
            .unwrap()
            .path();
        let bytes = std::fs::read(file).unwrap();
        let mut i = 0;
        let mut records = Vec::new();
        while i < bytes.len() {
            let len_bytes = &bytes[i..i + 8];
            let len = u64::from_le_bytes(len_bytes.try_into().unwrap()) as usize;
            assert_eq!(
                u32::from_le_bytes(bytes[i + 8..i + 12].try_into().unwrap()),
                masked_crc(len_bytes)
            );
            let data = &bytes[i + 12..i + 12 + len];
            assert_eq!(
                u32::from_le_bytes(bytes[i + 12 + len..i + 16 + len].try_into().unwrap()),
                masked_crc(data)
            );
            records.push(data.to_vec());
            i += 16 + len;
        }
        assert_eq!(records.len(), 2);
        let second = &records[1];
        assert!(second.windows(18).any(|w| w == b"train/success_rate"));
        assert!(second.windows(4).any(|w| w == 1.25f32.to_le_bytes()));
        // step 7 as a varint right after the wall time
        assert_eq!(&second[9..11], &[0x10, 7]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A run killed after update 5 and resumed from its checkpoint at update 3: rows and
    /// events after the checkpoint go, the event file is continued (no second file), and a cut
    /// record at the end of it is dropped.
    #[test]
    fn resume_drops_what_came_after_the_checkpoint() {
        let dir = std::env::temp_dir().join(format!("plato-resume-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let row = |u: u64| Row {
            update: u,
            step: 100 * u,
            ..Row::default()
        };
        {
            let mut log = MetricsLog::open(&dir, None).unwrap();
            for u in 1..=5 {
                log.push(row(u)).unwrap();
            }
        }
        let file = event_file(&dir).unwrap();
        let full = std::fs::read(&file).unwrap();
        assert_eq!(records_up_to(&full, u64::MAX), full.len());
        // A record cut short by the crash.
        std::fs::OpenOptions::new()
            .append(true)
            .open(&file)
            .unwrap()
            .write_all(&full[full.len() - 30..full.len() - 10])
            .unwrap();
        let at = ResumePoint {
            update: 3,
            step: 300,
        };
        {
            let mut log = MetricsLog::open(&dir, Some(at)).unwrap();
            assert_eq!(log.history.len(), 3);
            for u in 4..=6 {
                log.push(row(u)).unwrap();
            }
        }
        let updates: Vec<u64> = Row::read_csv(&dir.join("metrics.csv"))
            .unwrap()
            .iter()
            .map(|r| r.update)
            .collect();
        assert_eq!(updates, (1..=6).collect::<Vec<u64>>());
        let files = std::fs::read_dir(&dir)
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .is_ok_and(|e| e.file_name().to_string_lossy().starts_with("events.out"))
            })
            .count();
        assert_eq!(files, 1, "a second event file");
        let bytes = std::fs::read(&file).unwrap();
        assert_eq!(
            records_up_to(&bytes, u64::MAX),
            bytes.len(),
            "a torn record remains"
        );
        let mut steps = Vec::new();
        let mut i = 0;
        while i < bytes.len() {
            let len = u64::from_le_bytes(bytes[i..i + 8].try_into().unwrap()) as usize;
            steps.push(event_step(&bytes[i + 12..i + 12 + len]).unwrap());
            i += 16 + len;
        }
        assert_eq!(steps, vec![0, 100, 200, 300, 400, 500, 600]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn csv_round_trips() {
        let dir = std::env::temp_dir().join(format!("plato-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let row = Row {
            update: 3,
            step: 300,
            success_rate: 0.25,
            stage: 2,
            eval_success: Some(0.5),
            eval_length: Some(123.25),
            eval_success_unseen: Some(0.375),
            eval_length_unseen: Some(200.5),
            eps_allowed: Some(0.125),
            eps_taken: Some(0.5),
            ..Row::default()
        };
        {
            let mut log = MetricsLog::open(&dir, None).unwrap();
            log.push(row.clone()).unwrap();
        }
        let back = Row::read_csv(&dir.join("metrics.csv")).unwrap();
        assert_eq!(back, vec![row.clone()]);
        // A run written before the evaluation-length columns still reads.
        let old = "update,step,seconds,steps_per_second,episodes,success_rate,mean_return,mean_length,stage,policy_loss,value_loss,entropy,approx_kl,clip_fraction,grad_norm,explained_variance,eval_success\n\
                   1,100,1.000,100.0,3,0.5000,0.5000,10.00,1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.7500\n";
        std::fs::write(dir.join("old.csv"), old).unwrap();
        let old = Row::read_csv(&dir.join("old.csv")).unwrap();
        assert_eq!(old.len(), 1);
        assert_eq!(old[0].eval_success, Some(0.75));
        assert_eq!(old[0].eval_length, None);
        assert_eq!(old[0].eval_success_unseen, None);
        assert_eq!((old[0].eps_allowed, old[0].eps_taken), (None, None));
        let at = Some(ResumePoint {
            update: 3,
            step: 300,
        });
        let log = MetricsLog::open(&dir, at).unwrap();
        assert_eq!(log.history.len(), 1);
        assert_eq!(log.history[0].update, 3);
        assert_eq!(log.history[0].eval_success, Some(0.5));
        plot(&log.history, "test", &dir.join("curves.png")).unwrap();
        assert!(std::fs::metadata(dir.join("curves.png")).unwrap().len() > 1000);
        // Figures a row does not have stay empty, not 0.
        let bare_dir = dir.join("bare");
        std::fs::create_dir_all(&bare_dir).unwrap();
        let bare = Row {
            update: 4,
            ..Row::default()
        };
        MetricsLog::open(&bare_dir, None)
            .unwrap()
            .push(bare.clone())
            .unwrap();
        assert_eq!(
            Row::read_csv(&bare_dir.join("metrics.csv")).unwrap(),
            vec![bare]
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

//! Speed against accuracy (`pipesph chart speed-accuracy`): the validation error of every run
//! of one or more finished sweeps against its wall time, on log–log axes.
//!
//! ```text
//! pipesph chart speed-accuracy SWEEP_DIR... --out STEM [--entry PATTERN]... [--resolution-axis NAME]
//!     [--title TEXT] [--reference FILE]...
//! ```
//!
//! Each `SWEEP_DIR` is the output folder of `pipesph sweep`; only its `sweep.json` is read.
//!
//! * **Points**: one per completed run, at (`wall_time_s`, error), labelled by the run's
//!   value on the resolution axis (the axis named by `--resolution-axis`; default the axis
//!   named `resolution`, else the first axis). Runs that did not complete, and completed runs
//!   without a matching validation entry, are listed as notes and not drawn.
//! * **Error**: the validation entry named by the pattern ([`crate::sweep::entry_value`]: `*`
//!   matches any text, the largest match counts, so `co_current_*_steady_max` is the worse of
//!   the two phases). The pattern is `--entry` (once for every sweep, or once per sweep in
//!   order), else the study's `chart.cell_entry`, else the run's largest validation value.
//! * **Curves**: one per sweep and combination of its other axes' values (e.g. one per
//!   option), through its points in the resolution axis' order. A curve is named after its
//!   study (less the prefix ending in `_` that every study shares, which goes into the title)
//!   and the other axes' labels. Colour by sweep, marker shape by combination.
//! * **Reference points** (`--reference FILE`, repeatable): points measured elsewhere (another
//!   code, an earlier machine), drawn as their own curves in the same panel and listed in the
//!   table. The file is JSON ([`REFERENCE_SCHEMA`]): a list of curves, each a name and its
//!   points in drawing order, each point a label, a wall time [s] and an error (both > 0, for
//!   the log axes), optionally its steps and throughput for the table; other keys are ignored.
//!   `benches/pysph/poiseuille.py` writes such a file. Each reference curve has a colour after
//!   the sweeps' and a marker shape after the largest the sweeps use, its name as given.
//!
//! Every problem with the input (a missing or malformed `sweep.json`, an unknown axis, labels
//! that do not match the axes, an entry no completed run has, the wrong number of `--entry`
//! values, a reference file that is not JSON, lacks a key or holds a point that cannot be
//! drawn) is a [`SpeedAccuracyError`] naming the file and the key; the command exits 2, as
//! `pipesph plot` does.

use crate::sweep::{entry_value, Axis, Status, ValidationResult};
use pipesph::io::chart::{palette_color, Chart, ChartError, Panel, Scale, Series, Style};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Name of the axis taken as the resolution axis when none is named.
const DEFAULT_RESOLUTION_AXIS: &str = "resolution";
/// Pixel size of the chart's single panel (room for a legend beside the plot).
const PANEL_SIZE_PX: (u32, u32) = (1100, 720);
/// The shape of a `--reference` file, for its error messages and the docs.
///
/// ```json
/// {"curves": [{"name": "PySPH 1.0b2 TVF example, 1 thread",
///              "points": [{"label": "40", "wall_time_s": 60.5, "error": 0.0076,
///                          "steps": 12800, "particle_steps_per_second": 1.7e5}]}]}
/// ```
pub const REFERENCE_SCHEMA: &str = r#"{"curves": [{"name": NAME, "points": [{"label": TEXT, "wall_time_s": SECONDS, "error": FRACTION}, ...]}, ...]}"#;

/// Why the chart cannot be drawn; every variant names the file (or option) at fault.
#[derive(Debug, thiserror::Error)]
pub enum SpeedAccuracyError {
    /// `sweep.json` cannot be read.
    #[error("{file}: cannot read the sweep table (is this the output folder of `pipesph sweep`?): {source}")]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// `sweep.json` is not valid JSON or lacks a key.
    #[error("{file}: not a sweep table of `pipesph sweep`: {message}")]
    Parse {
        /// The file.
        file: PathBuf,
        /// What the parser says.
        message: String,
    },
    /// A key holds something the chart cannot use.
    #[error("{file}: key `{key}`: {message}")]
    Invalid {
        /// The file.
        file: PathBuf,
        /// Dotted key path (`runs.3.labels`).
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A `--reference` file cannot be read.
    #[error("{file}: cannot read the reference file (--reference): {source}")]
    ReferenceRead {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A `--reference` file is not JSON.
    #[error("{file}: not a reference file (--reference; JSON {schema}): {message}", schema = REFERENCE_SCHEMA)]
    ReferenceParse {
        /// The file.
        file: PathBuf,
        /// What the parser says.
        message: String,
    },
    /// The command-line options do not fit the sweeps.
    #[error("{option}: {message}")]
    Option {
        /// The option (`--entry`).
        option: String,
        /// What is wrong.
        message: String,
    },
    /// The chart could not be written.
    #[error(transparent)]
    Chart(#[from] ChartError),
}

/// The part of a run of `sweep.json` the chart reads.
#[derive(Clone, Debug, serde::Deserialize)]
struct RunView {
    labels: Vec<String>,
    status: Status,
    #[serde(default)]
    validation: Vec<ValidationResult>,
    max_validation_error: Option<f64>,
    wall_time_s: f64,
    steps: Option<u64>,
    particle_steps_per_second: Option<f64>,
    run_dir: String,
}

/// The `chart` block of `sweep.json` (absent in tables of older versions).
#[derive(Clone, Debug, Default, serde::Deserialize)]
struct ChartView {
    cell_entry: Option<String>,
}

/// The part of `sweep.json` the chart reads.
#[derive(Clone, Debug, serde::Deserialize)]
struct SweepView {
    study: String,
    axes: Vec<Axis>,
    #[serde(default)]
    chart: Option<ChartView>,
    runs: Vec<RunView>,
}

/// One point of a `--reference` file.
#[derive(Clone, Debug, serde::Deserialize)]
struct ReferencePointView {
    label: String,
    wall_time_s: f64,
    error: f64,
    #[serde(default)]
    steps: Option<u64>,
    #[serde(default)]
    particle_steps_per_second: Option<f64>,
}

/// One curve of a `--reference` file.
#[derive(Clone, Debug, serde::Deserialize)]
struct ReferenceCurveView {
    name: String,
    points: Vec<ReferencePointView>,
}

/// A `--reference` file ([`REFERENCE_SCHEMA`]).
#[derive(Clone, Debug, serde::Deserialize)]
struct ReferenceView {
    curves: Vec<ReferenceCurveView>,
}

/// A finished sweep, read from `DIR/sweep.json`.
#[derive(Clone, Debug)]
struct Sweep {
    /// The `sweep.json` file.
    file: PathBuf,
    view: SweepView,
}

/// Reads `dir/sweep.json`.
fn load(dir: &Path) -> Result<Sweep, SpeedAccuracyError> {
    let file = dir.join("sweep.json");
    let text = std::fs::read_to_string(&file).map_err(|source| SpeedAccuracyError::Read {
        file: file.clone(),
        source,
    })?;
    let view = serde_json::from_str(&text).map_err(|e| SpeedAccuracyError::Parse {
        file: file.clone(),
        message: e.to_string(),
    })?;
    Ok(Sweep { file, view })
}

/// The dotted key (`curves.0.points.1`) of a serde path.
fn dotted_key(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    path.iter()
        .map(|segment| match segment {
            Segment::Seq { index } => index.to_string(),
            Segment::Map { key } | Segment::Enum { variant: key } => key.clone(),
            Segment::Unknown => "?".to_string(),
        })
        .collect::<Vec<_>>()
        .join(".")
}

/// Reads a `--reference` file and checks every point can be drawn on log axes.
fn load_reference(file: &Path) -> Result<ReferenceView, SpeedAccuracyError> {
    let text =
        std::fs::read_to_string(file).map_err(|source| SpeedAccuracyError::ReferenceRead {
            file: file.to_path_buf(),
            source,
        })?;
    let parse = |message: String| SpeedAccuracyError::ReferenceParse {
        file: file.to_path_buf(),
        message,
    };
    let mut deserializer = serde_json::Deserializer::from_str(&text);
    let view: ReferenceView = serde_path_to_error::deserialize(&mut deserializer).map_err(|e| {
        let inner = e.inner();
        if !inner.is_data() {
            return parse(inner.to_string());
        }
        let mut key = dotted_key(e.path());
        let message = inner.to_string();
        // serde places a missing field at its object and names it only in the message.
        if let Some(field) = message
            .strip_prefix("missing field `")
            .and_then(|rest| rest.split('`').next())
        {
            key = if key.is_empty() || key == "?" {
                field.to_string()
            } else {
                format!("{key}.{field}")
            };
        }
        invalid(
            file,
            if key.is_empty() {
                "(top level)".into()
            } else {
                key
            },
            message,
        )
    })?;
    deserializer.end().map_err(|e| parse(e.to_string()))?;
    if view.curves.is_empty() {
        return Err(invalid(file, "curves", "no curves: give at least one"));
    }
    for (c, curve) in view.curves.iter().enumerate() {
        if curve.name.trim().is_empty() {
            return Err(invalid(file, format!("curves.{c}.name"), "an empty name"));
        }
        if curve.points.is_empty() {
            return Err(invalid(
                file,
                format!("curves.{c}.points"),
                "no points: give at least one",
            ));
        }
        for (p, point) in curve.points.iter().enumerate() {
            for (name, value, what) in [
                ("wall_time_s", point.wall_time_s, "wall time in seconds"),
                ("error", point.error, "error"),
            ] {
                if !(value > 0.0 && value.is_finite()) {
                    return Err(invalid(
                        file,
                        format!("curves.{c}.points.{p}.{name}"),
                        format!("{value:e}: the {what} must be a positive number (log axes)"),
                    ));
                }
            }
        }
    }
    Ok(view)
}

/// The curves of the reference files, after the sweeps' `curves`: colours after the sweeps'
/// (`sweeps` of them), marker shapes after the largest the sweeps use.
fn reference_curves(
    files: &[PathBuf],
    views: Vec<ReferenceView>,
    sweeps: usize,
    curves: &[Curve],
) -> Vec<Curve> {
    let first_marker = curves.iter().map(|c| c.option_index + 1).max().unwrap_or(0);
    let mut out = Vec::new();
    for (file, view) in files.iter().zip(views) {
        for curve in view.curves {
            let k = out.len();
            out.push(Curve {
                study: curve.name,
                resolution_axis: String::new(),
                option: String::new(),
                entry: None,
                sweep_index: sweeps + k,
                option_index: first_marker + k,
                points: curve
                    .points
                    .into_iter()
                    .map(|p| Point {
                        resolution: p.label,
                        error: p.error,
                        wall_time_s: p.wall_time_s,
                        steps: p.steps,
                        particle_steps_per_second: p.particle_steps_per_second,
                        run_dir: String::new(),
                    })
                    .collect(),
                reference: Some(file.clone()),
            });
        }
    }
    out
}

/// One run of a curve.
#[derive(Clone, Debug, PartialEq)]
struct Point {
    /// The run's label on the resolution axis (the point's label).
    resolution: String,
    /// Validation error (the value of the curve's entry).
    error: f64,
    /// Wall time of the run [s].
    wall_time_s: f64,
    /// Steps taken.
    steps: Option<u64>,
    /// Throughput [particle-steps/s].
    particle_steps_per_second: Option<f64>,
    /// The run folder, relative to the sweep folder.
    run_dir: String,
}

/// The runs of one sweep that share their values on every axis but the resolution axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// The study's name.
    study: String,
    /// Name of the resolution axis (whose labels mark the points).
    resolution_axis: String,
    /// The other axes' labels, joined by ` / ` (empty with a resolution axis alone).
    option: String,
    /// The validation entry pattern its errors are read with (None: the largest value).
    entry: Option<String>,
    /// Index of its sweep among the inputs (sets the colour).
    sweep_index: usize,
    /// Index of its combination of the other axes (sets the marker shape).
    option_index: usize,
    /// Its completed runs, in the resolution axis' order (a reference curve: its points in
    /// the file's order).
    points: Vec<Point>,
    /// The `--reference` file the curve was read from (None: a sweep's curve).
    reference: Option<PathBuf>,
}

/// Curves of all sweeps, with notes on the runs left out.
#[derive(Clone, Debug, Default)]
pub struct Curves {
    /// Every curve with at least one point, sweep by sweep.
    pub curves: Vec<Curve>,
    /// Runs not drawn, and why.
    pub notes: Vec<String>,
}

/// How to draw the chart.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Validation entry patterns: none (each study's `chart.cell_entry`), one for every sweep,
    /// or one per sweep in order.
    pub entries: Vec<String>,
    /// The resolution axis (default [`DEFAULT_RESOLUTION_AXIS`], else the first axis).
    pub resolution_axis: Option<String>,
    /// Chart title (default: from the studies' shared name prefix).
    pub title: Option<String>,
    /// Files of reference points ([`REFERENCE_SCHEMA`]), drawn after the sweeps' curves.
    pub references: Vec<PathBuf>,
}

fn invalid(file: &Path, key: impl Into<String>, message: impl Into<String>) -> SpeedAccuracyError {
    SpeedAccuracyError::Invalid {
        file: file.to_path_buf(),
        key: key.into(),
        message: message.into(),
    }
}

/// The curves of `sweeps` (see the module docs). Each sweep must have at least one point.
fn curves(sweeps: &[Sweep], options: &Options) -> Result<Curves, SpeedAccuracyError> {
    let entries: Vec<Option<String>> = match options.entries.len() {
        0 => sweeps
            .iter()
            .map(|s| s.view.chart.clone().unwrap_or_default().cell_entry)
            .collect(),
        1 => vec![Some(options.entries[0].clone()); sweeps.len()],
        n if n == sweeps.len() => options.entries.iter().cloned().map(Some).collect(),
        n => {
            return Err(SpeedAccuracyError::Option {
                option: "--entry".into(),
                message: format!(
                    "given {n} times for {} sweep folders: give it once (for every sweep) or once per sweep, in order",
                    sweeps.len()
                ),
            })
        }
    };
    let mut out = Curves::default();
    for (k, (sweep, entry)) in sweeps.iter().zip(entries).enumerate() {
        let (curves, notes) = sweep_curves(sweep, k, entry, options.resolution_axis.as_deref())?;
        out.curves.extend(curves);
        out.notes.extend(notes);
    }
    Ok(out)
}

/// The index of each of run `r`'s labels among its axis' values.
fn axis_indices(
    file: &Path,
    view: &SweepView,
    r: usize,
    labels: &[String],
) -> Result<Vec<usize>, SpeedAccuracyError> {
    if labels.len() != view.axes.len() {
        return Err(invalid(
            file,
            format!("runs.{r}.labels"),
            format!(
                "{} labels for {} axes ({})",
                labels.len(),
                view.axes.len(),
                axis_names(view)
            ),
        ));
    }
    let mut indices = Vec::with_capacity(labels.len());
    for (a, (label, axis)) in labels.iter().zip(&view.axes).enumerate() {
        let i = axis
            .values
            .iter()
            .position(|v| &v.label == label)
            .ok_or_else(|| {
                invalid(
                    file,
                    format!("runs.{r}.labels.{a}"),
                    format!("`{label}` is not a value of axis `{}`", axis.name),
                )
            })?;
        indices.push(i);
    }
    Ok(indices)
}

/// The sweep's axis names, for messages.
fn axis_names(view: &SweepView) -> String {
    view.axes
        .iter()
        .map(|a| a.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The curves of one sweep, and notes on its runs left out.
fn sweep_curves(
    sweep: &Sweep,
    sweep_index: usize,
    entry: Option<String>,
    resolution_axis: Option<&str>,
) -> Result<(Vec<Curve>, Vec<String>), SpeedAccuracyError> {
    let (file, view) = (&sweep.file, &sweep.view);
    if view.axes.is_empty() {
        return Err(invalid(file, "axes", "the sweep has no axes"));
    }
    let res = match resolution_axis {
        Some(name) => view
            .axes
            .iter()
            .position(|a| a.name == name)
            .ok_or_else(|| {
                invalid(
                    file,
                    "axes",
                    format!(
                        "no axis named `{name}` (--resolution-axis; axes: {})",
                        axis_names(view)
                    ),
                )
            })?,
        None => view
            .axes
            .iter()
            .position(|a| a.name == DEFAULT_RESOLUTION_AXIS)
            .unwrap_or(0),
    };
    let others: Vec<usize> = (0..view.axes.len()).filter(|&a| a != res).collect();
    let combinations = crate::sweep::grid(
        &others
            .iter()
            .map(|&a| view.axes[a].values.len())
            .collect::<Vec<_>>(),
    );
    let mut curves: Vec<Curve> = combinations
        .iter()
        .enumerate()
        .map(|(option_index, c)| Curve {
            study: view.study.clone(),
            resolution_axis: view.axes[res].name.clone(),
            option: c
                .iter()
                .zip(&others)
                .map(|(&v, &a)| view.axes[a].values[v].label.as_str())
                .collect::<Vec<_>>()
                .join(" / "),
            entry: entry.clone(),
            sweep_index,
            option_index,
            points: Vec::new(),
            reference: None,
        })
        .collect();
    // (resolution index, point) per curve, sorted by resolution below.
    let mut placed: Vec<Vec<(usize, Point)>> = vec![Vec::new(); curves.len()];
    let mut notes = Vec::new();
    let mut entry_seen = false;
    for (r, run) in view.runs.iter().enumerate() {
        let indices = axis_indices(file, view, r, &run.labels)?;
        let other: Vec<usize> = others.iter().map(|&a| indices[a]).collect();
        let c = combinations.iter().position(|x| *x == other).unwrap_or(0);
        let what = format!("{}: {}", view.study, run.run_dir);
        if run.status != Status::Completed {
            notes.push(format!("{what}: {}, not drawn", run.status.name()));
            continue;
        }
        let error = match &entry {
            Some(pattern) => entry_value(&run.validation, pattern),
            None => run.max_validation_error,
        };
        let Some(error) = error else {
            notes.push(format!(
                "{what}: no validation entry matching `{}`, not drawn",
                entry.as_deref().unwrap_or("*")
            ));
            continue;
        };
        entry_seen = true;
        if !(error > 0.0 && error.is_finite() && run.wall_time_s > 0.0) {
            notes.push(format!(
                "{what}: error {error:e} at wall time {} s cannot be drawn on log axes",
                run.wall_time_s
            ));
            continue;
        }
        placed[c].push((
            indices[res],
            Point {
                resolution: run.labels[res].clone(),
                error,
                wall_time_s: run.wall_time_s,
                steps: run.steps,
                particle_steps_per_second: run.particle_steps_per_second,
                run_dir: run.run_dir.clone(),
            },
        ));
    }
    if !entry_seen {
        let names: Vec<&str> = view
            .runs
            .iter()
            .flat_map(|r| r.validation.iter().map(|v| v.name.as_str()))
            .fold(Vec::new(), |mut seen, n| {
                if !seen.contains(&n) {
                    seen.push(n);
                }
                seen
            });
        return Err(invalid(
            file,
            "runs",
            match &entry {
                Some(p) => format!(
                    "no completed run has a validation entry matching `{p}` (entries: {})",
                    if names.is_empty() {
                        "none".to_string()
                    } else {
                        names.join(", ")
                    }
                ),
                None => "no completed run has a validation entry".to_string(),
            },
        ));
    }
    for (curve, mut points) in curves.iter_mut().zip(placed) {
        points.sort_by_key(|(i, _)| *i);
        curve.points = points.into_iter().map(|(_, p)| p).collect();
    }
    curves.retain(|c| !c.points.is_empty());
    Ok((curves, notes))
}

/// The prefix ending in `_`, `-` or a space that every name shares and that leaves each of
/// them non-empty ("" for fewer than two distinct names).
fn shared_prefix(names: &[&str]) -> String {
    let Some(first) = names.first() else {
        return String::new();
    };
    if names.iter().all(|n| n == first) {
        return String::new();
    }
    let mut len = first.len();
    for n in &names[1..] {
        len = first
            .char_indices()
            .zip(n.chars())
            .take_while(|((_, a), b)| a == b)
            .last()
            .map_or(0, |((i, a), _)| (i + a.len_utf8()).min(len));
    }
    let cut = first[..len].rfind(['_', '-', ' ']).map_or(0, |i| i + 1);
    if names.iter().any(|n| n.len() <= cut) {
        String::new()
    } else {
        first[..cut].to_string()
    }
}

/// Legend names of the curves, in order: the study less the prefix the sweeps' studies share,
/// then the option; a reference curve's name as its file gives it.
fn curve_names(curves: &[Curve]) -> (String, Vec<String>) {
    let studies: Vec<&str> = curves
        .iter()
        .filter(|c| c.reference.is_none())
        .map(|c| c.study.as_str())
        .collect();
    let prefix = shared_prefix(&studies);
    let names = curves
        .iter()
        .map(|c| {
            if c.reference.is_some() {
                return c.study.clone();
            }
            let study = &c.study[prefix.len()..];
            if c.option.is_empty() {
                study.to_string()
            } else {
                format!("{study}, {}", c.option)
            }
        })
        .collect();
    (prefix, names)
}

/// The error axis names the entry the errors are: the one pattern every curve uses, else a
/// pointer to the table.
fn error_axis_label(curves: &[Curve]) -> String {
    let mut entries: Vec<Option<&str>> = curves
        .iter()
        .filter(|c| c.reference.is_none())
        .map(|c| c.entry.as_deref())
        .collect();
    entries.dedup();
    match entries.as_slice() {
        [Some(pattern)] => format!("validation error: {pattern}"),
        [None] => "validation error: the largest entry of each run".to_string(),
        _ => "validation error: the entry of each curve (table)".to_string(),
    }
}

/// The chart: one log–log panel, wall time along x, error along y, one series per curve and
/// its resolution labels beside the points.
fn chart(curves: &[Curve], title: Option<&str>) -> Chart {
    let (prefix, names) = curve_names(curves);
    let mut axes: Vec<&str> = Vec::new();
    for c in curves.iter().filter(|c| c.reference.is_none()) {
        if !axes.contains(&c.resolution_axis.as_str()) {
            axes.push(&c.resolution_axis);
        }
    }
    let mut panel = Panel::new(
        "",
        format!(
            "wall time of the run (s); point labels: {}",
            axes.join(" / ")
        ),
        error_axis_label(curves),
    );
    panel.x_scale = Scale::Log10;
    panel.y_scale = Scale::Log10;
    for (curve, name) in curves.iter().zip(names) {
        let points = curve
            .points
            .iter()
            .map(|p| (p.wall_time_s, p.error))
            .collect();
        panel.series.push(
            Series::new(name, points, Style::LineAndMarkers)
                .with_color(palette_color(curve.sweep_index))
                .with_marker(curve.option_index),
        );
        panel.annotations.extend(
            curve
                .points
                .iter()
                .map(|p| (p.wall_time_s, p.error, p.resolution.clone())),
        );
    }
    let title = title.map_or_else(
        || {
            let study = prefix.trim_end_matches(['_', '-', ' ']);
            if study.is_empty() {
                "Validation error against wall time".to_string()
            } else {
                format!("{study}: validation error against wall time")
            }
        },
        str::to_string,
    );
    let mut chart = Chart::new(title, 1, vec![panel]);
    chart.panel_size_px = PANEL_SIZE_PX;
    chart
}

/// A Markdown table of every point: study, resolution, option, entry, error, wall time,
/// steps and throughput. A reference point's study is its curve's name, its resolution its
/// label and its entry the file it came from.
pub fn table(curves: &[Curve]) -> String {
    let mut s = String::from(
        "| study | resolution | option | entry | error | wall time (s) | steps | particle-steps/s |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    for c in curves {
        for p in &c.points {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {:.3e} | {:.2} | {} | {} |",
                c.study,
                p.resolution,
                if c.option.is_empty() { "-" } else { &c.option },
                match &c.reference {
                    Some(file) => format!(
                        "--reference {}",
                        file.file_name().map_or_else(
                            || file.display().to_string(),
                            |n| n.to_string_lossy().into_owned()
                        )
                    ),
                    None => c
                        .entry
                        .clone()
                        .unwrap_or_else(|| "max_validation_error".into()),
                },
                p.error,
                p.wall_time_s,
                p.steps.map_or_else(String::new, |n| n.to_string()),
                p.particle_steps_per_second
                    .map_or_else(String::new, |v| format!("{v:.3e}")),
            );
        }
    }
    s
}

/// What [`speed_accuracy`] wrote.
#[derive(Clone, Debug)]
pub struct Written {
    /// The curves drawn.
    pub curves: Curves,
    /// The PNG file.
    pub png: PathBuf,
    /// The SVG file.
    pub svg: PathBuf,
}

/// Reads every sweep folder and reference file, draws the chart and writes `out_stem.png`
/// and `out_stem.svg`.
pub fn speed_accuracy(
    sweep_dirs: &[PathBuf],
    out_stem: &Path,
    options: &Options,
) -> Result<Written, SpeedAccuracyError> {
    let sweeps = sweep_dirs
        .iter()
        .map(|d| load(d))
        .collect::<Result<Vec<_>, _>>()?;
    let references = options
        .references
        .iter()
        .map(|f| load_reference(f))
        .collect::<Result<Vec<_>, _>>()?;
    let mut curves = curves(&sweeps, options)?;
    let extra = reference_curves(
        &options.references,
        references,
        sweeps.len(),
        &curves.curves,
    );
    curves.curves.extend(extra);
    let (png, svg) = chart(&curves.curves, options.title.as_deref()).write_png_and_svg(out_stem)?;
    Ok(Written { curves, png, svg })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_prefix_stops_at_a_separator_and_keeps_names() {
        assert_eq!(
            shared_prefix(&["speed_accuracy_poiseuille", "speed_accuracy_channel"]),
            "speed_accuracy_"
        );
        assert_eq!(shared_prefix(&["speed_acc_a", "speed_accb"]), "speed_");
        assert_eq!(shared_prefix(&["same", "same"]), "");
        assert_eq!(shared_prefix(&["one"]), "");
        assert_eq!(shared_prefix(&["a_b", "a_"]), "");
        assert_eq!(shared_prefix(&["x", "y"]), "");
        assert_eq!(shared_prefix(&[]), "");
    }
}

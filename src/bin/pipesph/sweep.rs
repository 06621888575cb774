//! Parameter studies (`pipesph sweep`): one base case, a Cartesian grid of `--set` overrides,
//! one run per grid point, and a table and a chart of the outcomes.
//!
//! ## Study file
//!
//! ```toml
//! name = "stability_co_current"                  # default output folder runs/<name>
//! description = "optional free text"
//! base_case = "../co_current/stacked_force1_ratio1000.toml"   # relative to the study file
//! set = ["time.end_s=0.5"]                       # optional, applied to every run
//!
//! [[axis]]                                       # one table per axis, in grid order
//! name = "density_diffusion"
//! values = [ { label = "zheng_chen", set = ["physics.density_diffusion.kind=zheng_chen"] },
//!            { label = "none", set = ["physics.density_diffusion.kind=none"] } ]
//!
//! [[axis]]                                       # shorthand for a single-key axis:
//! name = "smoothing_length_ratio"                # label = the value's text
//! key = "particles.smoothing_length_ratio"
//! values = [1.3, 1.5]
//!
//! [chart]                                        # optional
//! x_axis = "smoothing_length_ratio"              # default: the last axis
//! cell_entry = "poiseuille_steady_max"           # value in a completed run's cell (default:
//!                                                # the run's largest validation value; `*`
//!                                                # matches any text, the largest match counts)
//! ```
//!
//! Unknown keys are rejected. Every override uses the `--set KEY=VALUE` syntax
//! ([`pipesph::case::apply_override`]).
//!
//! ## Grid and runs
//!
//! With axes of n_1 … n_A values the grid has N = Π_a n_a points, the first axis varying
//! slowest (at most [`MAX_GRID_POINTS`]). The overrides of a point are the study's `set`, then
//! each axis value's `set` in axis order; a later assignment to the same key wins. A point runs
//! into `DIR/runs/<label_1>__<label_2>…` (labels sanitised by [`sanitise_label`]) with progress
//! off. J points run at a time; with a budget of T threads each run gets max(1, ⌊T/J⌋).
//!
//! ## Checks
//!
//! Loading checks every override on its own over the base case and the study's `set`
//! (syntax, key path, schema), so a typo is a [`StudyError`] naming the study file and the key
//! (`axis[1].values[2].set`, counted from 0). What depends on the combination — resolution of
//! each grid point (Mach number, lattice fit, time step), or a schema error of the combined
//! overrides — is found per point and recorded as status `invalid` with the message; the
//! sweep goes on.
//!
//! ## Outcomes
//!
//! Each point ends `completed`, `diverged` (the health check stopped it, [`Unphysical`]),
//! `failed` (its output could not be written, or the solver panicked) or `invalid`. All four are
//! results, not errors of the sweep: only the sweep's own files raise a [`SweepError`].
//!
//! ```text
//! DIR/study.toml            the study file, verbatim under a comment naming its source
//! DIR/sweep.csv             one row per grid point (rewritten after every finished run)
//! DIR/sweep.json            the same data
//! DIR/sweep.png, .svg       outcome grid: a cell per run, coloured by outcome
//! DIR/runs/<point>/         each run's own output (case.toml, summary.json, snapshots, charts)
//! ```

use pipesph::case::keys::{self, KeyPath, Rejection};
use pipesph::case::{self, CaseError, ResolvedCase};
use pipesph::diagnostics::Unphysical;
use pipesph::io::chart::{ChartError, GridCell, GridChart};
use pipesph::io::write_atomic;
use pipesph::report;
use pipesph::run::{self, RunError, RunOptions, Summary};
use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError};
use std::time::Instant;

/// Largest number of grid points of a study.
const MAX_GRID_POINTS: usize = 10_000;
/// Longest sanitised label, in characters (run folders stay well under file-name limits).
const MAX_LABEL_CHARS: usize = 64;
/// Separator of the labels in a run folder's name.
const LABEL_SEPARATOR: &str = "__";

/// Columns of `sweep.csv` besides the axes and validation entries; no axis may use these names.
const FIXED_COLUMNS: [&str; 11] = [
    "overrides",
    "status",
    "failure_time_s",
    "failure_field",
    "failure_reason",
    "message",
    "max_validation_error",
    "wall_time_s",
    "steps",
    "particle_steps_per_second",
    "run_dir",
];

/// A study file that cannot be used, with the file, the key and the reason.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The file cannot be read.
    #[error("{file}: cannot read the study file: {source}")]
    Read {
        /// The study file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// TOML syntax error.
    #[error("{file}: TOML syntax error at line {line}, column {column}: {message}")]
    Syntax {
        /// The study file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser says.
        message: String,
    },
    /// A key is unknown, missing or has the wrong type or value.
    #[error("{file}: key `{key}`: {message}")]
    Invalid {
        /// The study file.
        file: PathBuf,
        /// Key path: tables joined by `.`, array elements by 0-based index
        /// (`axis[0].values[1].set`).
        key: String,
        /// What is wrong.
        message: String,
    },
}

/// The sweep's own output could not be written (the runs' outcomes are never errors).
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A file or folder of the sweep could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The chart could not be written.
    #[error(transparent)]
    Chart(#[from] ChartError),
}

/// One value of an axis: its label and its overrides.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AxisValue {
    /// Label (column text in `sweep.csv`, part of the run folder's name).
    pub label: String,
    /// `KEY=VALUE` overrides.
    set: Vec<String>,
}

/// A named axis of the grid.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Axis {
    /// Name (column header in `sweep.csv`).
    pub name: String,
    /// Its values, in grid order.
    pub values: Vec<AxisValue>,
}

/// A loaded and checked study.
#[derive(Clone, Debug)]
pub struct Study {
    /// Study name.
    pub name: String,
    /// Free text.
    description: Option<String>,
    /// The study file.
    source: PathBuf,
    /// The study file's text (copied to `DIR/study.toml`).
    text: String,
    /// The base case file (resolved against the study file's folder).
    base_case: PathBuf,
    /// The base case's text, read once.
    base_text: String,
    /// Overrides applied to every run, before the axes'.
    set: Vec<String>,
    /// The axes, in grid order.
    axes: Vec<Axis>,
    /// Axis drawn along the chart's x (index into `axes`).
    chart_x_axis: usize,
    /// Validation entry whose value a completed run's cell shows (`chart.cell_entry`, a
    /// pattern of [`entry_value`]; default: the largest validation value of the run, whatever
    /// its metric).
    chart_cell_entry: Option<String>,
}

/// One point of the grid.
#[derive(Clone, Debug, PartialEq)]
struct GridPoint {
    /// Index of the value on each axis.
    indices: Vec<usize>,
    /// Label of the value on each axis.
    labels: Vec<String>,
    /// The axis values' overrides, in axis order (without the study's `set`).
    overrides: Vec<String>,
    /// Run folder name under `DIR/runs/`.
    dir_name: String,
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Reached the end time.
    Completed,
    /// The health check stopped it.
    Diverged,
    /// Its output could not be written, or the solver panicked.
    Failed,
    /// The case did not resolve.
    Invalid,
}

impl Status {
    /// The name used in `sweep.csv` and `sweep.json`.
    pub fn name(self) -> &'static str {
        match self {
            Status::Completed => "completed",
            Status::Diverged => "diverged",
            Status::Failed => "failed",
            Status::Invalid => "invalid",
        }
    }
}

/// One validation entry of a run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ValidationResult {
    /// Entry name (e.g. `poiseuille_steady_max`).
    pub name: String,
    /// Measured value (relative L2 error; infinite when the reference is zero).
    #[serde(deserialize_with = "null_as_infinity")]
    value: f64,
    /// Largest acceptable value.
    tolerance: f64,
    /// `value <= tolerance`.
    passed: bool,
}

/// Whether validation entry `name` matches `pattern`, in which `*` stands for any run of
/// characters (none included) and every other character for itself.
fn entry_matches(pattern: &str, name: &str) -> bool {
    let mut parts = pattern.split('*');
    let first = parts.next().unwrap_or("");
    let Some(mut rest) = name.strip_prefix(first) else {
        return false;
    };
    let tail: Vec<&str> = parts.collect();
    let Some((last, middle)) = tail.split_last() else {
        return rest.is_empty();
    };
    for part in middle {
        match rest.find(part) {
            Some(at) => rest = &rest[at + part.len()..],
            None => return false,
        }
    }
    rest.len() >= last.len() && rest.ends_with(last)
}

/// The value of validation entry `pattern` ([`entry_matches`]; `*` matches any text): the
/// largest over the entries it matches, None when it matches none.
pub fn entry_value(validation: &[ValidationResult], pattern: &str) -> Option<f64> {
    validation
        .iter()
        .filter(|v| entry_matches(pattern, &v.name))
        .map(|v| v.value)
        .reduce(f64::max)
}

/// JSON writes non-finite numbers as `null`: read them back as +∞ (never acceptable).
fn null_as_infinity<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v: Option<f64> = serde::Deserialize::deserialize(d)?;
    Ok(v.unwrap_or(f64::INFINITY))
}

/// The outcome of one grid point: a row of `sweep.csv`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RunRecord {
    /// Index of the value on each axis.
    #[serde(skip)]
    indices: Vec<usize>,
    /// Label of the value on each axis (the study's axis order).
    labels: Vec<String>,
    /// The axis values' overrides, in axis order.
    overrides: Vec<String>,
    /// The run folder, relative to the sweep's folder.
    run_dir: String,
    /// How it ended.
    pub status: Status,
    /// What went unphysical, for a diverged run.
    failure: Option<Unphysical>,
    /// Why an invalid or failed run did not complete.
    message: Option<String>,
    /// Reference comparisons.
    validation: Vec<ValidationResult>,
    /// Largest validation value (None without validation entries).
    max_validation_error: Option<f64>,
    /// Wall time of the run [s].
    wall_time_s: f64,
    /// Steps taken (None if it never started).
    steps: Option<u64>,
    /// Throughput of the time loop [particle-steps/s] (None if it never started).
    particle_steps_per_second: Option<f64>,
}

/// What the chart shows for a run: its status, split by validation for completed runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Outcome {
    /// Completed, every validation entry within tolerance.
    Passed,
    /// Completed, some validation entry out of tolerance.
    OutOfTolerance,
    /// Completed, no validation entries.
    Completed,
    /// Diverged.
    Diverged,
    /// Failed.
    Failed,
    /// Invalid case.
    Invalid,
}

impl Outcome {
    /// Every outcome, in legend order.
    const ALL: [Outcome; 6] = [
        Outcome::Passed,
        Outcome::OutOfTolerance,
        Outcome::Completed,
        Outcome::Diverged,
        Outcome::Failed,
        Outcome::Invalid,
    ];

    /// Cell colour (light, under dark text).
    fn color(self) -> [u8; 3] {
        match self {
            Outcome::Passed => [0x9B, 0xD8, 0xA4],
            Outcome::OutOfTolerance => [0xF5, 0xD0, 0x7A],
            Outcome::Completed => [0xA8, 0xCF, 0xEE],
            Outcome::Diverged => [0xEE, 0x8E, 0x80],
            Outcome::Failed => [0xC4, 0xA5, 0xD6],
            Outcome::Invalid => [0xD4, 0xD4, 0xD4],
        }
    }

    /// Legend text.
    fn legend(self) -> &'static str {
        match self {
            Outcome::Passed => "completed, validation passed (cell: max validation error)",
            Outcome::OutOfTolerance => "completed, outside tolerance (cell: max validation error)",
            Outcome::Completed => "completed, no validation",
            Outcome::Diverged => "diverged (cell: failure time)",
            Outcome::Failed => "failed: output error or solver panic",
            Outcome::Invalid => "invalid case (see sweep.csv)",
        }
    }
}

impl RunRecord {
    /// The chart's classification of this run.
    fn outcome(&self) -> Outcome {
        match self.status {
            Status::Completed if self.validation.is_empty() => Outcome::Completed,
            Status::Completed if self.validation.iter().all(|v| v.passed) => Outcome::Passed,
            Status::Completed => Outcome::OutOfTolerance,
            Status::Diverged => Outcome::Diverged,
            Status::Failed => Outcome::Failed,
            Status::Invalid => Outcome::Invalid,
        }
    }

    /// The text of this run's chart cell: for a completed run the value of validation entry
    /// `entry` (or the largest validation value without one).
    fn cell_text(&self, entry: Option<&str>) -> String {
        let value = match entry {
            Some(pattern) => entry_value(&self.validation, pattern),
            None => self.max_validation_error,
        };
        match (self.status, &self.failure, value) {
            (Status::Completed, _, Some(e)) => format!("{e:.2e}"),
            (Status::Diverged, Some(u), _) => format!("t = {:.2e} s", u.time_s),
            (status, _, _) => status.name().to_string(),
        }
    }

    /// One line for the progress log: folder, status and the key numbers.
    pub fn log_line(&self) -> String {
        let name = self.run_dir.trim_start_matches("runs/");
        let mut s = format!(
            "{name}: {} in {:.2} s",
            self.status.name(),
            self.wall_time_s
        );
        if let Some(u) = &self.failure {
            let _ = write!(s, " at t = {:.4e} s ({}: {})", u.time_s, u.field, u.reason);
        }
        // A verdict only for a completed run: the checks of one that stopped early saw part of
        // the run, and "passed" would read as success.
        match (self.status, self.max_validation_error) {
            (Status::Completed, Some(e)) => {
                let passed = self.validation.iter().all(|v| v.passed);
                let verdict = if passed { "passed" } else { "FAILED" };
                let _ = write!(s, ", max validation error {e:.3e} ({verdict})");
            }
            (_, Some(e)) => {
                let _ = write!(s, ", max validation error {e:.3e} up to the stop");
            }
            (_, None) => {}
        }
        if let Some(m) = &self.message {
            let _ = write!(s, ": {m}");
        }
        s
    }
}

/// How to run a sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Output folder.
    pub out_dir: PathBuf,
    /// Total thread budget (at least 1).
    pub threads: usize,
    /// Runs at a time (at least 1).
    pub jobs: usize,
}

impl SweepOptions {
    /// Threads of each run: max(1, ⌊threads / jobs⌋).
    pub fn threads_per_run(&self) -> usize {
        (self.threads / self.jobs.max(1)).max(1)
    }
}

// ---------------------------------------------------------------------------------------------
// Loading
// ---------------------------------------------------------------------------------------------

/// A study file as serde reads it (keys and types); [`parse`] checks the values.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct StudySpec {
    // Optional here, so that a missing one gets the study's own message.
    name: Option<String>,
    description: Option<String>,
    base_case: Option<String>,
    #[serde(default, deserialize_with = "overrides")]
    set: Vec<String>,
    #[serde(default, deserialize_with = "axes")]
    axis: Vec<AxisSpec>,
    #[serde(default)]
    chart: ChartSpec,
}

fn overrides<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<String>, D::Error> {
    keys::array_of(d, "an array of \"KEY=VALUE\" strings")
}

fn axes<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<AxisSpec>, D::Error> {
    keys::array_of(d, "an array of tables: one [[axis]] section per axis")
}

#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [chart] table")]
struct ChartSpec {
    x_axis: Option<String>,
    cell_entry: Option<String>,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields, expecting = "an [[axis]] table")]
struct AxisSpec {
    name: String,
    key: Option<String>,
    // Tables ({ label, set }) or, with `key`, plain values: which depends on `key`, so
    // [`parse_axis`] reads each.
    values: Vec<toml::Value>,
}

#[derive(Debug, serde::Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "{ label = \"...\", set = [\"KEY=VALUE\", ...] }"
)]
struct ValueSpec {
    label: String,
    #[serde(deserialize_with = "overrides")]
    set: Vec<String>,
}

fn invalid(file: &Path, key: impl std::fmt::Display, message: impl Into<String>) -> StudyError {
    StudyError::Invalid {
        file: file.to_path_buf(),
        key: key.to_string(),
        message: message.into(),
    }
}

/// The error for a study (or a part of it) that serde rejects.
fn rejected(file: &Path) -> impl Fn(Rejection) -> StudyError + '_ {
    move |Rejection { key, message }| invalid(file, key, message)
}

/// Reads and checks a study file.
pub fn load(path: &Path) -> Result<Study, StudyError> {
    let text = std::fs::read_to_string(path).map_err(|source| StudyError::Read {
        file: path.to_path_buf(),
        source,
    })?;
    parse(&text, path)
}

/// Parses and checks study text (`path` locates the base case and names the file in errors).
fn parse(text: &str, path: &Path) -> Result<Study, StudyError> {
    keys::parse_table(text).map_err(|e| StudyError::Syntax {
        file: path.to_path_buf(),
        line: e.line,
        column: e.column,
        message: e.message,
    })?;
    let spec: StudySpec = keys::from_text(text).map_err(rejected(path))?;
    let name = spec
        .name
        .filter(|n| !n.trim().is_empty())
        .ok_or_else(|| invalid(path, "name", "missing or empty: the study needs a name"))?;
    let base = spec.base_case.ok_or_else(|| {
        invalid(
            path,
            "base_case",
            "missing: the case file the study varies, relative to the study file",
        )
    })?;
    let base_case = path.parent().unwrap_or(Path::new("")).join(&base);
    let base_text = std::fs::read_to_string(&base_case).map_err(|e| {
        invalid(
            path,
            "base_case",
            format!("cannot read the base case {}: {e}", base_case.display()),
        )
    })?;
    let check = |key: &str, overrides: &[String]| -> Result<(), StudyError> {
        case::parse(&base_text, &base_case, overrides)
            .map(|_| ())
            .map_err(|e: CaseError| invalid(path, key, e.to_string()))
    };
    check("base_case", &[])?;
    let set = spec.set;
    check("set", &set)?;

    let axes = parse_axes(path, spec.axis, &set, &check)?;
    let points = axes
        .iter()
        .try_fold(1usize, |n, a| n.checked_mul(a.values.len()))
        .filter(|&n| n <= MAX_GRID_POINTS);
    if points.is_none() {
        return Err(invalid(
            path,
            "axis",
            format!("the grid has more than {MAX_GRID_POINTS} points"),
        ));
    }

    let chart_x_axis = match spec.chart.x_axis {
        None => axes.len() - 1,
        Some(x) => axes.iter().position(|a| a.name == x).ok_or_else(|| {
            invalid(
                path,
                "chart.x_axis",
                format!(
                    "no axis named `{x}` (axes: {})",
                    axes.iter()
                        .map(|a| a.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })?,
    };
    let study = Study {
        name,
        description: spec.description,
        source: path.to_path_buf(),
        text: text.to_string(),
        base_case,
        base_text,
        set,
        axes,
        chart_x_axis,
        chart_cell_entry: spec.chart.cell_entry,
    };
    let mut seen = HashSet::new();
    if let Some(p) = study
        .points()
        .into_iter()
        .find(|p| !seen.insert(p.dir_name.clone()))
    {
        return Err(invalid(
            path,
            "axis",
            format!(
                "two grid points share the run folder `{}` (labels differ only in characters \
                 the folder name replaces by `_`)",
                p.dir_name
            ),
        ));
    }
    Ok(study)
}

/// Checks overrides (`--set` strings) on the base case; the key names them in an error.
type OverrideCheck<'a> = dyn Fn(&str, &[String]) -> Result<(), StudyError> + 'a;

/// The study's axes, each checked (names unique and not a `sweep.csv` column, every value's
/// overrides valid on the base case: `check`).
fn parse_axes(
    path: &Path,
    specs: Vec<AxisSpec>,
    set: &[String],
    check: &OverrideCheck<'_>,
) -> Result<Vec<Axis>, StudyError> {
    if specs.is_empty() {
        return Err(invalid(
            path,
            "axis",
            "the study needs at least one [[axis]]",
        ));
    }
    let mut axes: Vec<Axis> = Vec::new();
    for (a, spec) in specs.into_iter().enumerate() {
        let at = KeyPath::default().key("axis").index(a);
        let axis = parse_axis(path, &at, spec)?;
        if FIXED_COLUMNS.contains(&axis.name.as_str()) {
            return Err(invalid(
                path,
                at.key("name"),
                format!(
                    "`{}` is a column of sweep.csv; name the axis otherwise",
                    axis.name
                ),
            ));
        }
        if axes.iter().any(|b| b.name == axis.name) {
            return Err(invalid(
                path,
                at.key("name"),
                format!("a second axis named `{}`", axis.name),
            ));
        }
        for (v, value) in axis.values.iter().enumerate() {
            let mut overrides = set.to_vec();
            overrides.extend(value.set.iter().cloned());
            check(
                &at.key("values").index(v).key("set").to_string(),
                &overrides,
            )?;
        }
        axes.push(axis);
    }
    Ok(axes)
}

/// The axis of `spec` (at `at` in the study), its values read and checked.
fn parse_axis(path: &Path, at: &KeyPath, spec: AxisSpec) -> Result<Axis, StudyError> {
    if spec.name.trim().is_empty() {
        return Err(invalid(path, at.key("name"), "must not be empty"));
    }
    if spec.values.is_empty() {
        return Err(invalid(
            path,
            at.key("values"),
            "the axis needs at least one value",
        ));
    }
    let mut values = Vec::with_capacity(spec.values.len());
    for (v, raw) in spec.values.into_iter().enumerate() {
        let key = at.key("values").index(v);
        let value = match (&spec.key, raw) {
            (Some(k), toml::Value::Table(_)) => {
                return Err(invalid(
                    path,
                    key,
                    format!("with `key = \"{k}\"` each value is a plain TOML value (1.5, \"text\", true), not a table"),
                ))
            }
            (Some(k), value) => AxisValue {
                label: match &value {
                    toml::Value::String(s) => s.clone(),
                    other => other.to_string(),
                },
                set: vec![format!("{k}={value}")],
            },
            (None, toml::Value::Table(table)) => {
                let spec: ValueSpec = keys::from_table(&table, &key).map_err(rejected(path))?;
                if spec.set.is_empty() {
                    return Err(invalid(path, key.key("set"), "needs at least one KEY=VALUE"));
                }
                AxisValue {
                    label: spec.label,
                    set: spec.set,
                }
            }
            (None, _) => {
                return Err(invalid(
                    path,
                    key,
                    "expected { label = \"...\", set = [\"KEY=VALUE\", ...] }, or give the axis a `key` for plain values",
                ))
            }
        };
        if value.label.trim().is_empty() {
            return Err(invalid(path, key.key("label"), "must not be empty"));
        }
        if let Some(w) = values
            .iter()
            .position(|o: &AxisValue| sanitise_label(&o.label) == sanitise_label(&value.label))
        {
            return Err(invalid(
                path,
                key.key("label"),
                format!(
                    "`{}` gives the same run folder name as value {w} (`{}`)",
                    value.label, values[w].label
                ),
            ));
        }
        values.push(value);
    }
    Ok(Axis {
        name: spec.name,
        values,
    })
}

// ---------------------------------------------------------------------------------------------
// Grid
// ---------------------------------------------------------------------------------------------

/// Every combination of one index per axis of the given sizes, the first axis varying slowest:
/// Π sizes combinations (none if an axis is empty, one empty combination for no axes).
pub fn grid(sizes: &[usize]) -> Vec<Vec<usize>> {
    let mut out = vec![Vec::new()];
    for &n in sizes {
        out = out
            .into_iter()
            .flat_map(|prefix: Vec<usize>| {
                (0..n).map(move |i| {
                    let mut p = prefix.clone();
                    p.push(i);
                    p
                })
            })
            .collect();
    }
    out
}

/// A label as a folder-name part: ASCII letters, digits, `-`, `_` and `.` are kept, anything
/// else becomes `_`; a leading `.` becomes `_` (no hidden folders, no `.` or `..`); at most
/// [`MAX_LABEL_CHARS`] characters; never empty.
pub fn sanitise_label(label: &str) -> String {
    let mut s: String = label
        .trim()
        .chars()
        .take(MAX_LABEL_CHARS)
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.starts_with('.') {
        s.replace_range(..1, "_");
    }
    if s.is_empty() {
        s.push('_');
    }
    s
}

impl Study {
    /// The grid points, first axis slowest.
    fn points(&self) -> Vec<GridPoint> {
        let sizes: Vec<usize> = self.axes.iter().map(|a| a.values.len()).collect();
        grid(&sizes)
            .into_iter()
            .map(|indices| {
                let values: Vec<&AxisValue> = indices
                    .iter()
                    .zip(&self.axes)
                    .map(|(&i, a)| &a.values[i])
                    .collect();
                GridPoint {
                    labels: values.iter().map(|v| v.label.clone()).collect(),
                    overrides: values.iter().flat_map(|v| v.set.iter().cloned()).collect(),
                    dir_name: values
                        .iter()
                        .map(|v| sanitise_label(&v.label))
                        .collect::<Vec<_>>()
                        .join(LABEL_SEPARATOR),
                    indices,
                }
            })
            .collect()
    }

    /// Loads and resolves the case of a grid point: base case, study `set`, axis overrides.
    fn resolve(&self, point: &GridPoint) -> Result<ResolvedCase, CaseError> {
        let mut overrides = self.set.clone();
        overrides.extend(point.overrides.iter().cloned());
        let file = case::parse(&self.base_text, &self.base_case, &overrides)?;
        case::resolve(file, &self.base_case)
    }
}

// ---------------------------------------------------------------------------------------------
// Dry run
// ---------------------------------------------------------------------------------------------

/// Resolves every grid point without running it: one line per point with its particle counts,
/// initial time step and estimated steps, or why it is invalid; then the number of valid points.
pub fn dry_run(study: &Study) -> String {
    let mut s = String::new();
    let points = study.points();
    let mut valid = 0usize;
    for point in &points {
        match study.resolve(point) {
            Ok(case) => {
                valid += 1;
                let counts = report::counts(&case);
                let total: usize = counts.values().sum();
                let t = &case.time_step;
                let _ = writeln!(
                    s,
                    "{}: {total} particles ({}), dt = {:.4e} s ({} limit), about {} steps to t = {} s",
                    point.dir_name,
                    counts
                        .iter()
                        .map(|(k, n)| format!("{n} {k}"))
                        .collect::<Vec<_>>()
                        .join(", "),
                    t.min(),
                    t.limiting(),
                    case.steps_estimate,
                    case.file.time.end_s
                );
            }
            Err(e) => {
                let _ = writeln!(s, "{}: invalid: {e}", point.dir_name);
            }
        }
    }
    let _ = writeln!(
        s,
        "{}: {} grid points, {valid} valid",
        study.name,
        points.len()
    );
    s
}

// ---------------------------------------------------------------------------------------------
// Running
// ---------------------------------------------------------------------------------------------

/// The part of a run's `summary.json` a sweep reads back after a diverged or failed run.
#[derive(serde::Deserialize)]
struct SummaryView {
    steps: u64,
    wall_time_s: f64,
    particle_steps_per_second: f64,
    validation: Vec<ValidationResult>,
}

fn max_value(validation: &[ValidationResult]) -> Option<f64> {
    validation.iter().map(|v| v.value).reduce(f64::max)
}

/// Runs one grid point into `DIR/runs/<point>`; every outcome is a record.
fn execute(study: &Study, point: &GridPoint, out_dir: &Path, threads: usize) -> RunRecord {
    let started = Instant::now();
    let run_dir = format!("runs/{}", point.dir_name);
    let mut record = RunRecord {
        indices: point.indices.clone(),
        labels: point.labels.clone(),
        overrides: point.overrides.clone(),
        run_dir: run_dir.clone(),
        status: Status::Invalid,
        failure: None,
        message: None,
        validation: Vec::new(),
        max_validation_error: None,
        wall_time_s: 0.0,
        steps: None,
        particle_steps_per_second: None,
    };
    let case = match study.resolve(point) {
        Ok(case) => case,
        Err(e) => {
            record.message = Some(e.to_string());
            record.wall_time_s = started.elapsed().as_secs_f64();
            return record;
        }
    };
    let dir = out_dir.join(&run_dir);
    // No stop request: the command line registers SIGINT and SIGTERM for `run` only, so a
    // signal ends a sweep, and the runs in it, at once (the default action). The sweep owns
    // its points' folders: an earlier sweep's run there is replaced, its summary too (it must
    // not be read back as this run's).
    let options = RunOptions {
        threads: Some(threads),
        existing: run::ExistingRun::Overwrite,
        ..RunOptions::new(&dir)
    };
    let outcome =
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run::run(&case, &options)));
    let from_summary = |record: &mut RunRecord, s: &Summary| {
        record.steps = Some(s.steps);
        record.particle_steps_per_second = Some(s.particle_steps_per_second);
        record.validation = s
            .validation
            .iter()
            .map(|v| ValidationResult {
                name: v.name.clone(),
                value: v.value,
                tolerance: v.tolerance,
                passed: v.passed,
            })
            .collect();
    };
    let read_back = |record: &mut RunRecord| {
        let view = std::fs::read_to_string(dir.join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<SummaryView>(&t).ok());
        if let Some(v) = view {
            record.steps = Some(v.steps);
            record.particle_steps_per_second = Some(v.particle_steps_per_second);
            record.wall_time_s = v.wall_time_s;
            record.validation = v.validation;
        }
    };
    record.wall_time_s = started.elapsed().as_secs_f64();
    match outcome {
        Ok(Ok(summary)) => {
            record.status = Status::Completed;
            from_summary(&mut record, &summary);
            record.wall_time_s = summary.wall_time_s;
        }
        Ok(Err(RunError::Diverged(u))) => {
            record.status = Status::Diverged;
            record.steps = Some(u.step);
            read_back(&mut record);
            record.failure = Some(*u);
        }
        Ok(Err(e)) => {
            record.status = Status::Failed;
            record.message = Some(e.to_string());
            // A folder the run could not claim holds another run's summary, not this one's.
            if !matches!(e, RunError::Folder(_)) {
                read_back(&mut record);
            }
        }
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "no message".into());
            record.status = Status::Failed;
            record.message = Some(format!("the solver panicked: {what}"));
        }
    }
    record.max_validation_error = max_value(&record.validation);
    record
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> SweepError + '_ {
    move |source| SweepError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Runs every grid point, `options.jobs` at a time, and writes the sweep's files (see the
/// module docs). `on_finished(record, finished, total)` is called once per run as it ends (from
/// the worker threads, one call at a time). Returns the records in grid order.
pub fn run(
    study: &Study,
    options: &SweepOptions,
    on_finished: &(dyn Fn(&RunRecord, usize, usize) + Sync),
) -> Result<Vec<RunRecord>, SweepError> {
    let out = options.out_dir.as_path();
    std::fs::create_dir_all(out.join("runs")).map_err(io_error(out))?;
    let copy_path = out.join("study.toml");
    let source = std::fs::canonicalize(&study.source).unwrap_or_else(|_| study.source.clone());
    let copy = format!(
        "# Copy of {} (base_case is relative to that file's folder).\n{}",
        source.display(),
        study.text
    );
    write_atomic(&copy_path, copy.as_bytes()).map_err(io_error(&copy_path))?;

    let points = study.points();
    let total = points.len();
    let threads = options.threads_per_run();
    let next = AtomicUsize::new(0);
    let records: Mutex<Vec<Option<RunRecord>>> = Mutex::new(vec![None; total]);
    std::thread::scope(|scope| {
        for _ in 0..options.jobs.clamp(1, total.max(1)) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(point) = points.get(i) else {
                    break;
                };
                let record = execute(study, point, out, threads);
                let mut done = records.lock().unwrap_or_else(PoisonError::into_inner);
                on_finished(&record, done.iter().flatten().count() + 1, total);
                done[i] = Some(record);
                // Partial tables for a long sweep; the final write below reports errors.
                let _ = write_tables(
                    study,
                    out,
                    &done.iter().flatten().cloned().collect::<Vec<_>>(),
                );
            });
        }
    });
    let records: Vec<RunRecord> = records
        .into_inner()
        .unwrap_or_else(PoisonError::into_inner)
        .into_iter()
        .flatten()
        .collect();
    write_tables(study, out, &records)?;
    outcome_chart(study, &records).write_png_and_svg(&out.join("sweep"))?;
    Ok(records)
}

// ---------------------------------------------------------------------------------------------
// Tables and chart
// ---------------------------------------------------------------------------------------------

/// Validation entry names over all runs, in order of first appearance.
fn validation_names(records: &[RunRecord]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for v in records.iter().flat_map(|r| &r.validation) {
        if !names.contains(&v.name) {
            names.push(v.name.clone());
        }
    }
    names
}

/// A CSV field, quoted when it holds a comma, quote or line break (RFC 4180).
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn opt<T: ToString>(v: Option<T>) -> String {
    v.map(|v| v.to_string()).unwrap_or_default()
}

/// `sweep.csv`: a header, then one row per record (columns: the module docs, docs/user-guide.md).
fn csv(study: &Study, records: &[RunRecord]) -> String {
    let names = validation_names(records);
    let mut header: Vec<String> = study.axes.iter().map(|a| a.name.clone()).collect();
    header.extend(FIXED_COLUMNS[..6].iter().map(|c| c.to_string()));
    for n in &names {
        header.push(n.clone());
        header.push(format!("{n}_passed"));
    }
    header.extend(FIXED_COLUMNS[6..].iter().map(|c| c.to_string()));
    let mut s = String::new();
    let line = |s: &mut String, fields: Vec<String>| {
        let row: Vec<String> = fields.iter().map(|f| csv_field(f)).collect();
        s.push_str(&row.join(","));
        s.push('\n');
    };
    line(&mut s, header);
    for r in records {
        let mut row = r.labels.clone();
        row.push(r.overrides.join(";"));
        row.push(r.status.name().into());
        row.push(opt(r.failure.as_ref().map(|u| u.time_s)));
        row.push(opt(r.failure.as_ref().map(|u| u.field.to_string())));
        row.push(opt(r.failure.as_ref().map(|u| u.reason.clone())));
        row.push(r.message.clone().unwrap_or_default());
        for n in &names {
            let v = r.validation.iter().find(|v| &v.name == n);
            row.push(opt(v.map(|v| v.value)));
            row.push(opt(v.map(|v| v.passed)));
        }
        row.push(opt(r.max_validation_error));
        row.push(r.wall_time_s.to_string());
        row.push(opt(r.steps));
        row.push(opt(r.particle_steps_per_second));
        row.push(r.run_dir.clone());
        line(&mut s, row);
    }
    s
}

/// `sweep.json`: the study (name, files, axes, chart settings) and the records.
fn json(study: &Study, records: &[RunRecord]) -> serde_json::Value {
    serde_json::json!({
        "study": study.name,
        "description": study.description,
        "study_file": study.source,
        "base_case": study.base_case,
        "set": study.set,
        "axes": study.axes,
        "validation_names": validation_names(records),
        "chart": {
            "x_axis": study.axes.get(study.chart_x_axis).map(|a| a.name.as_str()),
            "cell_entry": study.chart_cell_entry,
        },
        "runs": records,
    })
}

fn write_tables(study: &Study, out: &Path, records: &[RunRecord]) -> Result<(), SweepError> {
    let csv_path = out.join("sweep.csv");
    write_atomic(&csv_path, csv(study, records).as_bytes()).map_err(io_error(&csv_path))?;
    let json_path = out.join("sweep.json");
    let text = serde_json::to_string_pretty(&json(study, records))
        .map_err(|e| io_error(&json_path)(std::io::Error::other(e)))?;
    write_atomic(&json_path, text.as_bytes()).map_err(io_error(&json_path))
}

/// The outcome grid: the chart's x axis along the columns, every other axis combined (in
/// axis order, labels joined by ` / `) along the rows.
fn outcome_chart(study: &Study, records: &[RunRecord]) -> GridChart {
    let x = study.chart_x_axis.min(study.axes.len().saturating_sub(1));
    let others: Vec<&Axis> = study
        .axes
        .iter()
        .enumerate()
        .filter(|(a, _)| *a != x)
        .map(|(_, axis)| axis)
        .collect();
    let row_combinations = grid(&others.iter().map(|a| a.values.len()).collect::<Vec<_>>());
    let rows: Vec<String> = row_combinations
        .iter()
        .map(|c| {
            c.iter()
                .zip(&others)
                .map(|(&i, a)| a.values[i].label.as_str())
                .collect::<Vec<_>>()
                .join(" / ")
        })
        .collect();
    let columns: Vec<String> = study
        .axes
        .get(x)
        .map(|a| a.values.iter().map(|v| v.label.clone()).collect())
        .unwrap_or_default();
    let blank = GridCell {
        color: [0xFF, 0xFF, 0xFF],
        text: String::new(),
    };
    let mut cells = vec![blank; rows.len() * columns.len()];
    for r in records {
        let column = r.indices.get(x).copied().unwrap_or(0);
        let other: Vec<usize> = (0..study.axes.len())
            .filter(|&a| a != x)
            .map(|a| r.indices.get(a).copied().unwrap_or(0))
            .collect();
        let row = row_combinations
            .iter()
            .position(|c| *c == other)
            .unwrap_or(0);
        if let Some(cell) = cells.get_mut(row * columns.len() + column) {
            *cell = GridCell {
                color: r.outcome().color(),
                text: r.cell_text(study.chart_cell_entry.as_deref()),
            };
        }
    }
    GridChart {
        title: format!("{}: outcome of each run", study.name),
        x_label: study
            .axes
            .get(x)
            .map(|a| a.name.clone())
            .unwrap_or_default(),
        y_label: others
            .iter()
            .map(|a| a.name.as_str())
            .collect::<Vec<_>>()
            .join(" / "),
        columns,
        rows,
        cells,
        legend: Outcome::ALL
            .iter()
            .map(|o| {
                let text = match &study.chart_cell_entry {
                    Some(entry) => o.legend().replace("max validation error", entry),
                    None => o.legend().to_string(),
                };
                (text, o.color())
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_is_the_cartesian_product_first_axis_slowest() {
        assert_eq!(grid(&[]), vec![Vec::<usize>::new()]);
        assert_eq!(grid(&[3]), vec![vec![0], vec![1], vec![2]]);
        assert_eq!(
            grid(&[2, 3]),
            [[0, 0], [0, 1], [0, 2], [1, 0], [1, 1], [1, 2]]
        );
        let g = grid(&[2, 3, 2]);
        assert_eq!(g.len(), 12);
        assert_eq!(g[0], [0, 0, 0]);
        assert_eq!(g[1], [0, 0, 1]);
        assert_eq!(g[2], [0, 1, 0]);
        assert_eq!(g[11], [1, 2, 1]);
        let unique: HashSet<&Vec<usize>> = g.iter().collect();
        assert_eq!(unique.len(), g.len());
        assert!(grid(&[2, 0, 3]).is_empty());
    }

    #[test]
    fn entry_patterns_match_with_stars() {
        for (pattern, name, expected) in [
            ("open_profile", "open_profile", true),
            ("open_profile", "open_profile_phase0", false),
            ("open_*", "open_profile", true),
            (
                "co_current_*_steady_max",
                "co_current_water_steady_max",
                true,
            ),
            ("*_steady_max", "co_current_water_steady_max", true),
            ("*_steady_max", "poiseuille_transient_max", false),
            ("a*b*c", "abc", true),
            ("a*b*c", "axxbyyc", true),
            ("a*b*c", "acb", false),
            ("a*a", "a", false),
            ("*", "", true),
            ("*", "anything", true),
            ("", "x", false),
        ] {
            assert_eq!(entry_matches(pattern, name), expected, "{pattern} ~ {name}");
        }
    }

    #[test]
    fn labels_become_safe_folder_names() {
        assert_eq!(sanitise_label("zheng_chen"), "zheng_chen");
        assert_eq!(sanitise_label("1.5"), "1.5");
        assert_eq!(sanitise_label("1e-3"), "1e-3");
        assert_eq!(sanitise_label("δ = 0.1 / Tait"), "____0.1___Tait");
        assert_eq!(sanitise_label(".."), "_.");
        assert_eq!(sanitise_label(" rho = 1e-3 kg/m^3 "), "rho___1e-3_kg_m_3");
        assert_eq!(sanitise_label("a/b\\c"), "a_b_c");
        assert_eq!(sanitise_label("."), "_");
        assert_eq!(sanitise_label(".hidden"), "_hidden");
        assert_eq!(sanitise_label(""), "_");
        assert_eq!(sanitise_label("ρ"), "_");
        let long = "x".repeat(3 * MAX_LABEL_CHARS);
        assert_eq!(sanitise_label(&long).len(), MAX_LABEL_CHARS);
    }

    const BASE: &str = "../cases/poiseuille_2d.toml";

    fn study(text: &str) -> Result<Study, StudyError> {
        // The study "file" sits in the crate's tests/ folder, so BASE resolves.
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests")
            .join("study.toml");
        parse(text, &path)
    }

    fn key_of(e: StudyError) -> String {
        match e {
            StudyError::Invalid { key, .. } => key,
            other => panic!("expected a key error, got {other}"),
        }
    }

    #[test]
    fn points_combine_labels_and_overrides_in_axis_order() {
        let s = study(&format!(
            r#"
            name = "t"
            base_case = "{BASE}"
            set = ["time.end_s=0.1"]
            [[axis]]
            name = "diffusion"
            values = [ {{ label = "zc", set = ["physics.density_diffusion.kind=zheng_chen"] }},
                       {{ label = "none", set = ["physics.density_diffusion.kind=none"] }} ]
            [[axis]]
            name = "ratio"
            key = "particles.smoothing_length_ratio"
            values = [1.3, 1.5, 2.0]
            "#
        ))
        .unwrap();
        let points = s.points();
        assert_eq!(points.len(), 6);
        assert_eq!(points[1].labels, ["zc", "1.5"]);
        assert_eq!(points[1].dir_name, "zc__1.5");
        assert_eq!(
            points[5].overrides,
            [
                "physics.density_diffusion.kind=none",
                "particles.smoothing_length_ratio=2.0"
            ]
        );
        assert_eq!(s.chart_x_axis, 1);
        assert!(s.resolve(&points[0]).is_ok());
    }

    #[test]
    fn bad_studies_name_the_key() {
        let axis = r#"[[axis]]
            name = "a"
            key = "time.end_s"
            values = [0.1]"#;
        let cases = [
            (format!("name = \"t\"\nbase_case = \"{BASE}\"\nbogus = 1\n{axis}"), "bogus"),
            (format!("base_case = \"{BASE}\"\n{axis}"), "name"),
            (format!("name = \"t\"\nbase_case = \"missing.toml\"\n{axis}"), "base_case"),
            (format!("name = \"t\"\nbase_case = \"{BASE}\"\nset = [\"time.end_s\"]\n{axis}"), "set"),
            (format!("name = \"t\"\nbase_case = \"{BASE}\""), "axis"),
            (
                format!("name = \"t\"\nbase_case = \"{BASE}\"\n[[axis]]\nname = \"a\"\nvalues = [{{ label = \"x\", set = [\"physics.foo=1\"] }}]"),
                "axis[0].values[0].set",
            ),
            (
                format!("name = \"t\"\nbase_case = \"{BASE}\"\n[[axis]]\nname = \"a\"\nvalues = [{{ lable = \"x\", set = [] }}]"),
                "axis[0].values[0].lable",
            ),
            (
                format!("name = \"t\"\nbase_case = \"{BASE}\"\n{axis}\n[[axis]]\nname = \"a\"\nkey = \"time.end_s\"\nvalues = [0.2]"),
                "axis[1].name",
            ),
            (
                format!("name = \"t\"\nbase_case = \"{BASE}\"\n[[axis]]\nname = \"a\"\nkey = \"time.end_s\"\nvalues = [\"a/b\", \"a_b\"]"),
                "axis[0].values[1].label",
            ),
            (format!("name = \"t\"\nbase_case = \"{BASE}\"\n{axis}\n[chart]\nx_axis = \"b\""), "chart.x_axis"),
            (format!("name = \"t\"\nbase_case = \"{BASE}\"\n{axis}\n[chart]\ny_axis = \"a\""), "chart.y_axis"),
            // Keys inside arrays of tables are named with their index.
            (
                format!("name = \"t\"\nbase_case = \"{BASE}\"\n{axis}\n[[axis]]\nname = \"b\"\nkee = \"time.end_s\"\nvalues = [0.2]"),
                "axis[1].kee",
            ),
            (
                format!("name = \"t\"\nbase_case = \"{BASE}\"\n{axis}\n[[axis]]\nkey = \"time.end_s\"\nvalues = [0.2]"),
                "axis[1].name",
            ),
            (
                format!("name = \"t\"\nbase_case = \"{BASE}\"\n[[axis]]\nname = \"a\"\nvalues = [{{ label = \"x\", set = [\"time.end_s=0.2\"] }}, {{ label = 2, set = [\"time.end_s=0.3\"] }}]"),
                "axis[0].values[1].label",
            ),
            (format!("name = \"t\"\nbase_case = \"{BASE}\"\nset = [\"time.end_s=0.2\", 3]\n{axis}"), "set[1]"),
            (format!("name = \"t\"\nbase_case = \"{BASE}\"\n{axis}\n[chart]\nx_axis = 1"), "chart.x_axis"),
        ];
        for (text, key) in cases {
            assert_eq!(key_of(study(&text).unwrap_err()), key, "{text}");
        }
    }

    #[test]
    fn a_value_of_the_wrong_type_is_named_with_what_was_expected() {
        let head = format!("name = \"t\"\nbase_case = \"{BASE}\"\n");
        let axis = "[[axis]]\nname = \"a\"\nkey = \"time.end_s\"\nvalues = [0.1]\n";
        let cases = [
            (format!("{head}axis = 1"), "key `axis`: invalid type: integer `1`, expected an array of tables: one [[axis]] section per axis"),
            (format!("{head}set = \"time.end_s=1\"\n{axis}"), "key `set`: invalid type: string \"time.end_s=1\", expected an array of \"KEY=VALUE\" strings"),
            (format!("{head}chart = 1\n{axis}"), "key `chart`: invalid type: integer `1`, expected a [chart] table"),
            (format!("{head}description = 1979-05-27\n{axis}"), "key `description`: invalid type: datetime `1979-05-27`, expected a string"),
            (format!("{head}[[axis]]\nname = \"a\"\nvalues = [{{ label = \"x\", set = \"time.end_s=1\" }}]"), "key `axis[0].values[0].set`: invalid type: string \"time.end_s=1\", expected an array of \"KEY=VALUE\" strings"),
            (format!("{head}[[axis]]\nname = \"a\"\nvalues = [{{ label = 1979-05-27, set = [] }}]"), "key `axis[0].values[0].label`: invalid type: datetime `1979-05-27`, expected a string"),
        ];
        for (text, expected) in cases {
            let message = study(&text).map_or_else(|e| e.to_string(), |_| "accepted".into());
            assert!(
                message.contains(expected),
                "{message}\nexpected: {expected}"
            );
        }
    }

    fn record(indices: Vec<usize>, status: Status, validation: &[(f64, bool)]) -> RunRecord {
        let validation: Vec<ValidationResult> = validation
            .iter()
            .enumerate()
            .map(|(k, &(value, passed))| ValidationResult {
                name: format!("v{k}"),
                value,
                tolerance: 0.1,
                passed,
            })
            .collect();
        RunRecord {
            labels: indices.iter().map(|i| i.to_string()).collect(),
            indices,
            overrides: vec!["a=1".into(), "b=2".into()],
            run_dir: "runs/x".into(),
            status,
            failure: None,
            message: (status == Status::Invalid).then(|| "bad, \"really\"".into()),
            max_validation_error: max_value(&validation),
            validation,
            wall_time_s: 1.0,
            steps: Some(3),
            particle_steps_per_second: Some(10.0),
        }
    }

    #[test]
    fn log_line_gives_a_verdict_only_for_a_completed_run() {
        let passed = record(vec![0], Status::Completed, &[(0.05, true)]).log_line();
        assert!(passed.contains("(passed)"), "{passed}");
        let failed = record(vec![0], Status::Completed, &[(0.5, false)]).log_line();
        assert!(failed.contains("(FAILED)"), "{failed}");
        let diverged = record(vec![0], Status::Diverged, &[(0.0, true)]).log_line();
        assert!(diverged.contains("up to the stop"), "{diverged}");
        assert!(!diverged.contains("passed"), "{diverged}");
    }

    #[test]
    fn csv_has_a_column_per_axis_and_validation_entry_and_quotes_fields() {
        let s = study(&format!(
            "name = \"t\"\nbase_case = \"{BASE}\"\n[[axis]]\nname = \"a\"\nkey = \"time.end_s\"\nvalues = [0.1, 0.2]"
        ))
        .unwrap();
        let records = [
            record(vec![0], Status::Completed, &[(0.05, true), (0.2, false)]),
            record(vec![1], Status::Invalid, &[]),
        ];
        let text = csv(&s, &records);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        assert!(lines[0].starts_with("a,overrides,status,"));
        assert!(lines[0].contains(",v0,v0_passed,v1,v1_passed,max_validation_error,"));
        assert!(lines[1].starts_with("0,a=1;b=2,completed,"));
        assert!(lines[1].contains(",0.05,true,0.2,false,0.2,"));
        assert!(lines[2].contains(",\"bad, \"\"really\"\"\","));
        assert_eq!(records[0].outcome(), Outcome::OutOfTolerance);
        assert_eq!(records[0].cell_text(None), "2.00e-1");
        assert_eq!(records[0].cell_text(Some("v0")), "5.00e-2");
        assert_eq!(records[0].cell_text(Some("v*")), "2.00e-1");
        assert_eq!(records[0].cell_text(Some("w*")), "completed");
        assert_eq!(records[1].cell_text(None), "invalid");
    }

    #[test]
    fn chart_puts_each_run_in_its_cell() {
        let s = study(&format!(
            r#"name = "t"
            base_case = "{BASE}"
            [[axis]]
            name = "a"
            key = "time.end_s"
            values = [0.1, 0.2, 0.3]
            [[axis]]
            name = "b"
            key = "time.output_interval_s"
            values = [0.01, 0.02]
            [chart]
            x_axis = "a""#
        ))
        .unwrap();
        let records: Vec<RunRecord> = grid(&[3, 2])
            .into_iter()
            .map(|ix| {
                let status = if ix == [2, 1] {
                    Status::Diverged
                } else {
                    Status::Completed
                };
                record(ix, status, &[(0.01, true)])
            })
            .collect();
        let chart = outcome_chart(&s, &records);
        assert_eq!(chart.columns, ["0.1", "0.2", "0.3"]);
        assert_eq!(chart.rows, ["0.01", "0.02"]);
        assert_eq!((chart.x_label.as_str(), chart.y_label.as_str()), ("a", "b"));
        // Run (a = 2, b = 1) is in row 1, column 2.
        assert_eq!(chart.cells[3 + 2].color, Outcome::Diverged.color());
        assert_eq!(chart.cells[0].color, Outcome::Passed.color());
    }
}

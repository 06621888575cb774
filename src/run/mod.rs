//! Running a case: the time loop as a short pipeline over its parts.
//!
//! ```text
//! setup → [restore a checkpoint] → validators → first snapshot → [coupling handshake] →
//! [series.h5]
//! loop:  step to min(next output time, window end) → after the step: progress, open-boundary
//!        monitor row → [window end: outflow out, record, next inflow] →
//!        [output time: snapshot, validation samples, series flush, checkpoint]
//! end:   [coupling: abort or final heartbeat] → series flush → [final snapshot and
//!        checkpoint of a stopped run] → verdicts and charts → summary.json
//! ```
//!
//! The parts live in `run/output.rs` (snapshots, series, coupling windows, restart),
//! `run/validate.rs` (references built from the resolved case, sampled at output times, judged
//! at the end) and `run/record.rs` (what a checkpoint carries). A run ends in one `Stop` (or an
//! I/O error).
//!
//! Output layout (a contract; see `docs/user-guide.md`, "Output"):
//!
//! ```text
//! DIR/case.toml                              resolved case (derived quantities in the header)
//! DIR/particles/particles_NNNNNN.h5part      one H5Part-compatible snapshot per output time
//! DIR/particles.xmf                          XDMF temporal collection, rewritten after each snapshot
//! DIR/summary.json                           status, counts, throughput, validation
//! DIR/series.h5                              open boundaries: per-step time series (flushed at
//!                                            every output time and every 1000 steps)
//! DIR/charts/*.png, *.svg                    validation charts
//! DIR/checkpoints/checkpoint_<step>.ckpt      the complete state at the last two output times
//!                                            (`--restart`; see `io::checkpoint`)
//! ```

pub mod folder;
mod output;
mod record;
mod validate;

pub use validate::{
    co_current_reference, hydrostatic_reference, open_monitor, poiseuille_reference,
};

use crate::case::ResolvedCase;
use crate::coupling::{Coupler, CouplingError};
use crate::diagnostics::{CountLimit, HealthLimits, Unphysical};
use crate::integrate::TimeStepFactors;
use crate::io::snapshot::SnapshotError;
use crate::io::write_atomic;
use crate::particles::Kind;
use crate::report;
use crate::setup;
use crate::solver::{Damping, Solver, SolverOptions, StageTimes};
use crate::validation::steady::Steadiness;
use crate::validation::turbulent_channel::TurbulenceReference;
use crate::validation::ValidationEntry;
pub use folder::ExistingRun;
use output::{Output, Series};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;
use validate::Validators;

/// Rows of `series.h5` buffered at most between two flushes (besides every output time).
pub(crate) const SERIES_FLUSH_ROWS: usize = 1000;

/// What a run tells about its progress, after every step; the command line draws it (the
/// library prints nothing).
pub trait ProgressSink: Send {
    /// The state after a step: simulated time [s], step count, last time step [s].
    fn update(&mut self, time_s: f64, step: u64, dt_s: f64);
    /// The run loop has ended.
    fn finish(&mut self) {}
}

/// No progress report.
pub struct NoProgress;

impl ProgressSink for NoProgress {
    fn update(&mut self, _time_s: f64, _step: u64, _dt_s: f64) {}
}

/// Options of one run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Output directory.
    pub out_dir: PathBuf,
    /// Worker threads (None: all cores).
    pub threads: Option<usize>,
    /// Replay the coupling from this record instead of talking to a partner (`--replay`).
    pub replay: Option<std::sync::Arc<crate::coupling::record::Record>>,
    /// Continue from this checkpoint (`--restart`).
    pub restart: Option<std::sync::Arc<crate::io::checkpoint::Checkpoint>>,
    /// A request to stop, polled before every step: 0 while none, else the number of the
    /// signal that asked for it (the command line registers SIGINT and SIGTERM on it). A
    /// request ends the run cleanly: final snapshot and checkpoint, `summary.json` with status
    /// `interrupted`, [`RunError::Interrupted`] naming the signal. None: the run is never
    /// asked to stop.
    pub stop: Option<std::sync::Arc<AtomicUsize>>,
    /// What to do when `out_dir` already holds a run ([`folder`]); a restart into its
    /// checkpoint's own folder continues that run instead.
    pub existing: ExistingRun,
}

impl RunOptions {
    /// A run into `out_dir` on every core, from the case's start, with no partner record and no
    /// stop request; set the other fields for more.
    pub fn new(out_dir: impl Into<PathBuf>) -> Self {
        Self {
            out_dir: out_dir.into(),
            threads: None,
            replay: None,
            restart: None,
            stop: None,
            existing: ExistingRun::Refuse,
        }
    }

    /// The signal that asked the run to stop, if one did.
    fn stop_signal(&self) -> Option<i32> {
        match self.stop.as_ref()?.load(Ordering::Relaxed) {
            0 => None,
            s => Some(s as i32),
        }
    }
}

/// Why a run did not complete.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// An output file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A snapshot could not be written.
    #[error(transparent)]
    Snapshot(#[from] SnapshotError),
    /// The time series could not be written.
    #[error(transparent)]
    Series(#[from] crate::io::series::SeriesError),
    /// The thread pool could not be built.
    #[error("cannot start {threads} worker threads: {message}")]
    Threads {
        /// Requested threads.
        threads: usize,
        /// Why not.
        message: String,
    },
    /// The state went unphysical; a final snapshot and the summary were written.
    #[error("the run diverged at {0}; final snapshot and summary.json written")]
    Diverged(Box<Unphysical>),
    /// The coupling stopped the run (no partner, partner lost or aborted); a final snapshot
    /// and the summary were written.
    #[error("coupling stopped the run: {0}; final snapshot and summary.json written")]
    Coupling(#[from] crate::coupling::CouplingError),
    /// The output folder is not this run's to write (another run's, in use, or the case
    /// file's own): nothing was written.
    #[error(transparent)]
    Folder(#[from] folder::FolderError),
    /// A validation metric came out as NaN: the run reached its end but its check could not
    /// be measured (summary.json keeps the entry, failed).
    #[error("validation {name}: {metric} is not a number: the check could not be measured")]
    Unmeasured {
        /// The validation entry.
        name: String,
        /// Its metric.
        metric: String,
    },
    /// A checkpoint could not be written or restored.
    #[error("checkpoint: {0}")]
    Checkpoint(#[from] crate::io::checkpoint::CheckpointError),
    /// A stop request ([`RunOptions::stop`]: SIGINT or SIGTERM at the command line) ended the
    /// run; a final snapshot, checkpoint and the summary were written.
    #[error("interrupted by signal {signal} at t = {time_s} s; final snapshot, checkpoint and summary.json written")]
    Interrupted {
        /// The signal number.
        signal: i32,
        /// Simulated time [s].
        time_s: f64,
    },
}

/// The content of `summary.json`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Summary {
    /// `completed`, `diverged`, `coupling_failed` or `failed`.
    pub status: String,
    /// Case name.
    pub case: String,
    /// 2 or 3.
    pub dimension: usize,
    /// Steps taken.
    pub steps: u64,
    /// Simulated time reached [s].
    pub simulated_time_s: f64,
    /// Wall time of the run [s].
    pub wall_time_s: f64,
    /// Particles of each kind.
    pub particles: BTreeMap<String, usize>,
    /// Worker threads.
    pub threads: usize,
    /// Particles × steps / wall time of the time loop.
    pub particle_steps_per_second: f64,
    /// Wall time per stage [s].
    pub stage_times_s: StageTimes,
    /// Reference comparisons.
    pub validation: Vec<ValidationEntry>,
    /// Each phase's steady window: its drift and precision band against a tenth of the
    /// tolerance (Poiseuille and co-current cases; [`crate::validation::steady`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub steady_state: Vec<Steadiness>,
    /// Error of the reference comparison at each output time.
    pub validation_series: Vec<ValidationSample>,
    /// What failed, for a diverged run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failure: Option<Unphysical>,
    /// Why a `failed` run stopped (an output file could not be written).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// The coupling's counters and timings, for a coupled run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coupling: Option<crate::coupling::CouplingStats>,
    /// Open-boundary crossings and ablation metrics, for a case with open boundaries.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub open_boundary: Option<OpenSummary>,
    /// The turbulent channel's mean flow against its correlations, reported as ratios
    /// (`reference = { profile = "turbulent_channel" }`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub turbulence_reference: Option<TurbulenceReference>,
}

/// The open-boundary part of `summary.json`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct OpenSummary {
    /// Zone boundaries along x [m]: x_in0, x_in1 (inflow threshold), x_b1 (buffer
    /// threshold), x_o0 (outflow threshold), x_max (outlet).
    pub zones_m: [f64; 5],
    /// Flow-through time L/U_in [s].
    pub flow_through_s: f64,
    /// Cumulative crossings.
    pub totals: crate::boundaries::open::BoundaryTotals,
    /// RMS pressure fluctuation over the inflow, buffer and first channel height: each
    /// particle's deviation from its Eulerian cell's (2Δx) mean at the same step, over the
    /// steady window [Pa] (NaN without a steady window).
    pub pressure_fluctuation_rms_pa: f64,
    /// The same over ½ ρ0 U_in² of the first phase.
    pub pressure_fluctuation_rms_over_dynamic: f64,
    /// The same per zone [Pa] (the paper's Fig. 5 compares the inflow region).
    pub pressure_fluctuation_rms_by_zone_pa:
        crate::validation::open_channel::PressureFluctuationByZone,
    /// Largest |u|/U_in of an outflow particle over the run.
    pub outflow_speed_ratio_max: f64,
    /// Largest relative drift of the non-wall particle count from the initial count.
    pub particle_count_drift_max: f64,
    /// Largest relative drift of the count over the steady window.
    pub particle_count_steady_drift_max: f64,
    /// Largest number of particles inside a wall at one step (beyond its surface; a pipe's
    /// by more than half a spacing, `geometry::CURVED_SURFACE_SLACK_SPACINGS`).
    pub wall_crossings_max: usize,
    /// The farthest any non-wall particle came beyond a wall surface, in spacings (negative:
    /// the nearest any came to one).
    pub beyond_wall_max_dx: Option<f64>,
    /// The first particle seen beyond a wall (null when none was).
    pub first_wall_crossing: Option<crate::validation::open_channel::WallCrossing>,
    /// The steady profile's relative L2 errors with each bin's mean compared at the bin
    /// centre (the check compares it at the particles' mean height).
    pub profile_error_at_bin_centres: std::collections::BTreeMap<String, f64>,
    /// The developing pipe against its reference (a pipe with the Poiseuille reference).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub developing_pipe: Option<crate::validation::open_channel::DevelopingPipeReport>,
    /// The turbulent pipe's mean flow against the smooth-pipe correlations, reported as
    /// ratios (`reference = { profile = "turbulent_pipe" }`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub turbulent_pipe_reference: Option<crate::validation::turbulent_pipe::TurbulentPipeReference>,
}

/// Error against the reference at one output time.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ValidationSample {
    /// What is compared (`poiseuille`, or `co_current_<phase>`).
    pub name: String,
    /// Output time [s].
    pub time_s: f64,
    /// Relative L2 error of the velocity profile.
    pub relative_l2: f64,
}

/// Runs a resolved case, dispatching once on its dimension.
pub fn run(case: &ResolvedCase, options: &RunOptions) -> Result<Summary, RunError> {
    run_with_progress(case, options, &mut NoProgress)
}

/// [`run`], telling `progress` after every step.
pub fn run_with_progress(
    case: &ResolvedCase,
    options: &RunOptions,
    progress: &mut dyn ProgressSink,
) -> Result<Summary, RunError> {
    // A restart continues the run of its checkpoint's folder; into another folder it starts
    // that folder as a new run would.
    let existing = match &options.restart {
        Some(c) if folder::is_run_of(&options.out_dir, &c.path) => ExistingRun::Continue,
        _ => options.existing,
    };
    let _lock = folder::claim(&options.out_dir, &case.source, existing)?;
    let threads = options
        .threads
        .unwrap_or_else(rayon::current_num_threads)
        .max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| RunError::Threads {
            threads,
            message: e.to_string(),
        })?;
    pool.install(|| match case.dimension {
        2 => run_dim::<2>(case, options, threads, progress),
        _ => run_dim::<3>(case, options, threads, progress),
    })
}

pub(crate) fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.to_path_buf(),
        source,
    }
}

pub(crate) fn chart_error(dir: &Path) -> impl FnOnce(String) -> RunError + '_ {
    move |e| RunError::Io {
        path: dir.join("charts"),
        source: std::io::Error::other(e),
    }
}

/// The solver options of a resolved case.
pub fn solver_options<const D: usize>(
    case: &ResolvedCase,
    s: &setup::Setup<D>,
) -> SolverOptions<D> {
    let t = &case.file.time;
    SolverOptions {
        time_step: TimeStepFactors {
            acoustic: t.cfl_acoustic,
            viscous: t.cfl_viscous,
            force: t.cfl_force,
        },
        damping: t.damping_until_s.zip(t.damping_time_constant_s).map(
            |(until_s, time_constant_s)| Damping {
                until_s,
                time_constant_s,
            },
        ),
        sort_interval_steps: case.file.numerics.sort_interval_steps as u64,
        skin_m: case.file.numerics.neighbour_skin_ratio * case.support_m,
        health: health_limits(case, s),
    }
}

/// The health checks of a resolved case (see [`crate::diagnostics`]).
fn health_limits<const D: usize>(case: &ResolvedCase, s: &setup::Setup<D>) -> HealthLimits<D> {
    let health = &case.file.health;
    let walls = if health.stop_on_wall_penetration {
        s.model.walls.clone()
    } else {
        Vec::new()
    };
    let count = s.open.as_ref().map(|_| CountLimit {
        reference: s
            .particles
            .kind
            .iter()
            .filter(|&&k| k != Kind::Wall as u8)
            .count(),
        max_drift: health.max_particle_count_drift,
    });
    HealthLimits {
        max_density_deviation: health.max_density_deviation,
        lower_m: s.bounds_lower_m,
        upper_m: s.bounds_upper_m,
        walls,
        count,
        max_mach_number: health.max_mach_number,
    }
}

/// Why the time loop ended.
enum Stop {
    /// The end time was reached.
    Completed,
    /// The state went unphysical.
    Unphysical(Unphysical),
    /// The coupling stopped the run (no partner, partner lost, partner aborted).
    Coupling(CouplingError),
    /// A stop request: SIGINT or SIGTERM (the signal number).
    Interrupted(i32),
}

/// The parts of a running case that the loop calls after a step and at an output time.
struct TimeLoop<'a, const D: usize> {
    case: &'a ResolvedCase,
    options: &'a RunOptions,
    dir: &'a Path,
    /// The resolved case text, carried by every checkpoint.
    case_toml: String,
    solver: Solver<D>,
    output: Output<'a>,
    validators: Validators,
    coupler: Option<Coupler>,
    series: Option<Series>,
    /// Index of the next output time.
    next_output: usize,
    /// Σ particles over the steps taken (the throughput).
    particle_steps: f64,
}

impl<const D: usize> TimeLoop<'_, D> {
    /// One step and what follows it; sets `stop` when the run stops here (an I/O error may
    /// follow a coupling stop in the same step: both are kept).
    fn advance(
        &mut self,
        progress: &mut dyn ProgressSink,
        stop: &mut Option<Stop>,
    ) -> Result<(), RunError> {
        if let Some(signal) = self.options.stop_signal() {
            *stop = Some(Stop::Interrupted(signal));
            return Ok(());
        }
        let time = &self.case.file.time;
        let target = (self.next_output as f64 * time.output_interval_s).min(time.end_s);
        let window_end = self
            .coupler
            .as_ref()
            .map_or(time.end_s, Coupler::window_end_s);
        let n = self.solver.particles.len() as f64;
        let stepped = self.solver.step(target.min(window_end));
        self.particle_steps += n;
        progress.update(self.solver.time_s, self.solver.step, self.solver.dt_s);
        if let Some(row) = self.validators.after_step(&self.solver) {
            if let Some(series) = self.series.as_mut() {
                series.push(row)?;
            }
        }
        if let Err(u) = stepped {
            *stop = Some(Stop::Unphysical(u));
            return Ok(());
        }
        self.coupling(window_end, stop)?;
        if self.solver.time_s >= target {
            self.at_output()?;
        }
        Ok(())
    }

    /// A coupled run's exchange after a step: at a window end, the outflow out and the next
    /// inflow in (both recorded); otherwise a heartbeat. A coupling error sets `stop`: the run
    /// stops after this step's output.
    fn coupling(&mut self, window_end: f64, stop: &mut Option<Stop>) -> Result<(), RunError> {
        let Some(c) = self.coupler.as_mut() else {
            return Ok(());
        };
        if self.solver.time_s < window_end {
            if let Err(e) = c.heartbeat(self.solver.time_s, false) {
                *stop = Some(Stop::Coupling(e));
            }
            return Ok(());
        }
        // The record up to the window's outflow is what a restart from this window boundary
        // keeps; the next window's inflow is taken again then.
        let ended = output::end_window(c, &mut self.solver);
        if let Some(series) = self.series.as_mut() {
            series.record(c)?;
            series.mark_window_start();
        }
        if let Err(e) = ended.and_then(|()| output::next_inflow(c, &mut self.solver)) {
            *stop = Some(Stop::Coupling(e));
        }
        if let Some(series) = self.series.as_mut() {
            series.record(c)?;
        }
        Ok(())
    }

    /// At an output time: snapshot, validation samples, series flush, checkpoint.
    fn at_output(&mut self) -> Result<(), RunError> {
        self.output.snapshot(&self.solver)?;
        self.validators.at_output(&self.solver, self.case);
        // The series first: it then holds at least the rows the checkpoint counts.
        if let Some(series) = self.series.as_mut() {
            series.flush()?;
        }
        // The rows are rebuilt at the next step, here as in a run restarted from this
        // checkpoint, which then need not carry them.
        self.solver.invalidate_neighbours();
        self.checkpoint()?;
        self.next_output += 1;
        Ok(())
    }

    /// Writes a checkpoint of the current state with the validation's record.
    fn checkpoint(&self) -> Result<(), RunError> {
        let mut checkpoint = self
            .solver
            .checkpoint(self.case_toml.clone(), self.case.file.time.end_s);
        let rows = self.series.as_ref().and_then(Series::kept_rows);
        checkpoint.run_record = self.validators.checkpoint_record(rows.as_deref());
        crate::io::checkpoint::write(self.dir, &checkpoint)?;
        Ok(())
    }

    /// After the loop: the partner told (abort when the run stops early), the series closed, and
    /// a stopped run's final snapshot and checkpoint. Returns the first I/O error.
    fn close(&mut self, stop: &Stop, mut error: Option<RunError>) -> Option<RunError> {
        let early = matches!(stop, Stop::Coupling(_) | Stop::Interrupted(_));
        if let Some(c) = self.coupler.as_mut() {
            // Interrupted too: the partner learns at once that the solver stops (it may restart).
            if early {
                c.abort(self.solver.time_s);
            }
            let _ = c.heartbeat(self.solver.time_s, true);
            if let Some(Err(e)) = self.series.as_mut().map(|s| s.record(c)) {
                error.get_or_insert(e);
            }
        }
        if let Some(Err(e)) = self.series.as_mut().map(Series::flush) {
            error.get_or_insert(e);
        }
        if !matches!(stop, Stop::Completed) && error.is_none() {
            error = self.output.final_snapshot(&self.solver).err();
        }
        // A partner lost or aborting stops a coupled run where it waits for a window's inflow,
        // at a window boundary: its checkpoint there is where a restart goes on (protocol 6.6).
        let coupling_stopped = matches!(stop, Stop::Coupling(_)) && self.coupler.is_some();
        if (matches!(stop, Stop::Interrupted(_)) || coupling_stopped) && error.is_none() {
            error = self.checkpoint().err();
        }
        error
    }
}

fn run_dim<const D: usize>(
    case: &ResolvedCase,
    options: &RunOptions,
    threads: usize,
    progress: &mut dyn ProgressSink,
) -> Result<Summary, RunError> {
    let started = Instant::now();
    let dir = options.out_dir.as_path();
    std::fs::create_dir_all(dir.join("particles")).map_err(io_error(dir))?;
    let case_toml = report::resolved_case_toml(case);
    let case_path = dir.join("case.toml");
    write_atomic(&case_path, case_toml.as_bytes()).map_err(io_error(&case_path))?;

    let s = setup::build::<D>(case);
    let opts = solver_options(case, &s);
    let mut solver = Solver::new(s, opts);
    let mut output = Output::new(dir, case);
    let restored = match &options.restart {
        Some(c) => output::restore(c, &mut solver, &mut output, dir)?,
        None => output::Restored::default(),
    };
    let validators = Validators::new(case, &solver, restored.record);
    if options.restart.is_none() {
        output.snapshot(&solver)?;
    }
    let (mut coupler, mut stop) = match start_coupling(case, options, &mut solver) {
        Ok(c) => (c, None),
        Err(e) => (None, Some(Stop::Coupling(e))),
    };
    let series = match &validators.open_monitor {
        Some(m) => Some(Series::create(
            dir,
            case,
            m,
            validators.phase_names(),
            coupler.as_mut(),
            restored.series,
            &solver,
        )?),
        None => None,
    };
    let mut run = TimeLoop {
        case,
        options,
        dir,
        case_toml,
        // A restart continues at an output time: the next one follows it.
        next_output: (solver.time_s / case.file.time.output_interval_s + 1e-9).floor() as usize + 1,
        solver,
        output,
        validators,
        coupler,
        series,
        particle_steps: 0.0,
    };

    let loop_start = Instant::now();
    let mut error = None;
    while stop.is_none() && run.solver.time_s < case.file.time.end_s {
        if let Err(e) = run.advance(progress, &mut stop) {
            error = Some(e);
            break;
        }
    }
    let loop_time = loop_start.elapsed().as_secs_f64();
    progress.finish();
    let stop = stop.unwrap_or(Stop::Completed);
    let mut error = run.close(&stop, error);

    let TimeLoop {
        solver,
        validators,
        coupler,
        particle_steps,
        ..
    } = run;
    let judged = validators.judge(&solver, case, dir, &mut error);
    if let Some(e) = unmeasured(&judged.validation) {
        error.get_or_insert(e);
    }
    let summary = Summary {
        open_boundary: judged.open_summary,
        turbulence_reference: judged.turbulence_reference,
        status: match (&error, &stop) {
            (Some(_), _) => "failed",
            (None, Stop::Interrupted(_)) => "interrupted",
            (None, Stop::Coupling(_)) => "coupling_failed",
            (None, Stop::Unphysical(_)) => "diverged",
            (None, Stop::Completed) => "completed",
        }
        .into(),
        case: case.file.name.clone(),
        dimension: D,
        steps: solver.step,
        simulated_time_s: solver.time_s,
        wall_time_s: started.elapsed().as_secs_f64(),
        particles: solver.particles.counts_by_kind_name(),
        threads,
        particle_steps_per_second: if loop_time > 0.0 {
            particle_steps / loop_time
        } else {
            0.0
        },
        stage_times_s: solver.stage_times,
        validation: judged.validation,
        steady_state: judged.steady_state,
        validation_series: judged.validation_series,
        failure: match &stop {
            Stop::Unphysical(u) => Some(u.clone()),
            _ => None,
        },
        error: match (&error, &stop) {
            (Some(e), _) => Some(e.to_string()),
            (None, Stop::Coupling(c)) => Some(c.to_string()),
            _ => None,
        },
        coupling: coupler.as_ref().map(|c| c.stats.clone()),
    };
    write_summary(dir, &summary, error.as_ref())?;
    match (error, stop) {
        (Some(e), _) => Err(e),
        (None, Stop::Interrupted(signal)) => Err(RunError::Interrupted {
            signal,
            time_s: solver.time_s,
        }),
        (None, Stop::Coupling(c)) => Err(RunError::Coupling(c)),
        (None, Stop::Unphysical(u)) => Err(RunError::Diverged(Box::new(u))),
        (None, Stop::Completed) => Ok(summary),
    }
}

/// A metric that is not a number was not measured: the run cannot say how it did, and must
/// not end as a success ([`RunError::Unmeasured`] for the first such entry).
fn unmeasured(validation: &[ValidationEntry]) -> Option<RunError> {
    validation
        .iter()
        .find(|v| v.value.is_nan())
        .map(|v| RunError::Unmeasured {
            name: v.name.clone(),
            metric: v.metric.clone(),
        })
}

/// Starts the coupling of a coupled case (`None` for another): a restart goes on at the window
/// that starts at the checkpoint.
fn start_coupling<const D: usize>(
    case: &ResolvedCase,
    options: &RunOptions,
    solver: &mut Solver<D>,
) -> Result<Option<Coupler>, CouplingError> {
    let Some(c) = case.coupling.as_ref() else {
        return Ok(None);
    };
    let first_window = match options.restart {
        None => Some(0),
        Some(_) => c.window_starting_at(solver.time_s),
    };
    let k = first_window.ok_or(CouplingError::RestartInsideWindow {
        time_s: solver.time_s,
        window_s: c.window_s,
    })?;
    output::start_coupling(c, solver, options.replay.as_deref(), k).map(Some)
}

/// Writes `summary.json`. When the run already failed (`error`), a failure to write it is
/// logged and the first failure stays the one reported.
fn write_summary(dir: &Path, summary: &Summary, error: Option<&RunError>) -> Result<(), RunError> {
    let summary_path = dir.join("summary.json");
    let json = serde_json::to_string_pretty(summary).map_err(|e| RunError::Io {
        path: summary_path.clone(),
        source: std::io::Error::other(e),
    })?;
    if let Err(e) = write_atomic(&summary_path, json.as_bytes()) {
        let e = io_error(&summary_path)(e);
        match error {
            // The first failure (a full disk, say) is the one to report; say what else is lost.
            Some(first) => log::error!("{e} (after: {first})"),
            None => return Err(e),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_metric_that_is_not_a_number_fails_the_run() {
        let ok = ValidationEntry::within("a", "relative_l2", 0.01, 0.02);
        let failed = ValidationEntry::within("b", "relative_l2", 0.05, 0.02);
        assert!(unmeasured(&[ok.clone(), failed.clone()]).is_none());
        let nan = ValidationEntry::within("c", "relative_l2", f64::NAN, 0.02);
        assert!(!nan.passed);
        let e = unmeasured(&[ok, nan, failed]).expect("a NaN metric fails the run");
        assert!(
            e.to_string()
                .contains("validation c: relative_l2 is not a number"),
            "{e}"
        );
    }
}

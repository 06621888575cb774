//! `pipesph`: the command line. Parses arguments, loads and resolves the case, dispatches.
//!
//! Exit status: 0 success, 2 bad input (case file, key or override; an output folder that
//! holds another run, is in use by one, or holds the case file itself), 3 the run went
//! unphysical (final snapshot and summary written), 4 the coupling stopped the run (no
//! partner, partner lost under `on_partner_loss = "abort"`, or the partner aborted; final
//! snapshot and summary written), 130 / 143 a SIGINT / SIGTERM ended the run (final
//! snapshot, checkpoint and summary written; `--restart` continues it), 1 any other failure
//! (I/O, or a CPU without the instruction-set extensions the binary was built for).
//!
//! `sweep` exits 0 when every grid point was attempted, whatever its outcome (completed,
//! diverged, failed or invalid: all recorded in `sweep.csv`), 2 for a bad study file or
//! option, 1 when the sweep's own files cannot be written.
//!
//! `plot` exits 0 when both images were written and 2 for every failure: a missing or
//! unreadable run directory or snapshot, an unknown field, a time beyond the snapshots, a bad
//! range, and an output path that cannot be written too. Each of them is a problem with an
//! argument the user gave, unlike `run`'s mid-run I/O failures (1).
//!
//! `chart speed-accuracy` exits 0 when both images were written and 2 for every failure (a
//! missing or malformed `sweep.json` or `--reference` file, an unknown axis or entry, an output
//! path that cannot be written), as `plot` does.

mod logger;
mod plot;
mod progress;
mod signals;
mod speed_accuracy;
mod sweep;

use clap::{Args, Parser, Subcommand};
use pipesph::case::{self, CaseError};
use pipesph::report;
use pipesph::run::folder::FolderError;
use pipesph::run::{self, ExistingRun, RunError, RunOptions};
use plot::{Field, PlotOptions};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use sweep::{RunRecord, Status, SweepOptions};

/// Weakly-compressible SPH for multiphase pipe flow.
#[derive(Parser, Debug)]
#[command(name = "pipesph", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Resolve a case and print particle counts, h, sound speeds, time step, steps and memory.
    Check {
        /// The case file (TOML).
        case: PathBuf,
        /// Override a case key by its dotted path, e.g. `--set time.end_s=0.1` (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
    },
    /// Run a case.
    Run {
        /// The case file (TOML).
        case: PathBuf,
        /// Output directory (default: runs/<case name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Override a case key by its dotted path, e.g. `--set particles.spacing_m=1e-5` (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
        /// Replay the coupling of a coupled case from the message record of an earlier run
        /// (its output directory or its series.h5), without the partner.
        #[arg(long, value_name = "RUN_DIR")]
        replay: Option<PathBuf>,
        /// Continue from a checkpoint: a run directory (its latest valid checkpoint) or a
        /// checkpoint file. The case must be the one of the checkpoint (the end time may
        /// differ); output goes on in that run directory unless --out says otherwise.
        #[arg(long, value_name = "RUN_DIR|FILE")]
        restart: Option<PathBuf>,
        /// Replace the run the output directory holds (its snapshots, checkpoints, summary and
        /// charts; nothing else) instead of refusing it.
        #[arg(long, conflicts_with = "restart")]
        overwrite: bool,
    },
    /// Run a parameter study: every point of a grid of overrides of one base case.
    Sweep(SweepArgs),
    /// Draw one snapshot of a run as a particle image (PNG and SVG) with a colour key.
    Plot(PlotArgs),
    /// Draw a chart from finished sweeps (PNG and SVG).
    #[command(subcommand)]
    Chart(ChartCommand),
}

/// The charts of `pipesph chart`.
#[derive(Subcommand, Debug)]
enum ChartCommand {
    /// Validation error against wall time, log-log: one curve per sweep (and per combination
    /// of its other axes), points labelled by resolution.
    SpeedAccuracy(SpeedAccuracyArgs),
}

/// The options of `pipesph chart speed-accuracy`.
#[derive(Args, Debug)]
struct SpeedAccuracyArgs {
    /// Output folders of `pipesph sweep` (each holds a sweep.json).
    #[arg(required = true, value_name = "SWEEP_DIR")]
    sweep_dirs: Vec<PathBuf>,
    /// Output file stem: writes STEM.png and STEM.svg.
    #[arg(long, value_name = "STEM")]
    out: PathBuf,
    /// Validation entry to chart (`*` matches any text; the largest match counts): once for
    /// every sweep or once per sweep, in order (default: each study's chart.cell_entry).
    #[arg(long = "entry", value_name = "PATTERN")]
    entries: Vec<String>,
    /// The axis whose labels mark the points (default: the axis named `resolution`, else the
    /// first axis).
    #[arg(long, value_name = "NAME")]
    resolution_axis: Option<String>,
    /// Chart title (default: from the study names).
    #[arg(long, value_name = "TEXT")]
    title: Option<String>,
    /// A JSON file of points measured elsewhere, drawn as their own curves and listed in the
    /// table (repeatable): {"curves": [{"name": NAME, "points": [{"label": TEXT,
    /// "wall_time_s": SECONDS, "error": FRACTION}, ...]}, ...]}; other keys are ignored.
    #[arg(long = "reference", value_name = "FILE")]
    references: Vec<PathBuf>,
}

fn speed_accuracy_command(args: SpeedAccuracyArgs) -> ExitCode {
    let options = speed_accuracy::Options {
        entries: args.entries,
        resolution_axis: args.resolution_axis,
        title: args.title,
        references: args.references,
    };
    match speed_accuracy::speed_accuracy(&args.sweep_dirs, &args.out, &options) {
        Ok(done) => {
            for note in &done.curves.notes {
                eprintln!("note: {note}");
            }
            let mut text = speed_accuracy::table(&done.curves.curves);
            text.push_str(&images_written(&done.png, &done.svg));
            to_stdout(&text, ExitCode::SUCCESS)
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}

/// The options of `pipesph plot`.
#[derive(Args, Debug)]
struct PlotArgs {
    /// The run output directory (as written by `pipesph run`).
    run_dir: PathBuf,
    /// The quantity: p (pressure, Pa), vel (speed, m/s), phase, rho (density, kg/m^3).
    #[arg(long, default_value = "p")]
    field: String,
    /// Draw the snapshot nearest to this time, in seconds (default: the latest).
    #[arg(long, value_name = "T", allow_hyphen_values = true)]
    time: Option<f64>,
    /// Output file stem: writes STEM.png and STEM.svg (default: RUN_DIR/plots/<field>_t<time>).
    #[arg(long, value_name = "STEM")]
    out: Option<PathBuf>,
    /// Fixed colour range (default: min to max of the drawn non-wall particles).
    #[arg(long, num_args = 2, value_names = ["LO", "HI"], allow_hyphen_values = true)]
    range: Option<Vec<f64>>,
    /// Hide the wall particles (drawn grey by default).
    #[arg(long)]
    no_walls: bool,
    /// 3D: the axis normal to the drawn section: z (the x–y mid-plane) or x (the cross-section,
    /// z across and y up).
    #[arg(long, value_name = "AXIS", default_value = "z", value_parser = ["z", "x"])]
    section: String,
}

fn plot_command(args: PlotArgs) -> ExitCode {
    let result = Field::parse(&args.field).and_then(|field| {
        plot::plot(&PlotOptions {
            run_dir: args.run_dir,
            field,
            time_s: args.time,
            out_stem: args.out,
            range: args.range.as_deref().and_then(|r| match r {
                [lo, hi] => Some((*lo, *hi)),
                _ => None,
            }),
            walls: !args.no_walls,
            section_normal: if args.section == "x" { 0 } else { 2 },
        })
    });
    match result {
        Ok(done) => {
            for note in &done.notes {
                eprintln!("note: {note}");
            }
            let (count, first, last) = done.snapshots;
            let t = plot::compact_number;
            let mut text = format!("snapshot: {}\n", done.snapshot.path.display());
            text += &format!(
                "time: {} s ({}; {count} snapshots, {} s to {} s)\n",
                t(done.snapshot.time_s),
                match args.time {
                    Some(requested) => format!("nearest to --time {requested} s"),
                    None => "the latest".to_string(),
                },
                t(first),
                t(last),
            );
            text += &match done.range {
                Some((lo, hi)) => format!(
                    "particles: {} ({} from {lo:.4e} to {hi:.4e} {})\n",
                    done.particles,
                    args.field,
                    done.field.unit()
                ),
                None => format!("particles: {}\n", done.particles),
            };
            text += &images_written(&done.png, &done.svg);
            to_stdout(&text, ExitCode::SUCCESS)
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}

/// The two image paths (the last lines of `plot` and `chart`).
fn images_written(png: &std::path::Path, svg: &std::path::Path) -> String {
    format!("png: {}\nsvg: {}\n", png.display(), svg.display())
}

/// Writes `text` to standard output and exits with `done`. A reader that closed the pipe
/// early (`pipesph check CASE | head`) has what it wanted: still `done`. Any other failure (a
/// full disk behind a redirection) is an error, exit 1: the output is lost.
fn to_stdout(text: &str, done: ExitCode) -> ExitCode {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => done,
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => done,
        Err(e) => {
            eprintln!("error: cannot write to standard output: {e}");
            ExitCode::from(EXIT_FAILED)
        }
    }
}

/// More worker threads than any one machine has cores (`--threads` beyond is refused: spawning
/// a hundred thousand threads takes minutes before it fails).
const MAX_THREADS: usize = 4096;

/// `--threads`: at least 1 and at most [`MAX_THREADS`]; more than this machine's cores is
/// allowed (a shared node may report fewer than it runs on) but said, since it only slows the
/// run down.
fn check_threads(threads: Option<usize>) -> Result<(), String> {
    let Some(n) = threads else {
        return Ok(());
    };
    if n == 0 {
        return Err("--threads must be at least 1".into());
    }
    if n > MAX_THREADS {
        return Err(format!(
            "--threads {n}: at most {MAX_THREADS} (one per core is fastest)"
        ));
    }
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
    if n > cores {
        log::warn!(
            "--threads {n} is more than the {cores} cores available here: the run will be slower than with {cores}"
        );
    }
    Ok(())
}

const EXIT_BAD_INPUT: u8 = 2;
const EXIT_DIVERGED: u8 = 3;
/// Exit status when the coupling stopped the run.
const EXIT_COUPLING: u8 = 4;
const EXIT_FAILED: u8 = 1;

fn load(path: &std::path::Path, overrides: &[String]) -> Result<case::ResolvedCase, CaseError> {
    let file = case::load(path, overrides)?;
    case::resolve(file, path)
}

/// The options of `pipesph sweep`.
#[derive(Args, Debug)]
struct SweepArgs {
    /// The study file (TOML).
    study: PathBuf,
    /// Output directory (default: runs/<study name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Total worker threads (default: all cores), split between the parallel runs.
    #[arg(long)]
    threads: Option<usize>,
    /// Runs at a time; each gets max(1, threads / jobs) threads.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// No log line per finished run.
    #[arg(long)]
    quiet: bool,
    /// Resolve every grid point and print its counts, without running.
    #[arg(long)]
    dry_run: bool,
}

fn sweep_command(args: SweepArgs) -> ExitCode {
    let study = match sweep::load(&args.study) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    if args.dry_run {
        return to_stdout(&sweep::dry_run(&study), ExitCode::SUCCESS);
    }
    if args.threads == Some(0) || args.jobs == 0 {
        eprintln!("error: --threads and --jobs must be at least 1");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    if let Err(message) = check_threads(args.threads) {
        eprintln!("error: {message}");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    let threads = args.threads.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    let out_dir = args
        .out
        .unwrap_or_else(|| PathBuf::from("runs").join(sweep::sanitise_label(&study.name)));
    let options = SweepOptions {
        out_dir: out_dir.clone(),
        threads,
        jobs: args.jobs,
    };
    let quiet = args.quiet;
    let log = move |r: &RunRecord, done: usize, total: usize| {
        if !quiet {
            eprintln!("pipesph: [{done}/{total}] {}", r.log_line());
        }
    };
    let started = std::time::Instant::now();
    match sweep::run(&study, &options, &log) {
        Ok(records) => {
            if !quiet {
                let count = |s: Status| records.iter().filter(|r| r.status == s).count();
                eprintln!(
                    "pipesph: sweep {}: {} runs ({} completed, {} diverged, {} failed, {} invalid) in {:.2} s on {} threads per run; results in {}",
                    study.name,
                    records.len(),
                    count(Status::Completed),
                    count(Status::Diverged),
                    count(Status::Failed),
                    count(Status::Invalid),
                    started.elapsed().as_secs_f64(),
                    options.threads_per_run(),
                    out_dir.join("sweep.csv").display()
                );
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_FAILED)
        }
    }
}

/// Reads the checkpoint a `--restart` names and checks it belongs to this case: its resolved
/// case, read with today's schema (keys added since it was written take their defaults), must
/// equal this one's with the checkpoint's end time.
fn restart_checkpoint(
    path: &std::path::Path,
    case_path: &std::path::Path,
    overrides: &[String],
    case: &case::ResolvedCase,
) -> Result<pipesph::io::checkpoint::Checkpoint, String> {
    // A coupled run goes on where a window starts: the new partner resumes there
    // (`first_window` of the Welcome). A checkpoint inside a window (one written at SIGTERM)
    // is passed over for the newest one on a window boundary.
    let on_window_boundary = |c: &pipesph::io::checkpoint::Checkpoint| match &case.coupling {
        Some(coupling) if coupling.window_starting_at(c.clock.time_s).is_none() => Err(format!(
            "t = {} s is inside a coupling window (coupling.window_s = {} s): a coupled run \
             restarts only where a window starts (set time.output_interval_s to a multiple \
             of the window)",
            c.clock.time_s, coupling.window_s
        )),
        _ => Ok(()),
    };
    let checkpoint =
        pipesph::io::checkpoint::read_where(path, on_window_boundary).map_err(|e| e.to_string())?;
    let mut same_end = overrides.to_vec();
    same_end.push(format!("time.end_s={:?}", checkpoint.end_s));
    let as_checkpointed = load(case_path, &same_end).map_err(|e| e.to_string())?;
    if !case::same_case(&checkpoint.case_toml, &as_checkpointed, case_path) {
        return Err(format!(
            "{} is not the case of {} (only time.end_s may change on a restart)",
            case_path.display(),
            checkpoint.path.display()
        ));
    }
    if checkpoint.clock.time_s >= case.file.time.end_s {
        return Err(format!(
            "{} is at t = {} s, at or after the case's end time {} s",
            checkpoint.path.display(),
            checkpoint.clock.time_s,
            case.file.time.end_s
        ));
    }
    Ok(checkpoint)
}

/// Reads the record a `--replay` names, for a case that is coupled, into another directory.
fn replay_record(
    source: &std::path::Path,
    case_path: &std::path::Path,
    case: &case::ResolvedCase,
    out_dir: &std::path::Path,
) -> Result<pipesph::coupling::record::Record, String> {
    if case.coupling.is_none() {
        return Err(format!(
            "{} has no [coupling] section: there is nothing to replay",
            case_path.display()
        ));
    }
    let source_dir = if source.is_dir() {
        source
    } else {
        source.parent().unwrap_or(source)
    };
    if pipesph::run::folder::same_file(source_dir, out_dir) {
        return Err(format!(
            "the replay would overwrite its own record: give another --out than {}",
            out_dir.display()
        ));
    }
    pipesph::coupling::record::read(source).map_err(|e| e.to_string())
}

fn main() -> ExitCode {
    let missing = pipesph::simd::missing_cpu_features();
    if !missing.is_empty() {
        eprintln!(
            "error: this CPU lacks {}, which this binary was built to use; rebuild it here \
             (`cargo build --release`) or, for a binary that runs on every x86-64 machine of a \
             cluster, build with `RUSTFLAGS=\"-C target-cpu=x86-64-v3\"` (AVX2 and FMA) or \
             `x86-64` (any)",
            missing.join(", ")
        );
        return ExitCode::from(EXIT_FAILED);
    }
    let cli = Cli::parse();
    logger::install();
    match cli.command {
        Command::Sweep(args) => sweep_command(args),
        Command::Plot(args) => plot_command(args),
        Command::Chart(ChartCommand::SpeedAccuracy(args)) => speed_accuracy_command(args),
        Command::Check { case, overrides } => match load(&case, &overrides) {
            Ok(resolved) => to_stdout(&report::describe(&resolved), ExitCode::SUCCESS),
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(EXIT_BAD_INPUT)
            }
        },
        Command::Run {
            case,
            out,
            threads,
            overrides,
            quiet,
            replay,
            restart,
            overwrite,
        } => {
            let resolved = match load(&case, &overrides) {
                Ok(r) => r,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(EXIT_BAD_INPUT);
                }
            };
            if let Err(message) = check_threads(threads) {
                eprintln!("error: {message}");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
            if restart.is_some() && replay.is_some() {
                eprintln!("error: --restart and --replay: a replay runs from the start");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
            let restart =
                match restart.map(|path| restart_checkpoint(&path, &case, &overrides, &resolved)) {
                    None => None,
                    Some(Ok(c)) => Some(c),
                    Some(Err(message)) => {
                        eprintln!("error: --restart: {message}");
                        return ExitCode::from(EXIT_BAD_INPUT);
                    }
                };
            // A restart goes on in the checkpoint's run directory by default.
            let restart_dir = restart.as_ref().and_then(|c| {
                pipesph::io::checkpoint::run_folder_of(&c.path).map(std::path::Path::to_path_buf)
            });
            let out_dir = out
                .or(restart_dir)
                .unwrap_or_else(|| PathBuf::from("runs").join(&resolved.file.name));
            let replay = match replay.map(|dir| replay_record(&dir, &case, &resolved, &out_dir)) {
                None => None,
                Some(Ok(record)) => Some(std::sync::Arc::new(record)),
                Some(Err(message)) => {
                    eprintln!("error: --replay: {message}");
                    return ExitCode::from(EXIT_BAD_INPUT);
                }
            };
            // Before anything is built: a folder that cannot be created (under a regular file,
            // or without permission) is named as what it is.
            if let Err(e) = std::fs::create_dir_all(&out_dir) {
                eprintln!(
                    "error: cannot create the output directory {}: {e}",
                    out_dir.display()
                );
                return ExitCode::from(EXIT_FAILED);
            }
            let stop = std::sync::Arc::default();
            if let Err(e) = signals::stop_on_signals(&stop) {
                eprintln!("pipesph: warning: SIGINT/SIGTERM will not end the run cleanly: {e}");
            }
            let options = RunOptions {
                out_dir: out_dir.clone(),
                threads,
                replay,
                restart: restart.map(std::sync::Arc::new),
                stop: Some(stop),
                existing: if overwrite {
                    ExistingRun::Overwrite
                } else {
                    ExistingRun::Refuse
                },
            };
            let mut progress = progress::ProgressReporter::new(
                std::io::stderr().is_terminal(),
                quiet,
                resolved.file.time.end_s,
            );
            match run::run_with_progress(&resolved, &options, &mut progress) {
                Ok(summary) => {
                    eprintln!(
                        "pipesph: {} completed: {} steps to t = {:.6e} s in {:.2} s ({:.3e} particle-steps/s on {} threads); output in {}",
                        summary.case,
                        summary.steps,
                        summary.simulated_time_s,
                        summary.wall_time_s,
                        summary.particle_steps_per_second,
                        summary.threads,
                        out_dir.display()
                    );
                    for v in &summary.validation {
                        eprintln!(
                            "pipesph: validation {}: {} = {:.4e} (tolerance {:.1e}) {}",
                            v.name,
                            v.metric,
                            v.value,
                            v.tolerance,
                            if v.passed { "passed" } else { "FAILED" }
                        );
                    }
                    ExitCode::SUCCESS
                }
                Err(RunError::Coupling(c)) => {
                    eprintln!(
                        "error: coupling stopped the run: {c}; final snapshot and summary.json in {}",
                        out_dir.display()
                    );
                    ExitCode::from(EXIT_COUPLING)
                }
                Err(RunError::Interrupted { signal, time_s }) => {
                    eprintln!(
                        "pipesph: interrupted by signal {signal} at t = {time_s:.6e} s; final snapshot, checkpoint and summary.json in {} (continue with --restart {})",
                        out_dir.display(),
                        out_dir.display()
                    );
                    // The shell's convention: 128 + the signal (130 SIGINT, 143 SIGTERM).
                    ExitCode::from(128 + signal.clamp(0, 127) as u8)
                }
                Err(RunError::Diverged(u)) => {
                    eprintln!(
                        "error: the run diverged: {u}; final snapshot and summary.json in {}",
                        out_dir.display()
                    );
                    ExitCode::from(EXIT_DIVERGED)
                }
                Err(e @ RunError::Folder(FolderError::Io { .. })) => {
                    eprintln!("error: {e}");
                    ExitCode::from(EXIT_FAILED)
                }
                Err(e @ RunError::Folder(_)) => {
                    eprintln!("error: {e}");
                    ExitCode::from(EXIT_BAD_INPUT)
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(EXIT_FAILED)
                }
            }
        }
    }
}

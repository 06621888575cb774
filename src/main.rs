//! `pipesph`: the command line. Parses arguments, loads and resolves the case, dispatches.
//!
//! Exit status: 0 success, 2 bad input (case file, key or override), 3 the run went
//! unphysical (final snapshot and summary written), 1 any other failure (I/O).

use clap::{Parser, Subcommand};
use pipesph::case::{self, CaseError};
use pipesph::report;
use pipesph::run::{self, Progress, RunError, RunOptions};
use std::path::PathBuf;
use std::process::ExitCode;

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
    },
}

const EXIT_BAD_INPUT: u8 = 2;
const EXIT_DIVERGED: u8 = 3;
const EXIT_FAILED: u8 = 1;

fn load(path: &std::path::Path, overrides: &[String]) -> Result<case::ResolvedCase, CaseError> {
    let file = case::load(path, overrides)?;
    case::resolve(file, path)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Check { case, overrides } => match load(&case, &overrides) {
            Ok(resolved) => {
                print!("{}", report::describe(&resolved));
                ExitCode::SUCCESS
            }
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
        } => {
            let resolved = match load(&case, &overrides) {
                Ok(r) => r,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(EXIT_BAD_INPUT);
                }
            };
            if threads == Some(0) {
                eprintln!("error: --threads must be at least 1");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
            let out_dir = out.unwrap_or_else(|| PathBuf::from("runs").join(&resolved.file.name));
            let options = RunOptions {
                out_dir: out_dir.clone(),
                threads,
                progress: if quiet {
                    Progress::Quiet
                } else {
                    Progress::Auto
                },
            };
            match run::run(&resolved, &options) {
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
                Err(RunError::Diverged(u)) => {
                    eprintln!(
                        "error: the run diverged: {u}; final snapshot and summary.json in {}",
                        out_dir.display()
                    );
                    ExitCode::from(EXIT_DIVERGED)
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(EXIT_FAILED)
                }
            }
        }
    }
}

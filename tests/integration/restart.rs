//! Checkpoint and restart: a restarted run is bit-identical to the uninterrupted one (1 and 2
//! threads), a run killed with SIGKILL at random moments and restarted each time ends in the
//! same state, no torn checkpoint is ever left, and bad restarts are refused.

use crate::common::{pipesph, repo, unique_dir};
use pipesph::io::checkpoint::{self, Checkpoint};
use pipesph::io::series::SeriesReader;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The laminar inflow-outflow channel (inflow, buffer, outflow, spawning and deleting
/// particles): the case with the most state to carry.
const CASE: &str = "cases/channel_inflow_outflow.toml";
const SETS: [&str; 2] = ["time.end_s=0.6", "time.output_interval_s=0.1"];

/// `pipesph run` of the case with [`SETS`] into `out`.
fn command(out: &Path, threads: &str) -> Command {
    case_command(CASE, &SETS, out, threads)
}

/// `pipesph run CASE --out OUT --quiet --threads N --set ...`.
fn case_command(case: &str, sets: &[&str], out: &Path, threads: &str) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_pipesph"));
    command
        .args(["run", repo().join(case).to_str().unwrap(), "--quiet"])
        .args(["--out", out.to_str().unwrap(), "--threads", threads]);
    for set in sets {
        command.args(["--set", set]);
    }
    command
}

fn run(out: &Path, threads: &str, extra: &[&str]) -> std::process::Output {
    command(out, threads).args(extra).output().unwrap()
}

fn latest(dir: &Path) -> Checkpoint {
    checkpoint::read(dir).unwrap()
}

/// The checkpoints of `dir`, oldest first.
fn checkpoints(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join(checkpoint::DIR))
        .map(|d| d.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    files.retain(|p| p.extension().is_some_and(|e| e == "ckpt"));
    files.sort();
    files
}

/// A stream of moments in [0, 1) from `seed` (xorshift64): the same seed, the same moments,
/// so a failure can be reproduced.
fn moments(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed | 1;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % 1000) as f64 / 1000.0
    }
}

/// The run ended with exit 0.
fn expect_completed(out: &std::process::Output, what: &str) {
    assert_eq!(
        out.status.code(),
        Some(0),
        "{what}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn assert_same_state(a: &Checkpoint, b: &Checkpoint, what: &str) {
    assert_eq!(a.clock, b.clock, "{what}: clock");
    assert_eq!(a.open, b.open, "{what}: open-boundary counters");
    assert_eq!(a.particles, b.particles, "{what}: particle count");
    for (x, y) in a.columns.iter().zip(&b.columns) {
        assert!(x == y, "{what}: column {} differs", x.name);
    }
    assert_eq!(a.columns.len(), b.columns.len());
}

#[test]
fn a_restarted_run_is_bit_identical_to_the_uninterrupted_one_with_one_and_two_threads() {
    let whole = unique_dir("restart", "whole");
    let done = run(&whole, "2", &[]);
    assert_eq!(
        done.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let end = latest(&whole);
    assert!((end.clock.time_s - 0.6).abs() < 1e-12);
    // The older of the two checkpoints kept: t = 0.5 s.
    let from = checkpoints(&whole)[0].clone();
    let start = checkpoint::read(&from).unwrap();
    assert!(
        (start.clock.time_s - 0.5).abs() < 1e-12,
        "{}",
        start.clock.time_s
    );
    assert!(start.clock.step > 0 && start.clock.step < end.clock.step);
    for threads in ["1", "2"] {
        let again = unique_dir("restart", &format!("again{threads}"));
        let done = run(&again, threads, &["--restart", from.to_str().unwrap()]);
        assert_eq!(
            done.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&done.stderr)
        );
        assert_same_state(&end, &latest(&again), &format!("{threads} threads"));
        let s = summary(&again);
        assert_eq!(s["status"], "completed");
        assert_eq!(s["steps"], end.clock.step);
        assert_same_record(&whole, &again, &format!("{threads} threads"));
    }
}

#[test]
fn a_run_shifting_every_third_step_restarts_mid_cycle_bit_identical() {
    // The shifting rhythm follows the step count, which the checkpoint carries.
    let every_third = "physics.shifting.interval_steps=3";
    let whole = unique_dir("restart", "interval_whole");
    let done = run(&whole, "2", &["--set", every_third]);
    assert_eq!(
        done.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let from = checkpoints(&whole)[0].clone();
    let start = checkpoint::read(&from).unwrap();
    assert_ne!(
        start.clock.step % 3,
        0,
        "the checkpoint falls between two shifts"
    );
    let again = unique_dir("restart", "interval_again");
    let done = run(
        &again,
        "2",
        &["--set", every_third, "--restart", from.to_str().unwrap()],
    );
    assert_eq!(
        done.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    assert_same_state(&latest(&whole), &latest(&again), "interval 3");
    // And the rhythm matters: the run differs from the one shifting every step.
    let every = unique_dir("restart", "interval_every");
    assert_eq!(run(&every, "2", &[]).status.code(), Some(0));
    let (a, b) = (latest(&whole), latest(&every));
    assert!(
        a.columns.iter().zip(&b.columns).any(|(x, y)| x != y),
        "shifting every third step changed nothing"
    );
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// Columns of the open boundary's table in `series.h5` compared after a restart.
const SERIES_COLUMNS: [&str; 5] = [
    "open_boundary/time_s",
    "open_boundary/dt_s",
    "open_boundary/count_fluid",
    "open_boundary/mass_out_kg_water",
    "open_boundary/p_mean_pa_buffer",
];

/// The restarted run judged the whole run: the same validation in `summary.json` and the same
/// rows in `series.h5` as the uninterrupted run.
fn assert_same_record(whole: &Path, restarted: &Path, what: &str) {
    let (a, b) = (summary(whole), summary(restarted));
    for key in [
        "validation",
        "validation_series",
        "open_boundary",
        "simulated_time_s",
    ] {
        assert_eq!(a[key], b[key], "{what}: summary.json {key}");
    }
    let column = |dir: &Path, name: &str| {
        SeriesReader::open(&dir.join("series.h5"))
            .unwrap()
            .column(name)
            .unwrap()
            .unwrap()
    };
    for name in SERIES_COLUMNS {
        let (x, y) = (column(whole, name), column(restarted, name));
        assert_eq!(
            x.len(),
            b["steps"].as_u64().unwrap() as usize,
            "{what}: {name}"
        );
        assert!(x == y, "{what}: series.h5 {name} differs");
    }
}

#[test]
fn a_run_killed_at_random_moments_and_restarted_each_time_ends_in_the_same_state() {
    let whole = unique_dir("restart", "reference");
    let done = run(&whole, "2", &[]);
    assert_eq!(done.status.code(), Some(0));
    let end = latest(&whole);

    // A fixed stream of kill moments, so a failure can be reproduced; `PIPESPH_KILL_SEED`
    // explores others. The verdict does not depend on when the kills land.
    let seed: u64 = std::env::var("PIPESPH_KILL_SEED")
        .ok()
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(0x5eed_c0de);
    let mut random = moments(seed);
    let dir = unique_dir("restart", "killed");
    let mut kills = 0;
    let mut restarts = 0;
    loop {
        let mut command = command(&dir, "2");
        if !checkpoints(&dir).is_empty() {
            command.args(["--restart", dir.to_str().unwrap()]);
            restarts += 1;
        }
        let mut child = command
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        if kills < 3 {
            // At a random moment after the run wrote a new checkpoint (so that each attempt
            // makes progress however loaded the machine is): between two output times, or
            // while it writes the next snapshot and checkpoint.
            let before = checkpoints(&dir).last().cloned();
            let deadline = Instant::now() + Duration::from_secs(120);
            while checkpoints(&dir).last() == before.as_ref()
                && child.try_wait().unwrap().is_none()
                && Instant::now() < deadline
            {
                std::thread::sleep(Duration::from_millis(5));
            }
            std::thread::sleep(Duration::from_secs_f64(0.6 * random()));
            if child.try_wait().unwrap().is_none() {
                child.kill().unwrap(); // SIGKILL
                child.wait().unwrap();
                kills += 1;
                // Whatever the moment, every checkpoint a reader can pick up is whole.
                for file in checkpoints(&dir) {
                    checkpoint::read(&file).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
                }
                continue;
            }
        }
        expect_completed(&child.wait_with_output().unwrap(), &format!("seed {seed}"));
        break;
    }
    assert!(kills >= 1, "seed {seed}: the run ended before any kill");
    assert!(restarts >= 1, "seed {seed}");
    assert_same_state(&end, &latest(&dir), &format!("seed {seed}, {kills} kills"));
    assert_same_record(&whole, &dir, &format!("seed {seed}, {kills} kills"));
}

/// Ends a run of `case` with SIGTERM `stops` times at moments drawn from `seed` (uniform over
/// `window_s` of stepping after the run's first snapshot), restarts it after each, and checks
/// that its end state is the uninterrupted run's, bit for bit. Returns how many stops fell
/// between output times (`interval_s` apart).
fn sigterm_study(
    case: &str,
    sets: &[&str],
    interval_s: f64,
    stops: usize,
    window_s: f64,
    seed: u64,
) -> usize {
    let whole = unique_dir("restart", "term-reference");
    expect_completed(
        &case_command(case, sets, &whole, "2").output().unwrap(),
        case,
    );
    let end = latest(&whole);
    let mut random = moments(seed);
    let dir = unique_dir("restart", "terminated");
    let (mut stopped, mut between_outputs) = (0, 0);
    loop {
        let mut command = case_command(case, sets, &dir, "2");
        if stopped > 0 {
            command.args(["--restart", dir.to_str().unwrap()]);
        }
        let child = command
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        if stopped < stops {
            // Once the run steps (a restart rewrites particles.xmf only at its next output:
            // wait for the lock instead, which it takes first).
            crate::common::wait_for_lock(&dir, Duration::from_secs(120));
            std::thread::sleep(Duration::from_secs_f64(0.3 + window_s * random()));
            let sent = Command::new("kill")
                .args(["-TERM", &child.id().to_string()])
                .status()
                .unwrap();
            assert!(sent.success());
        }
        let out = child.wait_with_output().unwrap();
        if out.status.code() == Some(143) {
            stopped += 1;
            let at = latest(&dir).clock.time_s / interval_s;
            if (at - at.round()).abs() > 1e-6 {
                between_outputs += 1;
            }
            continue;
        }
        // The last run, or a signal that came after the end: the run has completed.
        expect_completed(&out, &format!("{case}, seed {seed}"));
        break;
    }
    assert_same_state(
        &end,
        &latest(&dir),
        &format!("{case}, seed {seed}, {stopped} SIGTERMs"),
    );
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&dir);
    between_outputs
}

/// The seed of the SIGTERM moments: `PIPESPH_KILL_SEED` explores others.
fn term_seed(default: u64) -> u64 {
    std::env::var("PIPESPH_KILL_SEED")
        .ok()
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(default)
}

/// A cluster ends a job with SIGTERM at its time limit, at any step: the open channel (the
/// case with the most state) ended that way three times and restarted each time ends in the
/// uninterrupted run's state, bit for bit (the stop's checkpoint carries what the neighbour
/// rows were built from; without it the clock already differs).
#[test]
fn a_run_ended_by_sigterm_at_random_moments_and_restarted_each_time_ends_in_the_same_state() {
    let seed = term_seed(0x7e57_5157);
    let between = sigterm_study(CASE, &SETS, 0.1, 3, 1.5, seed);
    assert!(
        between >= 1,
        "seed {seed}: no stop fell between output times"
    );
}

/// The study of docs/testing.md ("Restarts after SIGTERM"): `PIPESPH_TERM_STOPS` (default 20)
/// stops in each of the Poiseuille, a 1000:1 co-current and the open channel case. Run with
/// `cargo test --test integration restart::sigterm_study_ -- --ignored --nocapture`.
#[test]
#[ignore = "a study of a few minutes: docs/testing.md"]
fn sigterm_study_over_three_cases() {
    let stops: usize = std::env::var("PIPESPH_TERM_STOPS")
        .ok()
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(20);
    let seed = term_seed(0x5747_0001);
    for (case, sets, interval_s, window_s) in [
        (
            "cases/poiseuille_2d.toml",
            &["time.end_s=10.0", "time.output_interval_s=2.5"][..],
            2.5,
            0.6,
        ),
        (
            "cases/co_current/stacked_force1_ratio1000.toml",
            &["time.end_s=10.0", "time.output_interval_s=2.5"][..],
            2.5,
            0.6,
        ),
        (CASE, &SETS[..], 0.1, 0.6),
    ] {
        let between = sigterm_study(case, sets, interval_s, stops, window_s, seed);
        eprintln!(
            "{case}: {stops} SIGTERMs, {between} between output times: end state bit-identical"
        );
    }
}

#[test]
fn sigterm_and_sigint_end_a_run_cleanly_and_it_continues_from_there() {
    for (signal, code) in [("TERM", 143), ("INT", 130)] {
        let dir = unique_dir("restart", signal);
        let mut command = command(&dir, "2");
        let child = command.stderr(Stdio::piped()).spawn().unwrap();
        // Once the run is under way (its first checkpoint exists).
        let deadline = Instant::now() + Duration::from_secs(60);
        while checkpoints(&dir).is_empty() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(20));
        }
        let sent = Command::new("kill")
            .args([format!("-{signal}"), child.id().to_string()])
            .status()
            .unwrap();
        assert!(sent.success());
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "SIG{signal}: {stderr}");
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(s["status"], "interrupted", "SIG{signal}");
        // The final checkpoint is where the run stopped; the restart completes from it.
        let last = latest(&dir);
        assert_eq!(last.clock.step, s["steps"].as_u64().unwrap(), "SIG{signal}");
        assert!(last.clock.time_s < 0.6);
        let done = run(&dir, "2", &["--restart", dir.to_str().unwrap()]);
        assert_eq!(
            done.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&done.stderr)
        );
        assert!((latest(&dir).clock.time_s - 0.6).abs() < 1e-12);
    }
}

#[test]
fn bad_restarts_are_refused_with_the_reason() {
    let case = repo().join(CASE);
    let case = case.to_str().unwrap();
    let empty = unique_dir("restart", "empty");
    std::fs::create_dir_all(&empty).unwrap();
    let empty = empty.to_str().unwrap();
    pipesph(&["run", case, "--restart", empty])
        .expect_code(2)
        .expect_error(&["--restart", "checkpoints"]);
    // A checkpoint of another case.
    let other = unique_dir("restart", "other");
    let done = run(&other, "2", &[]);
    assert_eq!(done.status.code(), Some(0));
    let other = other.to_str().unwrap();
    pipesph(&[
        "run",
        case,
        "--restart",
        other,
        "--set",
        "time.output_interval_s=0.2",
    ])
    .expect_code(2)
    .expect_error(&["--restart", "not the case of"]);
    // At or after the end time.
    let mut sets = vec!["run", case, "--restart", other];
    sets.extend([
        "--set",
        "time.end_s=0.3",
        "--set",
        "time.output_interval_s=0.1",
    ]);
    pipesph(&sets)
        .expect_code(2)
        .expect_error(&["--restart", "end time"]);
    // A longer run from the same checkpoint is fine: only the end time differs.
    let longer = unique_dir("restart", "longer");
    let longer = longer.to_str().unwrap();
    let done = Command::new(env!("CARGO_BIN_EXE_pipesph"))
        .args(["run", case, "--quiet", "--restart", other, "--out", longer])
        .args([
            "--set",
            "time.end_s=0.7",
            "--set",
            "time.output_interval_s=0.1",
        ])
        .output()
        .unwrap();
    assert_eq!(
        done.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    assert!((latest(Path::new(longer)).clock.time_s - 0.7).abs() < 1e-12);
    // A coupled case cannot restart yet.
    let coupled = repo().join("cases/coupled/channel_slug.toml");
    pipesph(&["run", coupled.to_str().unwrap(), "--restart", other])
        .expect_code(2)
        .expect_error(&["--restart", "coupled"]);
}

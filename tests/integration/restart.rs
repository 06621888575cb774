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
    let mut command = Command::new(env!("CARGO_BIN_EXE_pipesph"));
    command
        .args(["run", repo().join(CASE).to_str().unwrap(), "--quiet"])
        .args(["--out", out.to_str().unwrap(), "--threads", threads]);
    for set in SETS {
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
    let mut state = seed | 1;
    let mut random = move || {
        // xorshift64
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % 1000) as f64 / 1000.0
    };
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
        let out = child.wait_with_output().unwrap();
        assert_eq!(
            out.status.code(),
            Some(0),
            "seed {seed}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        break;
    }
    assert!(kills >= 1, "seed {seed}: the run ended before any kill");
    assert!(restarts >= 1, "seed {seed}");
    assert_same_state(&end, &latest(&dir), &format!("seed {seed}, {kills} kills"));
    assert_same_record(&whole, &dir, &format!("seed {seed}, {kills} kills"));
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

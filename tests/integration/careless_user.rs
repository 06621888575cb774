//! Runs a careless user and a cluster cannot spoil (issue #32): a case name is a folder name,
//! an output folder belongs to one run (refused when it holds another, overwritten only when
//! asked, locked while a run writes it, never the case file's own), a restart leaves no stale
//! summary or temporary file and refuses special files, absurd thread counts are refused, a
//! closed or full standard output is no panic, a flow beyond its Mach limit stops, and the
//! failure report says where and in which phase.

use crate::common::{pipesph, repo, unique_dir, wait_for_lock, Run};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const EXIT_BAD_INPUT: i32 = 2;
const EXIT_DIVERGED: i32 = 3;
/// The short Poiseuille run: two output intervals.
const SHORT: [&str; 2] = ["time.end_s=0.01", "time.output_interval_s=0.005"];

fn poiseuille() -> PathBuf {
    repo().join("cases").join("poiseuille_2d.toml")
}

fn dir(tag: &str) -> PathBuf {
    unique_dir("careless", tag)
}

/// `pipesph run CASE --out OUT --quiet ARGS --set SETS…`, on one thread unless `args` say.
fn run(case: &Path, out: &Path, args: &[&str], sets: &[&str]) -> Run {
    let (case, out) = (case.display().to_string(), out.display().to_string());
    let mut all = vec!["run", &case, "--out", &out, "--quiet"];
    if !args.contains(&"--threads") {
        all.extend(["--threads", "1"]);
    }
    all.extend_from_slice(args);
    for s in sets {
        all.push("--set");
        all.push(s);
    }
    pipesph(&all)
}

fn snapshot_count(out: &Path) -> usize {
    std::fs::read_dir(out.join("particles"))
        .map(|d| d.count())
        .unwrap_or(0)
}

#[test]
fn a_case_name_that_is_a_path_is_refused() {
    for name in ["../../x", "/tmp/x", "a/b", "", ".", "..", ".hidden"] {
        let set = format!("name=\"{name}\"");
        pipesph(&["check", poiseuille().to_str().unwrap(), "--set", &set])
            .expect_code(EXIT_BAD_INPUT)
            .expect_error(&["key `name`"]);
    }
}

#[test]
fn a_folder_holding_a_run_is_refused_unless_overwritten_and_then_holds_only_the_new_run() {
    let out = dir("reuse");
    run(
        &poiseuille(),
        &out,
        &[],
        &["time.end_s=0.02", "time.output_interval_s=0.005"],
    )
    .expect_code(0);
    assert_eq!(snapshot_count(&out), 5);
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    run(&poiseuille(), &out, &[], &SHORT)
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&["already holds a run", "--overwrite", "--restart"]);
    assert_eq!(snapshot_count(&out), 5, "the refused run wrote nothing");
    run(&poiseuille(), &out, &["--overwrite"], &SHORT).expect_code(0);
    // Only the new run's three snapshots and two checkpoints; the user's file stays.
    assert_eq!(snapshot_count(&out), 3);
    let checkpoints = std::fs::read_dir(out.join("checkpoints")).unwrap().count();
    assert_eq!(checkpoints, 2);
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"simulated_time_s\": 0.01"), "{summary}");
    assert!(
        !out.join("pipesph.lock").exists(),
        "the lock goes with the run"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_restart_into_another_run_s_folder_is_refused() {
    let (a, b) = (dir("restart-a"), dir("restart-b"));
    run(&poiseuille(), &a, &[], &SHORT).expect_code(0);
    run(&poiseuille(), &b, &[], &SHORT).expect_code(0);
    let from = a.display().to_string();
    run(
        &poiseuille(),
        &b,
        &["--restart", &from],
        &["time.end_s=0.02", "time.output_interval_s=0.005"],
    )
    .expect_code(EXIT_BAD_INPUT)
    .expect_error(&["already holds a run"]);
    // Into its own folder, or a new one, it goes on.
    let fresh = dir("restart-c");
    run(
        &poiseuille(),
        &fresh,
        &["--restart", &from],
        &["time.end_s=0.02", "time.output_interval_s=0.005"],
    )
    .expect_code(0);
    for d in [a, b, fresh] {
        let _ = std::fs::remove_dir_all(&d);
    }
}

#[test]
fn the_folder_of_the_case_file_is_never_an_output_folder() {
    let folder = dir("own-case");
    std::fs::create_dir_all(&folder).unwrap();
    let case = folder.join("case.toml");
    let text = std::fs::read_to_string(poiseuille()).unwrap();
    std::fs::write(&case, &text).unwrap();
    for args in [&[][..], &["--overwrite"][..]] {
        run(&case, &folder, args, &SHORT)
            .expect_code(EXIT_BAD_INPUT)
            .expect_error(&["holds the case file", "another --out"]);
        assert_eq!(std::fs::read_to_string(&case).unwrap(), text);
    }
    let _ = std::fs::remove_dir_all(&folder);
}

#[test]
fn a_second_run_into_a_folder_in_use_is_refused_with_the_owner() {
    let out = dir("two");
    let (case, out_s) = (
        poiseuille().display().to_string(),
        out.display().to_string(),
    );
    let mut first = Command::new(env!("CARGO_BIN_EXE_pipesph"))
        .args(["run", &case, "--out", &out_s, "--quiet", "--threads", "1"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_lock(&out, Duration::from_secs(60));
    let owner = first.id().to_string();
    for args in [&[][..], &["--overwrite"][..]] {
        run(&poiseuille(), &out, args, &SHORT)
            .expect_code(EXIT_BAD_INPUT)
            .expect_error(&["in use by another run", &owner]);
    }
    let _ = first.kill();
    let _ = first.wait();
    // Killed, its lock stays behind; its process is gone, so the next run takes the folder
    // over (a restart continues it).
    assert!(out.join("pipesph.lock").exists());
    let next = run(&poiseuille(), &out, &["--overwrite"], &SHORT);
    next.expect_code(0);
    assert!(
        next.stderr.contains("taking over the lock"),
        "{}",
        next.stderr
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_killed_restart_leaves_no_summary_of_the_earlier_run_and_no_temporary_files() {
    let out = dir("killed-restart");
    run(&poiseuille(), &out, &[], &SHORT).expect_code(0);
    // Temporary files of writes a killed run left behind.
    for f in [
        ".summary.json.tmp-1-0",
        "checkpoints/.checkpoint_9.ckpt.tmp-1-1",
    ] {
        std::fs::write(out.join(f), "torn").unwrap();
    }
    let (case, out_s) = (
        poiseuille().display().to_string(),
        out.display().to_string(),
    );
    let mut restart = Command::new(env!("CARGO_BIN_EXE_pipesph"))
        .args(["run", &case, "--out", &out_s, "--quiet", "--threads", "1"])
        .args(["--restart", &out_s, "--set", "time.output_interval_s=0.005"])
        .args(["--set", "time.end_s=1.0"])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_lock(&out, Duration::from_secs(60));
    std::thread::sleep(Duration::from_millis(300));
    restart.kill().unwrap(); // SIGKILL: no summary of its own
    restart.wait().unwrap();
    let summary = std::fs::read_to_string(out.join("summary.json"));
    assert!(
        summary
            .as_ref()
            .map_or(true, |s| !s.contains("\"completed\"")),
        "a killed run must not leave a summary saying completed: {summary:?}"
    );
    for f in [
        ".summary.json.tmp-1-0",
        "checkpoints/.checkpoint_9.ckpt.tmp-1-1",
    ] {
        assert!(!out.join(f).exists(), "{f} left behind");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_restart_from_a_fifo_or_a_device_is_refused_at_once() {
    let out = dir("special");
    std::fs::create_dir_all(out.join("checkpoints")).unwrap();
    let fifo = out.join("fifo.ckpt");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    std::os::unix::fs::symlink(
        "/dev/zero",
        out.join("checkpoints/checkpoint_000000000007.ckpt"),
    )
    .unwrap();
    for from in [fifo.clone(), PathBuf::from("/dev/zero"), out.clone()] {
        let started = Instant::now();
        let r = run(
            &poiseuille(),
            &dir("special-out"),
            &["--restart", from.to_str().unwrap()],
            &SHORT,
        );
        // From a run folder, the device is passed over (a warning) like a damaged checkpoint
        // before the error says none is left.
        r.expect_code(EXIT_BAD_INPUT);
        assert!(r.stderr.contains("error: --restart"), "{}", r.describe());
        assert!(!r.stderr.contains("panicked"), "{}", r.describe());
        assert!(r.stderr.contains("not a regular file"), "{}", r.describe());
        assert!(started.elapsed() < Duration::from_secs(30), "{from:?}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn absurd_thread_counts_are_refused_and_more_threads_than_cores_are_named() {
    let started = Instant::now();
    run(
        &poiseuille(),
        &dir("threads"),
        &["--threads", "100000"],
        &SHORT,
    )
    .expect_code(EXIT_BAD_INPUT)
    .expect_error(&["--threads 100000", "at most"]);
    assert!(started.elapsed() < Duration::from_secs(10));
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let many = (4 * cores).to_string();
    let out = dir("threads-many");
    let r = run(&poiseuille(), &out, &["--threads", &many], &SHORT);
    r.expect_code(0);
    assert!(r.stderr.contains("more than the"), "{}", r.describe());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_closed_or_full_standard_output_is_no_panic() {
    let case = poiseuille().display().to_string();
    // The reader of the pipe is gone before pipesph writes (`pipesph check CASE | head -0`).
    let mut child = Command::new(env!("CARGO_BIN_EXE_pipesph"))
        .args(["check", &case])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    // A full disk behind the redirection: the output is lost, which is an error.
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_pipesph"))
        .args(["check", &case])
        .stdout(full)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.starts_with("error: cannot write to standard output"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn a_wall_faster_than_the_mach_limit_is_refused() {
    pipesph(&[
        "check",
        poiseuille().to_str().unwrap(),
        "--set",
        "wall.0.velocity_m_s=[1000.0, 0.0]",
    ])
    .expect_code(EXIT_BAD_INPUT)
    .expect_error(&["wall[0].velocity_m_s", "health.max_mach_number"]);
}

#[test]
fn a_flow_beyond_its_mach_limit_stops_with_the_particle_its_position_and_phase() {
    let out = dir("mach");
    // The Poiseuille flow passes Mach 1e-4 within its first steps (its peak is Mach 0.1).
    let r = run(&poiseuille(), &out, &[], &["health.max_mach_number=1e-4"]);
    r.expect_code(EXIT_DIVERGED).expect_error(&[
        "Mach number",
        "health.max_mach_number",
        "phase ",
        " m):",
    ]);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let failure = &s["failure"];
    assert_eq!(failure["field"], "vel_m_s", "{failure:#}");
    assert_eq!(
        failure["position_m"].as_array().map(Vec::len),
        Some(2),
        "{failure:#}"
    );
    assert!(
        failure["phase"].as_str().is_some_and(|p| !p.is_empty()),
        "{failure:#}"
    );
    pipesph(&[
        "check",
        poiseuille().to_str().unwrap(),
        "--set",
        "health.max_mach_number=0",
    ])
    .expect_code(EXIT_BAD_INPUT)
    .expect_error(&["health.max_mach_number"]);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn check_counts_a_case_beyond_the_machine_without_building_it() {
    // 1e4 × 4e4 particles, limits raised past this machine: their store alone would be about
    // 23 GB. `check` walks the lattice without placing a particle.
    let started = Instant::now();
    let r = pipesph(&[
        "check",
        poiseuille().to_str().unwrap(),
        "--set",
        "particles.spacing_m=2.5e-8",
        "--set",
        "limits.max_memory_gib=1e6",
        "--set",
        "limits.max_particles=1e9",
        "--set",
        "time.end_s=1e-6",
    ]);
    r.expect_code(0);
    let total: f64 = r
        .stdout
        .lines()
        .find_map(|l| l.strip_prefix("particles"))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no particle count: {}", r.describe()));
    assert!((4.0e8..4.1e8).contains(&total), "{total}: {}", r.describe());
    assert!(
        started.elapsed() < Duration::from_secs(60),
        "{:?}",
        started.elapsed()
    );
}

#[test]
fn check_counts_what_a_run_places() {
    // Every case file small enough to build here: the counts of `check` are the store's.
    let mut files = Vec::new();
    let mut folders = vec![repo().join("cases")];
    while let Some(folder) = folders.pop() {
        for e in std::fs::read_dir(&folder).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                folders.push(p);
            } else if p.extension().is_some_and(|x| x == "toml") {
                files.push(p);
            }
        }
    }
    let mut compared = 0;
    for file in files {
        let Ok(case) =
            pipesph::case::load(&file, &[]).and_then(|f| pipesph::case::resolve(f, &file))
        else {
            continue; // a study file, not a case
        };
        if case.particles_estimate > 3e5 {
            continue;
        }
        let built = match case.dimension {
            2 => pipesph::setup::build::<2>(&case)
                .particles
                .counts_by_kind_name(),
            _ => pipesph::setup::build::<3>(&case)
                .particles
                .counts_by_kind_name(),
        };
        assert_eq!(pipesph::setup::counts(&case), built, "{}", file.display());
        compared += 1;
    }
    assert!(compared >= 20, "only {compared} case files compared");
}

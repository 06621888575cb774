//! Hostile input at the command line (issue #7): runs too large for the machine are refused by
//! `check` and `run` before anything is allocated, with the estimate, the limit and the key
//! that raises it (`[limits]`, or `--set limits.KEY=VALUE`); an output directory that cannot
//! be created ends the run with an error naming it.

use crate::common;

use crate::common::{pipesph, repo, Run};
use std::path::{Path, PathBuf};

const EXIT_OK: i32 = 0;
const EXIT_BAD_INPUT: i32 = 2;
const EXIT_IO: i32 = 1;

/// Overrides of a short Poiseuille run: 57 steps, two output intervals.
const SHORT_RUN: [&str; 2] = ["time.end_s=0.01", "time.output_interval_s=0.005"];

fn poiseuille() -> PathBuf {
    repo().join("cases").join("poiseuille_2d.toml")
}

fn with_sets<'a>(mut args: Vec<&'a str>, sets: &[&'a str]) -> Vec<&'a str> {
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    args
}

fn check(case: &Path, sets: &[&str]) -> Run {
    let case = case.to_string_lossy().into_owned();
    pipesph(&with_sets(vec!["check", &case], sets))
}

fn run(case: &Path, out: &Path, sets: &[&str]) -> Run {
    let case = case.to_string_lossy().into_owned();
    let out = out.to_string_lossy().into_owned();
    pipesph(&with_sets(
        vec!["run", &case, "--out", &out, "--quiet", "--threads", "1"],
        sets,
    ))
}

/// The number after `about ` in `text` (the estimate of a refusal or of the `check` report).
fn about(text: &str) -> f64 {
    let rest = text
        .split("about ")
        .nth(1)
        .unwrap_or_else(|| panic!("no `about` in {text}"));
    let number: String = rest
        .chars()
        .take_while(|c| c.is_ascii_digit() || matches!(c, '.' | 'e' | '+' | '-'))
        .collect();
    number
        .parse()
        .unwrap_or_else(|_| panic!("no number after `about` in {text}"))
}

/// Refused by `check` and by `run` (which creates nothing), with exit 2 and `needles` in the
/// message; returns the message.
fn refused_by_check_and_run(sets: &[&str], needles: &[&str]) -> String {
    let case = poiseuille();
    let shown = case.display().to_string();
    let mut all = vec![shown.as_str()];
    all.extend_from_slice(needles);
    let r = check(&case, sets);
    r.expect_code(EXIT_BAD_INPUT).expect_error(&all);
    let out = common::unique_dir("hostile", "refused");
    run(&case, &out, sets)
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&all);
    assert!(
        !out.exists(),
        "{} was created for a refused case",
        out.display()
    );
    r.stderr
}

#[test]
fn a_case_beyond_the_machine_memory_is_refused_with_the_estimate() {
    // 1e4 × 4e4 particles: about 100 GiB.
    let e = refused_by_check_and_run(
        &["particles.spacing_m=2.5e-8"],
        &["particles.spacing_m", "GiB", "limits.max_memory_gib"],
    );
    let particles = about(&e);
    assert!(
        (4.0e8..4.1e8).contains(&particles),
        "estimate {particles}: {e}"
    );
}

#[test]
fn billions_of_particles_are_refused_even_with_the_memory_to_hold_them() {
    // 2.5e4 × 1e5 particles with a terabyte of memory allowed.
    let e = refused_by_check_and_run(
        &["particles.spacing_m=1e-8", "limits.max_memory_gib=1e6"],
        &["particles.spacing_m", "limits.max_particles"],
    );
    let particles = about(&e);
    assert!(
        (2.5e9..2.6e9).contains(&particles),
        "estimate {particles}: {e}"
    );
    // More than 32-bit indices can count: no key lets it through.
    refused_by_check_and_run(
        &[
            "particles.spacing_m=2.5e-9",
            "limits.max_memory_gib=1e9",
            "limits.max_particles=4e9",
        ],
        &["particles.spacing_m", "32-bit"],
    );
    refused_by_check_and_run(
        &["limits.max_particles=1e10"],
        &["limits.max_particles", "32-bit"],
    );
}

#[test]
fn an_end_time_needing_billions_of_steps_is_refused_unless_the_limit_is_raised() {
    let case = poiseuille();
    let e = refused_by_check_and_run(
        &["time.end_s=1e6", "time.output_interval_s=1e3"],
        &["time.end_s", "time steps", "limits.max_steps"],
    );
    let refused = about(&e);
    let r = check(
        &case,
        &[
            "time.end_s=1e6",
            "time.output_interval_s=1e3",
            "limits.max_steps=1e10",
        ],
    );
    r.expect_code(EXIT_OK);
    let line = r
        .stdout
        .lines()
        .find(|l| l.starts_with("steps"))
        .unwrap_or_else(|| panic!("no steps line\n{}", r.describe()));
    let reported = about(line);
    assert!(
        (refused / reported - 1.0).abs() < 1e-3 && refused > 1e9,
        "the refusal's estimate {refused} is not the check's {reported}"
    );
    // Too many snapshots.
    refused_by_check_and_run(
        &["time.output_interval_s=1e-7"],
        &[
            "time.output_interval_s",
            "snapshots",
            "limits.max_snapshots",
        ],
    );
}

#[test]
fn each_limit_stops_a_run_and_its_key_lets_it_through() {
    let case = poiseuille();
    // The short run: 460 particles, about 15 MiB (the process baseline and 0.2 MiB of
    // particles), 57 steps, 3 snapshots.
    for (low, enough, needle) in [
        (
            "limits.max_particles=100",
            "limits.max_particles=1000",
            "limits.max_particles",
        ),
        (
            "limits.max_memory_gib=1e-5",
            "limits.max_memory_gib=0.05",
            "limits.max_memory_gib",
        ),
        (
            "limits.max_steps=10",
            "limits.max_steps=100",
            "limits.max_steps",
        ),
        (
            "limits.max_snapshots=1",
            "limits.max_snapshots=10",
            "limits.max_snapshots",
        ),
    ] {
        let refused = [SHORT_RUN[0], SHORT_RUN[1], low];
        refused_by_check_and_run(&refused, &[needle]);
        let out = common::unique_dir("hostile", "limit");
        let r = run(&case, &out, &[SHORT_RUN[0], SHORT_RUN[1], enough]);
        r.expect_code(EXIT_OK);
        // The limit the run used is part of its record.
        let written = std::fs::read_to_string(out.join("case.toml")).unwrap_or_default();
        assert!(
            written.contains("[limits]"),
            "case.toml of the run with {enough} has no [limits]:\n{written}"
        );
        let _ = std::fs::remove_dir_all(&out);
    }
    // A bad limit names its key.
    check(&case, &["limits.max_steps=-1"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&["limits.max_steps"]);
    check(&case, &["limits.max_memory_gib=nan"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&["limits.max_memory_gib"]);
}

#[test]
fn check_reports_the_limits() {
    let r = check(&poiseuille(), &[]);
    r.expect_code(EXIT_OK);
    assert!(
        r.stdout
            .lines()
            .any(|l| l.starts_with("limits") && l.contains("GiB") && l.contains("steps")),
        "{}",
        r.describe()
    );
}

#[test]
fn every_case_passes_the_default_limits() {
    let mut cases = Vec::new();
    let mut dirs = vec![repo().join("cases")];
    while let Some(dir) = dirs.pop() {
        for e in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                // Study files are another format (`pipesph sweep`).
                if p.file_name().is_some_and(|n| n != "studies") {
                    dirs.push(p);
                }
            } else if p.extension().is_some_and(|x| x == "toml") {
                cases.push(p);
            }
        }
    }
    assert!(cases.len() > 20, "{cases:?}");
    for case in &cases {
        check(case, &[]).expect_code(EXIT_OK);
    }
}

#[test]
fn a_case_path_that_is_not_a_regular_file_is_refused_before_reading() {
    // `/dev/zero` would be read until the memory is full, `/dev/stdin` would wait for the
    // terminal, a folder cannot be read at all.
    let dir = common::unique_dir("hostile", "case-dir");
    std::fs::create_dir_all(&dir).expect("create the test directory");
    for path in [
        Path::new("/dev/zero"),
        Path::new("/dev/stdin"),
        dir.as_path(),
    ] {
        if !path.exists() {
            continue;
        }
        let shown = path.display().to_string();
        check(path, &[])
            .expect_code(EXIT_BAD_INPUT)
            .expect_error(&[&shown, "not a regular file"]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `run --out` under a regular file: the directory cannot be created, even by root.
#[test]
fn an_output_directory_that_cannot_be_created_ends_the_run_with_its_path() {
    let dir = common::unique_dir("hostile", "unwritable");
    std::fs::create_dir_all(&dir).expect("create the test directory");
    let file = dir.join("not-a-folder");
    std::fs::write(&file, "a regular file").expect("write the blocker");
    for out in [
        file.join("run"),
        file.join("deeper").join("run"),
        file.clone(),
    ] {
        let shown = out.display().to_string();
        run(&poiseuille(), &out, &SHORT_RUN)
            .expect_code(EXIT_IO)
            .expect_error(&[&shown, "output directory"]);
    }
    assert_eq!(
        std::fs::read_to_string(&file).unwrap_or_default(),
        "a regular file"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

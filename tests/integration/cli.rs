//! End-to-end tests of the `pipesph` command line: exit status, error messages, and the run
//! output contract (`case.toml`, `particles.xmf`, `particles/*.h5part`, `summary.json`).
//!
//! Exit status: 0 success, 2 bad input, 3 the run went unphysical, 1 anything else. Every
//! error is one paragraph on stderr starting with `error:` that names the file, the key and the
//! problem, without a panic or a backtrace.
//!
//! The snapshot read-back with libhdf5 (`tests/py/check_snapshot.py`) runs on the interpreter of
//! `common::python` (h5py and numpy; a virtual environment under `target/` when the system
//! python3 lacks them): it never skips.

use crate::common;

use crate::common::{pipesph, repo, Run};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const EXIT_OK: i32 = 0;
const EXIT_BAD_INPUT: i32 = 2;
const EXIT_DIVERGED: i32 = 3;

/// Overrides of the short Poiseuille run: two output intervals.
const SHORT_RUN: [&str; 2] = ["time.end_s=0.01", "time.output_interval_s=0.005"];
/// A body force 5e6 times the case's: the density leaves its band within a few steps.
const DIVERGING: &str = "phase.0.body_acceleration_m_s2=[1e3,0.0]";
/// Fields a health-check failure can name (src/diagnostics.rs).
const FAILURE_FIELDS: [&str; 5] = ["rho_kg_m3", "p_pa", "vel_m_s", "pos_m", "particle_count"];

fn poiseuille() -> PathBuf {
    repo().join("cases").join("poiseuille_2d.toml")
}

fn fixture(name: &str) -> PathBuf {
    repo().join("tests").join("fixtures").join(name)
}

fn unique_dir(tag: &str) -> PathBuf {
    common::unique_dir("cli", tag)
}

/// `pipesph check CASE --set ...`.
fn check(case: &Path, sets: &[&str]) -> Run {
    let case = case.to_string_lossy().into_owned();
    let mut args = vec!["check", case.as_str()];
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    pipesph(&args)
}

/// `pipesph run CASE --out OUT --quiet [--threads N] --set ...`.
fn run(case: &Path, out: &Path, threads: Option<usize>, sets: &[&str]) -> Run {
    let case = case.to_string_lossy().into_owned();
    let out = out.to_string_lossy().into_owned();
    let threads = threads.map(|n| n.to_string());
    let mut args = vec!["run", case.as_str(), "--out", out.as_str(), "--quiet"];
    if let Some(n) = &threads {
        args.push("--threads");
        args.push(n);
    }
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    pipesph(&args)
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{} is not JSON: {e}\n{text}", path.display()))
}

fn field<'a>(v: &'a Value, key: &str, ctx: &str) -> &'a Value {
    v.get(key)
        .unwrap_or_else(|| panic!("{ctx}: missing `{key}` in {v:#}"))
}

fn f64_field(v: &Value, key: &str, ctx: &str) -> f64 {
    field(v, key, ctx)
        .as_f64()
        .unwrap_or_else(|| panic!("{ctx}: `{key}` is not a number in {v:#}"))
}

fn u64_field(v: &Value, key: &str, ctx: &str) -> u64 {
    field(v, key, ctx)
        .as_u64()
        .unwrap_or_else(|| panic!("{ctx}: `{key}` is not a non-negative integer in {v:#}"))
}

fn str_field<'a>(v: &'a Value, key: &str, ctx: &str) -> &'a str {
    field(v, key, ctx)
        .as_str()
        .unwrap_or_else(|| panic!("{ctx}: `{key}` is not a string in {v:#}"))
}

/// The snapshot files of a run folder, sorted.
fn snapshots(dir: &Path) -> Vec<PathBuf> {
    let pdir = dir.join("particles");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&pdir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", pdir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "h5part"))
        .collect();
    files.sort();
    files
}

/// Every snapshot starts with the HDF5 signature (a read-back without libhdf5).
fn assert_hdf5_files(files: &[PathBuf]) {
    const SIGNATURE: &[u8] = b"\x89HDF\r\n\x1a\n";
    for f in files {
        let bytes = std::fs::read(f).unwrap_or_else(|e| panic!("cannot read {}: {e}", f.display()));
        assert!(
            bytes.starts_with(SIGNATURE),
            "{} is not an HDF5 file ({} bytes)",
            f.display(),
            bytes.len()
        );
    }
}

/// Runs `tests/py/check_snapshot.py DIR` on the interpreter of `common::python`.
fn h5py_check(dir: &Path) {
    py_check("check_snapshot.py", &[dir.as_os_str()])
}

/// Runs `tests/py/SCRIPT ARGS` as [`h5py_check`] does; the script must print an `OK:` line.
fn py_check(script: &str, args: &[&std::ffi::OsStr]) {
    let script = repo().join("tests").join("py").join(script);
    let out = Command::new(common::python::python())
        .arg(&script)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", script.display()));
    assert!(
        out.status.success(),
        "{} {:?} failed ({:?})\n--- stdout ---\n{}\n--- stderr ---\n{}",
        script.display(),
        args,
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        String::from_utf8_lossy(&out.stdout).starts_with("OK:"),
        "{} printed no OK line: {}",
        script.display(),
        String::from_utf8_lossy(&out.stdout)
    );
}

/// The short Poiseuille run, done once and shared by the tests that inspect it.
fn short_run() -> &'static (PathBuf, Run) {
    static RUN: OnceLock<(PathBuf, Run)> = OnceLock::new();
    RUN.get_or_init(|| {
        let out = unique_dir("short");
        let r = run(&poiseuille(), &out, Some(1), &SHORT_RUN);
        (out, r)
    })
}

// ---------------------------------------------------------------------------------------------
// Bad input: exit 2 and a clean message.

#[test]
fn missing_case_file_is_bad_input_and_names_the_path() {
    let missing = unique_dir("missing").join("no_such_case.toml");
    let shown = missing.display().to_string();
    for r in [
        check(&missing, &[]),
        run(&missing, &unique_dir("missing-out"), None, &[]),
    ] {
        r.expect_code(EXIT_BAD_INPUT)
            .expect_error(&[&shown, "cannot read"]);
        assert!(r.stdout.is_empty(), "nothing on stdout\n{}", r.describe());
    }
}

#[test]
fn toml_syntax_error_names_file_and_line() {
    let case = fixture("syntax_error.toml");
    let shown = case.display().to_string();
    check(&case, &[])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "syntax", "line 6"]);
}

#[test]
fn unknown_key_names_the_key_and_file() {
    let case = fixture("unknown_key.toml");
    let shown = case.display().to_string();
    check(&case, &[])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "physics.foo", "unknown"]);
    // The same key added by an override is rejected the same way.
    let base = poiseuille();
    let shown = base.display().to_string();
    check(&base, &["physics.foo=1"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "physics.foo", "unknown"]);
    // A key in an array of tables is named with its element's index, here in a case whose
    // phases come from its base case.
    let case = repo().join("cases/co_current/stacked_force1_ratio1000.toml");
    let shown = case.display().to_string();
    check(&case, &["phase.1.viscosity_pa_s=1e-3"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "key `phase[1].viscosity_pa_s`", "unknown field"]);
    check(&case, &["phase.1.rest_density_kg_m3=heavy"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "key `phase[1].rest_density_kg_m3`", "invalid type"]);
}

#[test]
fn zero_or_negative_spacing_is_rejected() {
    let case = poiseuille();
    let shown = case.display().to_string();
    for set in [
        "particles.spacing_m=0",
        "particles.spacing_m=-1e-5",
        "particles.spacing_m=nan",
    ] {
        check(&case, &[set])
            .expect_code(EXIT_BAD_INPUT)
            .expect_error(&[&shown, "particles.spacing_m", "positive"]);
    }
    // `run` rejects it before writing anything.
    let out = unique_dir("spacing");
    run(&case, &out, None, &["particles.spacing_m=0"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&["particles.spacing_m"]);
    assert!(
        !out.exists(),
        "{} was created for a bad case",
        out.display()
    );
}

#[test]
fn domain_smaller_than_kernel_support_is_rejected() {
    let case = poiseuille();
    let shown = case.display().to_string();
    // Bounded y extent 5e-5 m < 2h = 7.5e-5 m.
    check(&case, &["domain.upper_m=[2.5e-4,5.0e-5]"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "domain.upper_m", "support"]);
    // Periodic x extent 1e-4 m (4 spacings) < twice the support 1.5e-4 m.
    check(&case, &["domain.upper_m=[1.0e-4,1.0e-3]"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "domain.upper_m", "periodic", "support"]);
}

#[test]
fn a_channel_validation_refuses_walls_that_move_apart() {
    // The Poiseuille reference holds in the walls' frame: both walls may move, but together.
    let case = poiseuille();
    let shown = case.display().to_string();
    check(&case, &["wall.1.velocity_m_s=[1e-4, 0.0]"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "wall[1].velocity_m_s", "move with"]);
    check(
        &case,
        &[
            "wall.0.velocity_m_s=[1e-4, 0.0]",
            "wall.1.velocity_m_s=[1e-4, 0.0]",
        ],
    )
    .expect_code(EXIT_OK);
}

#[test]
fn periodic_axis_must_fit_the_lattice() {
    let case = poiseuille();
    let shown = case.display().to_string();
    // 2.6e-4 m = 10.4 spacings.
    check(&case, &["domain.upper_m=[2.6e-4,1.0e-3]"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "domain.periodic", "spacing"]);
}

#[test]
fn mach_number_above_limit_is_rejected() {
    let case = poiseuille();
    let shown = case.display().to_string();
    // 2.5e-5 m/s / 1e-4 m/s = Mach 0.25.
    check(&case, &["phase.0.sound_speed_m_s=1e-4"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "sound_speed_m_s", "Mach"]);
    // Exactly Mach 0.1 is allowed.
    check(&case, &["phase.0.sound_speed_m_s=2.5e-4"]).expect_code(EXIT_OK);
}

#[test]
fn bad_override_is_rejected() {
    let case = poiseuille();
    let shown = case.display().to_string();
    for (set, needle) in [
        ("nothere.x=1", "nothere"),
        ("time.end_s", "KEY=VALUE"),
        ("phase.5.name=x", "phase.5"),
        ("=3", "--set"),
    ] {
        check(&case, &[set])
            .expect_code(EXIT_BAD_INPUT)
            .expect_error(&[&shown, needle]);
    }
    // A value of the wrong type names the key.
    check(&case, &["time.end_s=abc"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "time.end_s"]);
}

#[test]
fn enormous_runs_are_refused_with_the_estimate() {
    let case = poiseuille();
    let shown = case.display().to_string();
    check(&case, &["particles.spacing_m=2.5e-9"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "particles.spacing_m", "GiB"]);
    check(&case, &["time.end_s=1e300"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "time.end_s", "time steps"]);
    check(&case, &["time.output_interval_s=1e-9"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "time.output_interval_s", "snapshots"]);
}

#[test]
fn zero_threads_is_bad_input() {
    let out = unique_dir("threads0");
    run(&poiseuille(), &out, Some(0), &SHORT_RUN)
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&["--threads"]);
    assert!(
        !out.exists(),
        "{} was created for --threads 0",
        out.display()
    );
}

// ---------------------------------------------------------------------------------------------
// check

#[test]
fn check_reports_counts_h_c0_dt_steps_memory() {
    let r = check(&poiseuille(), &[]);
    r.expect_code(EXIT_OK);
    assert!(
        r.stderr.trim().is_empty(),
        "check wrote to stderr\n{}",
        r.describe()
    );
    // 10 × 40 fluid particles; walls of ceil(2h/dx) = 3 layers on two faces of 10 columns.
    for needle in [
        "poiseuille_2d",
        "460 total",
        "400 fluid",
        "60 wall",
        "h = 3.75",
        "c0 = 2.5000e-4 m/s",
        "dt = ",
        "viscous limit",
        "steps",
        "memory",
        "MiB",
    ] {
        assert!(
            r.stdout.contains(needle),
            "check output lacks `{needle}`\n{}",
            r.describe()
        );
    }
    // Overrides change what check reports.
    let r = check(&poiseuille(), &SHORT_RUN);
    r.expect_code(EXIT_OK);
    assert!(
        r.stdout.contains("3 snapshots"),
        "t = 0.01 s at 0.005 s intervals is 3 snapshots\n{}",
        r.describe()
    );
}

// ---------------------------------------------------------------------------------------------
// run

#[test]
fn short_run_writes_the_output_contract() {
    let (out, r) = short_run();
    r.expect_code(EXIT_OK);
    for bad in ["panicked", "error:"] {
        assert!(
            !r.stderr.contains(bad),
            "stderr has `{bad}`\n{}",
            r.describe()
        );
    }
    assert!(
        r.stderr.contains("completed"),
        "no completion line\n{}",
        r.describe()
    );

    // case.toml: resolved, and a valid case itself.
    let case_toml = out.join("case.toml");
    assert!(case_toml.is_file(), "{} missing", case_toml.display());
    let again = check(&case_toml, &[]);
    again.expect_code(EXIT_OK);
    for needle in ["400 fluid", "60 wall", "3 snapshots"] {
        assert!(
            again.stdout.contains(needle),
            "re-checking case.toml lacks `{needle}`\n{}",
            again.describe()
        );
    }

    // Snapshots at t = 0, 0.005, 0.01 s and the XDMF index.
    let xmf = out.join("particles.xmf");
    assert!(xmf.is_file(), "{} missing", xmf.display());
    let files = snapshots(out);
    let names: Vec<String> = files
        .iter()
        .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    assert_eq!(
        names,
        [
            "particles_000000.h5part",
            "particles_000001.h5part",
            "particles_000002.h5part"
        ],
        "snapshot files in {}",
        out.display()
    );
    assert_hdf5_files(&files);
    let xmf_text = std::fs::read_to_string(&xmf).unwrap_or_default();
    for n in &names {
        assert!(
            xmf_text.contains(n.as_str()),
            "particles.xmf does not list {n}"
        );
    }

    // summary.json.
    let s = read_json(&out.join("summary.json"));
    let ctx = "summary.json";
    assert_eq!(str_field(&s, "status", ctx), "completed");
    assert_eq!(str_field(&s, "case", ctx), "poiseuille_2d");
    assert_eq!(u64_field(&s, "dimension", ctx), 2);
    assert!(u64_field(&s, "steps", ctx) > 0, "steps = 0 in {s:#}");
    let t = f64_field(&s, "simulated_time_s", ctx);
    assert!(
        (t - 0.01).abs() <= 1e-9,
        "simulated_time_s = {t}, expected 0.01"
    );
    let particles = field(&s, "particles", ctx);
    assert_eq!(u64_field(particles, "fluid", "summary.json particles"), 400);
    assert_eq!(u64_field(particles, "wall", "summary.json particles"), 60);
    assert_eq!(
        u64_field(&s, "threads", ctx),
        1,
        "--threads 1 must be recorded"
    );
    let rate = f64_field(&s, "particle_steps_per_second", ctx);
    assert!(
        rate.is_finite() && rate > 0.0,
        "particle_steps_per_second = {rate}"
    );
    assert!(
        s.get("failure").is_none(),
        "a completed run has no failure: {s:#}"
    );
    let validation = field(&s, "validation", ctx)
        .as_array()
        .unwrap_or_else(|| panic!("validation is not an array: {s:#}"));
    assert!(!validation.is_empty(), "no validation entries: {s:#}");
    for v in validation {
        let ctx = "summary.json validation entry";
        assert!(!str_field(v, "name", ctx).is_empty());
        assert!(!str_field(v, "metric", ctx).is_empty());
        let value = f64_field(v, "value", ctx);
        let tolerance = f64_field(v, "tolerance", ctx);
        let passed = field(v, "passed", ctx)
            .as_bool()
            .unwrap_or_else(|| panic!("passed is not a bool: {v:#}"));
        assert!(value.is_finite() && value >= 0.0, "value = {value}");
        assert!(tolerance > 0.0, "tolerance = {tolerance}");
        assert_eq!(passed, value <= tolerance, "passed disagrees: {v:#}");
    }
}

#[test]
fn short_run_snapshots_read_back_with_h5py() {
    let (out, r) = short_run();
    r.expect_code(EXIT_OK);
    h5py_check(out);
}

#[test]
fn unphysical_run_exits_3_with_failure_report_and_final_snapshot() {
    let out = unique_dir("diverge");
    let r = run(&poiseuille(), &out, Some(2), &[DIVERGING]);
    r.expect_code(EXIT_DIVERGED).expect_error(&[
        "diverged",
        "particle",
        &out.display().to_string(),
    ]);

    let s = read_json(&out.join("summary.json"));
    let ctx = "summary.json";
    assert_eq!(str_field(&s, "status", ctx), "diverged");
    let f = field(&s, "failure", ctx);
    let ctx = "summary.json failure";
    let step = u64_field(f, "step", ctx);
    assert!(step > 0, "failure.step = 0");
    assert_eq!(step, u64_field(&s, "steps", "summary.json"), "failure step");
    let time = f64_field(f, "time_s", ctx);
    assert!(time.is_finite() && time > 0.0, "failure.time_s = {time}");
    assert!(
        field(f, "particle_id", ctx)
            .as_i64()
            .is_some_and(|id| id >= 0),
        "failure.particle_id: {f:#}"
    );
    let name = str_field(f, "field", ctx);
    assert!(
        FAILURE_FIELDS.contains(&name),
        "failure.field `{name}` is not one of {FAILURE_FIELDS:?}"
    );
    assert!(field(f, "value", ctx).is_number(), "failure.value: {f:#}");
    assert!(!str_field(f, "reason", ctx).is_empty());
    // It stopped early rather than running on (the default run takes 5689 steps).
    assert!(step < 1000, "took {step} steps to diverge");

    // Initial and final snapshots, readable.
    assert!(out.join("particles.xmf").is_file(), "particles.xmf missing");
    let files = snapshots(&out);
    assert!(
        files.len() >= 2,
        "expected the initial and the final snapshot, found {files:?}"
    );
    assert_hdf5_files(&files);
    h5py_check(&out);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn failure_report_does_not_depend_on_thread_count() {
    let failure = |threads: usize| {
        let out = unique_dir(&format!("diverge-t{threads}"));
        run(&poiseuille(), &out, Some(threads), &[DIVERGING]).expect_code(EXIT_DIVERGED);
        let s = read_json(&out.join("summary.json"));
        let f = field(&s, "failure", "summary.json").clone();
        let _ = std::fs::remove_dir_all(&out);
        f
    };
    assert_eq!(failure(1), failure(2));
}

#[test]
fn unwritable_snapshot_fails_the_run_but_keeps_what_was_written() {
    let out = unique_dir("unwritable");
    // A directory squatting on the second snapshot's name makes its rename fail mid-run.
    let blocker = out.join("particles").join("particles_000001.h5part");
    std::fs::create_dir_all(&blocker).expect("create blocker");
    let r = run(&poiseuille(), &out, Some(1), &SHORT_RUN);
    r.expect_code(1);
    assert!(r.stderr.starts_with("error:"), "{}", r.describe());
    assert!(!r.stderr.contains("panicked"), "{}", r.describe());
    let text = std::fs::read_to_string(out.join("summary.json")).expect("summary.json written");
    let summary: serde_json::Value = serde_json::from_str(&text).expect("summary parses");
    assert_eq!(summary["status"], "failed", "{text}");
    assert!(
        summary["error"]
            .as_str()
            .is_some_and(|e| e.contains("particles_000001")),
        "{text}"
    );
    // The first snapshot, written before the failure, is intact.
    assert!(out
        .join("particles")
        .join("particles_000000.h5part")
        .is_file());
    assert!(out.join("particles.xmf").is_file());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_phase_regions_and_properties_are_rejected() {
    let case = repo().join("cases/co_current/stacked_force1_ratio1000.toml");
    let shown = case.display().to_string();
    // The second region reaches down into the first.
    check(
        &case,
        &["fill.1.region={shape=\"box\",lower_m=[0.0,4.0e-4],upper_m=[2.5e-4,1.0e-3]}"],
    )
    .expect_code(EXIT_BAD_INPUT)
    .expect_error(&[&shown, "fill[1].region", "overlaps"]);
    // The second region stops short of the top wall.
    check(
        &case,
        &["fill.1.region={shape=\"box\",lower_m=[0.0,5.0e-4],upper_m=[2.5e-4,9.0e-4]}"],
    )
    .expect_code(EXIT_BAD_INPUT)
    .expect_error(&[&shown, "fill", "gap"]);
    // Cylinders are 3D regions.
    check(
        &case,
        &["fill.1.region={shape=\"cylinder\",axis=\"x\",centre_m=[5e-4,0.0],radius_m=1e-4}"],
    )
    .expect_code(EXIT_BAD_INPUT)
    .expect_error(&[&shown, "fill[1].region.shape", "3D"]);
    // A driving force on a phase that does not exist (the case has two).
    check(&case, &["phase.2.body_acceleration_m_s2=[1.0,0.0]"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&["phase.2.body_acceleration_m_s2", "past the end"]);
    check(&case, &["fill.0.phase=steam"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "fill[0].phase", "steam"]);
    check(&case, &["phase.1.rest_density_kg_m3=0"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "phase[1].rest_density_kg_m3"]);
    check(&case, &["phase.1.dynamic_viscosity_pa_s=-1e-5"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "phase[1].dynamic_viscosity_pa_s"]);
    check(&case, &["phase.0.name=fluid2"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "phase[1].name", "twice"]);
}

#[test]
fn light_phase_sound_speed_covers_the_heavy_phase_pressure_unless_shared() {
    let case = repo().join("cases/co_current/stacked_force1_ratio1000.toml");
    // method.md C.4: c_k ≥ 10 sqrt(Δp_max/ρ0_k); at 1000:1 the light phase needs sqrt(1000) ≈ 31.6×.
    let r = check(&case, &["physics.shared_sound_speed=false"]);
    r.expect_code(EXIT_OK);
    assert!(r.stdout.contains("c0 = 1.5811e-2 m/s"), "{}", r.describe());
    let r = check(&case, &[]);
    r.expect_code(EXIT_OK);
    assert_eq!(
        r.stdout.matches("c0 = 5.0000e-4 m/s").count(),
        2,
        "{}",
        r.describe()
    );
    // A light phase given the heavy phase's sound speed without sharing breaks the Mach rule.
    check(
        &case,
        &[
            "physics.shared_sound_speed=false",
            "phase.1.sound_speed_m_s=5e-4",
        ],
    )
    .expect_code(EXIT_BAD_INPUT)
    .expect_error(&["phase[1].sound_speed_m_s", "Mach"]);
}

#[test]
fn bad_shifting_pressure_and_damping_keys_are_rejected() {
    let case = poiseuille();
    let shown = case.display().to_string();
    for (set, needles) in [
        (
            "physics.shifting.kind=bogus",
            vec!["physics.shifting.kind", "bogus"],
        ),
        (
            "physics.shifting.max_displacement_ratio=2",
            vec!["physics.shifting.max_displacement_ratio", "[0, 0.5]"],
        ),
        (
            "physics.shifting.exponent=0",
            vec!["physics.shifting.exponent", "1..=8"],
        ),
        (
            "physics.shifting.interval_steps=0",
            vec!["physics.shifting.interval_steps", "1..=16"],
        ),
        (
            "physics.shifting.velocity_factor=-1",
            vec!["physics.shifting.velocity_factor"],
        ),
        (
            "physics.shifting.volume_relaxation_time_s=-1",
            vec!["physics.shifting.volume_relaxation_time_s"],
        ),
        (
            "physics.shifting={kind=\"none\",volume_relaxation_time_s=1e-3}",
            vec![
                "physics.shifting.volume_relaxation_time_s",
                "needs shifting",
            ],
        ),
        (
            "physics.pressure_gradient=nonsense",
            vec!["physics.pressure_gradient", "nonsense"],
        ),
        (
            "time.damping_until_s=0.5",
            vec!["time.damping_time_constant_s", "required"],
        ),
    ] {
        let mut want = vec![shown.as_str()];
        want.extend(needles);
        check(&case, &[set])
            .expect_code(EXIT_BAD_INPUT)
            .expect_error(&want);
    }
}

#[test]
fn bad_open_boundaries_in_a_pipe_are_rejected_with_the_key() {
    let case = repo().join("cases/pipe/developing_laminar.toml");
    let shown = case.display().to_string();
    check(&case, &[]).expect_code(EXIT_OK);
    let velocity = "open_boundary.inflow.velocity";
    let two_phases = "phase=[{name=\"water\",rest_density_kg_m3=1000.0,dynamic_viscosity_pa_s=1e-3},{name=\"air\",rest_density_kg_m3=1.0,dynamic_viscosity_pa_s=1e-5}]";
    let layers_ok = "open_boundary.inflow.phase=[{phase=\"water\",lower_m=-5e-4,upper_m=-2e-4,velocity_m_s=0.1},{phase=\"air\",lower_m=-2e-4,upper_m=5e-4,velocity_m_s=0.15}]";
    // A layered inflow (phase and velocity per band) and a grid over (y, z) resolve.
    check(
        &case,
        &[
            two_phases,
            layers_ok,
            "open_boundary.inflow.velocity={profile=\"layers\"}",
        ],
    )
    .expect_code(EXIT_OK);
    let grid = "open_boundary.inflow.velocity={profile=\"grid\",y_m=[-5e-4,5e-4],z_m=[-5e-4,0.0,5e-4],u_m_s=[[0.0,0.1,0.0],[0.0,0.15,0.0]]}";
    check(&case, &[grid]).expect_code(EXIT_OK);
    for (sets, needles) in [
        // x periodic with an open boundary along it.
        (
            vec!["domain.periodic=[true,false,false]"],
            vec!["domain.periodic", "must not be periodic"],
        ),
        // Profile points outside the section.
        (
            vec!["open_boundary.inflow.velocity={profile=\"table\",points=[[-5e-4,0.0],[6e-4,0.1]]}"],
            vec!["open_boundary.inflow.velocity.points", "point 1", "outside the section"],
        ),
        (
            vec!["open_boundary.inflow.velocity={profile=\"grid\",y_m=[-5e-4,5e-4],z_m=[-5e-4,7e-4],u_m_s=[[0.1,0.1],[0.1,0.1]]}"],
            vec!["open_boundary.inflow.velocity.z_m", "node 1", "outside the section"],
        ),
        (
            vec!["open_boundary.inflow.velocity={profile=\"grid\",y_m=[-5e-4,5e-4],z_m=[0.0],u_m_s=[[0.1]]}"],
            vec!["open_boundary.inflow.velocity.u_m_s", "one row per y node"],
        ),
        (
            vec!["open_boundary.inflow.velocity={profile=\"grid\",y_m=[5e-4,-5e-4],z_m=[0.0],u_m_s=[[0.1],[0.1]]}"],
            vec!["open_boundary.inflow.velocity.y_m", "increase strictly"],
        ),
        // A phase band outside the section.
        (
            vec!["open_boundary.inflow.phase=[{phase=\"water\",lower_m=6e-4,upper_m=9e-4}]"],
            vec!["open_boundary.inflow.phase[0].lower_m", "outside the section"],
        ),
        // A band's velocity without the layered profile, a layered profile without it.
        (
            vec!["open_boundary.inflow.phase=[{phase=\"water\",lower_m=-5e-4,upper_m=5e-4,velocity_m_s=0.1}]"],
            vec!["open_boundary.inflow.phase[0].velocity_m_s", "layers"],
        ),
        (
            vec![
                "open_boundary.inflow.velocity={profile=\"layers\"}",
                "open_boundary.inflow.phase=[{phase=\"water\",lower_m=-5e-4,upper_m=5e-4}]",
            ],
            vec!["open_boundary.inflow.phase[0].velocity_m_s", "every band"],
        ),
        (
            vec!["open_boundary.inflow.velocity={profile=\"layers\"}"],
            vec!["open_boundary.inflow.phase", "bands"],
        ),
        // The channels' references in a pipe.
        (
            vec!["validation.reference={profile=\"turbulent_channel\"}"],
            vec!["validation.reference", "for channels"],
        ),
        (
            vec!["validation.reference={profile=\"turbulent_pipe\",exponent=25.0}"],
            vec!["validation.reference.exponent", "[2, 20]"],
        ),
    ] {
        let mut want = vec![shown.as_str()];
        want.extend(needles);
        check(&case, &sets)
            .expect_code(EXIT_BAD_INPUT)
            .expect_error(&want);
    }
    // A grid in a 2D channel.
    let channel = repo().join("cases/channel_inflow_outflow.toml");
    check(
        &channel,
        &[&format!(
            "{velocity}={{profile=\"grid\",y_m=[0.0],z_m=[0.0],u_m_s=[[0.01]]}}"
        )],
    )
    .expect_code(EXIT_BAD_INPUT)
    .expect_error(&["open_boundary.inflow.velocity.profile", "3D"]);
}

#[test]
fn bad_pipes_are_rejected_with_the_key() {
    let case = repo().join("cases/pipe/hagen_poiseuille.toml");
    let shown = case.display().to_string();
    check(&case, &[]).expect_code(EXIT_OK);
    for (sets, needles) in [
        // 3.85 spacings across the radius.
        (
            vec![
                "particles.spacing_m=1.3e-4",
                "domain.upper_m=[1.04e-3,5e-4,5e-4]",
            ],
            vec!["pipe.radius_m", "at least 4"],
        ),
        // The section is not the pipe's bounding square.
        (
            vec!["pipe.radius_m=4e-4"],
            vec!["pipe.radius_m", "diameter"],
        ),
        (vec!["pipe.radius_m=-1"], vec!["pipe.radius_m", "positive"]),
        (
            vec!["domain.periodic=[true,true,false]"],
            vec!["domain.periodic", "y axis"],
        ),
        (
            vec!["domain.periodic=[false,false,false]"],
            vec![
                "domain.periodic",
                "x axis is periodic, or carries an [open_boundary]",
            ],
        ),
        (vec!["pipe.layers=1"], vec!["pipe.layers", "kernel support"]),
        (vec!["wall=[{face=\"y-\"}]"], vec!["wall[0].face", "[pipe]"]),
        (vec!["pipe.bore_m=1"], vec!["pipe", "bore_m"]),
    ] {
        let mut want = vec![shown.as_str()];
        want.extend(needles);
        check(&case, &sets)
            .expect_code(EXIT_BAD_INPUT)
            .expect_error(&want);
    }
    // A fill region in a corner of the section, between the pipe and its bounding square.
    let two_phases = "phase=[{name=\"water\",rest_density_kg_m3=1000.0,dynamic_viscosity_pa_s=1e-3},{name=\"air\",rest_density_kg_m3=1.0,dynamic_viscosity_pa_s=1e-5}]";
    let corner = concat!(
        "fill=[{phase=\"water\",region={shape=\"box\",lower_m=[0.0,-5e-4,-5e-4],upper_m=[4e-4,4.6e-4,5e-4]}},",
        "{phase=\"water\",region={shape=\"box\",lower_m=[0.0,4.6e-4,-5e-4],upper_m=[4e-4,5e-4,4.6e-4]}},",
        "{phase=\"air\",region={shape=\"box\",lower_m=[0.0,4.6e-4,4.6e-4],upper_m=[4e-4,5e-4,5e-4]}}]"
    );
    check(&case, &[two_phases, corner])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&shown, "fill[2].region", "outside the pipe"]);
    // A pipe in a 2D case.
    check(&poiseuille(), &["pipe={radius_m=5e-4}"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&["pipe", "only in 3D"]);
    // The plates' reference in a pipe, and the pipe's reference between plates.
    check(
        &case,
        &["validation={kind=\"poiseuille\",steady_from_s=0.4}"],
    )
    .expect_code(EXIT_BAD_INPUT)
    .expect_error(&["validation.kind", "y- and y+"]);
    check(
        &repo().join("cases/poiseuille_3d.toml"),
        &["validation={kind=\"hagen_poiseuille\",steady_from_s=0.4}"],
    )
    .expect_code(EXIT_BAD_INPUT)
    .expect_error(&["validation.kind", "[pipe]"]);
    // The stratified pipe's interface above the pipe; its reference with one phase.
    let stratified = repo().join("cases/pipe/stratified_ratio1000_h03.toml");
    check(&stratified, &["validation.interface_height_m=1.2e-3"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&["validation.interface_height_m", "(0, 2R)"]);
    check(
        &case,
        &["validation={kind=\"stratified_pipe\",steady_from_s=0.4,interface_height_m=3e-4}"],
    )
    .expect_code(EXIT_BAD_INPUT)
    .expect_error(&["validation.kind", "two phases"]);
}

#[test]
fn bad_open_boundaries_are_rejected_with_the_key() {
    let case = repo().join("cases/channel_inflow_outflow.toml");
    let shown = case.display().to_string();
    let bad = |sets: &[&str], needles: &[&str]| {
        let mut all = vec![shown.as_str()];
        all.extend_from_slice(needles);
        check(&case, sets)
            .expect_code(EXIT_BAD_INPUT)
            .expect_error(&all);
    };
    // Zones overlap: inflow 1 mm + buffer 30 mm + outflow 1.25 mm > the 37.25 mm domain.
    bad(
        &["open_boundary.buffer_length_m=0.036"],
        &["open_boundary", "overlap"],
    );
    // A buffer shorter than 2h = 0.75 mm.
    bad(
        &["open_boundary.buffer_length_m=5.0e-4"],
        &["open_boundary.buffer_length_m", "kernel support"],
    );
    // An outflow zone shorter than 2h + 2dx = 1.25 mm.
    bad(
        &["open_boundary.outflow_length_m=1.0e-3"],
        &["open_boundary.outflow_length_m", "2h + 2dx"],
    );
    bad(
        &["open_boundary.inflow_layers=2"],
        &["open_boundary.inflow_layers", "ceil(2h/dx) + 1"],
    );
    // Profile tables: non-monotone (inline and CSV) and NaN.
    bad(
        &["open_boundary.inflow.velocity={profile=\"table\",points=[[0.0,0.0],[0.006,0.01],[0.005,0.01]]}"],
        &["open_boundary.inflow.velocity.points", "increase"],
    );
    bad(
        &["open_boundary.inflow.velocity={profile=\"table\",file=\"../tests/fixtures/profile_non_monotone.csv\"}"],
        &["open_boundary.inflow.velocity.file", "profile_non_monotone.csv", "increase"],
    );
    bad(
        &["open_boundary.inflow.velocity={profile=\"table\",points=[[0.0,0.0],[0.005,nan]]}"],
        &["open_boundary.inflow.velocity.points", "not finite"],
    );
    bad(
        &["open_boundary.inflow.velocity={profile=\"table\",file=\"no_such_profile.csv\"}"],
        &["open_boundary.inflow.velocity.file", "cannot read"],
    );
    // Inflow velocity pointing out of the domain, directly or through the time factor.
    bad(
        &["open_boundary.inflow.velocity={profile=\"uniform\",velocity_m_s=-0.01}"],
        &["open_boundary.inflow.velocity", "into the domain"],
    );
    bad(
        &["open_boundary.inflow.time_function={kind=\"sinusoid\",amplitude_ratio=1.5,period_s=1.0}"],
        &["open_boundary.inflow.time_function.amplitude_ratio", "never reverses"],
    );
    // The x faces are the inflow and the outlet.
    bad(
        &["domain.periodic=[true,false]"],
        &["domain.periodic", "x axis"],
    );
    bad(
        &["open_boundary.inflow.phase=[{phase=\"oil\",lower_m=0.0,upper_m=0.01}]"],
        &["open_boundary.inflow.phase[0].phase", "oil"],
    );
    // The reference velocity must cover the inflow's peak.
    bad(
        &["open_boundary.inflow.velocity={profile=\"uniform\",velocity_m_s=0.02}"],
        &["physics.reference_velocity_m_s", "peak"],
    );
    bad(
        &["open_boundary.outflow.pressure={kind=\"uniform\",gauge_pa=nan}"],
        &["open_boundary.outflow.pressure.gauge_pa", "finite"],
    );
    bad(
        &["open_boundary.outflow.pressure={kind=\"relaxed\",gauge_pa=0.0,weight=0.0}"],
        &["open_boundary.outflow.pressure.weight", "(0, 1]"],
    );
    bad(
        &["open_boundary.outflow.pressure={kind=\"extrapolated\",gauge_pa=0.0,weight=1.5}"],
        &["open_boundary.outflow.pressure.weight", "[0, 1]"],
    );
    bad(
        &["open_boundary.outflow.velocity=\"mirrored\""],
        &["open_boundary.outflow.velocity"],
    );
    bad(
        &["validation.reference={profile=\"turbulent_channel\",exponent=0.5}"],
        &["validation.reference.exponent", "[2, 20]"],
    );
    bad(
        &["validation.reference={profile=\"turbulent_pipe\"}"],
        &["validation.reference", "needs a [pipe]"],
    );
}

#[test]
fn open_boundary_run_writes_its_series_and_summary() {
    let case = repo().join("cases/channel_inflow_outflow.toml");
    let out = unique_dir("open");
    // The channel at 10 across for 0.3 s: every zone exchanges particles.
    let sets = [
        "particles.spacing_m=1.0e-3",
        "domain.upper_m=[0.05, 0.01]",
        "open_boundary.buffer_length_m=0.01",
        "open_boundary.outflow_length_m=5.0e-3",
        "time.end_s=0.3",
        "time.output_interval_s=0.1",
        "validation.steady_from_s=0.1",
    ];
    run(&case, &out, Some(1), &sets).expect_code(0);
    let summary = read_json(&out.join("summary.json"));
    let open = field(&summary, "open_boundary", "summary.json");
    let totals = field(open, "totals", "open_boundary");
    assert!(u64_field(totals, "spawned", "totals") > 0);
    assert!(u64_field(totals, "deleted_outlet", "totals") > 0);
    assert_eq!(u64_field(open, "wall_crossings_max", "open_boundary"), 0);
    let zones = field(open, "zones_m", "open_boundary").as_array().unwrap();
    assert_eq!(zones.len(), 5);
    let names: Vec<&str> = field(&summary, "validation", "summary.json")
        .as_array()
        .unwrap()
        .iter()
        .map(|v| str_field(v, "name", "validation"))
        .collect();
    for name in [
        "open_mass_balance",
        "open_profile",
        "open_particle_count",
        "open_wall_crossings",
        "open_flow_throughs",
    ] {
        assert!(names.contains(&name), "{name} missing from {names:?}");
    }
    // The series holds one row per step, readable by libhdf5.
    let steps = u64_field(&summary, "steps", "summary.json");
    let series = out.join("series.h5");
    assert!(series.is_file());
    let rows = steps.to_string();
    py_check(
        "check_series.py",
        &[series.as_os_str(), std::ffi::OsStr::new(&rows)],
    );
}

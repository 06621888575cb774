//! End-to-end tests of `pipesph sweep`: the smoke study's table, JSON and chart; exit status 2
//! with the study file and key named for bad study files; invalid and diverging grid points
//! recorded as `invalid` and `diverged` while the sweep goes on and exits 0; the dry run.
//!
//! Optimised code (the default test profile; `cargo test --test integration sweep::`): the smoke study is four short runs.

use crate::common;

use crate::common::{pipesph, repo, Run};
use serde_json::Value;
use std::path::{Path, PathBuf};

const EXIT_OK: i32 = 0;
const EXIT_BAD_INPUT: i32 = 2;
/// Statuses a run of a sweep can end with (src/sweep.rs).
const STATUSES: [&str; 4] = ["completed", "diverged", "failed", "invalid"];
/// The first bytes of every PNG file.
const PNG_SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";
/// A body force 5e6 times the case's: the density leaves its band within a few steps.
const DIVERGING: &str = "phase.0.body_acceleration_m_s2=[1e3,0.0]";
/// Fields a health-check failure can name (src/diagnostics.rs).
const FAILURE_FIELDS: [&str; 4] = ["rho_kg_m3", "p_pa", "vel_m_s", "pos_m"];
/// Coarse overrides of the Poiseuille case (as in cases/studies/smoke.toml), short end time.
const COARSE: &str = r#"["particles.spacing_m=1e-4", "domain.upper_m=[8e-4, 1e-3]", "time.end_s=0.05", "time.output_interval_s=0.025"]"#;

fn unique_dir(tag: &str) -> PathBuf {
    common::unique_dir("sweep", tag)
}

fn sweep(study: &Path, out: &Path, extra: &[&str]) -> Run {
    let study = study.to_string_lossy().into_owned();
    let out = out.to_string_lossy().into_owned();
    let mut args = vec!["sweep", study.as_str(), "--out", out.as_str()];
    args.extend_from_slice(extra);
    pipesph(&args)
}

/// Writes a study file into a fresh folder; `{BASE}` becomes the Poiseuille case's path and
/// `{COARSE}` the coarse overrides.
fn study_file(tag: &str, text: &str) -> PathBuf {
    let dir = unique_dir(tag);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let base = repo().join("cases").join("poiseuille_2d.toml");
    let text = text
        .replace("{BASE}", &base.to_string_lossy())
        .replace("{COARSE}", COARSE)
        .replace("{DIVERGING}", DIVERGING);
    let path = dir.join("study.toml");
    std::fs::write(&path, text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    path
}

/// The fields of one CSV line (RFC 4180 quoting; the tables here have no line breaks in fields).
fn csv_fields(line: &str) -> Vec<String> {
    let (mut fields, mut field, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => fields.push(std::mem::take(&mut field)),
            (c, _) => field.push(c),
        }
    }
    fields.push(field);
    fields
}

/// `sweep.csv` as a header and rows of fields.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let mut lines = text.lines().map(csv_fields);
    let header: Vec<String> = lines.next().unwrap_or_default();
    (header, lines.collect())
}

fn column(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("sweep.csv has no column `{name}`: {header:?}"))
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{} is not JSON: {e}", path.display()))
}

#[test]
fn smoke_study_writes_table_json_and_chart() {
    let study = repo().join("cases").join("studies").join("smoke.toml");
    let out = unique_dir("smoke");
    let run = sweep(&study, &out, &["--jobs", "2", "--threads", "2"]);
    run.expect_code(EXIT_OK);
    // One log line per finished run, then the summary line.
    let logged = run.stderr.lines().filter(|l| l.contains("/4] ")).count();
    assert_eq!(logged, 4, "{}", run.describe());

    let (header, rows) = read_csv(&out.join("sweep.csv"));
    assert_eq!(rows.len(), 4, "{header:?}\n{rows:?}");
    let (diffusion, ratio) = (
        column(&header, "density_diffusion"),
        column(&header, "smoothing_length_ratio"),
    );
    let status = column(&header, "status");
    let mut points: Vec<(String, String)> = rows
        .iter()
        .map(|r| (r[diffusion].clone(), r[ratio].clone()))
        .collect();
    points.sort();
    let expected: Vec<(String, String)> = [
        ("none", "1.3"),
        ("none", "1.5"),
        ("zheng_chen", "1.3"),
        ("zheng_chen", "1.5"),
    ]
    .iter()
    .map(|(a, b)| (a.to_string(), b.to_string()))
    .collect();
    assert_eq!(points, expected);
    for r in &rows {
        assert!(STATUSES.contains(&r[status].as_str()), "{r:?}");
        assert_eq!(
            r[status], "completed",
            "the smoke runs must complete: {r:?}"
        );
        let steps: u64 = r[column(&header, "steps")].parse().unwrap_or(0);
        assert!(steps > 0, "{r:?}");
        let max: f64 = r[column(&header, "max_validation_error")]
            .parse()
            .unwrap_or(f64::NAN);
        assert!(max.is_finite() && max >= 0.0, "{r:?}");
        let dir = out.join(&r[column(&header, "run_dir")]);
        assert!(dir.join("summary.json").is_file(), "{}", dir.display());
    }
    for name in ["poiseuille_transient_max", "poiseuille_steady_max"] {
        column(&header, name);
        column(&header, &format!("{name}_passed"));
    }

    let json = read_json(&out.join("sweep.json"));
    let runs = json["runs"].as_array().map_or(0, Vec::len);
    assert_eq!(runs, 4, "{json:#}");
    assert_eq!(json["study"], "smoke");

    let png = std::fs::read(out.join("sweep.png")).unwrap_or_default();
    assert!(png.starts_with(PNG_SIGNATURE), "sweep.png is not a PNG");
    let svg = std::fs::read_to_string(out.join("sweep.svg")).unwrap_or_default();
    assert!(svg.starts_with("<?xml") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("zheng_chen") && svg.contains("smoothing_length_ratio"));
    let copy = std::fs::read_to_string(out.join("study.toml")).unwrap_or_default();
    assert!(copy.contains("name = \"smoke\""));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_study_files_exit_2_naming_file_and_key() {
    let axis =
        "[[axis]]\nname = \"ratio\"\nkey = \"particles.smoothing_length_ratio\"\nvalues = [1.5]\n";
    let cases = [
        (
            "unknown",
            format!("name = \"t\"\nbase_case = '{{BASE}}'\nbogus_key = 1\n{axis}"),
            "bogus_key",
        ),
        (
            "missing_base",
            format!("name = \"t\"\nbase_case = \"no_such_case.toml\"\n{axis}"),
            "base_case",
        ),
        (
            "bad_override",
            "name = \"t\"\nbase_case = '{BASE}'\n[[axis]]\nname = \"k\"\nvalues = [ { label = \"a\", set = [\"physics.no_such_key=1\"] } ]\n".to_string(),
            "axis[0].values[0].set",
        ),
        (
            "bad_axis_key",
            format!("name = \"t\"\nbase_case = '{{BASE}}'\n{axis}[[axis]]\nname = \"b\"\nkey = \"time.end_s\"\nvalues = [0.1]\nlabels = [\"x\"]\n"),
            "axis[1].labels",
        ),
        (
            "no_equals",
            format!("name = \"t\"\nbase_case = '{{BASE}}'\nset = [\"time.end_s\"]\n{axis}"),
            "set",
        ),
    ];
    for (tag, text, key) in cases {
        let study = study_file(tag, &text);
        let out = unique_dir(tag);
        let path = study.to_string_lossy().into_owned();
        let run = sweep(&study, &out, &["--quiet"]);
        run.expect_code(EXIT_BAD_INPUT)
            .expect_error(&[path.as_str(), &format!("`{key}`")]);
        assert!(!out.exists(), "{tag}: no output for a bad study");
        let _ = std::fs::remove_dir_all(study.parent().unwrap_or(&study));
    }
    let missing = unique_dir("nofile").join("study.toml");
    let path = missing.to_string_lossy().into_owned();
    sweep(&missing, &unique_dir("nofile_out"), &[])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[path.as_str(), "cannot read"]);
}

#[test]
fn invalid_and_diverged_points_are_recorded_and_the_sweep_goes_on() {
    let study = study_file(
        "invalid",
        "name = \"with_invalid\"\nbase_case = '{BASE}'\nset = {COARSE}\n\
         [[axis]]\nname = \"end\"\nvalues = [\n\
         { label = \"ok\", set = [\"time.end_s=0.05\"] },\n\
         { label = \"negative\", set = [\"time.end_s=-1.0\"] },\n\
         { label = \"diverging\", set = [\"{DIVERGING}\"] },\n]\n",
    );
    let out = unique_dir("invalid_out");
    let run = sweep(&study, &out, &["--quiet"]);
    run.expect_code(EXIT_OK);
    assert!(run.stderr.trim().is_empty(), "--quiet\n{}", run.describe());
    let (header, rows) = read_csv(&out.join("sweep.csv"));
    let field = |row: usize, name: &str| rows[row][column(&header, name)].clone();
    assert_eq!(rows.len(), 3, "{header:?}\n{rows:?}");
    let labels: Vec<String> = (0..3).map(|r| field(r, "end")).collect();
    assert_eq!(labels, ["ok", "negative", "diverging"]);
    let statuses: Vec<String> = (0..3).map(|r| field(r, "status")).collect();
    assert_eq!(statuses, ["completed", "invalid", "diverged"]);
    assert!(
        field(1, "message").contains("time.end_s"),
        "the message names the key: {rows:?}"
    );
    let failed_at: f64 = field(2, "failure_time_s").parse().unwrap_or(-1.0);
    assert!(failed_at >= 0.0, "{rows:?}");
    assert!(
        FAILURE_FIELDS.contains(&field(2, "failure_field").as_str()),
        "{rows:?}"
    );
    let json = read_json(&out.join("sweep.json"));
    assert_eq!(json["runs"][1]["status"], "invalid");
    assert_eq!(json["runs"][2]["status"], "diverged");
    assert!(json["runs"][2]["steps"].as_u64().is_some(), "{json:#}");
    assert!(out.join("sweep.png").is_file() && out.join("sweep.svg").is_file());

    // The dry run resolves every point and flags the invalid one, without running.
    let dry_out = unique_dir("dry");
    let dry = sweep(&study, &dry_out, &["--dry-run"]);
    dry.expect_code(EXIT_OK);
    assert!(dry.stdout.contains("ok: ") && dry.stdout.contains("negative: invalid"));
    assert!(
        dry.stdout.contains("3 grid points, 2 valid"),
        "{}",
        dry.describe()
    );
    assert!(!dry_out.exists());
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(study.parent().unwrap_or(&study));
}

#[test]
fn stability_smoke_study_shows_where_plain_delta_sph_fails() {
    let study = repo()
        .join("cases")
        .join("studies")
        .join("stability_smoke.toml");
    let out = unique_dir("stability");
    sweep(&study, &out, &["--jobs", "2", "--threads", "2"]).expect_code(EXIT_OK);
    let (header, rows) = read_csv(&out.join("sweep.csv"));
    assert_eq!(rows.len(), 4, "{header:?}\n{rows:?}");
    let (method, status, time) = (
        column(&header, "method"),
        column(&header, "status"),
        column(&header, "failure_time_s"),
    );
    for r in &rows {
        match r[method].as_str() {
            "default" => assert_eq!(r[status], "completed", "{r:?}"),
            "molteni" => {
                assert_eq!(r[status], "diverged", "{r:?}");
                let t: f64 = r[time].parse().unwrap_or(f64::NAN);
                assert!(t > 0.0 && t < 0.05, "failure time {t}: {r:?}");
            }
            other => panic!("unexpected method {other}"),
        }
    }
    assert!(out.join("sweep.png").is_file() && out.join("sweep.svg").is_file());
}

#[test]
fn every_study_file_resolves_in_a_dry_run() {
    let dir = repo().join("cases").join("studies");
    let mut studies: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    studies.sort();
    assert!(studies.len() >= 10, "{studies:?}");
    for study in &studies {
        let out = unique_dir("dry-every");
        let r = sweep(study, &out, &["--dry-run"]);
        r.expect_code(EXIT_OK);
        // "<name>: N grid points, N valid": every point of every committed study is valid.
        let last = r.stdout.lines().last().unwrap_or_default().to_string();
        let counts: Vec<&str> = last
            .split(|c: char| !c.is_ascii_digit())
            .filter(|s| !s.is_empty())
            .collect();
        assert!(
            last.contains("grid points")
                && counts.len() >= 2
                && counts[counts.len() - 2] == counts[counts.len() - 1],
            "{}: {last}",
            study.display()
        );
        assert!(!out.exists(), "a dry run wrote {}", out.display());
    }
}

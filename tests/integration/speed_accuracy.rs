//! End-to-end tests of `pipesph chart speed-accuracy`: PNG and SVG from synthetic sweep tables
//! and from a tiny real sweep; the log–log placement of the points (read back from the SVG);
//! runs left out with a note; reference points (`--reference`) drawn as their own curves and
//! listed in the table; exit status 2 with the file and key named for bad input.
//!
//! Optimised code (the default test profile; `cargo test --test integration speed_accuracy::`): the real sweep is two
//! Poiseuille runs of a few hundred steps.

use crate::common;

use crate::common::{pipesph, repo, svg_texts, Run};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

const EXIT_OK: i32 = 0;
const EXIT_BAD_INPUT: i32 = 2;
/// The first bytes of every PNG file.
const PNG_SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";

fn unique_dir(tag: &str) -> PathBuf {
    common::unique_dir("speed_accuracy", tag)
}

fn path_str(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

/// A run of a synthetic `sweep.json`: labels, status, one validation entry per `(name,
/// value)`, wall time.
fn run(labels: &[&str], status: &str, entries: &[(&str, f64)], wall_time_s: f64) -> Value {
    let validation: Vec<Value> = entries
        .iter()
        .map(|(name, value)| json!({"name": name, "value": value, "tolerance": 0.01, "passed": *value <= 0.01}))
        .collect();
    json!({
        "labels": labels,
        "overrides": [],
        "run_dir": format!("runs/{}", labels.join("__")),
        "status": status,
        "failure": null,
        "message": null,
        "validation": validation,
        "max_validation_error": entries.iter().map(|e| e.1).reduce(f64::max),
        "wall_time_s": wall_time_s,
        "steps": 100,
        "particle_steps_per_second": 1.0e6,
    })
}

/// A synthetic sweep table: `axes` as (name, labels), the chart's cell entry, the runs.
fn sweep_table(
    study: &str,
    axes: &[(&str, &[&str])],
    cell_entry: Option<&str>,
    runs: Vec<Value>,
) -> Value {
    let axes: Vec<Value> = axes
        .iter()
        .map(|(name, labels)| {
            json!({
                "name": name,
                "values": labels.iter().map(|l| json!({"label": l, "set": [format!("time.end_s={l}")]})).collect::<Vec<_>>(),
            })
        })
        .collect();
    json!({
        "study": study,
        "description": null,
        "study_file": "study.toml",
        "base_case": "case.toml",
        "set": [],
        "axes": axes,
        "validation_names": [],
        "chart": {"x_axis": null, "cell_entry": cell_entry},
        "runs": runs,
    })
}

/// Writes `table` as `DIR/sweep.json` into a fresh folder; returns the folder.
fn write_sweep(tag: &str, table: &Value) -> PathBuf {
    let dir = unique_dir(tag);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let text = serde_json::to_string_pretty(table).unwrap();
    std::fs::write(dir.join("sweep.json"), text).unwrap();
    dir
}

fn chart(dirs: &[&Path], out: &Path, extra: &[&str]) -> Run {
    let dirs: Vec<String> = dirs.iter().map(|d| path_str(d)).collect();
    let out = path_str(out);
    let mut args = vec!["chart", "speed-accuracy"];
    args.extend(dirs.iter().map(String::as_str));
    args.extend(["--out", out.as_str()]);
    args.extend_from_slice(extra);
    pipesph(&args)
}

fn assert_images(stem: &Path) -> String {
    let png = std::fs::read(stem.with_extension("png"))
        .unwrap_or_else(|e| panic!("{}.png: {e}", stem.display()));
    assert!(
        png.len() > 1000 && png.starts_with(PNG_SIGNATURE),
        "not a PNG"
    );
    let svg = std::fs::read_to_string(stem.with_extension("svg"))
        .unwrap_or_else(|e| panic!("{}.svg: {e}", stem.display()));
    assert!(svg.starts_with("<?xml") && svg.trim_end().ends_with("</svg>"));
    svg
}

/// A two-axis study (resolution × option) and a one-axis study, with different entries.
fn two_studies() -> (PathBuf, PathBuf) {
    let mut runs = Vec::new();
    for (k, res) in ["10", "20", "40"].into_iter().enumerate() {
        let t = 10f64.powi(k as i32);
        for (opt, f) in [("fast", 0.5), ("fine", 2.0)] {
            runs.push(run(
                &[res, opt],
                "completed",
                &[
                    ("profile_water", 0.02 / t / f),
                    ("profile_air", 0.01 / t / f),
                ],
                t * f,
            ));
        }
    }
    let a = write_sweep(
        "two_axes",
        &sweep_table(
            "speed_accuracy_alpha",
            &[
                ("resolution", &["10", "20", "40"]),
                ("option", &["fast", "fine"]),
            ],
            Some("profile_*"),
            runs,
        ),
    );
    let b = write_sweep(
        "one_axis",
        &sweep_table(
            "speed_accuracy_beta",
            &[("particles_across", &["16", "32"])],
            None,
            vec![
                run(
                    &["16"],
                    "completed",
                    &[("open_profile", 0.03), ("open_count", 9.0)],
                    2.0,
                ),
                run(&["32"], "diverged", &[], 5.0),
            ],
        ),
    );
    (a, b)
}

#[test]
fn charts_synthetic_sweeps_with_a_curve_per_study_and_option() {
    let (a, b) = two_studies();
    let out = unique_dir("out").join("fig");
    let r = chart(
        &[&a, &b],
        &out,
        &["--entry", "profile_*", "--entry", "open_profile"],
    );
    r.expect_code(EXIT_OK);
    let svg = assert_images(&out);
    // Curve names: the study less the shared prefix, then the option; the prefix in the title.
    let texts = svg_texts(&svg);
    for text in ["alpha, fast", "alpha, fine", "beta", "10", "20", "40", "16"] {
        assert!(
            texts.iter().any(|t| t == text),
            "SVG lacks {text}: {texts:?}"
        );
    }
    for text in [
        "speed_accuracy: validation error",
        "point labels: resolution / particles_across",
        // Two entries: the error axis points to the table instead of naming one.
        "validation error: the entry of each curve (table)",
    ] {
        assert!(
            texts.iter().any(|t| t.contains(text)),
            "SVG lacks {text}: {texts:?}"
        );
    }
    // The table: the largest matching entry (water's), the diverged run noted, not drawn.
    assert!(
        r.stdout
            .contains("| speed_accuracy_alpha | 40 | fine | profile_* | 1.000e-4 | 200.00 |"),
        "{}",
        r.describe()
    );
    assert!(
        r.stdout
            .contains("| speed_accuracy_beta | 16 | - | open_profile | 3.000e-2 | 2.00 |"),
        "{}",
        r.describe()
    );
    assert!(!r.stdout.contains("| 32 |"), "{}", r.describe());
    assert!(
        r.stderr.contains("note:") && r.stderr.contains("diverged"),
        "{}",
        r.describe()
    );
    assert!(r
        .stdout
        .contains(&format!("png: {}", path_str(&out.with_extension("png")))));
}

#[test]
fn the_studys_cell_entry_is_the_default_and_else_the_largest_value() {
    let (a, b) = two_studies();
    let out = unique_dir("default_entry").join("fig");
    let r = chart(&[&a, &b], &out, &[]);
    r.expect_code(EXIT_OK);
    assert_images(&out);
    assert!(
        r.stdout.contains("| 40 | fine | profile_* | 1.000e-4 |"),
        "{}",
        r.describe()
    );
    // The second study names no entry: its largest value (the count, 9).
    assert!(
        r.stdout
            .contains("| 16 | - | max_validation_error | 9.000e0 |"),
        "{}",
        r.describe()
    );
}

/// The points of the first data curve of the SVG: the first polyline in the first palette
/// colour (the legend's sample line of that colour comes after the data).
fn first_curve(svg: &str) -> Vec<(f64, f64)> {
    curve_in(svg, "#0072B2")
}

/// The points of the first polyline drawn in `stroke` (`#RRGGBB`): the data curve of that
/// colour.
fn curve_in(svg: &str, stroke: &str) -> Vec<(f64, f64)> {
    let stroke = format!(r#"stroke="{stroke}""#);
    let line = svg
        .lines()
        .find(|l| l.starts_with("<polyline") && l.contains(&stroke))
        .unwrap_or_else(|| panic!("no data polyline with {stroke} in the SVG"));
    let points = line
        .split("points=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap();
    points
        .split_whitespace()
        .map(|p| {
            let (x, y) = p.split_once(',').unwrap();
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect()
}

#[test]
fn points_sit_on_log_log_axes() {
    // Wall times 1, 10, 1000 s; errors 1e-1, 1e-2, 1e-4: one decade, then two, on both axes.
    let runs = vec![
        run(&["a"], "completed", &[("e", 1e-1)], 1.0),
        run(&["b"], "completed", &[("e", 1e-2)], 10.0),
        run(&["c"], "completed", &[("e", 1e-4)], 1000.0),
    ];
    let dir = write_sweep(
        "loglog",
        &sweep_table(
            "loglog",
            &[("resolution", &["a", "b", "c"])],
            Some("e"),
            runs,
        ),
    );
    let out = unique_dir("loglog_out").join("fig");
    chart(&[&dir], &out, &[]).expect_code(EXIT_OK);
    let pts = first_curve(&assert_images(&out));
    assert_eq!(pts.len(), 3, "{pts:?}");
    let (dx1, dx2) = (pts[1].0 - pts[0].0, pts[2].0 - pts[1].0);
    let (dy1, dy2) = (pts[1].1 - pts[0].1, pts[2].1 - pts[1].1);
    // Longer runs to the right, smaller errors lower (SVG y grows downwards).
    assert!(dx1 > 50.0 && dy1 > 50.0, "{pts:?}");
    // Equal pixels per decade: the two-decade step is twice the one-decade step, to the
    // rounding of the SVG's whole-pixel coordinates (up to 1 px on each step).
    assert!(
        (dx2 / dx1 - 2.0).abs() <= 3.0 / dx1,
        "x is not logarithmic: {pts:?}"
    );
    assert!(
        (dy2 / dy1 - 2.0).abs() <= 3.0 / dy1,
        "y is not logarithmic: {pts:?}"
    );
}

#[test]
fn charts_a_tiny_real_sweep() {
    let dir = unique_dir("real");
    std::fs::create_dir_all(&dir).unwrap();
    let base = repo().join("cases").join("poiseuille_2d.toml");
    let study = dir.join("study.toml");
    std::fs::write(
        &study,
        format!(
            r#"name = "tiny_poiseuille"
base_case = "{}"
set = ["time.end_s=0.2", "time.output_interval_s=0.1", "validation.steady_from_s=0.1"]
[[axis]]
name = "resolution"
values = [
    {{ label = "8", set = ["particles.spacing_m=1.25e-4", "domain.upper_m=[1.0e-3, 1.0e-3]"] }},
    {{ label = "10", set = ["particles.spacing_m=1.0e-4", "domain.upper_m=[8.0e-4, 1.0e-3]"] }},
]
[chart]
cell_entry = "poiseuille_steady_max"
"#,
            path_str(&base).replace('\\', "/")
        ),
    )
    .unwrap();
    let sweep_dir = dir.join("sweep");
    pipesph(&[
        "sweep",
        &path_str(&study),
        "--out",
        &path_str(&sweep_dir),
        "--threads",
        "1",
        "--quiet",
    ])
    .expect_code(EXIT_OK);
    let table: Value =
        serde_json::from_str(&std::fs::read_to_string(sweep_dir.join("sweep.json")).unwrap())
            .unwrap();
    assert_eq!(table["chart"]["cell_entry"], "poiseuille_steady_max");
    let out = dir.join("chart");
    let r = chart(&[&sweep_dir], &out, &[]);
    r.expect_code(EXIT_OK);
    let svg = assert_images(&out);
    let texts = svg_texts(&svg);
    for text in [
        "tiny_poiseuille",
        "8",
        "10",
        "validation error: poiseuille_steady_max",
    ] {
        assert!(
            texts.iter().any(|t| t == text),
            "SVG lacks {text}: {texts:?}"
        );
    }
    assert_eq!(
        r.stdout.matches("| tiny_poiseuille |").count(),
        2,
        "{}",
        r.describe()
    );
}

#[test]
fn bad_input_is_refused_with_status_2() {
    let (a, b) = two_studies();
    let out = unique_dir("bad_out").join("fig");
    let missing = unique_dir("missing");
    chart(&[&missing], &out, &[])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&["sweep.json", "cannot read"]);

    let garbled = unique_dir("garbled");
    std::fs::create_dir_all(&garbled).unwrap();
    std::fs::write(garbled.join("sweep.json"), "{\"study\": 3").unwrap();
    chart(&[&garbled], &out, &[])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&["sweep.json", "not a sweep table"]);

    chart(&[&a], &out, &["--resolution-axis", "dx"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[
            "sweep.json",
            "key `axes`",
            "no axis named `dx`",
            "resolution, option",
        ]);

    chart(&[&a], &out, &["--entry", "no_such_entry"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&["key `runs`", "no_such_entry", "profile_water"]);

    chart(
        &[&a, &b],
        &out,
        &["--entry", "x", "--entry", "y", "--entry", "z"],
    )
    .expect_code(EXIT_BAD_INPUT)
    .expect_error(&["--entry", "3 times for 2 sweep folders"]);

    let mislabelled = write_sweep(
        "mislabelled",
        &sweep_table(
            "m",
            &[("resolution", &["10"])],
            Some("e"),
            vec![run(&["11"], "completed", &[("e", 0.1)], 1.0)],
        ),
    );
    chart(&[&mislabelled], &out, &[])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[
            "key `runs.0.labels.0`",
            "`11` is not a value of axis `resolution`",
        ]);

    // An output path below a regular file cannot be written.
    let file = unique_dir("file");
    std::fs::write(&file, b"x").unwrap();
    chart(&[&a], &file.join("fig"), &[])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&["fig.png"]);

    // No --out: clap's usage error, also status 2.
    let r = pipesph(&["chart", "speed-accuracy", &path_str(&a)]);
    r.expect_code(EXIT_BAD_INPUT);
    assert!(r.stderr.contains("--out"), "{}", r.describe());
    assert!(
        !out.with_extension("png").exists(),
        "a refused chart must not be written"
    );
}

/// The log–log sweep of `points_sit_on_log_log_axes`: (1 s, 1e-1), (10 s, 1e-2), (1000 s, 1e-4).
fn loglog_sweep(tag: &str) -> PathBuf {
    let runs = vec![
        run(&["a"], "completed", &[("e", 1e-1)], 1.0),
        run(&["b"], "completed", &[("e", 1e-2)], 10.0),
        run(&["c"], "completed", &[("e", 1e-4)], 1000.0),
    ];
    write_sweep(
        tag,
        &sweep_table(
            "loglog",
            &[("resolution", &["a", "b", "c"])],
            Some("e"),
            runs,
        ),
    )
}

/// Writes `text` as `DIR/NAME` into a fresh folder; returns the file.
fn write_file(tag: &str, name: &str, text: &str) -> PathBuf {
    let dir = unique_dir(tag);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let file = dir.join(name);
    std::fs::write(&file, text).unwrap();
    file
}

#[test]
fn reference_points_are_drawn_as_their_own_curves() {
    let sweep = loglog_sweep("reference_sweep");
    // Two curves in one file, as benches/pysph/poiseuille.py writes it (extra keys ignored).
    // The first point of the first curve sits where the sweep's point `b` sits.
    let reference = json!({
        "description": "ignored",
        "machine": "ignored",
        "curves": [
            {"name": "PySPH TVF example", "points": [
                {"label": "40", "wall_time_s": 10.0, "error": 1e-2, "steps": 12800,
                 "particle_steps_per_second": 3.34e5, "machine": "ignored"},
                {"label": "160", "wall_time_s": 100.0, "error": 1e-3},
            ]},
            {"name": "other code", "points": [
                {"label": "x1", "wall_time_s": 2.0, "error": 0.05},
            ]},
        ],
    });
    let file = write_file(
        "reference_file",
        "ref.json",
        &serde_json::to_string_pretty(&reference).unwrap(),
    );
    let out = unique_dir("reference_out").join("fig");
    let r = chart(&[&sweep], &out, &["--reference", &path_str(&file)]);
    r.expect_code(EXIT_OK);
    let svg = assert_images(&out);
    let texts = svg_texts(&svg);
    // The reference curves in the legend under their own names, their points labelled (labels
    // that are no axis tick).
    for text in [
        "loglog",
        "PySPH TVF example",
        "other code",
        "40",
        "160",
        "x1",
    ] {
        assert!(
            texts.iter().any(|t| t == text),
            "SVG lacks {text}: {texts:?}"
        );
    }
    // The error axis still names the sweep's entry (references have none).
    assert!(
        texts.iter().any(|t| t == "validation error: e"),
        "{texts:?}"
    );
    // Colours after the sweep's (one sweep: palette 1 and 2), in the same panel's coordinates:
    // the reference point at (10 s, 1e-2) is drawn where the sweep's point `b` is.
    let sweep_points = first_curve(&svg);
    let pysph = curve_in(&svg, "#D55E00");
    assert_eq!(pysph.len(), 2, "{pysph:?}");
    assert_eq!(
        pysph[0], sweep_points[1],
        "{pysph:?} against {sweep_points:?}"
    );
    // One decade right and one decade down: as far as from the sweep's `a` to `b`.
    let decade = (
        sweep_points[1].0 - sweep_points[0].0,
        sweep_points[1].1 - sweep_points[0].1,
    );
    assert!(
        (pysph[1].0 - pysph[0].0 - decade.0).abs() <= 2.0
            && (pysph[1].1 - pysph[0].1 - decade.1).abs() <= 2.0,
        "{pysph:?} against {sweep_points:?}"
    );
    assert!(
        svg.contains(r##"stroke="#009E73""##),
        "the second reference curve is not drawn"
    );
    // Their rows in the table: name, label, the file as the entry, the optional columns.
    for row in [
        "| PySPH TVF example | 40 | - | --reference ref.json | 1.000e-2 | 10.00 | 12800 | 3.340e5 |",
        "| PySPH TVF example | 160 | - | --reference ref.json | 1.000e-3 | 100.00 |  |  |",
        "| other code | x1 | - | --reference ref.json | 5.000e-2 | 2.00 |  |  |",
        "| loglog | b | - | e | 1.000e-2 | 10.00 |",
    ] {
        assert!(r.stdout.contains(row), "no row {row}\n{}", r.describe());
    }
}

#[test]
fn a_malformed_reference_file_is_refused_with_status_2() {
    let sweep = loglog_sweep("bad_reference_sweep");
    let out = unique_dir("bad_reference_out").join("fig");
    let refuse = |file: &Path, needles: &[&str]| {
        chart(&[&sweep], &out, &["--reference", &path_str(file)])
            .expect_code(EXIT_BAD_INPUT)
            .expect_error(needles);
    };
    let missing = unique_dir("no_reference").join("ref.json");
    refuse(&missing, &["ref.json", "cannot read the reference file"]);

    let garbled = write_file(
        "garbled_reference",
        "ref.json",
        r#"{"curves": [{"name": "a""#,
    );
    refuse(
        &garbled,
        &["ref.json", "not a reference file", "\"wall_time_s\""],
    );

    let point = |p: &str| format!(r#"{{"curves": [{{"name": "a", "points": [{p}]}}]}}"#);
    for (text, needles) in [
        (
            point(
                r#"{"label": "1", "wall_time_s": 1.0, "error": 0.1}, {"label": "2", "wall_time_s": 2.0}"#,
            ),
            vec!["key `curves.0.points.1.error`", "missing field `error`"],
        ),
        (
            point(r#"{"label": "1", "wall_time_s": 1.0, "error": "small"}"#),
            vec![
                "key `curves.0.points.0.error`",
                "invalid type: string \"small\"",
            ],
        ),
        (
            point(r#"{"label": "1", "wall_time_s": -3.0, "error": 0.1}"#),
            vec!["key `curves.0.points.0.wall_time_s`", "-3e0", "positive"],
        ),
        (
            point(r#"{"label": "1", "wall_time_s": 1.0, "error": 0.0}"#),
            vec!["key `curves.0.points.0.error`", "positive"],
        ),
        (point(""), vec!["key `curves.0.points`", "no points"]),
        (
            r#"{"curves": []}"#.to_string(),
            vec!["key `curves`", "no curves"],
        ),
        (
            r#"{"points": []}"#.to_string(),
            vec!["key `curves`", "missing field `curves`"],
        ),
        (
            r#"{"curves": [{"name": " ", "points": []}]}"#.to_string(),
            vec!["key `curves.0.name`", "empty"],
        ),
    ] {
        let file = write_file("bad_reference", "ref.json", &text);
        let mut all = vec!["ref.json"];
        all.extend(needles);
        refuse(&file, &all);
    }
    assert!(
        !out.with_extension("png").exists(),
        "a refused chart must not be written"
    );
}

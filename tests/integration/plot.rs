//! End-to-end tests of `pipesph plot RUN_DIR`: the images of every field, the snapshot chosen
//! by `--time`, the 3D section, and the bad inputs (exit status 2, one `error:` paragraph
//! naming the problem). Also the colour map as a function (the nearest-snapshot rule and the
//! number format of titles are unit tests of the binary, `src/bin/pipesph/plot.rs`).
//!
//! Two short runs are made once and shared: the two-phase co-current channel (snapshots at 0,
//! 0.01 and 0.02 s) and the single-phase Poiseuille channel (0 and 0.005 s).

use crate::common;

use crate::common::{pipesph, repo, svg_texts, Run};
use pipesph::io::chart::{palette_color, viridis, WALL_GREY};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const EXIT_OK: i32 = 0;
const EXIT_BAD_INPUT: i32 = 2;

/// Snapshot times of the shared two-phase run [s], as `plot` prints them.
const TWO_PHASE_TIMES_S: [&str; 3] = ["0", "0.01", "0.02"];
/// Fluid and wall particles of the 2D channels (10 × 40 fluid, 2 × 3 wall layers of 10).
const FLUID_2D: usize = 400;
const WALL_2D: usize = 60;
/// A colour covering at least this many pixels fills disc interiors, not a single colour-bar
/// row (20 pixels) or anti-aliased edges and text.
const DISC_FILL_PIXELS: usize = 150;
/// Spread of the channels above which a colour is not white, black or grey.
const MIN_SATURATION: u8 = 30;
/// Tolerance per channel on the colour-bar ends (the first and last rows are half a row in).
const BAR_END_TOLERANCE: i32 = 6;

fn unique_dir(tag: &str) -> PathBuf {
    common::unique_dir("plot", tag)
}

/// `pipesph run CASE --out OUT --quiet --threads 1 --set ...`, which must succeed.
fn short_run(case: &str, tag: &str, sets: &[&str]) -> PathBuf {
    let out = unique_dir(tag);
    let case = repo().join("cases").join(case);
    let (case, out_s) = (case.to_string_lossy(), out.to_string_lossy());
    let mut args = vec!["run", &case, "--out", &out_s, "--quiet", "--threads", "1"];
    for s in sets {
        args.extend(["--set", *s]);
    }
    pipesph(&args).expect_code(EXIT_OK);
    out
}

/// The runs the tests share, each made once.
#[derive(Clone, Copy)]
enum Shared {
    /// The two-phase co-current channel (water below, `fluid2` above).
    TwoPhase = 0,
    /// The single-phase Poiseuille channel.
    SinglePhase = 1,
}

fn shared(which: Shared) -> &'static Path {
    static RUNS: [OnceLock<PathBuf>; 2] = [OnceLock::new(), OnceLock::new()];
    let (case, tag, sets): (&str, &str, &[&str]) = match which {
        Shared::TwoPhase => (
            "co_current/stacked_force1_ratio10.toml",
            "two-phase",
            &["time.end_s=0.02", "time.output_interval_s=0.01"],
        ),
        Shared::SinglePhase => (
            "poiseuille_2d.toml",
            "single-phase",
            &["time.end_s=0.005", "time.output_interval_s=0.005"],
        ),
    };
    RUNS[which as usize].get_or_init(|| short_run(case, tag, sets))
}

fn two_phase() -> &'static Path {
    shared(Shared::TwoPhase)
}

fn single_phase() -> &'static Path {
    shared(Shared::SinglePhase)
}

/// `pipesph plot RUN ARGS...`.
fn plot(run: &Path, args: &[&str]) -> Run {
    let run = run.to_string_lossy();
    let mut all = vec!["plot", &run];
    all.extend(args);
    pipesph(&all)
}

/// The value after `key: ` on stdout.
fn stdout_value<'a>(r: &'a Run, key: &str) -> &'a str {
    let prefix = format!("{key}: ");
    r.stdout
        .lines()
        .find_map(|l| l.strip_prefix(&prefix))
        .unwrap_or_else(|| panic!("no `{key}:` line on stdout\n{}", r.describe()))
}

/// A decoded RGB PNG: width, height, pixels.
struct Image {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

impl Image {
    fn read(path: &Path) -> Image {
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
            "{} has no PNG signature",
            path.display()
        );
        let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut rgb = vec![0; reader.output_buffer_size().unwrap_or(0)];
        let frame = reader
            .next_frame(&mut rgb)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(frame.color_type, png::ColorType::Rgb, "{}", path.display());
        rgb.truncate(frame.buffer_size());
        Image {
            width: frame.width,
            height: frame.height,
            rgb,
        }
    }

    /// Pixels per colour.
    fn histogram(&self) -> HashMap<[u8; 3], usize> {
        let mut h = HashMap::new();
        for px in self.rgb.chunks_exact(3) {
            *h.entry([px[0], px[1], px[2]]).or_insert(0) += 1;
        }
        h
    }

    /// Colours (not white, black or grey) that fill at least [`DISC_FILL_PIXELS`] pixels.
    fn fill_colours(&self) -> Vec<[u8; 3]> {
        let saturated = |c: &[u8; 3]| {
            c.iter().max().unwrap_or(&0) - c.iter().min().unwrap_or(&0) > MIN_SATURATION
        };
        let mut v: Vec<[u8; 3]> = self
            .histogram()
            .into_iter()
            .filter(|(c, n)| *n >= DISC_FILL_PIXELS && saturated(c))
            .map(|(c, _)| c)
            .collect();
        v.sort_unstable();
        v
    }
}

/// The images of a successful `plot`, checked: sane PNG size, an SVG with the particle layer,
/// the axis labels and a closing tag.
fn images(r: &Run) -> (Image, String) {
    r.expect_code(EXIT_OK);
    let (png, svg) = (stdout_value(r, "png"), stdout_value(r, "svg"));
    assert!(
        png.ends_with(".png") && svg.ends_with(".svg"),
        "{}",
        r.describe()
    );
    let image = Image::read(Path::new(png));
    for side in [image.width, image.height] {
        assert!(
            (200..=4000).contains(&side),
            "{png} is {}x{}",
            image.width,
            image.height
        );
    }
    let text = std::fs::read_to_string(svg).unwrap_or_else(|e| panic!("{svg}: {e}"));
    assert!(
        text.starts_with("<?xml") && text.trim_end().ends_with("</svg>"),
        "{svg}"
    );
    assert_eq!(text.matches("<svg ").count(), 1, "{svg}");
    assert_eq!(
        text.matches("<text ").count(),
        text.matches("</text>").count(),
        "{svg}"
    );
    for needle in [r#"<image id="particles""#, "data:image/png;base64,"] {
        assert!(text.contains(needle), "{svg} lacks {needle}");
    }
    let texts = svg_texts(&text);
    // The horizontal axis is x, or z for a cross-section normal to x.
    for labels in [&["x (m)", "z (m)"][..], &["y (m)"]] {
        assert!(
            texts.iter().any(|t| labels.contains(&t.as_str())),
            "{svg} lacks {labels:?}"
        );
    }
    (image, text)
}

#[test]
fn every_field_draws_a_coloured_image_with_its_key() {
    let run = two_phase();
    let out = unique_dir("fields");
    for (field, unit) in [
        ("p", "(Pa)"),
        ("vel", "(m/s)"),
        ("rho", "(kg/m^3)"),
        ("phase", ""),
    ] {
        let stem = out.join(field);
        let r = plot(run, &["--field", field, "--out", &stem.to_string_lossy()]);
        let (image, svg) = images(&r);
        assert_eq!(stdout_value(&r, "png"), format!("{}.png", stem.display()));
        assert_eq!(
            stdout_value(&r, "particles").split(' ').next(),
            Some((FLUID_2D + WALL_2D).to_string().as_str()),
            "{}",
            r.describe()
        );
        let hist = image.histogram();
        assert!(
            hist.get(&WALL_GREY).is_some_and(|&n| n >= DISC_FILL_PIXELS),
            "{field}: no grey walls"
        );
        let fills = image.fill_colours();
        if field == "phase" {
            for k in 0..2 {
                assert!(
                    fills.contains(&palette_color(k)),
                    "{field}: no phase {k} discs"
                );
            }
            for name in ["water", "fluid2", "wall"] {
                assert!(
                    svg_texts(&svg).iter().any(|t| t == name),
                    "{field}: legend lacks {name}"
                );
            }
            assert!(
                !svg.contains("colour-bar"),
                "{field}: a colour bar for categories"
            );
        } else {
            assert!(
                fills.len() >= 2,
                "{field}: the particles are one colour: {fills:?}"
            );
            assert!(
                svg.contains(r#"<image id="colour-bar""#),
                "{field}: no colour bar"
            );
            assert!(
                svg_texts(&svg).iter().any(|t| t.ends_with(unit)),
                "{field}: no unit {unit}"
            );
            // The bar runs from the low end of viridis (bottom) to the high end (top).
            for end in [viridis(0.0), viridis(1.0)] {
                let near = hist.keys().any(|c| {
                    c.iter()
                        .zip(end)
                        .all(|(&a, b)| (i32::from(a) - i32::from(b)).abs() <= BAR_END_TOLERANCE)
                });
                assert!(near, "{field}: no colour near the viridis end {end:?}");
            }
        }
        let title = "at t = 0.02 s";
        assert!(svg.contains(title), "{field}: title lacks `{title}`");
    }
}

#[test]
fn time_picks_the_nearest_snapshot_and_names_it() {
    let run = two_phase();
    let out = unique_dir("time");
    for (requested, index) in [
        ("0", 0),
        ("0.004", 0),
        ("0.006", 1),
        ("0.0149", 1),
        ("0.0151", 2),
        ("0.02", 2),
    ] {
        let stem = out.join(format!("t{requested}"));
        let r = plot(
            run,
            &["--time", requested, "--out", &stem.to_string_lossy()],
        );
        r.expect_code(EXIT_OK);
        let file = format!("particles_{index:06}.h5part");
        assert!(
            stdout_value(&r, "snapshot").ends_with(&file),
            "--time {requested}\n{}",
            r.describe()
        );
        let time = stdout_value(&r, "time");
        let expected = format!(
            "{} s (nearest to --time {requested} s; 3 snapshots",
            TWO_PHASE_TIMES_S[index]
        );
        assert!(time.starts_with(&expected), "--time {requested}: `{time}`");
    }
    // Default: the latest snapshot, into RUN/plots/<field>_t<time>.
    let r = plot(run, &["--field", "rho"]);
    r.expect_code(EXIT_OK);
    assert!(stdout_value(&r, "snapshot").ends_with("particles_000002.h5part"));
    assert!(
        stdout_value(&r, "time").contains("the latest"),
        "{}",
        r.describe()
    );
    let png = run.join("plots").join("rho_t0.02.png");
    assert_eq!(stdout_value(&r, "png"), png.display().to_string());
    assert!(png.is_file() && png.with_extension("svg").is_file());
}

#[test]
fn no_walls_and_a_fixed_range_change_what_is_drawn() {
    let run = two_phase();
    let stem = unique_dir("no-walls").join("p");
    let r = plot(
        run,
        &[
            "--no-walls",
            "--range",
            "-1e-3",
            "1e-3",
            "--out",
            &stem.to_string_lossy(),
        ],
    );
    let (image, svg) = images(&r);
    let particles = stdout_value(&r, "particles");
    assert!(
        particles.starts_with(&format!("{FLUID_2D} (p from -1.0000e-3 to 1.0000e-3 Pa)")),
        "{particles}"
    );
    // Anti-aliased text has a few pixels of every grey; a wall disc fills many.
    let wall_pixels = image.histogram().get(&WALL_GREY).copied().unwrap_or(0);
    assert!(
        wall_pixels < DISC_FILL_PIXELS,
        "walls drawn with --no-walls: {wall_pixels} pixels"
    );
    assert!(!svg_texts(&svg).iter().any(|t| t == "wall"));
}

#[test]
fn three_d_draws_the_mid_plane_layer() {
    let run = short_run(
        "poiseuille_3d.toml",
        "three-d",
        &["time.end_s=0.002", "time.output_interval_s=0.002"],
    );
    let r = plot(&run, &["--field", "vel"]);
    let (_, svg) = images(&r);
    // One layer: 8 columns × (40 fluid + 2 × 3 wall) particles.
    let particles = stdout_value(&r, "particles");
    assert!(particles.starts_with("368 "), "{particles}");
    assert!(svg.contains("slice z = "), "no slice in the title");
}

#[test]
fn section_x_draws_the_cross_section_of_a_pipe() {
    let run = short_run(
        "pipe/hagen_poiseuille.toml",
        "pipe-section",
        &["time.end_s=0.002", "time.output_interval_s=0.002"],
    );
    let r = plot(&run, &["--field", "vel", "--section", "x"]);
    let (_, svg) = images(&r);
    // One layer normal to x: the whole lattice section of the pipe, 316 fluid inside r < R
    // and 224 wall particles in its three layers (2,528 and 1,792 over the 8 layers).
    let particles = stdout_value(&r, "particles");
    assert!(particles.starts_with("540 "), "{particles}");
    assert!(svg.contains("slice x = "), "no slice in the title");
    let texts = svg_texts(&svg);
    assert!(texts.iter().any(|t| t == "z (m)"), "{texts:?}");
}

#[test]
fn phase_of_a_single_phase_run_is_drawn_with_a_note() {
    let r = plot(single_phase(), &["--field", "phase"]);
    let (image, svg) = images(&r);
    assert!(
        r.stderr
            .contains("note: the run has a single phase (water)"),
        "{}",
        r.describe()
    );
    assert_eq!(image.fill_colours(), [palette_color(0)]);
    assert!(svg_texts(&svg).iter().any(|t| t == "water"));
}

// ---------------------------------------------------------------------------------------------
// Bad input: exit 2 and one clean paragraph naming the problem.

#[test]
fn missing_or_wrong_run_dir_is_bad_input() {
    let missing = unique_dir("missing");
    let shown = missing.display().to_string();
    plot(&missing, &[])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&["cannot read run directory", &shown]);

    let file = unique_dir("file");
    std::fs::write(&file, "not a run").unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    plot(&file, &[])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&file.display().to_string(), "is not a directory"]);

    let empty = unique_dir("empty");
    std::fs::create_dir_all(&empty).unwrap_or_else(|e| panic!("{}: {e}", empty.display()));
    plot(&empty, &[])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&["no snapshot in", &empty.display().to_string()]);
}

#[test]
fn unreadable_snapshot_is_bad_input_naming_the_file() {
    let dir = unique_dir("garbage");
    let particles = dir.join("particles");
    std::fs::create_dir_all(&particles).unwrap_or_else(|e| panic!("{}: {e}", particles.display()));
    let bad = particles.join("particles_000000.h5part");
    std::fs::write(&bad, "definitely not HDF5")
        .unwrap_or_else(|e| panic!("{}: {e}", bad.display()));
    plot(&dir, &[])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[&bad.display().to_string()]);
}

#[test]
fn bad_options_are_bad_input() {
    let run = two_phase();
    let cases: [(&[&str], &[&str]); 6] = [
        (
            &["--field", "temperature"],
            &["--field", "\"temperature\"", "p, vel, phase, rho"],
        ),
        (
            &["--time", "5"],
            &["--time 5 s is outside", "3 snapshots from 0 s to 0.02 s"],
        ),
        (&["--time", "-0.01"], &["--time -0.01 s is outside"]),
        (&["--range", "2", "1"], &["--range 2 1", "LO < HI"]),
        (&["--range", "1", "inf"], &["--range 1 inf"]),
        (&["--section", "x"], &["--section x", "2D run"]),
    ];
    for (args, needles) in cases {
        let r = plot(run, args);
        r.expect_code(EXIT_BAD_INPUT).expect_error(needles);
        assert!(r.stdout.is_empty(), "nothing on stdout\n{}", r.describe());
    }
}

#[test]
fn unwritable_output_is_bad_input_naming_the_path() {
    let blocker = unique_dir("blocker");
    std::fs::write(&blocker, "a file, not a folder")
        .unwrap_or_else(|e| panic!("{}: {e}", blocker.display()));
    let stem = blocker.join("plots").join("p");
    let r = plot(two_phase(), &["--out", &stem.to_string_lossy()]);
    r.expect_code(EXIT_BAD_INPUT)
        .expect_error(&["cannot write chart", &stem.display().to_string()]);
}

// ---------------------------------------------------------------------------------------------
// The rules as functions.

#[test]
fn viridis_runs_from_dark_purple_to_yellow_getting_lighter() {
    assert_eq!(viridis(0.0), [0x44, 0x01, 0x54]);
    assert_eq!(viridis(1.0), [0xFD, 0xE7, 0x25]);
    assert_eq!(viridis(0.5), [0x21, 0x91, 0x8C]);
    assert_eq!(viridis(-3.0), viridis(0.0), "below 0 is clamped");
    assert_eq!(viridis(7.0), viridis(1.0), "above 1 is clamped");
    assert_eq!(viridis(f64::NAN), viridis(0.0), "NaN is the low end");
    // Perceptually ordered: the luma rises monotonically along the map.
    let luma =
        |c: [u8; 3]| 0.2126 * f64::from(c[0]) + 0.7152 * f64::from(c[1]) + 0.0722 * f64::from(c[2]);
    let steps = 200;
    for i in 0..steps {
        let (a, b) = (
            f64::from(i) / f64::from(steps),
            f64::from(i + 1) / f64::from(steps),
        );
        assert!(
            luma(viridis(b)) >= luma(viridis(a)),
            "luma falls between {a} and {b}"
        );
    }
}

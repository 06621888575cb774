//! `pipesph plot`: one snapshot of a run drawn as a particle image, PNG and SVG
//! ([`pipesph::io::chart::ParticleImage`]).
//!
//! # Which snapshot
//!
//! The snapshots of a run are the files `RUN_DIR/particles/particles_NNNNNN.h5part`. Each is
//! written to a hidden temporary name and renamed, so every file of that name is complete,
//! even while the run goes on. Their times come from the index `RUN_DIR/particles.xmf`. A file
//! the index does not list yet (the run stopped between the two writes), or every file when
//! the index is missing or unreadable, is timed by reading its header. Without `--time` the
//! latest snapshot is drawn. `--time T` picks the snapshot nearest to T (the earlier of two
//! equally near). T must lie within the run's first and last snapshot times, with a relative
//! slack of [`TIME_SLACK`] for rounding. A time beyond them is an error that gives the range.
//!
//! # What is drawn
//!
//! * Fields ([`Field`]): `p` pressure [Pa], `vel` speed |u| [m/s], `rho` density [kg/m^3], each
//!   on the perceptually uniform **viridis** map ([`pipesph::io::chart::viridis`]). One map
//!   serves every magnitude, pressure included: the background pressure of a weakly
//!   compressible run is a free parameter, so a diverging map would have no natural centre.
//!   The last field is `phase`: categorical Okabe–Ito colours, with a legend of the phase names
//!   taken from `RUN_DIR/case.toml` (`phase k` where that file cannot be read).
//! * Single-phase run with `--field phase`: drawn all the same (one colour, one legend entry),
//!   which still shows the fluid against the walls, with a note on stderr. It is not an error,
//!   so a script can plot every field of every run. The snapshot schema has no optional
//!   column, so no other field can be missing. A file without one is refused when read, with
//!   the file and the dataset named.
//! * Colour range: min–max of the finite values of the drawn non-wall particles, or
//!   `--range LO HI`. Values outside a fixed range take the end colours.
//! * Wall particles are grey ([`pipesph::io::chart::WALL_GREY`]) and drawn first, under the
//!   fluid. `--no-walls` hides them. Non-finite values (a diverged run's last snapshot) are red
//!   ([`pipesph::io::chart::NON_FINITE_RED`]) and counted in the key.
//! * Each particle is a disc of diameter Δx (the snapshot's `dx_m`) at its (x, y), with equal
//!   aspect and axes in metres.
//! * **3D**: a section, not a projection. The slab |z − z₀| < Δx/2 is drawn, where z₀ is the
//!   z of the particle nearest to the mid-plane z = (z_min + z_max)/2 of all particles. On a
//!   lattice that is exactly one layer of particles, through the middle of the domain (through
//!   the axis of a pipe along x). A projection of every layer would hide the inside behind
//!   the outer layers and draw walls over the fluid. The title gives z₀. `--section x` draws
//!   the cross-section instead: the slab normal to x through the middle of the x range, with
//!   z across and y up (a pipe's circular section).
//!
//! # Output
//!
//! `RUN_DIR/plots/<field>_t<time>.png` and `.svg` (`--out STEM` writes `STEM.png` and
//! `STEM.svg`; a `.png` or `.svg` ending of STEM is dropped), written atomically, folders
//! created. The SVG embeds the particle layer as one PNG (see
//! [`pipesph::io::chart::ParticleImage`]), so its size does not grow with the particle count.
//!
//! Every failure is a [`PlotError`] naming the path or the option and the problem; the command
//! line exits with status 2 for all of them.

use pipesph::io::chart::{
    palette_color, viridis, ChartError, ColorKey, Disc, ParticleImage, NON_FINITE_RED, WALL_GREY,
};
use pipesph::io::snapshot::{self, Snapshot, SnapshotError};
use pipesph::io::xdmf;
use pipesph::particles::Kind;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Relative slack on `--time` beyond the first and last snapshot times (of the larger of the
/// span and the last time): absorbs rounding in a time typed from a printed value.
const TIME_SLACK: f64 = 1e-9;

/// Significant digits of times and positions in titles and file names.
const LABEL_DIGITS: usize = 6;

/// Folder of the snapshot files in a run directory.
const PARTICLES_DIR: &str = "particles";
/// The XDMF index of a run directory.
const INDEX_FILE: &str = "particles.xmf";
/// The resolved case of a run directory (phase names).
const CASE_FILE: &str = "case.toml";
/// Default output folder in a run directory.
const PLOTS_DIR: &str = "plots";

/// The quantity a particle image shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// Pressure `p` [Pa].
    Pressure,
    /// Speed |u| [m/s].
    Speed,
    /// Phase index, categorical.
    Phase,
    /// Density `rho` [kg/m^3].
    Density,
}

impl Field {
    /// Every field, in the order the help lists them.
    const ALL: [Field; 4] = [Field::Pressure, Field::Speed, Field::Phase, Field::Density];

    /// The field named `name` on the command line (`p`, `vel`, `phase`, `rho`).
    pub fn parse(name: &str) -> Result<Field, PlotError> {
        Field::ALL
            .into_iter()
            .find(|f| f.name() == name)
            .ok_or_else(|| PlotError::UnknownField {
                name: name.to_string(),
            })
    }

    /// Command-line name, also the start of the output file name.
    fn name(self) -> &'static str {
        match self {
            Field::Pressure => "p",
            Field::Speed => "vel",
            Field::Phase => "phase",
            Field::Density => "rho",
        }
    }

    /// Symbol as drawn (ASCII, as on the command line and in the summary).
    fn symbol(self) -> &'static str {
        match self {
            Field::Pressure => "p",
            Field::Speed => "|u|",
            Field::Phase => "phase",
            Field::Density => "rho",
        }
    }

    /// SI unit (empty for the phase index).
    pub fn unit(self) -> &'static str {
        match self {
            Field::Pressure => "Pa",
            Field::Speed => "m/s",
            Field::Phase => "",
            Field::Density => "kg/m^3",
        }
    }

    /// Symbol and unit, as on the colour bar: `p (Pa)`.
    fn label(self) -> String {
        match self.unit() {
            "" => self.symbol().to_string(),
            unit => format!("{} ({unit})", self.symbol()),
        }
    }

    /// Name of the quantity in the title.
    fn quantity(self) -> &'static str {
        match self {
            Field::Pressure => "pressure",
            Field::Speed => "speed",
            Field::Phase => "phase",
            Field::Density => "density",
        }
    }

    /// The field's value at every particle (phase: its index).
    fn values(self, s: &Snapshot) -> Vec<f64> {
        match self {
            Field::Pressure => s.p_pa.iter().map(|&v| f64::from(v)).collect(),
            Field::Density => s.rho_kg_m3.clone(),
            Field::Phase => s.phase.iter().map(|&v| f64::from(v)).collect(),
            Field::Speed => (0..s.p_pa.len())
                .map(|i| {
                    s.vel_m_s
                        .iter()
                        .map(|c| f64::from(c[i]).powi(2))
                        .sum::<f64>()
                        .sqrt()
                })
                .collect(),
        }
    }
}

/// What to draw and where.
#[derive(Clone, Debug)]
pub struct PlotOptions {
    /// The run output directory.
    pub run_dir: PathBuf,
    /// The quantity.
    pub field: Field,
    /// Draw the snapshot nearest this time [s] (None: the latest).
    pub time_s: Option<f64>,
    /// Output file stem (None: `RUN_DIR/plots/<field>_t<time>`).
    pub out_stem: Option<PathBuf>,
    /// Fixed colour range (LO, HI) (None: min–max of the drawn non-wall particles).
    pub range: Option<(f64, f64)>,
    /// Draw the wall particles (grey).
    pub walls: bool,
    /// 3D: the axis normal to the drawn section, 2 (z: the x–y mid-plane, the default) or 0
    /// (x: the y–z cross-section of a pipe along x, drawn with z across and y up).
    pub section_normal: usize,
}

/// One snapshot file of a run and its time.
#[derive(Clone, Debug, PartialEq)]
pub struct SnapshotEntry {
    /// The file.
    pub path: PathBuf,
    /// Its simulation time [s].
    pub time_s: f64,
}

/// What [`plot`] drew.
#[derive(Clone, Debug)]
pub struct PlotOutcome {
    /// The field drawn.
    pub field: Field,
    /// The snapshot drawn.
    pub snapshot: SnapshotEntry,
    /// Snapshots in the run, and the first and last of their times [s].
    pub snapshots: (usize, f64, f64),
    /// The PNG written.
    pub png: PathBuf,
    /// The SVG written.
    pub svg: PathBuf,
    /// Particles drawn.
    pub particles: usize,
    /// Colour range of a continuous field (None for `phase`).
    pub range: Option<(f64, f64)>,
    /// Remarks for the user (fallbacks taken, files skipped).
    pub notes: Vec<String>,
}

/// Why a run could not be plotted; every message names the path or option and the problem.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The run directory (or its `particles` folder) cannot be read.
    #[error("cannot read run directory {}: {source}", .path.display())]
    RunDir {
        /// The folder.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The run directory is a file.
    #[error("{} is not a directory (expected a run output directory, as written by `pipesph run`)", .path.display())]
    NotADirectory {
        /// The path given.
        path: PathBuf,
    },
    /// No snapshot file in the run directory.
    #[error("no snapshot in {}: expected {PARTICLES_DIR}/particles_NNNNNN.h5part (`pipesph run` writes them unless output.snapshots = false)", .dir.display())]
    NoSnapshots {
        /// The run directory.
        dir: PathBuf,
    },
    /// A snapshot file cannot be read.
    #[error(transparent)]
    Snapshot(#[from] SnapshotError),
    /// `--time` lies beyond the run's snapshot times.
    #[error(
        "--time {time_s} s is outside the snapshot times of {}: {count} snapshots from {} s to {} s",
        .dir.display(),
        compact_number(*.first_s),
        compact_number(*.last_s)
    )]
    TimeOutOfRange {
        /// The requested time [s].
        time_s: f64,
        /// The run directory.
        dir: PathBuf,
        /// Number of snapshots.
        count: usize,
        /// First snapshot time [s].
        first_s: f64,
        /// Last snapshot time [s].
        last_s: f64,
    },
    /// `--field` names no field.
    #[error("--field {name:?} is not a field (expected one of p, vel, phase, rho)")]
    UnknownField {
        /// The name given.
        name: String,
    },
    /// `--range` is not an increasing pair of finite numbers.
    /// `--section x` on a 2D run.
    #[error("--section x: {} is a 2D run, drawn whole; a cross-section exists only in 3D", .dir.display())]
    SectionIn2d {
        /// The run directory.
        dir: PathBuf,
    },
    #[error("--range {lo} {hi}: LO and HI must be finite numbers with LO < HI")]
    BadRange {
        /// LO given.
        lo: f64,
        /// HI given.
        hi: f64,
    },
    /// The snapshot has nothing to draw.
    #[error("nothing to draw in {}: {reason}", .path.display())]
    NothingToDraw {
        /// The snapshot.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The image files cannot be written.
    #[error(transparent)]
    Output(#[from] ChartError),
}

/// The index of the time in `times_s` nearest to `t_s` (the first of equally near ones), or
/// None if `t_s` is not finite or lies beyond the first or last time by more than
/// [`TIME_SLACK`] × max(span, |last|), or `times_s` is empty. `times_s` need not be sorted.
fn nearest_snapshot(times_s: &[f64], t_s: f64) -> Option<usize> {
    let (lo, hi) = times_s
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &t| {
            (lo.min(t), hi.max(t))
        });
    if !(t_s.is_finite() && lo <= hi) {
        return None;
    }
    let slack = TIME_SLACK * (hi - lo).max(hi.abs());
    if t_s < lo - slack || t_s > hi + slack {
        return None;
    }
    let mut best: Option<(usize, f64)> = None;
    for (i, &t) in times_s.iter().enumerate() {
        let d = (t - t_s).abs();
        if best.is_none_or(|(_, bd)| d < bd) {
            best = Some((i, d));
        }
    }
    best.map(|(i, _)| i)
}

/// The snapshot files of `run_dir` sorted by time, and notes on fallbacks taken (index
/// unreadable, unreadable unindexed files skipped). When no file is usable, the error is the
/// first file's read error, or [`PlotError::NoSnapshots`] if there is no file at all.
fn list_snapshots(run_dir: &Path) -> Result<(Vec<SnapshotEntry>, Vec<String>), PlotError> {
    let meta = std::fs::metadata(run_dir).map_err(|source| PlotError::RunDir {
        path: run_dir.to_path_buf(),
        source,
    })?;
    if !meta.is_dir() {
        return Err(PlotError::NotADirectory {
            path: run_dir.to_path_buf(),
        });
    }
    let particles = run_dir.join(PARTICLES_DIR);
    let listing = match std::fs::read_dir(&particles) {
        Ok(l) => l,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(PlotError::NoSnapshots {
                dir: run_dir.to_path_buf(),
            })
        }
        Err(source) => {
            return Err(PlotError::RunDir {
                path: particles,
                source,
            })
        }
    };
    let mut names: Vec<String> = listing
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| is_snapshot_name(n))
        .collect();
    names.sort();

    let mut notes = Vec::new();
    let index_path = run_dir.join(INDEX_FILE);
    let indexed: HashMap<String, f64> = match xdmf::read_xdmf(&index_path) {
        Ok(entries) => entries.into_iter().map(|e| (e.file, e.time_s)).collect(),
        Err(e) => {
            if e.kind() != std::io::ErrorKind::NotFound {
                notes.push(format!("{e}; the times are read from the snapshot files"));
            }
            HashMap::new()
        }
    };
    let mut entries = Vec::with_capacity(names.len());
    let mut first_error = None;
    for name in names {
        let path = particles.join(&name);
        let time_s = match indexed.get(&format!("{PARTICLES_DIR}/{name}")) {
            Some(&t) => t,
            None => match snapshot::read_snapshot_header(&path) {
                Ok(h) => h.time_s,
                Err(e) => {
                    notes.push(format!("skipped {e}"));
                    first_error.get_or_insert(e);
                    continue;
                }
            },
        };
        entries.push(SnapshotEntry { path, time_s });
    }
    if entries.is_empty() {
        return Err(match first_error {
            Some(e) => PlotError::Snapshot(e),
            None => PlotError::NoSnapshots {
                dir: run_dir.to_path_buf(),
            },
        });
    }
    entries.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    Ok((entries, notes))
}

/// `particles_` + digits + `.h5part` (what [`snapshot::snapshot_file_name`] writes).
fn is_snapshot_name(name: &str) -> bool {
    name.strip_prefix("particles_")
        .and_then(|n| n.strip_suffix(".h5part"))
        .is_some_and(|digits| !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()))
}

/// `v` rounded to [`LABEL_DIGITS`] significant digits, in positional notation without
/// trailing zeros (`0.005`, `1.25`, `0.0005`): for titles and file names.
pub fn compact_number(v: f64) -> String {
    let rounded: f64 = format!("{v:.prec$e}", prec = LABEL_DIGITS - 1)
        .parse()
        .unwrap_or(v);
    if rounded == 0.0 {
        "0".into()
    } else {
        format!("{rounded}")
    }
}

/// Draws the snapshot `options` select; see the module docs for every choice.
pub fn plot(options: &PlotOptions) -> Result<PlotOutcome, PlotError> {
    if let Some((lo, hi)) = options.range {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(PlotError::BadRange { lo, hi });
        }
    }
    let dir = &options.run_dir;
    let (entries, mut notes) = list_snapshots(dir)?;
    let times: Vec<f64> = entries.iter().map(|e| e.time_s).collect();
    let (first_s, last_s) = (times[0], times[times.len() - 1]);
    let chosen = match options.time_s {
        None => entries.len() - 1,
        Some(t) => nearest_snapshot(&times, t).ok_or_else(|| PlotError::TimeOutOfRange {
            time_s: t,
            dir: dir.clone(),
            count: entries.len(),
            first_s,
            last_s,
        })?,
    };
    let entry = entries[chosen].clone();
    let snap = snapshot::read_snapshot(&entry.path)?;
    let field = options.field;
    let nothing = |reason: String| PlotError::NothingToDraw {
        path: entry.path.clone(),
        reason,
    };

    let is_wall = |i: usize| snap.kind[i] == Kind::Wall as u8;
    let normal = options.section_normal;
    if snap.dimension == 2 && normal != 2 {
        return Err(PlotError::SectionIn2d {
            dir: dir.to_path_buf(),
        });
    }
    // The drawn axes: (x, y) for the x–y section, (z, y) for the cross-section normal to x.
    let (across, up) = if normal == 0 { (2, 1) } else { (0, 1) };
    let (selected, slice_m) = drawn_particles(&snap, options.walls, normal).map_err(nothing)?;

    let values = field.values(&snap);
    let fluid_values = || {
        selected
            .iter()
            .filter(|&&i| !is_wall(i))
            .map(|&i| values[i])
            .filter(|v| v.is_finite())
    };
    let mut swatches = Vec::new();
    let mut range = None;
    let (key, colour): (ColorKey, Box<dyn Fn(f64) -> [u8; 3]>) = if field == Field::Phase {
        let names = phase_names(dir, &snap, &mut notes);
        if names.len() <= 1 {
            notes.push(format!(
                "the run has a single phase ({}): the phase image is one colour",
                names.first().map_or("none", String::as_str)
            ));
        }
        let key = names
            .iter()
            .enumerate()
            .map(|(k, name)| (name.clone(), palette_color(k)))
            .collect();
        (
            ColorKey::Categories(key),
            Box::new(|v: f64| palette_color(v as usize)),
        )
    } else {
        let (lo, hi) = options.range.unwrap_or_else(|| {
            fluid_values().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
        });
        range = Some((lo, hi));
        let span = hi - lo;
        (
            ColorKey::Bar {
                label: field.label(),
                range: (lo, hi),
                map: viridis,
            },
            Box::new(move |v: f64| viridis(if span > 0.0 { (v - lo) / span } else { 0.5 })),
        )
    };
    let discs: Vec<Disc> = selected
        .iter()
        .map(|&i| Disc {
            x_m: snap.pos_m[across][i],
            y_m: snap.pos_m[up][i],
            color: if is_wall(i) {
                WALL_GREY
            } else if values[i].is_finite() {
                colour(values[i])
            } else {
                NON_FINITE_RED
            },
        })
        .collect();
    if options.walls && selected.iter().any(|&i| is_wall(i)) {
        swatches.push(("wall".to_string(), WALL_GREY));
    }
    let non_finite = selected
        .iter()
        .filter(|&&i| !is_wall(i) && !values[i].is_finite())
        .count();
    if non_finite > 0 {
        swatches.push((format!("non-finite ({non_finite})"), NON_FINITE_RED));
    }

    let time = compact_number(snap.time_s);
    let mut title = match field {
        Field::Phase => format!("phase at t = {time} s"),
        _ => format!("{} {} at t = {time} s", field.quantity(), field.label()),
    };
    const AXES: [&str; 3] = ["x", "y", "z"];
    if let Some(c) = slice_m {
        title.push_str(&format!(
            ", slice {} = {} m",
            AXES[normal],
            compact_number(c)
        ));
    }
    let image = ParticleImage {
        title,
        x_label: format!("{} (m)", AXES[across]),
        y_label: format!("{} (m)", AXES[up]),
        discs,
        diameter_m: snap.dx_m,
        key,
        swatches,
    };
    let stem = match &options.out_stem {
        Some(s) => strip_image_extension(s),
        None => dir
            .join(PLOTS_DIR)
            .join(format!("{}_t{time}", field.name())),
    };
    let (png, svg) = image.write_png_and_svg(&stem)?;
    Ok(PlotOutcome {
        field,
        snapshot: entry,
        snapshots: (entries.len(), first_s, last_s),
        png,
        svg,
        particles: selected.len(),
        range,
        notes,
    })
}

/// The particles drawn: all in 2D, in 3D the mid-plane slab normal to axis `normal` (with
/// its coordinate), walls first and only when `walls`; `Err` says why nothing is left to draw.
fn drawn_particles(
    snap: &Snapshot,
    walls: bool,
    normal: usize,
) -> Result<(Vec<usize>, Option<f64>), String> {
    let n = snap.id.len();
    let is_wall = |i: usize| snap.kind[i] == Kind::Wall as u8;
    let mut slice_m = None;
    let mut selected: Vec<usize> = (0..n).collect();
    if snap.dimension == 3 {
        let c0 = mid_plane_layer(snap, &is_wall, normal);
        selected.retain(|&i| (snap.pos_m[normal][i] - c0).abs() < snap.dx_m / 2.0);
        slice_m = Some(c0);
    }
    if !walls {
        selected.retain(|&i| !is_wall(i));
    }
    selected.sort_by_key(|&i| !is_wall(i));
    if selected.is_empty() {
        return Err(if n == 0 {
            "the snapshot holds no particles".into()
        } else {
            "it holds wall particles only, and --no-walls hides them".into()
        });
    }
    Ok((selected, slice_m))
}

/// The coordinate along `axis` of the particle nearest to the mid-plane of all particles'
/// range (non-wall particles preferred, so the section shows the fluid).
fn mid_plane_layer(snap: &Snapshot, is_wall: &dyn Fn(usize) -> bool, axis: usize) -> f64 {
    let z = &snap.pos_m[axis];
    let (lo, hi) = z
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let mid = (lo + hi) / 2.0;
    let any_fluid = (0..z.len()).any(|i| !is_wall(i));
    (0..z.len())
        .filter(|&i| !any_fluid || !is_wall(i))
        .map(|i| z[i])
        .min_by(|a, b| (a - mid).abs().total_cmp(&(b - mid).abs()))
        .unwrap_or(mid)
}

/// The phase names of the run, one per phase index up to the largest in the snapshot: from
/// `case.toml`, else `phase k` (with a note).
fn phase_names(dir: &Path, snap: &Snapshot, notes: &mut Vec<String>) -> Vec<String> {
    let highest = snap.phase.iter().copied().max().map_or(0, usize::from);
    let from_case = match pipesph::case::load(&dir.join(CASE_FILE), &[]) {
        Ok(case) => case.phases.into_iter().map(|p| p.name).collect(),
        Err(e) => {
            notes.push(format!("phase names unknown ({e})"));
            Vec::new()
        }
    };
    let count = from_case.len().max(highest + 1);
    (0..count)
        .map(|k| {
            from_case
                .get(k)
                .cloned()
                .unwrap_or_else(|| format!("phase {k}"))
        })
        .collect()
}

/// `stem` without a final `.png` or `.svg`.
fn strip_image_extension(stem: &Path) -> PathBuf {
    match stem.extension().and_then(|e| e.to_str()) {
        Some("png" | "svg") => stem.with_extension(""),
        _ => stem.to_path_buf(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_snapshot_picks_the_nearest_time_the_earlier_of_a_tie() {
        let times = [0.0, 0.005, 0.01];
        assert_eq!(nearest_snapshot(&times, 0.004), Some(1));
        assert_eq!(
            nearest_snapshot(&times, 0.0025),
            Some(0),
            "a tie: the earlier"
        );
        assert_eq!(nearest_snapshot(&times, 0.02), None);
    }

    #[test]
    fn nearest_snapshot_within_the_run_and_none_beyond() {
        let times = [0.0, 0.01, 0.02];
        assert_eq!(nearest_snapshot(&times, 0.0), Some(0));
        assert_eq!(nearest_snapshot(&times, 0.0049), Some(0));
        assert_eq!(
            nearest_snapshot(&times, 0.005),
            Some(0),
            "a tie goes to the earlier"
        );
        assert_eq!(nearest_snapshot(&times, 0.0051), Some(1));
        assert_eq!(nearest_snapshot(&times, 0.02), Some(2));
        // Rounding slack at the ends, nothing beyond it.
        let slack = TIME_SLACK * 0.02;
        assert_eq!(nearest_snapshot(&times, 0.02 + slack / 2.0), Some(2));
        assert_eq!(nearest_snapshot(&times, -slack / 2.0), Some(0));
        assert_eq!(nearest_snapshot(&times, 0.02 + 2.0 * slack), None);
        assert_eq!(nearest_snapshot(&times, -2.0 * slack), None);
        assert_eq!(nearest_snapshot(&times, f64::NAN), None);
        assert_eq!(nearest_snapshot(&times, f64::INFINITY), None);
        assert_eq!(nearest_snapshot(&[], 0.0), None);
        // Unsorted times, and a single snapshot.
        assert_eq!(nearest_snapshot(&[0.3, 0.1, 0.2], 0.12), Some(1));
        assert_eq!(nearest_snapshot(&[0.25], 0.25), Some(0));
        assert_eq!(nearest_snapshot(&[0.25], 0.26), None);
    }

    #[test]
    fn compact_numbers_for_titles_and_file_names() {
        assert_eq!(compact_number(0.0), "0");
        assert_eq!(compact_number(0.01), "0.01");
        assert_eq!(compact_number(0.02), "0.02");
        assert_eq!(compact_number(0.1 + 0.2), "0.3");
        assert_eq!(compact_number(1.0 / 3.0), "0.333333");
        assert_eq!(compact_number(1.5e-7), "0.00000015");
        assert_eq!(compact_number(-0.0), "0");
    }
}

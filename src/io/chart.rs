//! Report charts written as PNG and SVG by the program itself, with no system library.
//!
//! A [`Chart`] is a grid of [`Panel`]s (`columns` wide, each `panel_size_px` big) under an
//! optional overall title. Each panel is an x–y plot of any number of [`Series`] and draws:
//!
//! * a frame with outward ticks at "nice" values — 1-2-5 steps on linear axes, decades on
//!   [`Scale::Log10`] axes (with unlabelled 2…9 minor ticks when there is room, or 1-2-5 ticks
//!   when the range spans less than a decade) — and light grey grid lines at the major ticks;
//! * compact tick labels (`0`, `0.001`, `2.5e-5`, `10`, `1e-3`); the step grows until the
//!   labels no longer overlap;
//! * the panel title above the plot, the x label below it and the y label rotated along the
//!   left side (in both PNG and SVG);
//! * series as anti-aliased solid or dashed lines ([`Style::Line`], [`Style::Dashed`]) and/or
//!   filled markers ([`Style::Markers`], [`Style::LineAndMarkers`]); each series gets the next
//!   colour of the colour-blind-friendly Okabe–Ito palette (unless it sets
//!   [`Series::color`]) and the next marker shape (circle, square, triangle, diamond,
//!   inverted triangle, cross), so series stay distinguishable in greyscale too;
//! * a legend box (style swatch + label for every series with a non-empty label), put in the
//!   plot corner that has no data under it, or outside the plot on the right when every
//!   corner holds data;
//! * point annotations `(x, y, text)` (e.g. the resolution next to a convergence point),
//!   placed beside the point where they collide least with other labels and the legend.
//!
//! A [`GridChart`] is a table instead: one coloured [`GridCell`] with a short text per
//! (column, row) pair, column labels above, row labels on the left and a colour legend below
//! (the outcome of each run of a parameter sweep, `pipesph sweep`).
//!
//! A [`ParticleImage`] draws particles as discs at their positions with equal aspect, axes in
//! metres and a colour key: a [`viridis`] colour bar or a legend of categories (`pipesph
//! plot`; see its module for the layout and for how the SVG embeds the particle layer).
//!
//! The PNG is rasterised here: lines of any width are anti-aliased by exact per-pixel
//! coverage of a round-capped stroke, markers by coverage of their outline, and text uses a
//! 5×9 bitmap font embedded in this file (printable ASCII 32…126; any other character is
//! drawn as `?`) scaled ×2 by default. The SVG carries the same layout as plain SVG 1.1 text
//! with `font-family="sans-serif"` (and the original Unicode text).
//!
//! Bad data never panics: non-finite points, and points ≤ 0 on a log axis, are skipped (a
//! line breaks there); an empty series or panel still renders its axes. Files are written
//! atomically (to `<path>.tmp`, then renamed); missing parent directories are created.
//!
//! ```text
//! let mut panel = Panel::new("Density profile", "x (m)", "rho (kg/m^3)");
//! panel.series.push(Series::new("analytic", analytic_points, Style::Line));
//! panel.series.push(Series::new("t = 0.1 s", sph_points, Style::Markers));
//! let (png, svg) = Chart::single(panel).write_png_and_svg(Path::new("out/density"))?;
//! ```

use std::fmt;
use std::fmt::Write as _;
use std::fs;
use std::io;
use std::path::{Path, PathBuf};

mod colormap;
mod particle_image;

pub use colormap::{viridis, NON_FINITE_RED, WALL_GREY};
pub use particle_image::{
    ColorKey, Disc, ParticleImage, MIN_DISC_DIAMETER_PX, PARTICLE_LAYER_MAX_PX,
};

// ---------------------------------------------------------------------------------------------
// Public API
// ---------------------------------------------------------------------------------------------

/// How a [`Series`] is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Style {
    /// A solid anti-aliased line through the points, in order.
    #[default]
    Line,
    /// One filled marker per point, no line.
    Markers,
    /// A solid line with a filled marker at every point.
    LineAndMarkers,
    /// A dashed line through the points, in order.
    Dashed,
}

/// One data set of a [`Panel`].
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text; an empty label keeps the series out of the legend.
    pub label: String,
    /// `(x, y)` points in data units, drawn in this order.
    pub points: Vec<(f64, f64)>,
    /// Line, markers or both.
    pub style: Style,
    /// None → automatic palette colour by index
    pub color: Option<[u8; 3]>,
    /// Marker shape by index into the cycle circle, square, triangle, diamond, inverted
    /// triangle, cross; None → the next shape among the series drawn with markers.
    pub marker: Option<usize>,
}

impl Series {
    /// A series with the automatic palette colour.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, style: Style) -> Series {
        Series {
            label: label.into(),
            points,
            style,
            color: None,
            marker: None,
        }
    }

    /// The same series drawn in `rgb`.
    pub fn with_color(mut self, rgb: [u8; 3]) -> Series {
        self.color = Some(rgb);
        self
    }

    /// The same series with marker shape `index` of the cycle (see [`Series::marker`]).
    pub fn with_marker(mut self, index: usize) -> Series {
        self.marker = Some(index);
        self
    }
}

/// Axis scale.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Scale {
    /// Linear axis with 1-2-5 tick steps.
    #[default]
    Linear,
    /// Base-10 logarithmic axis with decade ticks; values ≤ 0 are skipped.
    Log10,
}

/// One x–y plot of a [`Chart`].
#[derive(Clone, Debug, Default)]
pub struct Panel {
    /// Title drawn above the plot (may be empty).
    pub title: String,
    /// Label under the x axis (may be empty).
    pub x_label: String,
    /// Label along the y axis (may be empty).
    pub y_label: String,
    /// Scale of the x axis.
    pub x_scale: Scale,
    /// Scale of the y axis.
    pub y_scale: Scale,
    /// None → nice automatic range with padding
    pub x_range: Option<(f64, f64)>,
    /// None → nice automatic range with padding
    pub y_range: Option<(f64, f64)>,
    /// Data sets, drawn in order (later on top).
    pub series: Vec<Series>,
    /// optional point labels drawn next to markers (e.g. resolution), (x, y, text)
    pub annotations: Vec<(f64, f64, String)>,
}

impl Panel {
    /// An empty linear–linear panel with automatic ranges.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Panel {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Panel::default()
        }
    }
}

/// A grid of panels under an overall title, written as PNG and/or SVG.
#[derive(Clone, Debug)]
pub struct Chart {
    /// Overall title drawn above all panels (may be empty).
    pub title: String,
    /// panels laid out in a grid with this many columns
    pub columns: usize,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
    /// Size of one panel's cell in pixels (width, height).
    pub panel_size_px: (u32, u32),
}

/// Default cell size of one panel, in pixels.
pub const DEFAULT_PANEL_SIZE: (u32, u32) = (800, 560);

/// Largest accepted image side, in pixels.
pub const MAX_SIDE_PX: u64 = 16_384;

/// Drawing sizes used when rendering; [`RenderOptions::default`] is what
/// [`Chart::write_png`] and [`Chart::write_svg`] use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Width of series lines in pixels (default 2).
    pub line_width: f64,
    /// Marker diameter in pixels (default 9).
    pub marker_size: f64,
    /// Integer scale of the 5×9 bitmap font, 1…4 (default 2; titles use one more).
    pub text_scale: u32,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            line_width: 2.0,
            marker_size: 9.0,
            text_scale: 2,
        }
    }
}

/// Colour the automatic palette (Okabe–Ito) gives the series at `index`.
pub fn palette_color(index: usize) -> [u8; 3] {
    PALETTE[index % PALETTE.len()]
}

/// Why a chart could not be written; every variant names the file.
#[derive(Debug)]
pub enum ChartError {
    /// Creating, writing or renaming the file (or its directory) failed.
    Io {
        /// The file being written.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
    /// The PNG encoder rejected the image.
    Png {
        /// The file being written.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
    /// The image would be empty or larger than [`MAX_SIDE_PX`] on a side.
    Size {
        /// The file being written.
        path: PathBuf,
        /// Requested width in pixels.
        width: u64,
        /// Requested height in pixels.
        height: u64,
    },
}

impl ChartError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            ChartError::Io { path, .. }
            | ChartError::Png { path, .. }
            | ChartError::Size { path, .. } => path,
        }
    }
}

impl fmt::Display for ChartError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ChartError::Io { path, source } => {
                write!(f, "cannot write chart {}: {source}", path.display())
            }
            ChartError::Png { path, message } => {
                write!(
                    f,
                    "cannot encode chart {} as PNG: {message}",
                    path.display()
                )
            }
            ChartError::Size {
                path,
                width,
                height,
            } => write!(
                f,
                "chart {} would be {width}x{height} pixels (each side must be 1..={MAX_SIDE_PX})",
                path.display()
            ),
        }
    }
}

impl std::error::Error for ChartError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ChartError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

impl From<ChartError> for io::Error {
    fn from(e: ChartError) -> io::Error {
        match e {
            ChartError::Io { ref source, .. } => io::Error::new(source.kind(), e.to_string()),
            _ => io::Error::new(io::ErrorKind::InvalidInput, e.to_string()),
        }
    }
}

impl Chart {
    /// A chart of one panel, no overall title, [`DEFAULT_PANEL_SIZE`].
    pub fn single(panel: Panel) -> Chart {
        Chart::new("", 1, vec![panel])
    }

    /// A chart of `panels` in a grid `columns` wide, cells of [`DEFAULT_PANEL_SIZE`].
    pub fn new(title: impl Into<String>, columns: usize, panels: Vec<Panel>) -> Chart {
        Chart {
            title: title.into(),
            columns,
            panels,
            panel_size_px: DEFAULT_PANEL_SIZE,
        }
    }

    /// Writes the chart as an RGB PNG (atomically, via `path.tmp`).
    pub fn write_png(&self, path: &Path) -> Result<(), ChartError> {
        self.write_png_with(path, &RenderOptions::default())
    }

    /// [`Chart::write_png`] with explicit drawing sizes.
    pub fn write_png_with(&self, path: &Path, opts: &RenderOptions) -> Result<(), ChartError> {
        write_scene_png(&self.scene(path, opts)?, path)
    }

    /// Writes the chart as SVG text (atomically, via `path.tmp`).
    pub fn write_svg(&self, path: &Path) -> Result<(), ChartError> {
        self.write_svg_with(path, &RenderOptions::default())
    }

    /// [`Chart::write_svg`] with explicit drawing sizes.
    pub fn write_svg_with(&self, path: &Path, opts: &RenderOptions) -> Result<(), ChartError> {
        let scene = self.scene(path, opts)?;
        write_atomic(path, svg_document(&scene).as_bytes())
    }

    /// Writes `stem.png` and `stem.svg` (stem has no extension); returns both paths.
    pub fn write_png_and_svg(&self, stem: &Path) -> Result<(PathBuf, PathBuf), ChartError> {
        let (png_path, svg_path) = (with_ext(stem, ".png"), with_ext(stem, ".svg"));
        self.write_png(&png_path)?;
        self.write_svg(&svg_path)?;
        Ok((png_path, svg_path))
    }

    /// Image size in pixels for these options, or the error to report for `path`.
    fn scene(&self, path: &Path, opts: &RenderOptions) -> Result<Scene, ChartError> {
        build_scene(self, opts).map_err(|(width, height)| ChartError::Size {
            path: path.to_path_buf(),
            width,
            height,
        })
    }
}

/// `stem` with `ext` (including its dot) appended.
fn with_ext(stem: &Path, ext: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_owned();
    s.push(ext);
    PathBuf::from(s)
}

/// Writes a laid-out scene as `stem.png` and `stem.svg`; `Err((width, height))` from the
/// layout becomes [`ChartError::Size`] for the PNG.
fn write_scene_pair(
    scene: Result<Scene, (u64, u64)>,
    stem: &Path,
) -> Result<(PathBuf, PathBuf), ChartError> {
    let (png_path, svg_path) = (with_ext(stem, ".png"), with_ext(stem, ".svg"));
    let scene = scene.map_err(|(width, height)| ChartError::Size {
        path: png_path.clone(),
        width,
        height,
    })?;
    write_scene_png(&scene, &png_path)?;
    write_atomic(&svg_path, svg_document(&scene).as_bytes())?;
    Ok((png_path, svg_path))
}

/// Rasterises `scene` and writes it as an RGB PNG (atomically).
fn write_scene_png(scene: &Scene, path: &Path) -> Result<(), ChartError> {
    let rgb = rasterize(scene);
    let bytes = encode_png(scene.width, scene.height, &rgb).map_err(|e| ChartError::Png {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    write_atomic(path, &bytes)
}

// ---------------------------------------------------------------------------------------------
// Look
// ---------------------------------------------------------------------------------------------

type Rgb = [u8; 3];

/// Okabe–Ito, reordered so the first colours contrast most on white; yellow last.
const PALETTE: [Rgb; 8] = [
    [0x00, 0x72, 0xB2], // blue
    [0xD5, 0x5E, 0x00], // vermillion
    [0x00, 0x9E, 0x73], // bluish green
    [0xCC, 0x79, 0xA7], // reddish purple
    [0xE6, 0x9F, 0x00], // orange
    [0x56, 0xB4, 0xE9], // sky blue
    [0x00, 0x00, 0x00], // black
    [0xF0, 0xE4, 0x42], // yellow
];
const SHAPES: [Shape; 6] = [
    Shape::Circle,
    Shape::Square,
    Shape::TriangleUp,
    Shape::Diamond,
    Shape::TriangleDown,
    Shape::Cross,
];
const WHITE: Rgb = [0xFF, 0xFF, 0xFF];
const TEXT: Rgb = [0x22, 0x22, 0x22];
const NOTE: Rgb = [0x44, 0x44, 0x44];
const FRAME: Rgb = [0x55, 0x55, 0x55];
const GRID: Rgb = [0xDD, 0xDD, 0xDD];
const GRID_MINOR: Rgb = [0xEE, 0xEE, 0xEE];
const LEGEND_EDGE: Rgb = [0xBB, 0xBB, 0xBB];
/// Outer padding of a panel cell.
const PAD: f64 = 12.0;
/// Length of a major tick.
const TICK: f64 = 5.0;
/// Length of the legend's line swatch.
const SWATCH: f64 = 32.0;

// ---------------------------------------------------------------------------------------------
// Scene: the laid-out chart in pixel coordinates, shared by the PNG and SVG back ends
// ---------------------------------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq)]
struct Rect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Rect {
    fn new(x0: f64, y0: f64, w: f64, h: f64) -> Rect {
        Rect {
            x0,
            y0,
            x1: x0 + w,
            y1: y0 + h,
        }
    }
    fn w(&self) -> f64 {
        self.x1 - self.x0
    }
    fn h(&self) -> f64 {
        self.y1 - self.y0
    }
    fn inflate(&self, d: f64) -> Rect {
        Rect {
            x0: self.x0 - d,
            y0: self.y0 - d,
            x1: self.x1 + d,
            y1: self.y1 + d,
        }
    }
    fn contains(&self, p: Pt) -> bool {
        p.0 >= self.x0 && p.0 <= self.x1 && p.1 >= self.y0 && p.1 <= self.y1
    }
    fn contains_rect(&self, r: &Rect) -> bool {
        r.x0 >= self.x0 && r.x1 <= self.x1 && r.y0 >= self.y0 && r.y1 <= self.y1
    }
    fn intersects(&self, r: &Rect) -> bool {
        self.x0 < r.x1 && r.x0 < self.x1 && self.y0 < r.y1 && r.y0 < self.y1
    }
}

type Pt = (f64, f64);

#[derive(Clone, Copy, Debug, PartialEq)]
enum Shape {
    Circle,
    Square,
    TriangleUp,
    Diamond,
    TriangleDown,
    Cross,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Anchor {
    Start,
    Middle,
    End,
}

/// A text run. Horizontal: `x` is the anchor along the text, `y` the top of the capitals.
/// Vertical (rotated 90° anticlockwise, read bottom to top): `x` is the left edge (the top of
/// the capitals) and `y` the anchor along the text.
#[derive(Clone, Debug)]
struct Text {
    x: f64,
    y: f64,
    text: String,
    scale: u32,
    anchor: Anchor,
    color: Rgb,
    bold: bool,
    vertical: bool,
    /// Draw a white outline first, so the text stays legible over data.
    halo: bool,
}

#[derive(Clone, Debug)]
enum Prim {
    Fill {
        rect: Rect,
        color: Rgb,
    },
    Stroke {
        pts: Vec<Pt>,
        closed: bool,
        color: Rgb,
        width: f64,
        dash: Option<(f64, f64)>,
        clip: Option<usize>,
    },
    Marker {
        at: Pt,
        shape: Shape,
        size: f64,
        color: Rgb,
        clip: Option<usize>,
    },
    Text(Text),
    /// An RGB raster (`width` × `height` pixels, row-major) drawn 1:1 with its top-left corner
    /// at the integer pixel `at`; in SVG, an `<image>` holding it as a base64 PNG with `id`.
    Image {
        at: (u32, u32),
        width: u32,
        height: u32,
        rgb: Vec<u8>,
        id: &'static str,
    },
}

#[derive(Clone, Debug, Default)]
struct Scene {
    width: u32,
    height: u32,
    clips: Vec<Rect>,
    prims: Vec<Prim>,
}

impl Scene {
    /// An empty scene of `width` × `height` pixels, or `Err((width, height))` if a side is 0
    /// or larger than [`MAX_SIDE_PX`].
    fn new(width: u64, height: u64) -> Result<Scene, (u64, u64)> {
        if width == 0 || height == 0 || width > MAX_SIDE_PX || height > MAX_SIDE_PX {
            return Err((width, height));
        }
        Ok(Scene {
            width: width as u32,
            height: height as u32,
            ..Scene::default()
        })
    }
    fn line(&mut self, pts: Vec<Pt>, color: Rgb, width: f64) {
        self.prims.push(Prim::Stroke {
            pts,
            closed: false,
            color,
            width,
            dash: None,
            clip: None,
        });
    }
    fn text(&mut self, t: Text) {
        if !t.text.trim().is_empty() {
            self.prims.push(Prim::Text(t));
        }
    }
}

/// Font-derived sizes for one text scale.
#[derive(Clone, Copy, Debug)]
struct Metrics {
    scale: u32,
    /// Height of capitals and digits.
    cap: f64,
    /// Height of a line including descenders.
    line: f64,
    /// Advance of a digit.
    digit: f64,
}

impl Metrics {
    fn new(scale: u32) -> Metrics {
        let s = f64::from(scale);
        Metrics {
            scale,
            cap: CAP_H as f64 * s,
            line: GLYPH_H as f64 * s,
            digit: (GLYPH_W + 1) as f64 * s,
        }
    }
    fn width(&self, text: &str) -> f64 {
        text_width(text, self.scale, false)
    }
    fn label(&self, x: f64, y: f64, text: &str, anchor: Anchor) -> Text {
        Text {
            x,
            y,
            text: text.to_string(),
            scale: self.scale,
            anchor,
            color: TEXT,
            bold: false,
            vertical: false,
            halo: false,
        }
    }
}

fn sanitize(opts: &RenderOptions) -> RenderOptions {
    let d = RenderOptions::default();
    let ok = |v: f64, lo: f64, hi: f64, def: f64| {
        if v.is_finite() && v >= lo {
            v.min(hi)
        } else {
            def
        }
    };
    RenderOptions {
        line_width: ok(opts.line_width, 0.25, 20.0, d.line_width),
        marker_size: ok(opts.marker_size, 1.0, 60.0, d.marker_size),
        text_scale: opts.text_scale.clamp(1, 4),
    }
}

/// Lays the whole chart out; `Err((width, height))` if the image size is unusable.
fn build_scene(chart: &Chart, opts: &RenderOptions) -> Result<Scene, (u64, u64)> {
    let opts = sanitize(opts);
    let n = chart.panels.len();
    let cols = chart.columns.max(1).min(n.max(1));
    let rows = n.div_ceil(cols).max(1);
    let (pw, ph) = (
        u64::from(chart.panel_size_px.0),
        u64::from(chart.panel_size_px.1),
    );
    let title_m = Metrics::new(opts.text_scale + 1);
    let has_title = !chart.title.trim().is_empty();
    let title_h = if has_title {
        (PAD + title_m.line + 4.0).round() as u64
    } else {
        0
    };
    let width = (cols as u64).saturating_mul(pw);
    let height = (rows as u64).saturating_mul(ph).saturating_add(title_h);
    if pw == 0 || ph == 0 {
        return Err((width, height));
    }
    let mut scene = Scene::new(width, height)?;
    if has_title {
        scene.text(Text {
            bold: true,
            ..title_m.label(width as f64 / 2.0, PAD, &chart.title, Anchor::Middle)
        });
    }
    for (i, panel) in chart.panels.iter().enumerate() {
        let cell = Rect::new(
            ((i % cols) as u64 * pw) as f64,
            ((i / cols) as u64 * ph + title_h) as f64,
            pw as f64,
            ph as f64,
        );
        layout_panel(&mut scene, panel, cell, &opts);
    }
    Ok(scene)
}

// ---------------------------------------------------------------------------------------------
// Axes and ticks
// ---------------------------------------------------------------------------------------------

/// Maps a data value to the axis' linear space (log10 for log axes), if drawable.
fn transform(scale: Scale, v: f64) -> Option<f64> {
    match scale {
        Scale::Linear => v.is_finite().then_some(v),
        Scale::Log10 => (v.is_finite() && v > 0.0).then(|| v.log10()),
    }
}

#[derive(Clone, Copy, Debug)]
struct Axis {
    scale: Scale,
    /// Range in transformed units.
    lo: f64,
    hi: f64,
    /// Pixel positions of `lo` and `hi`.
    p0: f64,
    p1: f64,
}

impl Axis {
    fn pos(&self, t: f64) -> f64 {
        self.p0 + (t - self.lo) / (self.hi - self.lo) * (self.p1 - self.p0)
    }
    fn px(&self, v: f64) -> Option<f64> {
        let p = self.pos(transform(self.scale, v)?);
        p.is_finite().then_some(p)
    }
}

/// A linear range around the single value `t`: ±10 % of it, or ±1 about 0.
fn widen_linear(t: f64) -> (f64, f64) {
    let d = if t == 0.0 { 1.0 } else { t.abs() * 0.1 };
    (t - d, t + d)
}

/// Transformed range of one axis: the user's if valid, else the data's padded by 5 %.
fn axis_range(panel: &Panel, vertical: bool) -> (f64, f64) {
    let (scale, other, user) = if vertical {
        (panel.y_scale, panel.x_scale, panel.y_range)
    } else {
        (panel.x_scale, panel.y_scale, panel.x_range)
    };
    let widen = |t: f64| match scale {
        Scale::Linear => widen_linear(t),
        Scale::Log10 => (t - 0.5, t + 0.5),
    };
    if let Some((a, b)) = user {
        if let (Some(ta), Some(tb)) = (transform(scale, a), transform(scale, b)) {
            let (lo, hi) = (ta.min(tb), ta.max(tb));
            return if hi > lo { (lo, hi) } else { widen(lo) };
        }
    }
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let points = panel.series.iter().flat_map(|s| s.points.iter().copied());
    let notes = panel.annotations.iter().map(|a| (a.0, a.1));
    for (x, y) in points.chain(notes) {
        let (v, w) = if vertical { (y, x) } else { (x, y) };
        if let (Some(t), Some(_)) = (transform(scale, v), transform(other, w)) {
            lo = lo.min(t);
            hi = hi.max(t);
        }
    }
    if lo > hi {
        return (0.0, 1.0);
    }
    if hi == lo {
        return widen(lo);
    }
    let pad = (hi - lo) * 0.05;
    if pad.is_finite() {
        (lo - pad, hi + pad)
    } else {
        (lo, hi)
    }
}

/// Tick positions (transformed units) with labels, plus unlabelled minor ticks.
#[derive(Clone, Debug, Default)]
struct Ticks {
    major: Vec<(f64, String)>,
    minor: Vec<f64>,
}

/// Smallest 1-2-5 × 10^k value ≥ `raw`.
fn nice_at_least(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return f64::NAN;
    }
    let p = 10f64.powf(raw.log10().floor());
    let f = raw / p;
    let m = if f <= 1.0 + 1e-9 {
        1.0
    } else if f <= 2.0 + 1e-9 {
        2.0
    } else if f <= 5.0 + 1e-9 {
        5.0
    } else {
        10.0
    };
    m * p
}

/// The 1-2-5 step after `step`.
fn next_nice(step: f64) -> f64 {
    let e = (step.log10() + 1e-9).floor();
    let p = 10f64.powf(e);
    let m = (step / p).round();
    if m < 2.0 {
        2.0 * p
    } else if m < 5.0 {
        5.0 * p
    } else {
        10.0 * p
    }
}

/// Exponent of the last significant digit of a 1-2-5 step.
fn step_exponent(step: f64) -> i32 {
    (step.log10() + 1e-9).floor() as i32
}

fn trim_fraction(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// `v` in positional notation, exact to 10^`lsd`, without trailing zeros.
fn format_plain(v: f64, lsd: i32) -> String {
    let decimals = (-lsd).clamp(0, 20) as usize;
    let s = format!("{v:.decimals$}");
    let t = trim_fraction(&s);
    if t == "-0" {
        "0".to_string()
    } else {
        t.to_string()
    }
}

/// `v` as `2.5e-5` style, exact to 10^`lsd`; `1` for 10^0.
fn format_sci(v: f64, lsd: i32) -> String {
    if v == 0.0 || !v.is_finite() {
        return if v.is_finite() {
            "0".into()
        } else {
            format!("{v}")
        };
    }
    let ev = v.abs().log10().floor() as i32;
    let digits = (ev.saturating_sub(lsd)).clamp(0, 15) as usize;
    let s = format!("{v:.digits$e}");
    match s.split_once('e') {
        Some((m, "0")) => trim_fraction(m).to_string(),
        Some((m, e)) => format!("{}e{e}", trim_fraction(m)),
        None => s,
    }
}

/// Compact labels for tick values; `lsd[i]` is the exponent of the last digit that matters.
/// Uses positional notation unless scientific notation is clearly shorter.
fn format_values(vals: &[f64], lsd: &[i32]) -> Vec<String> {
    let plain: Vec<String> = vals
        .iter()
        .zip(lsd)
        .map(|(&v, &e)| format_plain(v, e))
        .collect();
    let sci: Vec<String> = vals
        .iter()
        .zip(lsd)
        .map(|(&v, &e)| format_sci(v, e))
        .collect();
    let longest = |l: &[String]| l.iter().map(|s| s.len()).max().unwrap_or(0);
    if longest(&plain) <= (longest(&sci) + 1).max(5) {
        plain
    } else {
        sci
    }
}

/// Labels of decades 10^k: `0.01`…`1000` when all fit that range, else `1e-3`, `1`, `1e2`.
fn decade_labels(ks: &[i64]) -> Vec<String> {
    let plain = ks.iter().all(|k| (-2..=3).contains(k));
    ks.iter()
        .map(|&k| {
            if plain {
                if k >= 0 {
                    format!("1{}", "0".repeat(k as usize))
                } else {
                    format!("0.{}1", "0".repeat((-k - 1) as usize))
                }
            } else if k == 0 {
                "1".into()
            } else {
                format!("1e{k}")
            }
        })
        .collect()
}

const MANTISSAS_125: [f64; 3] = [1.0, 2.0, 5.0];
const MANTISSAS_ALL: [f64; 9] = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];

/// Tick generation for one axis of `len_px` pixels.
struct TickFitter<'a> {
    lo: f64,
    hi: f64,
    px_per_unit: f64,
    horizontal: bool,
    m: &'a Metrics,
}

impl TickFitter<'_> {
    /// True if labels at transformed positions `pos` keep clear of each other and are at
    /// least `min_px` apart.
    fn fits(&self, pos: &[f64], labels: &[String], min_px: f64) -> bool {
        (1..pos.len()).all(|i| {
            let d = (pos[i] - pos[i - 1]).abs() * self.px_per_unit;
            let need = if self.horizontal {
                (self.m.width(&labels[i - 1]) + self.m.width(&labels[i])) / 2.0 + self.m.digit * 1.5
            } else {
                self.m.line + 6.0
            };
            d >= need.max(min_px)
        })
    }

    /// 1-2-5 ticks in value space `[a, b]`, about `target_px` apart and never closer than
    /// `min_px`; `to_t` maps a value to transformed units.
    fn linear(
        &self,
        (a, b): (f64, f64),
        (min_px, target_px): (f64, f64),
        to_t: fn(f64) -> Option<f64>,
    ) -> Option<Ticks> {
        let len_px = ((self.hi - self.lo) * self.px_per_unit).max(1.0);
        let target_n = (len_px / target_px).max(1.0);
        let mut step = nice_at_least((b - a) * min_px / len_px);
        let mut best: Option<(f64, Ticks)> = None;
        for _ in 0..40 {
            if !(step.is_finite() && step > 0.0) {
                break;
            }
            let intervals = (b - a) / step;
            let k0 = (a / step - 1e-9).ceil();
            let k1 = (b / step + 1e-9).floor();
            if k1 - k0 > 400.0 || !(k0.is_finite() && k1.is_finite()) {
                step = next_nice(step);
                continue;
            }
            let mut vals = Vec::new();
            let mut pos = Vec::new();
            let mut k = k0;
            while k <= k1 {
                let v = k * step;
                if let Some(t) = to_t(v) {
                    vals.push(v);
                    pos.push(t);
                }
                k += 1.0;
            }
            let lsd = vec![step_exponent(step); vals.len()];
            let labels = format_values(&vals, &lsd);
            if vals.len() <= 1 || self.fits(&pos, &labels, min_px) {
                let score = (intervals / target_n).ln().abs();
                if best.as_ref().is_none_or(|(s, _)| score < *s) {
                    let ticks = Ticks {
                        major: pos.into_iter().zip(labels).collect(),
                        minor: Vec::new(),
                    };
                    best = Some((score, ticks));
                }
                if vals.len() <= 1 || intervals < target_n / 2.6 {
                    break;
                }
            }
            step = next_nice(step);
        }
        best.map(|(_, t)| t)
    }

    /// Ticks at `m`·10^k for the mantissas `set`, if at least `min_count` are in range and
    /// their labels fit.
    fn mantissa_ticks(&self, set: &[f64], min_count: usize) -> Option<Ticks> {
        let (lo, hi) = (self.lo, self.hi);
        let mut vals = Vec::new();
        let mut lsd = Vec::new();
        for k in (lo.floor() as i64 - 1)..=(hi.floor() as i64 + 1) {
            for &m in set {
                let t = k as f64 + m.log10();
                if t >= lo - 1e-9 && t <= hi + 1e-9 {
                    vals.push(m * 10f64.powi(k as i32));
                    lsd.push(k as i32);
                }
            }
        }
        let pos: Vec<f64> = vals.iter().map(|v| v.log10()).collect();
        let labels = format_values(&vals, &lsd);
        (vals.len() >= min_count && self.fits(&pos, &labels, 0.0)).then(|| Ticks {
            major: pos.into_iter().zip(labels).collect(),
            minor: Vec::new(),
        })
    }

    fn log(&self) -> Ticks {
        let (lo, hi) = (self.lo, self.hi);
        let k0 = (lo - 1e-9).ceil().max(-400.0) as i64;
        let k1 = (hi + 1e-9).floor().min(400.0) as i64;
        if k1 > k0 {
            let mut chosen: Option<(i64, Vec<i64>, Vec<String>)> = None;
            for stride in [1i64, 2, 3, 4, 5, 10, 20, 25, 50, 100, 200] {
                let ks: Vec<i64> = (k0..=k1).filter(|k| k.rem_euclid(stride) == 0).collect();
                if ks.is_empty() {
                    break;
                }
                let labels = decade_labels(&ks);
                let pos: Vec<f64> = ks.iter().map(|&k| k as f64).collect();
                let ok = self.fits(&pos, &labels, 0.0);
                chosen = Some((stride, ks, labels));
                if ok {
                    break;
                }
            }
            let Some((stride, ks, labels)) = chosen else {
                return Ticks::default();
            };
            let mut minor = Vec::new();
            if stride == 1 && self.px_per_unit >= 40.0 {
                for k in (lo.floor() as i64)..=k1 {
                    for m in 2..=9 {
                        let t = k as f64 + f64::from(m).log10();
                        if t > lo && t < hi {
                            minor.push(t);
                        }
                    }
                }
            } else if stride > 1 && self.px_per_unit >= 6.0 {
                minor.extend(
                    (k0..=k1)
                        .filter(|k| k.rem_euclid(stride) != 0)
                        .map(|k| k as f64),
                );
            }
            // Two decades or fewer in view: label 2 and 5 too, when they fit.
            if stride == 1 && ks.len() <= 2 {
                if let Some(mut t) = self.mantissa_ticks(&MANTISSAS_125, 3) {
                    let labelled: Vec<f64> = t.major.iter().map(|(p, _)| *p).collect();
                    minor.retain(|p| labelled.iter().all(|q| (p - q).abs() > 1e-9));
                    t.minor = minor;
                    return t;
                }
            }
            return Ticks {
                major: ks.iter().map(|&k| k as f64).zip(labels).collect(),
                minor,
            };
        }
        // Less than a decade: mantissa ticks, else linear ticks in value space.
        for set in [&MANTISSAS_125[..], &MANTISSAS_ALL[..]] {
            if let Some(t) = self.mantissa_ticks(set, 3) {
                return t;
            }
        }
        let to_t: fn(f64) -> Option<f64> = |v| (v > 0.0).then(|| v.log10());
        let (a, b) = (10f64.powf(lo), 10f64.powf(hi));
        self.linear((a, b), (30.0, 60.0), to_t).unwrap_or_default()
    }
}

fn make_ticks(scale: Scale, lo: f64, hi: f64, len_px: f64, horizontal: bool, m: &Metrics) -> Ticks {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0 && len_px.is_finite() && len_px > 1.0) {
        return Ticks::default();
    }
    let f = TickFitter {
        lo,
        hi,
        px_per_unit: len_px / span,
        horizontal,
        m,
    };
    match scale {
        Scale::Linear => {
            // Target spacing grows with the text: 90 px (x) and 60 px (y) at scale 2.
            let k = f64::from(m.scale.max(1)) / 2.0;
            let spacing = if horizontal {
                (45.0 * k, 90.0 * k)
            } else {
                (30.0 * k, 60.0 * k)
            };
            f.linear((lo, hi), spacing, Some).unwrap_or_default()
        }
        Scale::Log10 => f.log(),
    }
}

// ---------------------------------------------------------------------------------------------
// Panel layout
// ---------------------------------------------------------------------------------------------

/// A series mapped to pixels: runs of consecutive drawable points.
struct Mapped {
    runs: Vec<Vec<Pt>>,
    style: Style,
    color: Rgb,
    shape: Shape,
    label: String,
}

impl Mapped {
    fn has_line(&self) -> bool {
        matches!(
            self.style,
            Style::Line | Style::LineAndMarkers | Style::Dashed
        )
    }
    fn has_markers(&self) -> bool {
        matches!(self.style, Style::Markers | Style::LineAndMarkers)
    }
}

/// Maps every series to pixels. Colours follow the series index; marker shapes follow the
/// index among the series that have markers, so those get distinct shapes first (unless a
/// series sets its colour or marker).
fn map_series(panel: &Panel, xa: &Axis, ya: &Axis) -> Vec<Mapped> {
    let mut with_markers = 0;
    panel
        .series
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let shape = SHAPES[s.marker.unwrap_or(with_markers) % SHAPES.len()];
            if matches!(s.style, Style::Markers | Style::LineAndMarkers) {
                with_markers += 1;
            }
            let mut runs = Vec::new();
            let mut run: Vec<Pt> = Vec::new();
            for &(x, y) in &s.points {
                match (xa.px(x), ya.px(y)) {
                    (Some(px), Some(py)) => run.push((px, py)),
                    _ if !run.is_empty() => runs.push(std::mem::take(&mut run)),
                    _ => {}
                }
            }
            if !run.is_empty() {
                runs.push(run);
            }
            Mapped {
                runs,
                style: s.style,
                color: s.color.unwrap_or_else(|| palette_color(i)),
                shape,
                label: s.label.trim().to_string(),
            }
        })
        .collect()
}

/// Liang–Barsky: the part of segment `a`–`b` inside `r`.
fn clip_segment(a: Pt, b: Pt, r: &Rect) -> Option<(Pt, Pt)> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let mut t0: f64 = 0.0;
    let mut t1: f64 = 1.0;
    for (p, q) in [
        (-dx, a.0 - r.x0),
        (dx, r.x1 - a.0),
        (-dy, a.1 - r.y0),
        (dy, r.y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    if t0 > t1 || !(t0.is_finite() && t1.is_finite()) {
        return None;
    }
    Some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

/// Splits a polyline into the pieces inside `r`.
fn clip_polyline(run: &[Pt], r: &Rect) -> Vec<Vec<Pt>> {
    let mut out = Vec::new();
    let mut cur: Vec<Pt> = Vec::new();
    for w in run.windows(2) {
        match clip_segment(w[0], w[1], r) {
            Some((a, b)) => {
                let joined = cur
                    .last()
                    .is_some_and(|l| (l.0 - a.0).abs() < 1e-9 && (l.1 - a.1).abs() < 1e-9);
                if !joined {
                    if cur.len() > 1 {
                        out.push(std::mem::take(&mut cur));
                    }
                    cur.clear();
                    cur.push(a);
                }
                cur.push(b);
            }
            None => {
                if cur.len() > 1 {
                    out.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
    }
    if cur.len() > 1 {
        out.push(cur);
    }
    out
}

/// How much of the series data lies under `r` (markers inside plus line segments crossing).
fn occupancy(r: &Rect, mapped: &[Mapped], notes: &[Rect], opts: &RenderOptions) -> usize {
    let mut n = 0;
    for s in mapped {
        let with_markers = r.inflate(opts.marker_size / 2.0 + 2.0);
        let with_line = r.inflate(opts.line_width / 2.0 + 2.0);
        for run in &s.runs {
            if s.has_markers() {
                n += run.iter().filter(|p| with_markers.contains(**p)).count();
            }
            if s.has_line() {
                n += run
                    .windows(2)
                    .filter(|w| clip_segment(w[0], w[1], &with_line).is_some())
                    .count();
            }
        }
    }
    n + notes.iter().filter(|b| b.intersects(r)).count()
}

/// Places the x axis between `left` and at most `right_limit`: shrinks the plot so that the
/// last tick label stays inside the cell. Returns the right edge and the ticks.
fn fit_x_axis(
    panel: &Panel,
    range: (f64, f64),
    left: f64,
    right_limit: f64,
    m: &Metrics,
) -> (f64, Ticks) {
    let mut right = (right_limit - 4.0).max(left + 10.0);
    let mut ticks = make_ticks(panel.x_scale, range.0, range.1, right - left, true, m);
    for _ in 0..2 {
        let axis = Axis {
            scale: panel.x_scale,
            lo: range.0,
            hi: range.1,
            p0: left,
            p1: right,
        };
        let overhang = ticks
            .major
            .iter()
            .map(|(t, l)| axis.pos(*t) + m.width(l) / 2.0 - right_limit)
            .fold(0.0, f64::max);
        if overhang <= 0.5 {
            break;
        }
        right = (right - overhang.ceil()).max(left + 10.0);
        ticks = make_ticks(panel.x_scale, range.0, range.1, right - left, true, m);
    }
    (right.round(), ticks)
}

/// Candidate boxes for an annotation's text next to point `p`.
fn note_boxes(p: Pt, w: f64, m: &Metrics) -> [Rect; 6] {
    let (gap, h) = (6.0, m.cap);
    [
        Rect::new(p.0 + gap, p.1 - gap - h, w, h),
        Rect::new(p.0 + gap, p.1 + gap, w, h),
        Rect::new(p.0 - gap - w, p.1 - gap - h, w, h),
        Rect::new(p.0 - gap - w, p.1 + gap, w, h),
        Rect::new(p.0 - w / 2.0, p.1 - 2.0 * gap - h, w, h),
        Rect::new(p.0 - w / 2.0, p.1 + 2.0 * gap, w, h),
    ]
}

fn snap(v: f64) -> f64 {
    v.floor() + 0.5
}

/// The frame of `plot` with outward ticks (major ones labelled) on its bottom and left sides.
fn draw_frame_and_ticks(
    scene: &mut Scene,
    plot: &Rect,
    (xa, ya): (&Axis, &Axis),
    (xticks, yticks): (&Ticks, &Ticks),
    m: &Metrics,
) {
    let (fx0, fy0, fx1, fy1) = (plot.x0 + 0.5, plot.y0 + 0.5, plot.x1 - 0.5, plot.y1 - 0.5);
    scene.prims.push(Prim::Stroke {
        pts: vec![(fx0, fy0), (fx1, fy0), (fx1, fy1), (fx0, fy1)],
        closed: true,
        color: FRAME,
        width: 1.0,
        dash: None,
        clip: None,
    });
    for &t in &xticks.minor {
        let x = snap(xa.pos(t));
        scene.line(vec![(x, plot.y1), (x, plot.y1 + TICK * 0.6)], FRAME, 1.0);
    }
    for &t in &yticks.minor {
        let y = snap(ya.pos(t));
        scene.line(vec![(plot.x0 - TICK * 0.6, y), (plot.x0, y)], FRAME, 1.0);
    }
    for (t, label) in &xticks.major {
        let x = snap(xa.pos(*t));
        scene.line(vec![(x, plot.y1), (x, plot.y1 + TICK)], FRAME, 1.0);
        scene.text(m.label(x, plot.y1 + TICK + 4.0, label, Anchor::Middle));
    }
    for (t, label) in &yticks.major {
        let y = snap(ya.pos(*t));
        scene.line(vec![(plot.x0 - TICK, y), (plot.x0, y)], FRAME, 1.0);
        let top_of_label = (y - m.cap / 2.0).round();
        scene.text(m.label(plot.x0 - TICK - 4.0, top_of_label, label, Anchor::End));
    }
}

/// The title above `plot`, the x label under its tick labels and the y label rotated along
/// the left edge of `cell`; titles wider than the plot shift to stay inside `cell`.
fn draw_titles(scene: &mut Scene, cell: &Rect, plot: &Rect, m: &Metrics, texts: [&str; 3]) {
    let [title, x_label, y_label] = texts;
    // Centred over the plot, but shifted to stay inside the cell when wider than the plot.
    let centre = |w: f64| {
        let mid = (plot.x0 + plot.x1) / 2.0;
        let (lo, hi) = (cell.x0 + PAD + w / 2.0, cell.x1 - PAD - w / 2.0);
        if lo <= hi {
            mid.clamp(lo, hi).round()
        } else {
            ((cell.x0 + cell.x1) / 2.0).round()
        }
    };
    let title_x = centre(text_width(title, m.scale, true));
    scene.text(Text {
        bold: true,
        ..m.label(title_x, cell.y0 + PAD, title, Anchor::Middle)
    });
    let xlabel_top = plot.y1 + TICK + 4.0 + m.line + 6.0;
    let xlabel_x = centre(m.width(x_label));
    scene.text(m.label(xlabel_x, xlabel_top, x_label, Anchor::Middle));
    scene.text(Text {
        vertical: true,
        ..m.label(
            cell.x0 + PAD,
            ((plot.y0 + plot.y1) / 2.0).round(),
            y_label,
            Anchor::Middle,
        )
    });
}

/// Top edge of a plot in `cell`, under its title (if any).
fn plot_top(cell: &Rect, has_title: bool, m: &Metrics) -> f64 {
    (cell.y0
        + PAD
        + if has_title {
            m.line + 8.0
        } else {
            m.cap / 2.0 + 4.0
        })
    .round()
}

/// Room under a plot for the x tick labels and the x label (if any).
fn plot_bottom_space(has_x_label: bool, m: &Metrics) -> f64 {
    TICK + 4.0 + m.line + if has_x_label { m.line + 6.0 } else { 0.0 }
}

/// Left edge of a plot in `cell`: room for the y label (if any) and the y tick labels.
fn plot_left(cell: &Rect, yticks: &Ticks, has_y_label: bool, m: &Metrics) -> f64 {
    let ytick_w = yticks
        .major
        .iter()
        .map(|(_, l)| m.width(l))
        .fold(0.0, f64::max);
    let ylabel_w = if has_y_label { m.line + 8.0 } else { 0.0 };
    (cell.x0 + PAD + ylabel_w + ytick_w + 4.0 + TICK).round()
}

/// Lays out and draws one panel in `cell`: grid, data, frame and ticks, titles, annotations,
/// legend (on top of everything).
fn layout_panel(scene: &mut Scene, panel: &Panel, cell: Rect, opts: &RenderOptions) {
    let m = Metrics::new(opts.text_scale);
    let l = PanelLayout::new(panel, &cell, opts, &m);
    draw_grid(scene, &l);
    draw_series(scene, &l, opts);
    draw_frame_and_ticks(scene, &l.plot, (&l.xa, &l.ya), (&l.xticks, &l.yticks), &m);
    draw_titles(
        scene,
        &cell,
        &l.plot,
        &m,
        [&panel.title, &panel.x_label, &panel.y_label],
    );
    draw_annotations(scene, panel, &l, &m, opts);
    draw_legend(scene, &l, &m, opts);
}

/// A panel fitted into its cell: the plot area, its axes and ticks, the series in pixels,
/// and the legend's box (if any) with the series it lists.
struct PanelLayout {
    plot: Rect,
    xa: Axis,
    ya: Axis,
    xticks: Ticks,
    yticks: Ticks,
    mapped: Vec<Mapped>,
    legend: Option<Rect>,
    /// Indices of the labelled series, in legend order.
    entries: Vec<usize>,
}

impl PanelLayout {
    fn new(panel: &Panel, cell: &Rect, opts: &RenderOptions, m: &Metrics) -> Self {
        let xr = axis_range(panel, false);
        let yr = axis_range(panel, true);
        let has = |s: &str| !s.trim().is_empty();

        // Vertical extent first: it fixes the y ticks, whose labels fix the left margin.
        let top = plot_top(cell, has(&panel.title), m);
        let bottom = (cell.y1 - PAD - plot_bottom_space(has(&panel.x_label), m))
            .round()
            .max(top + 10.0);
        let yticks = make_ticks(panel.y_scale, yr.0, yr.1, bottom - top, false, m);
        let left = plot_left(cell, &yticks, has(&panel.y_label), m);

        let entries: Vec<usize> = (0..panel.series.len())
            .filter(|&i| !panel.series[i].label.trim().is_empty())
            .collect();
        let (mut right, mut xticks) = fit_x_axis(panel, xr, left, cell.x1 - PAD, m);
        let axes = |right: f64| {
            (
                Axis {
                    scale: panel.x_scale,
                    lo: xr.0,
                    hi: xr.1,
                    p0: left,
                    p1: right,
                },
                Axis {
                    scale: panel.y_scale,
                    lo: yr.0,
                    hi: yr.1,
                    p0: bottom,
                    p1: top,
                },
            )
        };
        let (mut xa, mut ya) = axes(right);
        let mut mapped = map_series(panel, &xa, &ya);

        // Legend: the emptiest inside corner, else outside on the right.
        let mut legend: Option<Rect> = None;
        if !entries.is_empty() {
            let (lw, lh) = legend_size(panel, &entries, m);
            let plot = Rect {
                x0: left,
                y0: top,
                x1: right,
                y1: bottom,
            };
            let notes = annotation_boxes(panel, &xa, &ya, m);
            legend = inside_legend_corner(&plot, (lw, lh), &mapped, &notes, opts);
            if legend.is_none() {
                let x0 = (cell.x1 - PAD - lw).round();
                (right, xticks) = fit_x_axis(panel, xr, left, x0 - 12.0, m);
                (xa, ya) = axes(right);
                mapped = map_series(panel, &xa, &ya);
                legend = Some(Rect::new(x0, top, lw, lh));
            }
        }
        PanelLayout {
            plot: Rect {
                x0: left,
                y0: top,
                x1: right,
                y1: bottom,
            },
            xa,
            ya,
            xticks,
            yticks,
            mapped,
            legend,
            entries,
        }
    }
}

/// Height of one legend row.
fn legend_row_height(m: &Metrics) -> f64 {
    m.line + 4.0
}

/// Width and height of the legend listing the series `entries` of `panel`.
fn legend_size(panel: &Panel, entries: &[usize], m: &Metrics) -> (f64, f64) {
    let label_w = entries
        .iter()
        .map(|&i| m.width(panel.series[i].label.trim()))
        .fold(0.0, f64::max);
    (
        (8.0 + SWATCH + 8.0 + label_w + 10.0).round(),
        (entries.len() as f64 * legend_row_height(m) + 10.0).round(),
    )
}

/// The first candidate box of each annotation's text (what a legend should not cover).
fn annotation_boxes(panel: &Panel, xa: &Axis, ya: &Axis, m: &Metrics) -> Vec<Rect> {
    panel
        .annotations
        .iter()
        .filter_map(|(x, y, t)| {
            let p = (xa.px(*x)?, ya.px(*y)?);
            Some(note_boxes(p, m.width(t), m)[0])
        })
        .collect()
}

/// The emptiest inside corner of `plot` for a legend of `size`, if it covers no data and no
/// note and the legend fits inside.
fn inside_legend_corner(
    plot: &Rect,
    (lw, lh): (f64, f64),
    mapped: &[Mapped],
    notes: &[Rect],
    opts: &RenderOptions,
) -> Option<Rect> {
    let inset = 8.0;
    let corners = [
        Rect::new(plot.x1 - inset - lw, plot.y0 + inset, lw, lh),
        Rect::new(plot.x0 + inset, plot.y0 + inset, lw, lh),
        Rect::new(plot.x1 - inset - lw, plot.y1 - inset - lh, lw, lh),
        Rect::new(plot.x0 + inset, plot.y1 - inset - lh, lw, lh),
    ];
    let fits_inside = lw + 2.0 * inset < plot.w() * 0.6 && lh + 2.0 * inset < plot.h();
    let best = corners
        .iter()
        .map(|c| (occupancy(c, mapped, notes, opts), *c))
        .min_by_key(|(n, _)| *n);
    match best {
        Some((0, c)) if fits_inside => Some(c),
        _ => None,
    }
}

/// The minor, then the major grid lines.
fn draw_grid(scene: &mut Scene, l: &PanelLayout) {
    let plot = &l.plot;
    for &t in &l.yticks.minor {
        let y = snap(l.ya.pos(t));
        scene.line(vec![(plot.x0, y), (plot.x1, y)], GRID_MINOR, 1.0);
    }
    for &t in &l.xticks.minor {
        let x = snap(l.xa.pos(t));
        scene.line(vec![(x, plot.y0), (x, plot.y1)], GRID_MINOR, 1.0);
    }
    for (t, _) in &l.yticks.major {
        let y = snap(l.ya.pos(*t));
        scene.line(vec![(plot.x0, y), (plot.x1, y)], GRID, 1.0);
    }
    for (t, _) in &l.xticks.major {
        let x = snap(l.xa.pos(*t));
        scene.line(vec![(x, plot.y0), (x, plot.y1)], GRID, 1.0);
    }
}

/// The series' lines and markers, clipped to the plot area.
fn draw_series(scene: &mut Scene, l: &PanelLayout, opts: &RenderOptions) {
    let plot = l.plot;
    scene.clips.push(plot);
    let clip = Some(scene.clips.len() - 1);
    let lw = opts.line_width;
    for s in &l.mapped {
        if s.has_line() {
            let dash = (s.style == Style::Dashed).then(|| dash_pattern(lw));
            for run in &s.runs {
                for pts in clip_polyline(run, &plot.inflate(lw + 2.0)) {
                    scene.prims.push(Prim::Stroke {
                        pts,
                        closed: false,
                        color: s.color,
                        width: lw,
                        dash,
                        clip,
                    });
                }
            }
        }
        if s.has_markers() {
            let size = if s.style == Style::LineAndMarkers {
                opts.marker_size * 0.9
            } else {
                opts.marker_size
            };
            let near = plot.inflate(size);
            for &at in s.runs.iter().flatten() {
                if near.contains(at) {
                    scene.prims.push(Prim::Marker {
                        at,
                        shape: s.shape,
                        size,
                        color: s.color,
                        clip,
                    });
                }
            }
        }
    }
}

/// Each annotation at the candidate position that collides least (with the legend, earlier
/// notes, the plot's edges and the data).
fn draw_annotations(
    scene: &mut Scene,
    panel: &Panel,
    l: &PanelLayout,
    m: &Metrics,
    opts: &RenderOptions,
) {
    let plot = &l.plot;
    let mut taken: Vec<Rect> = l.legend.iter().copied().collect();
    for (x, y, note) in &panel.annotations {
        let (Some(px), Some(py)) = (l.xa.px(*x), l.ya.px(*y)) else {
            continue;
        };
        if !plot.contains((px, py)) || note.trim().is_empty() {
            continue;
        }
        let w = m.width(note);
        let mut best: Option<(usize, Rect)> = None;
        for (k, b) in note_boxes((px, py), w, m).into_iter().enumerate() {
            let b_pad = b.inflate(2.0);
            let mut cost = k;
            if !plot.inflate(-2.0).contains_rect(&b) {
                cost += 10_000;
            }
            cost += 1000 * taken.iter().filter(|t| t.intersects(&b_pad)).count();
            cost += 20 * occupancy(&b, &l.mapped, &[], opts);
            if best.is_none_or(|(c, _)| cost < c) {
                best = Some((cost, b));
            }
        }
        if let Some((_, b)) = best {
            taken.push(b);
            scene.text(Text {
                color: NOTE,
                halo: true,
                ..m.label(b.x0.round(), b.y0.round(), note, Anchor::Start)
            });
        }
    }
}

/// The legend (if any): a framed white box with a swatch and the label of each entry.
fn draw_legend(scene: &mut Scene, l: &PanelLayout, m: &Metrics, opts: &RenderOptions) {
    let Some(r) = l.legend else {
        return;
    };
    let lw = opts.line_width;
    let row_h = legend_row_height(m);
    scene.prims.push(Prim::Fill {
        rect: r,
        color: WHITE,
    });
    scene.prims.push(Prim::Stroke {
        pts: vec![
            (r.x0 + 0.5, r.y0 + 0.5),
            (r.x1 - 0.5, r.y0 + 0.5),
            (r.x1 - 0.5, r.y1 - 0.5),
            (r.x0 + 0.5, r.y1 - 0.5),
        ],
        closed: true,
        color: LEGEND_EDGE,
        width: 1.0,
        dash: None,
        clip: None,
    });
    for (row, &i) in l.entries.iter().enumerate() {
        let s = &l.mapped[i];
        let cy = (r.y0 + 5.0 + row_h * (row as f64 + 0.5)).round();
        let (sx0, sx1) = (r.x0 + 8.0, r.x0 + 8.0 + SWATCH);
        if s.has_line() {
            scene.prims.push(Prim::Stroke {
                pts: vec![(sx0, cy), (sx1, cy)],
                closed: false,
                color: s.color,
                width: lw,
                dash: (s.style == Style::Dashed).then(|| dash_pattern(lw)),
                clip: None,
            });
        }
        if s.has_markers() {
            scene.prims.push(Prim::Marker {
                at: ((sx0 + sx1) / 2.0, cy),
                shape: s.shape,
                size: opts.marker_size,
                color: s.color,
                clip: None,
            });
        }
        let text_top = (cy - m.cap / 2.0).round();
        scene.text(m.label(sx1 + 8.0, text_top, &s.label, Anchor::Start));
    }
}

/// Dash and gap lengths for a dashed line of width `w` (drawn with round caps).
fn dash_pattern(w: f64) -> (f64, f64) {
    (4.0 * w + 2.0, 3.0 * w + 2.0)
}

// ---------------------------------------------------------------------------------------------
// Bitmap font: 5 columns × 9 rows (7 above the baseline, 2 descender rows), ASCII 32..=126.
// Each row is a 5-bit value, bit 4 = leftmost column.
// ---------------------------------------------------------------------------------------------

const GLYPH_W: usize = 5;
const GLYPH_H: usize = 9;
const CAP_H: usize = 7;

#[rustfmt::skip]
static FONT: [[u8; GLYPH_H]; 95] = [
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00], // ' '
    [0x04, 0x04, 0x04, 0x04, 0x04, 0x00, 0x04, 0x00, 0x00], // '!'
    [0x0A, 0x0A, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00], // '"'
    [0x0A, 0x0A, 0x1F, 0x0A, 0x1F, 0x0A, 0x0A, 0x00, 0x00], // '#'
    [0x04, 0x0F, 0x14, 0x0E, 0x05, 0x1E, 0x04, 0x00, 0x00], // '$'
    [0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03, 0x00, 0x00], // '%'
    [0x0C, 0x12, 0x14, 0x08, 0x15, 0x12, 0x0D, 0x00, 0x00], // '&'
    [0x04, 0x04, 0x08, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00], // '\''
    [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02, 0x00, 0x00], // '('
    [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08, 0x00, 0x00], // ')'
    [0x00, 0x04, 0x15, 0x0E, 0x15, 0x04, 0x00, 0x00, 0x00], // '*'
    [0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00, 0x00, 0x00], // '+'
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x04, 0x08, 0x00], // ','
    [0x00, 0x00, 0x00, 0x0E, 0x00, 0x00, 0x00, 0x00, 0x00], // '-'
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C, 0x00, 0x00], // '.'
    [0x01, 0x02, 0x02, 0x04, 0x08, 0x08, 0x10, 0x00, 0x00], // '/'
    [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E, 0x00, 0x00], // '0'
    [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E, 0x00, 0x00], // '1'
    [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F, 0x00, 0x00], // '2'
    [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E, 0x00, 0x00], // '3'
    [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02, 0x00, 0x00], // '4'
    [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E, 0x00, 0x00], // '5'
    [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E, 0x00, 0x00], // '6'
    [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08, 0x00, 0x00], // '7'
    [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E, 0x00, 0x00], // '8'
    [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C, 0x00, 0x00], // '9'
    [0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00, 0x00, 0x00], // ':'
    [0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x04, 0x08, 0x00], // ';'
    [0x02, 0x04, 0x08, 0x10, 0x08, 0x04, 0x02, 0x00, 0x00], // '<'
    [0x00, 0x00, 0x1F, 0x00, 0x1F, 0x00, 0x00, 0x00, 0x00], // '='
    [0x08, 0x04, 0x02, 0x01, 0x02, 0x04, 0x08, 0x00, 0x00], // '>'
    [0x0E, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04, 0x00, 0x00], // '?'
    [0x0E, 0x11, 0x01, 0x0D, 0x15, 0x15, 0x0E, 0x00, 0x00], // '@'
    [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11, 0x00, 0x00], // 'A'
    [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E, 0x00, 0x00], // 'B'
    [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E, 0x00, 0x00], // 'C'
    [0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C, 0x00, 0x00], // 'D'
    [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F, 0x00, 0x00], // 'E'
    [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10, 0x00, 0x00], // 'F'
    [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F, 0x00, 0x00], // 'G'
    [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11, 0x00, 0x00], // 'H'
    [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E, 0x00, 0x00], // 'I'
    [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C, 0x00, 0x00], // 'J'
    [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11, 0x00, 0x00], // 'K'
    [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F, 0x00, 0x00], // 'L'
    [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11, 0x00, 0x00], // 'M'
    [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11, 0x00, 0x00], // 'N'
    [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E, 0x00, 0x00], // 'O'
    [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10, 0x00, 0x00], // 'P'
    [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D, 0x00, 0x00], // 'Q'
    [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11, 0x00, 0x00], // 'R'
    [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E, 0x00, 0x00], // 'S'
    [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04, 0x00, 0x00], // 'T'
    [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E, 0x00, 0x00], // 'U'
    [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04, 0x00, 0x00], // 'V'
    [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A, 0x00, 0x00], // 'W'
    [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11, 0x00, 0x00], // 'X'
    [0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04, 0x00, 0x00], // 'Y'
    [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F, 0x00, 0x00], // 'Z'
    [0x0E, 0x08, 0x08, 0x08, 0x08, 0x08, 0x0E, 0x00, 0x00], // '['
    [0x10, 0x08, 0x08, 0x04, 0x02, 0x02, 0x01, 0x00, 0x00], // '\\'
    [0x0E, 0x02, 0x02, 0x02, 0x02, 0x02, 0x0E, 0x00, 0x00], // ']'
    [0x04, 0x0A, 0x11, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00], // '^'
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1F, 0x00], // '_'
    [0x08, 0x04, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00], // '`'
    [0x00, 0x00, 0x0E, 0x01, 0x0F, 0x11, 0x0F, 0x00, 0x00], // 'a'
    [0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x1E, 0x00, 0x00], // 'b'
    [0x00, 0x00, 0x0E, 0x10, 0x10, 0x11, 0x0E, 0x00, 0x00], // 'c'
    [0x01, 0x01, 0x0D, 0x13, 0x11, 0x11, 0x0F, 0x00, 0x00], // 'd'
    [0x00, 0x00, 0x0E, 0x11, 0x1F, 0x10, 0x0E, 0x00, 0x00], // 'e'
    [0x06, 0x09, 0x08, 0x1C, 0x08, 0x08, 0x08, 0x00, 0x00], // 'f'
    [0x00, 0x00, 0x0F, 0x11, 0x11, 0x11, 0x0F, 0x01, 0x0E], // 'g'
    [0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x11, 0x00, 0x00], // 'h'
    [0x04, 0x00, 0x0C, 0x04, 0x04, 0x04, 0x0E, 0x00, 0x00], // 'i'
    [0x02, 0x00, 0x06, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C], // 'j'
    [0x10, 0x10, 0x12, 0x14, 0x18, 0x14, 0x12, 0x00, 0x00], // 'k'
    [0x0C, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E, 0x00, 0x00], // 'l'
    [0x00, 0x00, 0x1A, 0x15, 0x15, 0x15, 0x15, 0x00, 0x00], // 'm'
    [0x00, 0x00, 0x16, 0x19, 0x11, 0x11, 0x11, 0x00, 0x00], // 'n'
    [0x00, 0x00, 0x0E, 0x11, 0x11, 0x11, 0x0E, 0x00, 0x00], // 'o'
    [0x00, 0x00, 0x1E, 0x11, 0x11, 0x11, 0x1E, 0x10, 0x10], // 'p'
    [0x00, 0x00, 0x0F, 0x11, 0x11, 0x11, 0x0F, 0x01, 0x01], // 'q'
    [0x00, 0x00, 0x16, 0x19, 0x10, 0x10, 0x10, 0x00, 0x00], // 'r'
    [0x00, 0x00, 0x0F, 0x10, 0x0E, 0x01, 0x1E, 0x00, 0x00], // 's'
    [0x08, 0x08, 0x1C, 0x08, 0x08, 0x09, 0x06, 0x00, 0x00], // 't'
    [0x00, 0x00, 0x11, 0x11, 0x11, 0x13, 0x0D, 0x00, 0x00], // 'u'
    [0x00, 0x00, 0x11, 0x11, 0x11, 0x0A, 0x04, 0x00, 0x00], // 'v'
    [0x00, 0x00, 0x11, 0x11, 0x15, 0x15, 0x0A, 0x00, 0x00], // 'w'
    [0x00, 0x00, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x00, 0x00], // 'x'
    [0x00, 0x00, 0x11, 0x11, 0x11, 0x11, 0x0F, 0x01, 0x0E], // 'y'
    [0x00, 0x00, 0x1F, 0x02, 0x04, 0x08, 0x1F, 0x00, 0x00], // 'z'
    [0x02, 0x04, 0x04, 0x08, 0x04, 0x04, 0x02, 0x00, 0x00], // '{'
    [0x04, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04, 0x00], // '|'
    [0x08, 0x04, 0x04, 0x02, 0x04, 0x04, 0x08, 0x00, 0x00], // '}'
    [0x00, 0x00, 0x00, 0x08, 0x15, 0x02, 0x00, 0x00, 0x00], // '~'
];

fn glyph(c: char) -> &'static [u8; GLYPH_H] {
    let i = u32::from(c);
    let idx = if (32..127).contains(&i) {
        i - 32
    } else {
        u32::from('?') - 32
    };
    &FONT[idx as usize]
}

/// First inked column and width in columns (digits keep full width, space is 3 wide).
fn glyph_columns(c: char) -> (usize, usize) {
    if c.is_ascii_digit() {
        return (0, GLYPH_W);
    }
    let bits = glyph(c).iter().fold(0u8, |a, r| a | r);
    if bits == 0 {
        return (0, 3);
    }
    let first = (0..GLYPH_W)
        .find(|col| bits >> (GLYPH_W - 1 - col) & 1 == 1)
        .unwrap_or(0);
    let last = (0..GLYPH_W)
        .rev()
        .find(|col| bits >> (GLYPH_W - 1 - col) & 1 == 1)
        .unwrap_or(GLYPH_W - 1);
    (first, last + 1 - first)
}

/// Width in pixels of `text` drawn with the bitmap font.
fn text_width(text: &str, scale: u32, bold: bool) -> f64 {
    let cols: usize = text.chars().map(|c| glyph_columns(c).1 + 1).sum();
    (cols.saturating_sub(1) as f64) * f64::from(scale) + if bold { 1.0 } else { 0.0 }
}

// ---------------------------------------------------------------------------------------------
// Grid charts (a table of coloured cells)
// ---------------------------------------------------------------------------------------------

/// One cell of a [`GridChart`]: its fill colour and a short text drawn in its middle.
#[derive(Clone, Debug, PartialEq)]
pub struct GridCell {
    /// Fill colour (pick light colours: the text is dark).
    pub color: [u8; 3],
    /// Text in the middle of the cell (may be empty).
    pub text: String,
}

/// A table of coloured cells, one column per x label and one row per y label (first row on
/// top), with the x label and the column labels above, the y label heading the row labels on
/// the left, and a colour legend below: e.g. the outcome of every run of a parameter sweep.
///
/// Every column is as wide as the widest column label or cell text (at least
/// [`GRID_MIN_CELL_W`]); the image grows with the table and is refused
/// ([`ChartError::Size`]) beyond [`MAX_SIDE_PX`] on a side.
#[derive(Clone, Debug, Default)]
pub struct GridChart {
    /// Title above the table (may be empty).
    pub title: String,
    /// What the columns are, drawn above the column labels (may be empty).
    pub x_label: String,
    /// What the rows are, drawn in bold above the row labels (may be empty).
    pub y_label: String,
    /// Column labels, left to right.
    pub columns: Vec<String>,
    /// Row labels, top to bottom.
    pub rows: Vec<String>,
    /// Cells row by row, `rows.len() × columns.len()`; a missing cell is left blank and extra
    /// cells are ignored.
    pub cells: Vec<GridCell>,
    /// Legend entries (text, colour), drawn one per line under the table.
    pub legend: Vec<(String, [u8; 3])>,
}

/// Smallest column width of a [`GridChart`] [px].
pub const GRID_MIN_CELL_W: f64 = 96.0;
/// Padding between a cell's text and its edges [px].
const GRID_CELL_PAD: f64 = 10.0;
/// White gap between neighbouring cells [px].
const GRID_GAP: f64 = 2.0;
/// Side of a legend swatch, in text line heights.
const GRID_SWATCH_LINES: f64 = 1.0;

impl GridChart {
    /// Writes `stem.png` and `stem.svg` (stem has no extension); returns both paths.
    pub fn write_png_and_svg(&self, stem: &Path) -> Result<(PathBuf, PathBuf), ChartError> {
        write_scene_pair(self.scene(), stem)
    }

    /// Lays the table out; `Err((width, height))` if the image size is unusable.
    fn scene(&self) -> Result<Scene, (u64, u64)> {
        let m = Metrics::new(RenderOptions::default().text_scale);
        let title_m = Metrics::new(m.scale + 1);
        let has = |s: &str| !s.trim().is_empty();
        let cell_h = (m.line + 2.0 * GRID_CELL_PAD).round();
        let widest = |texts: &mut dyn Iterator<Item = &str>| {
            texts.map(|t| m.width(t.trim())).fold(0.0, f64::max)
        };
        let cell_w = (widest(
            &mut self
                .columns
                .iter()
                .map(String::as_str)
                .chain(self.cells.iter().map(|c| c.text.as_str())),
        ) + 2.0 * GRID_CELL_PAD)
            .max(GRID_MIN_CELL_W)
            .round();
        // The y label heads the row-label column, level with the column labels.
        let row_label_w = widest(
            &mut self
                .rows
                .iter()
                .map(String::as_str)
                .chain(std::iter::once(self.y_label.as_str())),
        );
        let left = (PAD + row_label_w + GRID_CELL_PAD).round();
        let mut top = PAD;
        let title_y = top;
        if has(&self.title) {
            top += title_m.line + 8.0;
        }
        let x_label_y = top;
        if has(&self.x_label) {
            top += m.line + 6.0;
        }
        let column_label_y = top;
        top = (top + m.line + 6.0).round();
        let (n_cols, n_rows) = (self.columns.len(), self.rows.len());
        let grid = Rect::new(left, top, n_cols as f64 * cell_w, n_rows as f64 * cell_h);
        let swatch = (GRID_SWATCH_LINES * m.line).round();
        let row_h = m.line + 6.0;
        let legend_top = grid.y1 + 2.0 * GRID_CELL_PAD;
        let legend_w = self
            .legend
            .iter()
            .map(|(t, _)| swatch + 8.0 + m.width(t.trim()))
            .fold(0.0, f64::max);
        let width = (grid.x1.max(PAD + legend_w)).max(if has(&self.title) {
            2.0 * PAD + title_m.width(self.title.trim())
        } else {
            0.0
        }) + PAD;
        let height = legend_top + self.legend.len() as f64 * row_h + PAD;
        let mut scene = Scene::new(width.ceil() as u64, height.ceil() as u64)?;
        if has(&self.title) {
            scene.text(Text {
                bold: true,
                ..title_m.label(width / 2.0, title_y, self.title.trim(), Anchor::Middle)
            });
        }
        let grid_mid_x = (grid.x0 + grid.x1) / 2.0;
        scene.text(Text {
            bold: true,
            ..m.label(grid_mid_x, x_label_y, self.x_label.trim(), Anchor::Middle)
        });
        for (c, label) in self.columns.iter().enumerate() {
            let x = grid.x0 + (c as f64 + 0.5) * cell_w;
            scene.text(m.label(x, column_label_y, label.trim(), Anchor::Middle));
        }
        for (r, label) in self.rows.iter().enumerate() {
            let y = grid.y0 + (r as f64 + 0.5) * cell_h - m.cap / 2.0;
            scene.text(m.label(grid.x0 - GRID_CELL_PAD, y, label.trim(), Anchor::End));
        }
        scene.text(Text {
            bold: true,
            ..m.label(
                grid.x0 - GRID_CELL_PAD,
                column_label_y,
                self.y_label.trim(),
                Anchor::End,
            )
        });
        for (k, cell) in self.cells.iter().take(n_cols * n_rows).enumerate() {
            let (r, c) = (k / n_cols.max(1), k % n_cols.max(1));
            let rect = Rect::new(
                grid.x0 + c as f64 * cell_w,
                grid.y0 + r as f64 * cell_h,
                cell_w,
                cell_h,
            )
            .inflate(-GRID_GAP / 2.0);
            scene.prims.push(Prim::Fill {
                rect,
                color: cell.color,
            });
            let (cx, cy) = ((rect.x0 + rect.x1) / 2.0, (rect.y0 + rect.y1) / 2.0);
            scene.text(m.label(cx, cy - m.cap / 2.0, cell.text.trim(), Anchor::Middle));
        }
        for (k, (text, color)) in self.legend.iter().enumerate() {
            let y = legend_top + k as f64 * row_h;
            scene.prims.push(Prim::Fill {
                rect: Rect::new(PAD, y, swatch, swatch),
                color: *color,
            });
            let ty = y + (swatch - m.cap) / 2.0;
            scene.text(m.label(PAD + swatch + 8.0, ty, text.trim(), Anchor::Start));
        }
        Ok(scene)
    }
}

// ---------------------------------------------------------------------------------------------
// PNG back end
// ---------------------------------------------------------------------------------------------

struct Canvas {
    w: usize,
    h: usize,
    rgb: Vec<u8>,
    /// Per-pixel coverage of the stroke being drawn (so overlapping pieces blend once).
    mask: Vec<f32>,
}

/// Pixel index range `[floor(lo), ceil(hi))` clamped to `[min, max)`.
fn span(lo: f64, hi: f64, min: usize, max: usize) -> (usize, usize) {
    let clamp = |v: f64| {
        if v.is_nan() {
            min
        } else {
            (v.max(min as f64).min(max as f64)) as usize
        }
    };
    (clamp(lo.floor()), clamp(hi.ceil()))
}

impl Canvas {
    fn new(w: usize, h: usize) -> Canvas {
        Canvas {
            w,
            h,
            rgb: vec![0xFF; w * h * 3],
            mask: vec![0.0; w * h],
        }
    }

    fn blend(&mut self, idx: usize, c: Rgb, a: f32) {
        let a = a.clamp(0.0, 1.0);
        if let Some(px) = self.rgb.get_mut(idx * 3..idx * 3 + 3) {
            for (d, s) in px.iter_mut().zip(c) {
                let v = f32::from(*d) + (f32::from(s) - f32::from(*d)) * a;
                *d = v.round().clamp(0.0, 255.0) as u8;
            }
        }
    }

    fn put(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            let idx = y as usize * self.w + x as usize;
            self.rgb[idx * 3..idx * 3 + 3].copy_from_slice(&c);
        }
    }

    /// Pixel bounds `(x0, x1, y0, y1)` of the image, or of `clip` within it.
    fn bounds(&self, clip: Option<Rect>) -> (usize, usize, usize, usize) {
        match clip {
            None => (0, self.w, 0, self.h),
            Some(r) => {
                let (x0, x1) = span(r.x0, r.x1, 0, self.w);
                let (y0, y1) = span(r.y0, r.y1, 0, self.h);
                (x0, x1, y0, y1)
            }
        }
    }

    fn fill(&mut self, r: Rect, c: Rgb) {
        let (x0, x1) = span(r.x0, r.x1, 0, self.w);
        let (y0, y1) = span(r.y0, r.y1, 0, self.h);
        for y in y0..y1 {
            let cy = (r.y1.min(y as f64 + 1.0) - r.y0.max(y as f64)).clamp(0.0, 1.0);
            for x in x0..x1 {
                let cx = (r.x1.min(x as f64 + 1.0) - r.x0.max(x as f64)).clamp(0.0, 1.0);
                self.blend(y * self.w + x, c, (cx * cy) as f32);
            }
        }
    }

    /// Anti-aliased round-capped polyline: coverage of each pixel centre by the stroke.
    fn stroke(
        &mut self,
        pts: &[Pt],
        closed: bool,
        style: (Rgb, f64, Option<(f64, f64)>),
        clip: Option<Rect>,
    ) {
        let (color, width, dash) = style;
        if !(width.is_finite() && width > 0.0) || pts.is_empty() {
            return;
        }
        let mut segs: Vec<(Pt, Pt)> = pts.windows(2).map(|w| (w[0], w[1])).collect();
        if pts.len() == 1 {
            segs.push((pts[0], pts[0]));
        }
        if closed && pts.len() > 2 {
            segs.push((pts[pts.len() - 1], pts[0]));
        }
        if let Some((on, off)) = dash {
            segs = dash_segments(&segs, on, off);
        }
        let hw = width.max(1.0) / 2.0;
        let alpha = width.min(1.0) as f32;
        let (bx0, bx1, by0, by1) = self.bounds(clip);
        let mut touched = (usize::MAX, 0usize, usize::MAX, 0usize);
        for (a, b) in segs {
            if !(a.0.is_finite() && a.1.is_finite() && b.0.is_finite() && b.1.is_finite()) {
                continue;
            }
            let (x0, x1) = span(a.0.min(b.0) - hw - 1.0, a.0.max(b.0) + hw + 1.0, bx0, bx1);
            let (y0, y1) = span(a.1.min(b.1) - hw - 1.0, a.1.max(b.1) + hw + 1.0, by0, by1);
            if x0 >= x1 || y0 >= y1 {
                continue;
            }
            touched = (
                touched.0.min(x0),
                touched.1.max(x1),
                touched.2.min(y0),
                touched.3.max(y1),
            );
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let len2 = dx * dx + dy * dy;
            for y in y0..y1 {
                let py = y as f64 + 0.5;
                for x in x0..x1 {
                    let px = x as f64 + 0.5;
                    let t = if len2 > 0.0 {
                        (((px - a.0) * dx + (py - a.1) * dy) / len2).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let d = (a.0 + t * dx - px).hypot(a.1 + t * dy - py);
                    let cov = (hw + 0.5 - d).clamp(0.0, 1.0) as f32;
                    let i = y * self.w + x;
                    if cov > self.mask[i] {
                        self.mask[i] = cov;
                    }
                }
            }
        }
        for y in touched.2..touched.3 {
            for x in touched.0..touched.1 {
                let i = y * self.w + x;
                let cov = self.mask[i];
                if cov > 0.0 {
                    self.mask[i] = 0.0;
                    self.blend(i, color, cov * alpha);
                }
            }
        }
    }

    /// Filled marker with a thin white rim, anti-aliased from its signed distance.
    fn marker(&mut self, at: Pt, shape: Shape, size: f64, color: Rgb, clip: Option<Rect>) {
        let r = size / 2.0;
        let (bx0, bx1, by0, by1) = self.bounds(clip);
        let (x0, x1) = span(at.0 - 2.0 * r - 2.0, at.0 + 2.0 * r + 2.0, bx0, bx1);
        let (y0, y1) = span(at.1 - 2.0 * r - 2.0, at.1 + 2.0 * r + 2.0, by0, by1);
        for y in y0..y1 {
            for x in x0..x1 {
                let d = marker_distance(shape, x as f64 + 0.5 - at.0, y as f64 + 0.5 - at.1, r);
                let rim = (1.5 - d).clamp(0.0, 1.0) as f32;
                if rim > 0.0 {
                    let i = y * self.w + x;
                    self.blend(i, WHITE, rim);
                    self.blend(i, color, (0.5 - d).clamp(0.0, 1.0) as f32);
                }
            }
        }
    }

    /// Filled disc of radius `r` (no rim), anti-aliased by the distance of each pixel centre.
    fn disc(&mut self, at: Pt, r: f64, color: Rgb) {
        let (x0, x1) = span(at.0 - r - 1.0, at.0 + r + 1.0, 0, self.w);
        let (y0, y1) = span(at.1 - r - 1.0, at.1 + r + 1.0, 0, self.h);
        for y in y0..y1 {
            for x in x0..x1 {
                let d = (x as f64 + 0.5 - at.0).hypot(y as f64 + 0.5 - at.1);
                let cov = (r + 0.5 - d).clamp(0.0, 1.0) as f32;
                if cov > 0.0 {
                    self.blend(y * self.w + x, color, cov);
                }
            }
        }
    }

    /// Copies the `size` RGB raster `rgb` with its top-left pixel at `at` (clipped to the
    /// canvas; a raster shorter than `size` says is drawn as far as it goes).
    fn blit(&mut self, at: (u32, u32), size: (usize, usize), rgb: &[u8]) {
        if size.0 == 0 {
            return;
        }
        let (x0, y0) = (at.0 as usize, at.1 as usize);
        let cols = size.0.min(self.w.saturating_sub(x0));
        for (row, src) in rgb.chunks_exact(size.0 * 3).take(size.1).enumerate() {
            let y = y0 + row;
            if y >= self.h || cols == 0 {
                break;
            }
            let dst = (y * self.w + x0) * 3;
            self.rgb[dst..dst + cols * 3].copy_from_slice(&src[..cols * 3]);
        }
    }

    fn text(&mut self, t: &Text) {
        let s = t.scale.max(1) as usize;
        let w = text_width(&t.text, t.scale, t.bold);
        let shift = match t.anchor {
            Anchor::Start => 0.0,
            Anchor::Middle => (w / 2.0).round(),
            Anchor::End => w,
        };
        let (ox, oy) = if t.vertical {
            (t.x.round() as i64, (t.y + shift).round() as i64)
        } else {
            ((t.x - shift).round() as i64, t.y.round() as i64)
        };
        // Top-left corners (along the text, across it) of the inked font cells.
        let mut cells = Vec::new();
        let mut pen = 0i64;
        for c in t.text.chars() {
            let (c0, cw) = glyph_columns(c);
            for (row, bits) in glyph(c).iter().enumerate() {
                for col in 0..cw {
                    if bits >> (GLYPH_W - 1 - (c0 + col)) & 1 == 1 {
                        cells.push((pen + (col * s) as i64, (row * s) as i64));
                    }
                }
            }
            pen += ((cw + 1) * s) as i64;
        }
        let (along, across) = ((s + usize::from(t.bold)) as i64, s as i64);
        let passes: &[(i64, Rgb)] = if t.halo {
            &[(1, WHITE), (0, t.color)]
        } else {
            &[(0, t.color)]
        };
        for &(grow, color) in passes {
            for &(u0, v0) in &cells {
                for u in u0 - grow..u0 + along + grow {
                    for v in v0 - grow..v0 + across + grow {
                        if t.vertical {
                            self.put(ox + v, oy - 1 - u, color);
                        } else {
                            self.put(ox + u, oy + v, color);
                        }
                    }
                }
            }
        }
    }
}

/// Signed distance (pixels, < 0 inside) from offset `(dx, dy)` to a marker of radius `r`.
fn marker_distance(shape: Shape, dx: f64, dy: f64, r: f64) -> f64 {
    match shape {
        Shape::Circle => dx.hypot(dy) - r,
        Shape::Square => {
            let h = r * 0.88;
            (dx.abs() - h).max(dy.abs() - h)
        }
        Shape::Diamond => (dx.abs() + dy.abs() - r * 1.2) / std::f64::consts::SQRT_2,
        Shape::TriangleUp | Shape::TriangleDown => {
            let dy = if shape == Shape::TriangleUp { dy } else { -dy };
            let big = r * 1.3; // circumradius; the inradius is half of it
            let (c, s) = (0.866_025_403_784_438_6, 0.5);
            (dy - big * 0.5)
                .max(-c * dx - s * dy - big * 0.5)
                .max(c * dx - s * dy - big * 0.5)
        }
        Shape::Cross => {
            let (arm, half) = (r * 1.15, r * 0.4);
            let a = (dx.abs() - arm).max(dy.abs() - half);
            let b = (dx.abs() - half).max(dy.abs() - arm);
            a.min(b)
        }
    }
}

/// Vertices of a polygonal marker (for SVG), clockwise in image coordinates.
fn marker_polygon(shape: Shape, at: Pt, r: f64) -> Vec<Pt> {
    let rel: Vec<Pt> = match shape {
        Shape::Circle => Vec::new(),
        Shape::Square => {
            let h = r * 0.88;
            vec![(-h, -h), (h, -h), (h, h), (-h, h)]
        }
        Shape::Diamond => {
            let h = r * 1.2;
            vec![(0.0, -h), (h, 0.0), (0.0, h), (-h, 0.0)]
        }
        Shape::TriangleUp | Shape::TriangleDown => {
            let big = r * 1.3;
            let f = if shape == Shape::TriangleUp {
                1.0
            } else {
                -1.0
            };
            let c = 0.866_025_403_784_438_6 * big;
            vec![(0.0, -big * f), (c, big * 0.5 * f), (-c, big * 0.5 * f)]
        }
        Shape::Cross => {
            let (a, h) = (r * 1.15, r * 0.4);
            vec![
                (-h, -a),
                (h, -a),
                (h, -h),
                (a, -h),
                (a, h),
                (h, h),
                (h, a),
                (-h, a),
                (-h, h),
                (-a, h),
                (-a, -h),
                (-h, -h),
            ]
        }
    };
    rel.into_iter().map(|(x, y)| (at.0 + x, at.1 + y)).collect()
}

/// The "on" pieces of segments under a dash pattern that runs on across vertices.
fn dash_segments(segs: &[(Pt, Pt)], on: f64, off: f64) -> Vec<(Pt, Pt)> {
    let (on, off) = (on.max(0.5), off.max(0.5));
    let mut out = Vec::new();
    let mut drawing = true;
    let mut left = on;
    for &(a, b) in segs {
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        if !len.is_finite() || len > 1e6 {
            continue;
        }
        let mut t = 0.0;
        while t < len && out.len() < 1_000_000 {
            let step = left.min(len - t);
            if drawing {
                let p = |s: f64| (a.0 + (b.0 - a.0) * s / len, a.1 + (b.1 - a.1) * s / len);
                out.push((p(t), p(t + step)));
            }
            t += step;
            left -= step;
            if left <= 1e-9 {
                drawing = !drawing;
                left = if drawing { on } else { off };
            }
        }
    }
    out
}

fn rasterize(scene: &Scene) -> Vec<u8> {
    let mut c = Canvas::new(scene.width as usize, scene.height as usize);
    let clip_of = |i: &Option<usize>| i.and_then(|i| scene.clips.get(i).copied());
    for p in &scene.prims {
        match p {
            Prim::Fill { rect, color } => c.fill(*rect, *color),
            Prim::Stroke {
                pts,
                closed,
                color,
                width,
                dash,
                clip,
            } => c.stroke(pts, *closed, (*color, *width, *dash), clip_of(clip)),
            Prim::Marker {
                at,
                shape,
                size,
                color,
                clip,
            } => c.marker(*at, *shape, *size, *color, clip_of(clip)),
            Prim::Text(t) => c.text(t),
            Prim::Image {
                at,
                width,
                height,
                rgb,
                ..
            } => c.blit(*at, (*width as usize, *height as usize), rgb),
        }
    }
    c.rgb
}

fn encode_png(width: u32, height: u32, rgb: &[u8]) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header()?;
        writer.write_image_data(rgb)?;
        writer.finish()?;
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// SVG back end
// ---------------------------------------------------------------------------------------------

/// A number for SVG attributes: at most 2 decimals, no trailing zeros.
fn num(v: f64) -> String {
    if !v.is_finite() {
        return "0".into();
    }
    let s = format!("{v:.2}");
    let t = trim_fraction(&s);
    if t == "-0" {
        "0".into()
    } else {
        t.to_string()
    }
}

/// Standard base64 (RFC 4648, with `=` padding) of `bytes`.
fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let v = u32::from(b[0]) << 16 | u32::from(b[1]) << 8 | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(char::from(ALPHABET[(v >> (18 - 6 * k) & 0x3F) as usize]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn hex(c: Rgb) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

fn escape_xml(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if c.is_control() => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

fn points_attr(pts: &[Pt]) -> String {
    let v: Vec<String> = pts
        .iter()
        .map(|p| format!("{},{}", num(p.0), num(p.1)))
        .collect();
    v.join(" ")
}

/// The scene as an SVG document: header, background and clip paths, then each primitive.
fn svg_document(scene: &Scene) -> String {
    let mut o = String::new();
    svg_header(&mut o, scene);
    for p in &scene.prims {
        svg_prim(&mut o, p);
    }
    o.push_str("</svg>\n");
    o
}

/// The XML declaration, the `<svg>` element, a white background and the clip paths.
fn svg_header(o: &mut String, scene: &Scene) {
    let (w, h) = (scene.width, scene.height);
    // Writing to a String cannot fail; the results are ignored.
    let _ = writeln!(o, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let has_image = scene.prims.iter().any(|p| matches!(p, Prim::Image { .. }));
    let xlink = if has_image {
        r#" xmlns:xlink="http://www.w3.org/1999/xlink""#
    } else {
        ""
    };
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg"{xlink} version="1.1" width="{w}" height="{h}" viewBox="0 0 {w} {h}">"#
    );
    let _ = writeln!(
        o,
        r##"<rect x="0" y="0" width="{w}" height="{h}" fill="#ffffff"/>"##
    );
    if !scene.clips.is_empty() {
        let _ = writeln!(o, "<defs>");
        for (i, r) in scene.clips.iter().enumerate() {
            let _ = writeln!(
                o,
                r#"<clipPath id="plot{i}"><rect x="{}" y="{}" width="{}" height="{}"/></clipPath>"#,
                num(r.x0),
                num(r.y0),
                num(r.w()),
                num(r.h())
            );
        }
        let _ = writeln!(o, "</defs>");
    }
}

/// The `clip-path` attribute of clip `c` (empty for none).
fn svg_clip_attr(c: &Option<usize>) -> String {
    match c {
        Some(i) => format!(r##" clip-path="url(#plot{i})""##),
        None => String::new(),
    }
}

/// One primitive as an SVG element.
fn svg_prim(o: &mut String, p: &Prim) {
    match p {
        Prim::Fill { rect, color } => {
            let _ = writeln!(
                o,
                r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{}"/>"#,
                num(rect.x0),
                num(rect.y0),
                num(rect.w()),
                num(rect.h()),
                hex(*color)
            );
        }
        Prim::Stroke {
            pts,
            closed,
            color,
            width,
            dash,
            clip,
        } => {
            let tag = if *closed { "polygon" } else { "polyline" };
            let dash_attr = match dash {
                Some((a, b)) => format!(r#" stroke-dasharray="{},{}""#, num(*a), num(*b)),
                None => String::new(),
            };
            let _ = writeln!(
                o,
                r#"<{tag} points="{}" fill="none" stroke="{}" stroke-width="{}" stroke-linecap="round" stroke-linejoin="round"{dash_attr}{}/>"#,
                points_attr(pts),
                hex(*color),
                num(*width),
                svg_clip_attr(clip)
            );
        }
        Prim::Marker {
            at,
            shape,
            size,
            color,
            clip,
        } => {
            let r = size / 2.0;
            let paint = format!(
                r##"fill="{}" stroke="#ffffff" stroke-width="1"{}"##,
                hex(*color),
                svg_clip_attr(clip)
            );
            if *shape == Shape::Circle {
                let _ = writeln!(
                    o,
                    r#"<circle cx="{}" cy="{}" r="{}" {paint}/>"#,
                    num(at.0),
                    num(at.1),
                    num(r)
                );
            } else {
                let _ = writeln!(
                    o,
                    r#"<polygon points="{}" {paint}/>"#,
                    points_attr(&marker_polygon(*shape, *at, r))
                );
            }
        }
        Prim::Image {
            at,
            width,
            height,
            rgb,
            id,
        } => match encode_png(*width, *height, rgb) {
            Ok(png) => {
                let _ = writeln!(
                    o,
                    r#"<image id="{id}" x="{}" y="{}" width="{width}" height="{height}" preserveAspectRatio="none" xlink:href="data:image/png;base64,{}"/>"#,
                    at.0,
                    at.1,
                    base64(&png)
                );
            }
            Err(e) => {
                let _ = writeln!(o, "<!-- {id}: {} -->", escape_xml(&e.to_string()));
            }
        },
        Prim::Text(t) => svg_text(o, t),
    }
}

/// A text run as an SVG `<text>` (rotated when vertical, with a white halo when asked).
fn svg_text(o: &mut String, t: &Text) {
    let m = Metrics::new(t.scale);
    let size = m.cap / 0.72;
    let anchor = match t.anchor {
        Anchor::Start => "start",
        Anchor::Middle => "middle",
        Anchor::End => "end",
    };
    let weight = if t.bold { r#" font-weight="bold""# } else { "" };
    let halo = if t.halo {
        r##" stroke="#ffffff" stroke-width="3" stroke-linejoin="round" paint-order="stroke""##
    } else {
        ""
    };
    let (x, y, rotate) = if t.vertical {
        let (x, y) = (t.x + m.cap, t.y);
        (
            x,
            y,
            format!(r#" transform="rotate(-90 {} {})""#, num(x), num(y)),
        )
    } else {
        (t.x, t.y + m.cap, String::new())
    };
    let _ = writeln!(
        o,
        r#"<text x="{}" y="{}" font-family="sans-serif" font-size="{}" fill="{}" text-anchor="{anchor}"{weight}{halo}{rotate}>{}</text>"#,
        num(x),
        num(y),
        num(size),
        hex(t.color),
        escape_xml(&t.text)
    );
}

// ---------------------------------------------------------------------------------------------
// Files
// ---------------------------------------------------------------------------------------------

/// [`crate::io::write_atomic`], creating missing directories first.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ChartError> {
    let io_err = |source| ChartError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        fs::create_dir_all(dir).map_err(io_err)?;
    }
    crate::io::write_atomic(path, bytes).map_err(io_err)
}

// ---------------------------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A fresh directory under the system temp dir, unique per test and process.
    fn scratch(name: &str) -> PathBuf {
        static N: AtomicUsize = AtomicUsize::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!(
            "pipesph_chart_{}_{}_{}",
            std::process::id(),
            n,
            name
        ));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
        let file = fs::File::open(path).unwrap();
        let dec = png::Decoder::new(io::BufReader::new(file));
        let mut reader = dec.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        buf.truncate(info.buffer_size());
        (info.width, info.height, buf)
    }

    fn pixel(img: &(u32, u32, Vec<u8>), x: f64, y: f64) -> Rgb {
        let i = (y as usize * img.0 as usize + x as usize) * 3;
        [img.2[i], img.2[i + 1], img.2[i + 2]]
    }

    fn close(a: Rgb, b: Rgb, tol: i32) -> bool {
        a.iter()
            .zip(b)
            .all(|(&x, y)| (i32::from(x) - i32::from(y)).abs() <= tol)
    }

    /// Minimal XML well-formedness check: declaration, balanced tags, no stray `<`/`&`.
    fn assert_xmlish(s: &str) {
        assert!(s.starts_with("<?xml"), "no XML declaration");
        let mut stack: Vec<String> = Vec::new();
        let mut rest = s;
        while let Some(i) = rest.find('<') {
            let text = &rest[..i];
            for (k, _) in text.match_indices('&') {
                let ent = &text[k..];
                assert!(
                    ["&amp;", "&lt;", "&gt;", "&quot;", "&apos;"]
                        .iter()
                        .any(|e| ent.starts_with(e)),
                    "bare & in {text:?}"
                );
            }
            let end = rest[i..].find('>').expect("unclosed tag") + i;
            let tag = &rest[i + 1..end];
            assert!(!tag.contains('<'), "'<' inside tag {tag:?}");
            if tag.starts_with('?') {
                assert!(tag.ends_with('?'));
            } else if let Some(name) = tag.strip_prefix('/') {
                assert_eq!(
                    stack.pop().as_deref(),
                    Some(name.trim()),
                    "mismatched </{name}>"
                );
            } else if !tag.ends_with('/') {
                let name = tag.split_whitespace().next().unwrap_or("");
                stack.push(name.to_string());
            }
            rest = &rest[end + 1..];
        }
        assert!(stack.is_empty(), "unclosed elements {stack:?}");
        assert!(s.trim_end().ends_with("</svg>"));
    }

    fn sample_panel() -> Panel {
        let mut p = Panel::new("Profile <&> test", "x (m)", "rho (kg/m^3)");
        let xs: Vec<f64> = (0..=50).map(|i| -1.0 + 0.04 * f64::from(i)).collect();
        p.series.push(Series::new(
            "analytic",
            xs.iter().map(|&x| (x, x * x)).collect(),
            Style::Line,
        ));
        p.series.push(Series::new(
            "t = 0.1 s",
            xs.iter().step_by(3).map(|&x| (x, x * x + 0.05)).collect(),
            Style::Markers,
        ));
        p.series.push(Series::new(
            "dashed",
            xs.iter().map(|&x| (x, 0.5 * x * x)).collect(),
            Style::Dashed,
        ));
        p
    }

    #[test]
    fn png_has_right_size_and_ink_on_the_line() {
        let dir = scratch("png");
        let mut panel = Panel::new("flat", "x", "y");
        panel.x_range = Some((0.0, 1.0));
        panel.y_range = Some((0.0, 1.0));
        panel.series.push(
            Series::new("level", vec![(0.0, 0.5), (1.0, 0.5)], Style::Line).with_color([200, 0, 0]),
        );
        let chart = Chart::single(panel);
        let path = dir.join("flat.png");
        chart.write_png(&path).unwrap();
        let img = decode(&path);
        assert_eq!((img.0, img.1), DEFAULT_PANEL_SIZE);
        // Where the scene put the red line, the PNG is red.
        let scene = build_scene(&chart, &RenderOptions::default()).unwrap();
        let pts = scene
            .prims
            .iter()
            .find_map(|p| match p {
                Prim::Stroke { pts, color, .. } if *color == [200, 0, 0] => Some(pts.clone()),
                _ => None,
            })
            .unwrap();
        let (a, b) = (pts[0], pts[pts.len() - 1]);
        assert!((a.1 - b.1).abs() < 1e-9, "horizontal line expected");
        for f in [0.25, 0.5, 0.75] {
            let x = a.0 + (b.0 - a.0) * f;
            assert!(
                close(pixel(&img, x, a.1), [200, 0, 0], 10),
                "no line at x={x}"
            );
        }
        // Away from the line, inside the plot, it is background or grid.
        let p = pixel(&img, (a.0 + b.0) / 2.0 + 3.0, a.1 - 60.0);
        assert!(p.iter().all(|&c| c >= 0xDD), "unexpected ink {p:?}");
        // Text was rendered: some dark pixels in the title band.
        let dark = (0..img.0)
            .flat_map(|x| (0..30).map(move |y| (x, y)))
            .filter(|&(x, y)| pixel(&img, f64::from(x), f64::from(y))[0] < 0x60)
            .count();
        assert!(dark > 20, "title text missing");
        assert!(!dir.join("flat.png.tmp").exists());
        let _ = fs::remove_dir_all(dir);
    }

    #[test]
    fn svg_is_xmlish_and_names_series() {
        let dir = scratch("svg");
        let chart = Chart::single(sample_panel());
        let path = dir.join("sample.svg");
        chart.write_svg(&path).unwrap();
        let s = fs::read_to_string(&path).unwrap();
        assert_xmlish(&s);
        for name in [
            "analytic",
            "t = 0.1 s",
            "dashed",
            "Profile &lt;&amp;&gt; test",
        ] {
            assert!(s.contains(name), "missing {name}");
        }
        assert!(s.contains(r#"font-family="sans-serif""#));
        assert!(s.contains("rotate(-90"), "y label should be rotated");
        assert!(s.contains("stroke-dasharray"));
        let _ = fs::remove_dir_all(dir);
    }

    #[test]
    fn png_and_svg_pair_in_a_grid() {
        let dir = scratch("pair");
        let mut log = Panel::new("log", "h", "error");
        log.x_scale = Scale::Log10;
        log.y_scale = Scale::Log10;
        log.series.push(Series::new(
            "L2",
            vec![(0.1, 1e-2), (0.05, 2.6e-3), (0.025, 6e-4)],
            Style::LineAndMarkers,
        ));
        log.annotations.push((0.05, 2.6e-3, "N=40".into()));
        let chart = Chart {
            title: "Grid".into(),
            columns: 2,
            panels: vec![sample_panel(), log, Panel::default()],
            panel_size_px: (400, 300),
        };
        let (png_path, svg_path) = chart.write_png_and_svg(&dir.join("sub/fig.v1")).unwrap();
        assert_eq!(png_path, dir.join("sub/fig.v1.png"));
        assert_eq!(svg_path, dir.join("sub/fig.v1.svg"));
        let img = decode(&png_path);
        let title_h = (PAD + Metrics::new(3).line + 4.0).round() as u32;
        assert_eq!((img.0, img.1), (800, 600 + title_h));
        let svg = fs::read_to_string(&svg_path).unwrap();
        assert_xmlish(&svg);
        assert!(svg.contains("N=40") && svg.contains("L2") && svg.contains(">Grid<"));
        let _ = fs::remove_dir_all(dir);
    }

    #[test]
    fn bad_data_is_skipped_not_fatal() {
        let dir = scratch("bad");
        let mut p = Panel::new("bad", "x", "y");
        p.x_scale = Scale::Log10;
        p.y_scale = Scale::Log10;
        p.series.push(Series::new(
            "mixed",
            vec![
                (f64::NAN, 1.0),
                (1.0, 1.0),
                (-1.0, 2.0),
                (2.0, 0.0),
                (3.0, f64::INFINITY),
                (4.0, 16.0),
                (1e300, 1e-300),
            ],
            Style::LineAndMarkers,
        ));
        p.series.push(Series::new("empty", vec![], Style::Markers));
        p.annotations.push((f64::NAN, 1.0, "lost".into()));
        p.x_range = Some((f64::NAN, 5.0));
        let chart = Chart::single(p);
        chart.write_png_and_svg(&dir.join("bad")).unwrap();
        // Only non-positive/NaN data, a single point, huge values: all still render.
        for pts in [
            vec![(-1.0, -1.0), (0.0, 0.0)],
            vec![(2.0, 3.0)],
            vec![(1e-300, 1e300), (1e300, 1e-300)],
            vec![(f64::MAX, f64::MIN), (f64::MIN, f64::MAX)],
        ] {
            for scale in [Scale::Linear, Scale::Log10] {
                let mut q = Panel::new("edge", "x", "y");
                q.x_scale = scale;
                q.y_scale = scale;
                q.series
                    .push(Series::new("s", pts.clone(), Style::LineAndMarkers));
                Chart::single(q).write_png(&dir.join("edge.png")).unwrap();
            }
        }
        let _ = fs::remove_dir_all(dir);
    }

    #[test]
    fn odd_sizes_and_options_still_render() {
        let dir = scratch("odd");
        let mut chart = Chart::new("tiny", 5, vec![sample_panel(), sample_panel()]);
        let options = [
            RenderOptions::default(),
            RenderOptions {
                line_width: 0.5,
                marker_size: 3.0,
                text_scale: 1,
            },
            RenderOptions {
                line_width: 8.0,
                marker_size: 20.0,
                text_scale: 4,
            },
            RenderOptions {
                line_width: f64::NAN,
                marker_size: -1.0,
                text_scale: 0,
            },
        ];
        for size in [(1, 1), (40, 30), (200, 150), (1200, 300)] {
            chart.panel_size_px = size;
            for o in &options {
                let png_path = dir.join("odd.png");
                chart.write_png_with(&png_path, o).unwrap();
                let img = decode(&png_path);
                // Two panels in a row (columns is capped at the panel count).
                assert_eq!(img.0, 2 * size.0);
                chart.write_svg_with(&dir.join("odd.svg"), o).unwrap();
            }
        }
        let _ = fs::remove_dir_all(dir);
    }

    #[test]
    fn empty_panel_still_draws_axes() {
        let dir = scratch("empty");
        let chart = Chart::single(Panel::new("nothing", "x", "y"));
        let path = dir.join("empty.png");
        chart.write_png(&path).unwrap();
        let img = decode(&path);
        let scene = build_scene(&chart, &RenderOptions::default()).unwrap();
        let plot = scene.clips[0];
        // The frame's left edge is drawn in the frame colour.
        let p = pixel(&img, plot.x0 + 0.5, (plot.y0 + plot.y1) / 2.0);
        assert!(close(p, FRAME, 2), "frame missing: {p:?}");
        let labels: Vec<&str> = scene
            .prims
            .iter()
            .filter_map(|p| match p {
                Prim::Text(t) => Some(t.text.as_str()),
                _ => None,
            })
            .collect();
        assert!(labels.contains(&"0") && labels.contains(&"1"), "{labels:?}");
        // No panels at all: a blank cell, still a valid file.
        let none = Chart::new("only a title", 3, vec![]);
        none.write_png(&dir.join("none.png")).unwrap();
        let _ = fs::remove_dir_all(dir);
    }

    #[test]
    fn errors_name_the_path() {
        let dir = scratch("err");
        let mut chart = Chart::single(Panel::default());
        chart.panel_size_px = (0, 100);
        let path = dir.join("zero.png");
        let e = chart.write_png(&path).unwrap_err();
        assert!(matches!(e, ChartError::Size { .. }));
        assert!(e.to_string().contains("zero.png"), "{e}");
        chart.panel_size_px = (100_000, 100);
        assert!(chart.write_svg(&dir.join("huge.svg")).is_err());
        // A regular file where a directory should be.
        fs::write(dir.join("file"), b"x").unwrap();
        chart.panel_size_px = (200, 150);
        let bad = dir.join("file").join("x.png");
        let e = chart.write_png(&bad).unwrap_err();
        assert!(matches!(e, ChartError::Io { .. }));
        assert!(e.to_string().contains("x.png"), "{e}");
        assert_eq!(e.path(), bad.as_path());
        let io: io::Error = e.into();
        assert!(io.to_string().contains("x.png"));
        let _ = fs::remove_dir_all(dir);
    }

    #[test]
    fn log_axes_map_equal_ratios_to_equal_pixel_steps() {
        let a = Axis {
            scale: Scale::Log10,
            lo: -1.0,
            hi: 2.0,
            p0: 100.0,
            p1: 400.0,
        };
        assert_eq!(a.px(0.1), Some(100.0));
        assert_eq!(a.px(1.0), Some(200.0));
        assert_eq!(a.px(100.0), Some(400.0));
        assert!((a.px(10f64.sqrt()).unwrap() - 250.0).abs() < 1e-9);
        assert_eq!(a.px(0.0), None);
        assert_eq!(a.px(-1.0), None);
        // A vertical axis runs from the bottom (p0) up.
        let v = Axis {
            p0: 500.0,
            p1: 200.0,
            ..a
        };
        assert_eq!(v.px(1.0), Some(400.0));
    }

    #[test]
    fn tick_labels_are_compact() {
        assert_eq!(
            format_values(&[0.0, 2.5e-5, 5e-5], &[-6; 3]),
            ["0", "2.5e-5", "5e-5"]
        );
        assert_eq!(format_values(&[0.001, 0.002], &[-3; 2]), ["0.001", "0.002"]);
        assert_eq!(format_values(&[0.0, 5.0, 10.0], &[0; 3]), ["0", "5", "10"]);
        assert_eq!(
            format_values(&[-0.5, 0.0, 0.5], &[-1; 3]),
            ["-0.5", "0", "0.5"]
        );
        let v: Vec<f64> = (0..4).map(|k| f64::from(k) * 0.1).collect();
        assert_eq!(format_values(&v, &[-1; 4]), ["0", "0.1", "0.2", "0.3"]);
        assert_eq!(
            format_values(&[0.0, 1e5, 2e5], &[5; 3]),
            ["0", "1e5", "2e5"]
        );
        assert_eq!(
            format_values(&[20000.0, 40000.0], &[4; 2]),
            ["20000", "40000"]
        );
        assert_eq!(
            decade_labels(&[-3, -2, -1, 0, 1]),
            ["1e-3", "1e-2", "1e-1", "1", "1e1"]
        );
        assert_eq!(decade_labels(&[-2, 0, 3]), ["0.01", "1", "1000"]);
    }

    #[test]
    fn ticks_use_1_2_5_steps_and_decades() {
        let m = Metrics::new(2);
        let t = make_ticks(Scale::Linear, -0.05, 1.05, 600.0, true, &m);
        let labels: Vec<&str> = t.major.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(labels, ["0", "0.2", "0.4", "0.6", "0.8", "1"]);
        let t = make_ticks(Scale::Linear, 0.0, 7.3e-5, 600.0, true, &m);
        let step = t.major[1].0 - t.major[0].0;
        let mant = step / 10f64.powf(step.log10().floor());
        assert!(
            [1.0, 2.0, 5.0].iter().any(|x| (x - mant).abs() < 1e-6),
            "{step}"
        );
        let t = make_ticks(Scale::Log10, -3.2, 0.3, 400.0, false, &m);
        let labels: Vec<&str> = t.major.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(labels, ["1e-3", "1e-2", "1e-1", "1"]);
        assert!(!t.minor.is_empty());
        // Less than a decade: 1-2-5 ticks.
        let t = make_ticks(Scale::Log10, 0.1, 0.9, 600.0, true, &m);
        let labels: Vec<&str> = t.major.iter().map(|(_, l)| l.as_str()).collect();
        assert!(labels.len() >= 3, "{labels:?}");
        // Many decades: thinned so labels do not overlap.
        let t = make_ticks(Scale::Log10, -30.0, 30.0, 300.0, true, &m);
        assert!(t.major.len() >= 2 && t.major.len() <= 8, "{:?}", t.major);
    }

    #[test]
    fn base64_matches_rfc_4648() {
        for (raw, enc) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(raw.as_bytes()), enc, "{raw:?}");
        }
        assert_eq!(base64(&[0xFB, 0xFF]), "+/8=");
    }

    #[test]
    fn font_covers_printable_ascii() {
        for c in (33u8..127).map(char::from) {
            assert!(glyph(c).iter().any(|&r| r != 0), "glyph {c:?} is blank");
            assert!(glyph(c).iter().all(|&r| r < 32), "glyph {c:?} too wide");
        }
        assert!(glyph(' ').iter().all(|&r| r == 0));
        assert_eq!(glyph('é'), glyph('?'));
        assert_eq!(text_width("10", 2, false), 22.0);
        assert!(text_width(".", 2, false) < text_width("0", 2, false));
    }

    #[test]
    fn legend_avoids_data() {
        let m = Metrics::new(2);
        let chart = Chart::single(sample_panel());
        let scene = build_scene(&chart, &RenderOptions::default()).unwrap();
        let legend = scene
            .prims
            .iter()
            .find_map(|p| match p {
                Prim::Fill { rect, .. } => Some(*rect),
                _ => None,
            })
            .unwrap();
        let plot = scene.clips[0];
        let markers = scene.prims.iter().filter(|p| match p {
            Prim::Marker { at, clip, .. } => clip.is_some() && legend.inflate(2.0).contains(*at),
            _ => false,
        });
        assert_eq!(markers.count(), 0);
        assert!(legend.x1 <= plot.x1 + m.digit * 20.0);
    }

    fn sample_grid() -> GridChart {
        let colors = [[0x9B, 0xD8, 0xA4], [0xEE, 0x8E, 0x80], [0xD0, 0xD0, 0xD0]];
        GridChart {
            title: "Sweep <&>".into(),
            x_label: "density_ratio".into(),
            y_label: "diffusion".into(),
            columns: vec!["1".into(), "10".into(), "1000".into()],
            rows: vec!["zheng_chen".into(), "none".into()],
            cells: (0..6)
                .map(|k| GridCell {
                    color: colors[k % 3],
                    text: format!("{:.2e}", 1e-3 * k as f64),
                })
                .collect(),
            legend: vec![("passed".into(), colors[0]), ("diverged".into(), colors[1])],
        }
    }

    #[test]
    fn grid_cells_are_filled_with_their_colours() {
        let grid = sample_grid();
        let scene = grid.scene().unwrap();
        let fills: Vec<(Rect, Rgb)> = scene
            .prims
            .iter()
            .filter_map(|p| match p {
                Prim::Fill { rect, color } => Some((*rect, *color)),
                _ => None,
            })
            .collect();
        // Six cells, then two legend swatches.
        assert_eq!(fills.len(), grid.cells.len() + grid.legend.len());
        // Row-major: cell 1 is right of cell 0, cell 3 below it; cells do not overlap.
        assert!(fills[1].0.x0 > fills[0].0.x1 && fills[3].0.y0 > fills[0].0.y1);
        assert!(fills[0].0.w() >= GRID_MIN_CELL_W - GRID_GAP);
        let dir = scratch("grid");
        let (png_path, svg_path) = grid.write_png_and_svg(&dir.join("sweep")).unwrap();
        let img = decode(&png_path);
        assert_eq!((img.0, img.1), (scene.width, scene.height));
        for (k, (rect, color)) in fills.iter().enumerate().take(grid.cells.len()) {
            // Inside the cell, away from its centred text.
            let at = pixel(&img, rect.x0 + 3.0, rect.y0 + 3.0);
            assert!(close(at, *color, 2), "cell {k}: {at:?} != {color:?}");
        }
        let svg = fs::read_to_string(&svg_path).unwrap();
        assert_xmlish(&svg);
        for text in [
            "Sweep &lt;&amp;&gt;",
            "zheng_chen",
            "1000",
            "5.00e-3",
            "passed",
        ] {
            assert!(svg.contains(text), "SVG lacks {text}");
        }
    }

    #[test]
    fn grid_too_large_is_refused_and_empty_grid_renders() {
        let mut grid = sample_grid();
        grid.rows = (0..1000).map(|r| r.to_string()).collect();
        let dir = scratch("grid_big");
        match grid.write_png_and_svg(&dir.join("big")) {
            Err(ChartError::Size { height, .. }) => assert!(height > MAX_SIDE_PX),
            other => panic!("expected a size error, got {other:?}"),
        }
        let empty = GridChart {
            title: "nothing".into(),
            ..GridChart::default()
        };
        let scene = empty.scene().unwrap();
        assert!(scene.width > 0 && scene.height > 0);
        // Fewer cells than rows × columns: the rest stay blank, no panic.
        let mut partial = sample_grid();
        partial.cells.truncate(2);
        assert!(partial.scene().is_ok());
    }
}

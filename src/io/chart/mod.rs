//! Report charts, written as PNG and SVG with no system library: drawn by
//! [`plotters`](https://docs.rs/plotters) on its bitmap and SVG back ends, text in the DejaVu
//! Sans font embedded in the binary (the `dejavu` crate, rendered by `ab_glyph`).
//!
//! Three kinds of figure share one writer:
//!
//! * a [`Chart`]: a grid of x–y [`Panel`]s under an optional title, each with its
//!   [`Series`] as solid or dashed lines and/or markers, linear or base-10 logarithmic axes,
//!   a legend in the plot corner with the fewest data points and optional point annotations
//!   (`pipesph report`, `pipesph chart`);
//! * a [`GridChart`]: a table of coloured cells with a short text each (the outcome of every
//!   run of a parameter sweep, `pipesph sweep`);
//! * a [`ParticleImage`]: particles as discs at their positions, equal aspect, axes in metres
//!   and a colour key (`pipesph plot`).
//!
//! Colours: series take the colour-blind-friendly Okabe–Ito palette ([`palette_color`]) and
//! a cycle of marker shapes, so they stay distinguishable in greyscale; magnitudes use
//! [`viridis`].
//!
//! A figure may carry raster *layers* (the particle discs, a colour bar): pixel blocks drawn
//! under the vector content. The PNG copies them into the bitmap; the SVG embeds each as one
//! base64 PNG `<image id="…">`, so an SVG's size is bounded by the layer's pixels, not by the
//! number of particles.
//!
//! Bad data never panics: non-finite points, and points ≤ 0 on a log axis, are skipped (a line
//! breaks there); an empty series or panel still renders its axes. Files are written
//! atomically; missing parent directories are created.

use plotters::coord::Shift;
use plotters::prelude::*;
use std::fmt;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

mod colormap;
mod grid;
mod particle_image;
mod xy;

pub use colormap::{viridis, NON_FINITE_RED, WALL_GREY};
pub use grid::{GridCell, GridChart};
pub use particle_image::{
    ColorKey, Disc, ParticleImage, MIN_DISC_DIAMETER_PX, PARTICLE_LAYER_MAX_PX,
};
pub use xy::{Chart, Panel, Scale, Series, Style, DEFAULT_PANEL_SIZE};

/// Largest accepted image side, in pixels.
pub const MAX_SIDE_PX: u64 = 16_384;

/// Font family every text is drawn in (registered with the embedded DejaVu Sans).
const FONT: &str = "sans-serif";
/// Size of ordinary text (tick labels, axis labels, legends) [px].
const TEXT_PX: f64 = 16.0;
/// Size of titles [px].
const TITLE_PX: f64 = 20.0;
/// Colour of text and frames.
const INK: RGBColor = RGBColor(0x22, 0x22, 0x22);

/// The Okabe–Ito palette (Wong, Nature Methods 8, 441, 2011), black moved to the end.
const PALETTE: [[u8; 3]; 8] = [
    [0x00, 0x72, 0xB2], // blue
    [0xD5, 0x5E, 0x00], // vermillion
    [0x00, 0x9E, 0x73], // bluish green
    [0xCC, 0x79, 0xA7], // reddish purple
    [0xE6, 0x9F, 0x00], // orange
    [0x56, 0xB4, 0xE9], // sky blue
    [0x00, 0x00, 0x00], // black
    [0xF0, 0xE4, 0x42], // yellow
];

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
    /// Drawing failed (for example a glyph the font cannot lay out).
    Draw {
        /// The file being written.
        path: PathBuf,
        /// The drawing library's message.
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
            | ChartError::Draw { path, .. }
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
            ChartError::Draw { path, message } => {
                write!(f, "cannot draw chart {}: {message}", path.display())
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

/// A block of RGB pixels drawn under a figure's vector content.
struct Layer {
    /// Element id in the SVG (`particles`, `colour-bar`).
    id: &'static str,
    /// Top-left corner in the image [px].
    at: (u32, u32),
    /// Width and height [px].
    size: (u32, u32),
    /// Row-major RGB, `3 × width × height` bytes.
    rgb: Vec<u8>,
}

/// What the writer draws: an image size, raster layers and vector content on either back end.
trait Figure {
    /// Width and height of the whole image [px] (checked against [`MAX_SIDE_PX`]).
    fn size_px(&self) -> (u64, u64);
    /// Raster layers, drawn first.
    fn layers(&self) -> Vec<Layer>;
    /// The vector content, drawn over the layers on a white image of [`Figure::size_px`].
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

/// What drawing on back end `DB` may fail with.
type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Registers the embedded font once; plotters looks fonts up by family name.
fn register_fonts() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            for (style, bytes) in [
                (FontStyle::Normal, dejavu::sans::regular()),
                (FontStyle::Bold, dejavu::sans::bold()),
            ] {
                plotters::style::register_font(FONT, style, bytes).map_err(|_| {
                    format!("the embedded font ({}) cannot be read", style.as_str())
                })?;
            }
            Ok(())
        })
        .clone()
}

/// A text style of `size_px` in the embedded font.
fn font(size_px: f64) -> TextStyle<'static> {
    (FONT, size_px).into_font().color(&INK)
}

/// A bold text style of `size_px` in the embedded font.
fn bold(size_px: f64) -> TextStyle<'static> {
    (FONT, size_px)
        .into_font()
        .style(FontStyle::Bold)
        .color(&INK)
}

/// Width and height of `text` in `style` [px] (0 when it cannot be laid out).
fn text_size(text: &str, style: &TextStyle) -> (u32, u32) {
    // Layouts measure text before anything is drawn: the font must be known by then.
    if register_fonts().is_err() {
        return (0, 0);
    }
    style.font.box_size(text).unwrap_or((0, 0))
}

/// `rgb` as a plotters colour.
fn rgb([r, g, b]: [u8; 3]) -> RGBColor {
    RGBColor(r, g, b)
}

/// Writes `stem.png` and `stem.svg` (stem has no extension) of `figure`; returns both paths.
fn write_png_and_svg(figure: &impl Figure, stem: &Path) -> Result<(PathBuf, PathBuf), ChartError> {
    let (png_path, svg_path) = (with_ext(stem, ".png"), with_ext(stem, ".svg"));
    let (width, height) = figure.size_px();
    if !(1..=MAX_SIDE_PX).contains(&width) || !(1..=MAX_SIDE_PX).contains(&height) {
        return Err(ChartError::Size {
            path: png_path,
            width,
            height,
        });
    }
    let size = (width as u32, height as u32);
    let draw_error = |path: &Path| {
        let path = path.to_path_buf();
        move |message: String| ChartError::Draw { path, message }
    };
    register_fonts().map_err(draw_error(&png_path))?;
    let layers = figure.layers();

    let mut pixels = vec![0xFF; 3 * width as usize * height as usize];
    for layer in &layers {
        blit(&mut pixels, width as usize, layer);
    }
    {
        let root = BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area();
        figure
            .draw(&root)
            .and_then(|()| root.present())
            .map_err(|e| draw_error(&png_path)(e.to_string()))?;
    }
    let png = encode_png(size, &pixels).map_err(|e| ChartError::Png {
        path: png_path.clone(),
        message: e.to_string(),
    })?;
    write_atomic(&png_path, &png)?;

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        figure
            .draw(&root)
            .and_then(|()| root.present())
            .map_err(|e| draw_error(&svg_path)(e.to_string()))?;
    }
    let svg = with_layers(&svg, size, &layers).map_err(|e| ChartError::Png {
        path: svg_path.clone(),
        message: e.to_string(),
    })?;
    write_atomic(&svg_path, svg.as_bytes())?;
    Ok((png_path, svg_path))
}

/// Copies `layer` into the RGB image `pixels` of `width` columns (clipped to the image).
fn blit(pixels: &mut [u8], width: usize, layer: &Layer) {
    let (x0, y0) = (layer.at.0 as usize, layer.at.1 as usize);
    let (w, h) = (layer.size.0 as usize, layer.size.1 as usize);
    let height = pixels.len() / (3 * width.max(1));
    let visible_w = w.min(width.saturating_sub(x0));
    for row in 0..h.min(height.saturating_sub(y0)) {
        let from = &layer.rgb[3 * row * w..][..3 * visible_w];
        pixels[3 * ((y0 + row) * width + x0)..][..3 * visible_w].copy_from_slice(from);
    }
}

/// The SVG text of plotters' document with an XML declaration, a white background and the
/// layers as embedded PNG images right after the opening `<svg>` tag (so under everything).
fn with_layers(
    svg: &str,
    size: (u32, u32),
    layers: &[Layer],
) -> Result<String, png::EncodingError> {
    use base64::Engine as _;
    let (open, body) = svg.split_once('\n').unwrap_or((svg, ""));
    let mut out = format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{open}\n");
    out.push_str(&format!(
        "<rect x=\"0\" y=\"0\" width=\"{}\" height=\"{}\" fill=\"#FFFFFF\"/>\n",
        size.0, size.1
    ));
    for layer in layers {
        let png = encode_png(layer.size, &layer.rgb)?;
        out.push_str(&format!(
            "<image id=\"{}\" x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" \
             style=\"image-rendering:pixelated\" href=\"data:image/png;base64,{}\"/>\n",
            layer.id,
            layer.at.0,
            layer.at.1,
            layer.size.0,
            layer.size.1,
            base64::engine::general_purpose::STANDARD.encode(png)
        ));
    }
    out.push_str(body);
    Ok(out)
}

/// `stem` with `ext` appended (the stem's own dots are kept).
fn with_ext(stem: &Path, ext: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_os_string();
    s.push(ext);
    PathBuf::from(s)
}

/// An 8-bit RGB PNG of `rgb`.
fn encode_png((width, height): (u32, u32), rgb: &[u8]) -> Result<Vec<u8>, png::EncodingError> {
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

/// Writes `bytes` to `path` atomically, creating missing parent directories.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ChartError> {
    let io_err = |source| ChartError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io_err)?;
    }
    crate::io::write_atomic(path, bytes).map_err(io_err)
}

/// A compact tick or point label: `0`, `0.001`, `2.5e-5`, `10`, `1e4`.
fn compact(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return if v.is_finite() {
            "0".into()
        } else {
            v.to_string()
        };
    }
    let magnitude = v.abs().log10();
    if (-3.0..5.0).contains(&magnitude) {
        let s = format!("{:.6}", v);
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        let s = format!("{v:.3e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
        format!("{mantissa}e{exponent}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A fresh directory under the system temp dir, unique per test and process.
    pub(super) fn scratch(name: &str) -> PathBuf {
        static N: AtomicUsize = AtomicUsize::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!(
            "pipesph_chart_{}_{}_{}",
            std::process::id(),
            n,
            name
        ));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    /// The trimmed text content of every `<text>` element of an SVG.
    pub(super) fn svg_texts(svg: &str) -> Vec<String> {
        svg.split("<text")
            .skip(1)
            .filter_map(|element| {
                let body = &element[element.find('>')? + 1..];
                Some(body[..body.find("</text>")?].trim().to_string())
            })
            .collect()
    }

    /// A decoded PNG: (width, height, RGB pixels).
    pub(super) fn read_png(path: &Path) -> (u32, u32, Vec<u8>) {
        let bytes = std::fs::read(path).unwrap();
        let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .unwrap();
        let mut rgb = vec![0; reader.output_buffer_size().unwrap()];
        let frame = reader.next_frame(&mut rgb).unwrap();
        assert_eq!(frame.color_type, png::ColorType::Rgb);
        rgb.truncate(frame.buffer_size());
        (frame.width, frame.height, rgb)
    }

    #[test]
    fn labels_are_compact() {
        for (v, s) in [
            (0.0, "0"),
            (0.001, "0.001"),
            (2.5e-5, "2.5e-5"),
            (10.0, "10"),
            (-0.25, "-0.25"),
            (1e5, "1e5"),
            (123456.0, "1.235e5"),
        ] {
            assert_eq!(compact(v), s, "{v}");
        }
    }

    #[test]
    fn the_embedded_font_lays_out_text() {
        register_fonts().unwrap();
        let (w, h) = text_size("x (m)", &font(TEXT_PX));
        assert!(w > 20 && h > 8, "{w}x{h}");
        let (wide, _) = text_size("x (m) and more", &font(TEXT_PX));
        assert!(wide > w);
    }

    #[test]
    fn layers_go_under_the_vector_content_in_both_files() {
        let mut pixels = vec![0xFF; 3 * 4 * 3];
        let layer = Layer {
            id: "particles",
            at: (2, 1),
            size: (3, 2),
            rgb: [1, 2, 3].repeat(6),
        };
        blit(&mut pixels, 4, &layer);
        // Row 1, columns 2 and 3 are the layer's (column 4 is outside the image); row 0 white.
        assert_eq!(&pixels[3 * (4 + 2)..3 * (4 + 4)], &[1, 2, 3, 1, 2, 3]);
        assert!(pixels[..12].iter().all(|&b| b == 0xFF));
        let svg = with_layers("<svg width=\"4\">\n<line/>\n</svg>\n", (4, 3), &[layer]).unwrap();
        let image = svg.find("<image id=\"particles\"").unwrap();
        assert!(svg.starts_with("<?xml") && image < svg.find("<line/>").unwrap());
        assert!(svg.contains("data:image/png;base64,iVBORw0KGgo"));
    }
}

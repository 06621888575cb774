//! Particle images: every particle a filled disc at its position, in metres, with a colour key
//! (`pipesph plot`).
//!
//! A [`ParticleImage`] is laid out like a chart [`super::Panel`], with the same font, frame,
//! 1-2-5 ticks and labels, but:
//!
//! * **equal aspect**: one pixel is the same length along x and y. The plot area is the
//!   particles' extent (padded by one disc diameter) scaled to fit
//!   [`PARTICLE_LAYER_MAX_PX`]; a long thin domain gives a long thin image;
//! * each particle is an anti-aliased disc of [`ParticleImage::diameter_m`] (the particle
//!   spacing Δx, so a lattice looks like touching discs), at least [`MIN_DISC_DIAMETER_PX`]
//!   across, drawn in the order given (later on top);
//! * a key on the right: a continuous colour bar with its own ticks and a rotated label
//!   ([`ColorKey::Bar`]), or one swatch and name per category ([`ColorKey::Categories`]);
//!   extra swatches (walls, non-finite values) follow under it.
//!
//! The particles are rasterised once into an RGB layer the size of the plot area. The PNG
//! copies it 1:1. The SVG embeds the same layer as one base64 PNG `<image id="particles">`
//! (and the colour bar as `<image id="colour-bar">`), while the frame, ticks, text and
//! swatches stay vector: the SVG's size is bounded by the layer's pixel count (at most
//! [`PARTICLE_LAYER_MAX_PX`]), not by the number of particles. A 10⁶-particle snapshot gives
//! a file of the same order as a 10³-particle one (measured 100–480 kB on the project's 2D
//! cases, about 1.3 times the PNG: base64 adds a third).

use super::widen_linear;
use super::{
    draw_frame_and_ticks, draw_titles, make_ticks, plot_bottom_space, plot_left, plot_top,
    write_scene_pair, Anchor, Axis, Canvas, ChartError, Metrics, Prim, Rect, RenderOptions, Scale,
    Scene, Text, FRAME, MAX_SIDE_PX, PAD, TICK,
};
use std::path::{Path, PathBuf};

/// Largest particle layer (plot area), in pixels (width, height): the extent is scaled by
/// one factor so that it fits.
pub const PARTICLE_LAYER_MAX_PX: (u32, u32) = (1000, 700);

/// Smallest disc drawn, in pixels: a finer particle would fade into its anti-aliasing.
pub const MIN_DISC_DIAMETER_PX: f64 = 2.0;

/// Margin around the particles' extent, in disc diameters.
const EDGE_PAD_DIAMETERS: f64 = 1.0;
/// Gap between the plot area (or its last x tick label) and the key [px].
const KEY_GAP_PX: f64 = 24.0;
/// Width of the colour bar [px].
const COLORBAR_W_PX: f64 = 20.0;
/// Shortest colour bar [px]; a flatter plot gets a bar taller than itself.
const COLORBAR_MIN_H_PX: f64 = 160.0;
/// Gap between the colour bar's tick labels and its rotated label [px].
const COLORBAR_LABEL_GAP_PX: f64 = 8.0;
/// Gap between a swatch and its text, and between the bar and the swatches under it [px].
const SWATCH_GAP_PX: f64 = 8.0;
/// Vertical space between swatch rows, beyond a text line [px].
const SWATCH_ROW_GAP_PX: f64 = 6.0;

/// One particle of a [`ParticleImage`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disc {
    /// Centre, x [m].
    pub x_m: f64,
    /// Centre, y [m].
    pub y_m: f64,
    /// Fill colour.
    pub color: [u8; 3],
}

/// What the colours of a [`ParticleImage`] mean.
#[derive(Clone, Debug)]
pub enum ColorKey {
    /// A continuous colour bar: `range.0` at the bottom, `range.1` at the top, the colour at
    /// the fraction `t` of the range being `map(t)` (e.g. [`super::viridis`]).
    Bar {
        /// Rotated label beside the bar (quantity and unit).
        label: String,
        /// Values at the ends of the bar (an empty or reversed range is widened).
        range: (f64, f64),
        /// Colour at a fraction of the range, 0…1.
        map: fn(f64) -> [u8; 3],
    },
    /// One swatch and name per category, top to bottom.
    Categories(Vec<(String, [u8; 3])>),
}

/// A particle image with axes in metres and a colour key, written as PNG and SVG.
#[derive(Clone, Debug)]
pub struct ParticleImage {
    /// Title above the plot (may be empty).
    pub title: String,
    /// Label under the x axis, e.g. `x (m)`.
    pub x_label: String,
    /// Label along the y axis, e.g. `y (m)`.
    pub y_label: String,
    /// The particles, drawn in order.
    pub discs: Vec<Disc>,
    /// Disc diameter [m] (the particle spacing).
    pub diameter_m: f64,
    /// What the colours mean.
    pub key: ColorKey,
    /// Extra swatches (text, colour) under the key, e.g. `wall` in [`super::WALL_GREY`].
    pub swatches: Vec<(String, [u8; 3])>,
}

impl ParticleImage {
    /// Writes `stem.png` and `stem.svg` (stem has no extension); returns both paths.
    pub fn write_png_and_svg(&self, stem: &Path) -> Result<(PathBuf, PathBuf), ChartError> {
        write_scene_pair(self.scene(), stem)
    }

    /// The particles' extent in metres, padded, as ((x_lo, x_hi), (y_lo, y_hi)).
    fn extent_m(&self) -> ((f64, f64), (f64, f64)) {
        let d = if self.diameter_m.is_finite() && self.diameter_m > 0.0 {
            self.diameter_m
        } else {
            0.0
        };
        let fold = |f: fn(&Disc) -> f64| {
            self.discs
                .iter()
                .map(f)
                .filter(|v| v.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                })
        };
        let pad = |(lo, hi): (f64, f64)| {
            let p = d * EDGE_PAD_DIAMETERS;
            widen((lo - p, hi + p))
        };
        (pad(fold(|c| c.x_m)), pad(fold(|c| c.y_m)))
    }

    /// Lays the image out; `Err((width, height))` if the image size is unusable.
    fn scene(&self) -> Result<Scene, (u64, u64)> {
        let m = Metrics::new(RenderOptions::default().text_scale);
        let has = |s: &str| !s.trim().is_empty();
        let ((x0, x1), (y0, y1)) = self.extent_m();
        let (max_w, max_h) = (
            f64::from(PARTICLE_LAYER_MAX_PX.0),
            f64::from(PARTICLE_LAYER_MAX_PX.1),
        );
        let px_per_m = (max_w / (x1 - x0)).min(max_h / (y1 - y0));
        let layer_w = ((x1 - x0) * px_per_m).round().clamp(1.0, max_w);
        let layer_h = ((y1 - y0) * px_per_m).round().clamp(1.0, max_h);
        // Exactly equal aspect after rounding: widen the ranges about their centres.
        let fit = |(lo, hi): (f64, f64), px: f64| {
            let (mid, half) = ((lo + hi) / 2.0, px / px_per_m / 2.0);
            (mid - half, mid + half)
        };
        let (xr, yr) = (fit((x0, x1), layer_w), fit((y0, y1), layer_h));

        // Margins as in a chart panel; the origin cell is as large as an image may be.
        let cell = Rect::new(0.0, 0.0, MAX_SIDE_PX as f64, MAX_SIDE_PX as f64);
        let top = plot_top(&cell, has(&self.title), &m);
        let yticks = make_ticks(Scale::Linear, yr.0, yr.1, layer_h, false, &m);
        let left = plot_left(&cell, &yticks, has(&self.y_label), &m);
        let plot = Rect::new(left, top, layer_w, layer_h);
        let xticks = make_ticks(Scale::Linear, xr.0, xr.1, layer_w, true, &m);
        let axis = |(lo, hi): (f64, f64), p0: f64, p1: f64| Axis {
            scale: Scale::Linear,
            lo,
            hi,
            p0,
            p1,
        };
        let (xa, ya) = (axis(xr, plot.x0, plot.x1), axis(yr, plot.y1, plot.y0));
        let last_label_end = xticks
            .major
            .iter()
            .map(|(t, l)| xa.pos(*t) + m.width(l) / 2.0)
            .fold(plot.x1, f64::max);
        let key_x = (plot.x1 + KEY_GAP_PX)
            .max(last_label_end + KEY_GAP_PX / 2.0)
            .round();

        let mut key = Scene::default();
        let (key_right, key_bottom) = self.draw_key(&mut key, (key_x, top), layer_h, &m);
        let title_w = super::text_width(&self.title, m.scale, true) + 2.0 * PAD;
        let width = (key_right + PAD).max(title_w).ceil();
        let bottom = plot.y1 + plot_bottom_space(has(&self.x_label), &m);
        let height = (bottom.max(key_bottom) + PAD).ceil();
        let mut scene = Scene::new(width as u64, height as u64)?;
        scene.prims.push(Prim::Image {
            at: (plot.x0 as u32, plot.y0 as u32),
            width: layer_w as u32,
            height: layer_h as u32,
            rgb: self.particle_layer((xr.0, yr.1), px_per_m, (layer_w, layer_h)),
            id: "particles",
        });
        draw_frame_and_ticks(&mut scene, &plot, (&xa, &ya), (&xticks, &yticks), &m);
        let image = Rect::new(0.0, 0.0, width, height);
        draw_titles(
            &mut scene,
            &image,
            &plot,
            &m,
            [&self.title, &self.x_label, &self.y_label],
        );
        scene.prims.append(&mut key.prims);
        Ok(scene)
    }

    /// The discs rasterised on white: `origin` is the data point (x_lo, y_hi) at the top-left
    /// pixel corner, `size` the layer in pixels.
    fn particle_layer(&self, origin: (f64, f64), px_per_m: f64, size: (f64, f64)) -> Vec<u8> {
        let mut canvas = Canvas::new(size.0 as usize, size.1 as usize);
        let r = (self.diameter_m * px_per_m).max(MIN_DISC_DIAMETER_PX) / 2.0;
        for d in &self.discs {
            let at = ((d.x_m - origin.0) * px_per_m, (origin.1 - d.y_m) * px_per_m);
            if at.0.is_finite() && at.1.is_finite() {
                canvas.disc(at, r, d.color);
            }
        }
        canvas.rgb
    }

    /// Draws the key with its top-left corner at `at`; returns its right and bottom edges.
    fn draw_key(&self, scene: &mut Scene, at: (f64, f64), layer_h: f64, m: &Metrics) -> (f64, f64) {
        let (x, mut y) = at;
        let mut right = x;
        match &self.key {
            ColorKey::Bar { label, range, map } => {
                let bar_h = layer_h.max(COLORBAR_MIN_H_PX).round();
                let bar = Rect::new(x, y, COLORBAR_W_PX, bar_h);
                let (lo, hi) = widen(*range);
                scene.prims.push(Prim::Image {
                    at: (bar.x0 as u32, bar.y0 as u32),
                    width: COLORBAR_W_PX as u32,
                    height: bar_h as u32,
                    rgb: (0..bar_h as usize)
                        .flat_map(|row| {
                            let c = map(1.0 - (row as f64 + 0.5) / bar_h);
                            std::iter::repeat_n(c, COLORBAR_W_PX as usize).flatten()
                        })
                        .collect(),
                    id: "colour-bar",
                });
                let frame = bar.inflate(-0.5);
                scene.prims.push(Prim::Stroke {
                    pts: vec![
                        (frame.x0, frame.y0),
                        (frame.x1, frame.y0),
                        (frame.x1, frame.y1),
                        (frame.x0, frame.y1),
                    ],
                    closed: true,
                    color: FRAME,
                    width: 1.0,
                    dash: None,
                    clip: None,
                });
                let ticks = make_ticks(Scale::Linear, lo, hi, bar_h, false, m);
                let ta = Axis {
                    scale: Scale::Linear,
                    lo,
                    hi,
                    p0: bar.y1,
                    p1: bar.y0,
                };
                let label_x = bar.x1 + TICK + 4.0;
                let mut tick_w: f64 = 0.0;
                for (t, text) in &ticks.major {
                    let ty = super::snap(ta.pos(*t));
                    scene.line(vec![(bar.x1, ty), (bar.x1 + TICK, ty)], FRAME, 1.0);
                    let top_of_label = (ty - m.cap / 2.0).round();
                    scene.text(m.label(label_x, top_of_label, text, Anchor::Start));
                    tick_w = tick_w.max(m.width(text));
                }
                let title_x = (label_x + tick_w + COLORBAR_LABEL_GAP_PX).round();
                scene.text(Text {
                    vertical: true,
                    ..m.label(title_x, (bar.y0 + bar.y1) / 2.0, label, Anchor::Middle)
                });
                right = right.max(title_x + m.line).max(label_x + tick_w);
                y = bar.y1 + m.cap + SWATCH_GAP_PX;
            }
            ColorKey::Categories(entries) => {
                (right, y) = swatches(scene, entries, (x, y), m);
            }
        }
        let (r, bottom) = swatches(scene, &self.swatches, (x, y), m);
        (right.max(r), bottom.max(y))
    }
}

/// A usable linear range: `range` if it is finite and increasing, (0, 1) if it or its span
/// is not finite (no data, or data beyond any drawable range), else widened about its low end.
fn widen((lo, hi): (f64, f64)) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite() && (hi - lo).is_finite()) {
        (0.0, 1.0)
    } else if hi > lo {
        (lo, hi)
    } else {
        widen_linear(lo)
    }
}

/// Draws one swatch and text per entry, a row each from `at` down; returns the right edge and
/// the bottom of the last row.
fn swatches(
    scene: &mut Scene,
    entries: &[(String, [u8; 3])],
    at: (f64, f64),
    m: &Metrics,
) -> (f64, f64) {
    let side = m.line.round();
    let row_h = m.line + SWATCH_ROW_GAP_PX;
    let (x, mut y) = at;
    let mut right = x;
    for (text, color) in entries {
        scene.prims.push(Prim::Fill {
            rect: Rect::new(x, y, side, side),
            color: *color,
        });
        let tx = x + side + SWATCH_GAP_PX;
        scene.text(m.label(tx, y + (side - m.cap) / 2.0, text.trim(), Anchor::Start));
        right = right.max(tx + m.width(text.trim()));
        y += row_h;
    }
    (right, y)
}

#[cfg(test)]
mod tests {
    use super::super::{rasterize, svg_document, viridis, WALL_GREY};
    use super::*;

    fn image(discs: Vec<Disc>, diameter_m: f64) -> ParticleImage {
        ParticleImage {
            title: "p (Pa) at t = 0 s".into(),
            x_label: "x (m)".into(),
            y_label: "y (m)".into(),
            discs,
            diameter_m,
            key: ColorKey::Bar {
                label: "p (Pa)".into(),
                range: (0.0, 1.0),
                map: viridis,
            },
            swatches: vec![("wall".into(), WALL_GREY)],
        }
    }

    /// The particle layer's top-left corner and size.
    fn layer(scene: &Scene) -> ((u32, u32), (u32, u32)) {
        scene
            .prims
            .iter()
            .find_map(|p| match p {
                Prim::Image {
                    at,
                    width,
                    height,
                    id: "particles",
                    ..
                } => Some((*at, (*width, *height))),
                _ => None,
            })
            .expect("no particle layer")
    }

    #[test]
    fn equal_aspect_and_discs_in_their_colours() {
        // A 2 m × 1 m lattice of 0.1 m discs, one red disc at (1, 0.5).
        let red = [0xFF, 0x00, 0x00];
        let mut discs = Vec::new();
        for i in 0..=20 {
            for j in 0..=10 {
                let (x, y) = (f64::from(i) * 0.1, f64::from(j) * 0.1);
                let color = if (i, j) == (10, 5) { red } else { viridis(0.5) };
                discs.push(Disc {
                    x_m: x,
                    y_m: y,
                    color,
                });
            }
        }
        let scene = image(discs, 0.1).scene().unwrap();
        let (at, (w, h)) = layer(&scene);
        // Extent 2.2 m × 1.2 m (one diameter of margin), fitted to 1000 × 700 px.
        assert_eq!((w, h), (1000, 545));
        let rgb = rasterize(&scene);
        let centre = |x_px: u32, y_px: u32| {
            let i = ((y_px * scene.width + x_px) * 3) as usize;
            [rgb[i], rgb[i + 1], rgb[i + 2]]
        };
        // The middle of the layer is the red disc's centre.
        assert_eq!(centre(at.0 + w / 2, at.1 + h / 2), red);
        assert_eq!(centre(at.0 + w / 2 + 50, at.1 + h / 2), viridis(0.5));
        let svg = svg_document(&scene);
        assert!(svg.contains(r#"<image id="particles""#));
        assert!(svg.contains(r#"<image id="colour-bar""#));
        assert!(svg.contains(">wall</text>"));
    }

    #[test]
    fn degenerate_input_still_renders() {
        let nan = Disc {
            x_m: f64::NAN,
            y_m: 0.0,
            color: WALL_GREY,
        };
        let far = |x_m: f64| Disc {
            x_m,
            y_m: 0.0,
            color: WALL_GREY,
        };
        for (discs, d) in [
            (vec![], 0.1),
            (vec![nan], 0.1),
            (vec![far(0.0)], 0.0),
            (vec![far(-1e308), far(1e308)], 1.0),
            (vec![far(1.0), far(2.0)], f64::NAN),
        ] {
            let scene = image(discs, d).scene().unwrap();
            let (_, (w, h)) = layer(&scene);
            assert!(w >= 1 && h >= 1);
            assert_eq!(
                rasterize(&scene).len(),
                (scene.width * scene.height * 3) as usize
            );
        }
        let mut flat = image(vec![far(0.0)], 0.1);
        flat.key = ColorKey::Bar {
            label: String::new(),
            range: (5.0, 5.0),
            map: viridis,
        };
        assert!(flat.scene().is_ok());
    }
}

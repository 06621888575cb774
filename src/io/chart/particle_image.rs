//! Particle images: every particle a filled disc at its position, in metres, with a colour key
//! (`pipesph plot`).
//!
//! * **Equal aspect**: one pixel is the same length along x and y. The plot area is the
//!   particles' extent (padded by one disc diameter) scaled to fit [`PARTICLE_LAYER_MAX_PX`];
//!   a long thin domain gives a long thin image.
//! * Each particle is a disc of [`ParticleImage::diameter_m`] (the particle spacing Δx, so a
//!   lattice looks like touching discs), at least [`MIN_DISC_DIAMETER_PX`] across, drawn in
//!   the order given (later on top) and not anti-aliased, so every disc keeps its exact
//!   colour.
//! * A key on the right: a continuous colour bar with ticks and a rotated label
//!   ([`ColorKey::Bar`]), or one swatch and name per category ([`ColorKey::Categories`]);
//!   extra swatches (walls, non-finite values) follow under it.
//!
//! The discs and the colour bar are raster layers (see [the chart module](super)): the SVG
//! embeds them as PNG images `particles` and `colour-bar`, so a 10⁶-particle snapshot gives a
//! file of the same order as a 10³-particle one.

use super::{
    bold, compact, font, rgb, text_size, ChartError, DrawResult, Figure, Layer, INK, TEXT_PX,
    TITLE_PX,
};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// Largest particle layer (plot area), in pixels (width, height): the extent is scaled by
/// one factor so that it fits.
pub const PARTICLE_LAYER_MAX_PX: (u32, u32) = (1000, 700);

/// Smallest disc drawn, in pixels: a finer particle would vanish.
pub const MIN_DISC_DIAMETER_PX: f64 = 2.0;

/// Margin around the particles' extent, in disc diameters.
const EDGE_PAD_DIAMETERS: f64 = 1.0;
/// Margin around the image [px].
const PAD: u32 = 12;
/// Height of the x tick labels and the x label under the plot [px].
const X_LABEL_AREA_PX: u32 = 52;
/// Space for the y label beside the y tick labels [px].
const Y_DESC_PX: u32 = 30;
/// Gap between the plot area and the key [px].
const KEY_GAP_PX: u32 = 40;
/// Width of the colour bar [px].
const COLORBAR_W_PX: u32 = 20;
/// Shortest colour bar [px]; a flatter plot gets a bar taller than itself.
const COLORBAR_MIN_H_PX: u32 = 160;
/// Tick length on the colour bar, and the gap to its labels [px].
const TICK_PX: u32 = 5;
/// Distance between x ticks, and between y ticks, at least [px] (room for a label such as
/// `2.5e-4`).
const X_TICK_SPACING_PX: u32 = 90;
const Y_TICK_SPACING_PX: u32 = 50;
/// Vertical distance between colour bar ticks, at least [px].
const COLORBAR_TICK_SPACING_PX: u32 = 40;
/// Side of a swatch and height of one key row [px].
const SWATCH_PX: u32 = 18;
/// Gap between a swatch and its text, and between key rows [px].
const SWATCH_GAP_PX: u32 = 8;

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

/// Where everything of a [`ParticleImage`] goes.
struct Layout {
    /// x and y ranges of the plot area [m].
    x_m: (f64, f64),
    y_m: (f64, f64),
    px_per_m: f64,
    /// Width of the y tick labels and the y label, left of the plot [px].
    y_area: u32,
    /// Top-left corner and size of the plot area [px].
    plot_at: (u32, u32),
    plot_size: (u32, u32),
    /// Left edge of the key [px].
    key_x: u32,
    bar_h: u32,
    width: u64,
    height: u64,
}

impl ParticleImage {
    /// Writes `stem.png` and `stem.svg` (stem has no extension); returns both paths.
    pub fn write_png_and_svg(&self, stem: &Path) -> Result<(PathBuf, PathBuf), ChartError> {
        super::write_png_and_svg(self, stem)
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

    fn layout(&self) -> Layout {
        let ((x0, x1), (y0, y1)) = self.extent_m();
        let (max_w, max_h) = (
            f64::from(PARTICLE_LAYER_MAX_PX.0),
            f64::from(PARTICLE_LAYER_MAX_PX.1),
        );
        let px_per_m = (max_w / (x1 - x0)).min(max_h / (y1 - y0));
        let w = ((x1 - x0) * px_per_m).round().clamp(1.0, max_w);
        let h = ((y1 - y0) * px_per_m).round().clamp(1.0, max_h);
        // Exactly equal aspect after rounding: widen the ranges about their centres.
        let fit = |(lo, hi): (f64, f64), px: f64| {
            let (mid, half) = ((lo + hi) / 2.0, px / px_per_m / 2.0);
            (mid - half, mid + half)
        };
        let (x_m, y_m) = (fit((x0, x1), w), fit((y0, y1), h));
        let (w, h) = (w as u32, h as u32);
        let label_w = |v: f64| text_size(&compact(v), &font(TEXT_PX)).0;
        let y_area = label_w(y_m.0).max(label_w(y_m.1)) + 12 + Y_DESC_PX;
        let top = if self.title.trim().is_empty() {
            PAD
        } else {
            2 * PAD + text_size(&self.title, &bold(TITLE_PX)).1
        };
        let plot_at = (PAD + y_area, top);
        let key_x = plot_at.0 + w + KEY_GAP_PX;
        let bar_h = h.max(COLORBAR_MIN_H_PX);
        let (key_w, key_h) = self.key_size(bar_h);
        let title_w = u64::from(text_size(&self.title, &bold(TITLE_PX)).0 + 2 * PAD);
        Layout {
            x_m,
            y_m,
            px_per_m,
            y_area,
            plot_at,
            plot_size: (w, h),
            key_x,
            bar_h,
            width: u64::from(key_x + key_w + PAD).max(title_w),
            height: u64::from((top + h + X_LABEL_AREA_PX).max(top + key_h) + PAD),
        }
    }

    /// Width and height of the key: the bar or the categories, then the swatches [px].
    fn key_size(&self, bar_h: u32) -> (u32, u32) {
        let text_w = |t: &str| text_size(t.trim(), &font(TEXT_PX)).0;
        let rows = |entries: &[(String, [u8; 3])]| {
            let w = entries.iter().map(|(t, _)| text_w(t)).max().unwrap_or(0);
            (
                SWATCH_PX + SWATCH_GAP_PX + w,
                entries.len() as u32 * (SWATCH_PX + SWATCH_GAP_PX),
            )
        };
        let (key_w, key_h) = match &self.key {
            ColorKey::Bar { label, range, .. } => {
                let ticks = bar_ticks(*range, bar_h);
                let tick_w = ticks
                    .iter()
                    .map(|&v| text_w(&compact(v)))
                    .max()
                    .unwrap_or(0);
                let label_h = text_size(label, &font(TEXT_PX)).1;
                (
                    COLORBAR_W_PX + 2 * TICK_PX + tick_w + SWATCH_GAP_PX + label_h,
                    bar_h + SWATCH_GAP_PX + TEXT_PX as u32 / 2,
                )
            }
            ColorKey::Categories(entries) => rows(entries),
        };
        let (swatch_w, swatch_h) = rows(&self.swatches);
        (key_w.max(swatch_w), key_h + swatch_h)
    }

    /// The discs rasterised into the plot area's pixels (plain discs: exact colours).
    fn particle_layer(&self, l: &Layout) -> Vec<u8> {
        let (w, h) = (l.plot_size.0 as usize, l.plot_size.1 as usize);
        let mut rgb = vec![0xFF; 3 * w * h];
        let r = (self.diameter_m * l.px_per_m).max(MIN_DISC_DIAMETER_PX) / 2.0;
        for d in &self.discs {
            let (cx, cy) = (
                (d.x_m - l.x_m.0) * l.px_per_m,
                (l.y_m.1 - d.y_m) * l.px_per_m,
            );
            if !(cx.is_finite() && cy.is_finite()) {
                continue;
            }
            // Pixels whose centres lie in the disc; the range casts saturate off the image.
            let columns = ((cx - r - 0.5).ceil().max(0.0) as usize)
                ..((cx + r + 0.5).ceil().max(0.0) as usize).min(w);
            let rows = ((cy - r - 0.5).ceil().max(0.0) as usize)
                ..((cy + r + 0.5).ceil().max(0.0) as usize).min(h);
            for y in rows {
                for x in columns.clone() {
                    let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                    if dx * dx + dy * dy <= r * r {
                        rgb[3 * (y * w + x)..][..3].copy_from_slice(&d.color);
                    }
                }
            }
        }
        rgb
    }

    /// Draws the swatches `entries` downwards from `(x, y)`; returns the y under them.
    fn draw_swatches<DB: DrawingBackend>(
        root: &DrawingArea<DB, Shift>,
        entries: &[(String, [u8; 3])],
        (x, mut y): (i32, i32),
    ) -> Result<i32, DrawingAreaErrorKind<DB::ErrorType>> {
        let side = SWATCH_PX as i32;
        for (text, color) in entries {
            root.draw(&Rectangle::new(
                [(x, y), (x + side, y + side)],
                rgb(*color).filled(),
            ))?;
            let style = font(TEXT_PX).pos(Pos::new(HPos::Left, VPos::Center));
            root.draw_text(
                text.trim(),
                &style,
                (x + side + SWATCH_GAP_PX as i32, y + side / 2),
            )?;
            y += side + SWATCH_GAP_PX as i32;
        }
        Ok(y)
    }
}

/// Values of the colour bar's ticks over `range` on a bar `bar_h` pixels high.
fn bar_ticks(range: (f64, f64), bar_h: u32) -> Vec<f64> {
    let (lo, hi) = widen(range);
    RangedCoordf64::from(lo..hi).key_points((bar_h / COLORBAR_TICK_SPACING_PX).max(2) as usize)
}

impl Figure for ParticleImage {
    fn size_px(&self) -> (u64, u64) {
        let l = self.layout();
        (l.width, l.height)
    }

    fn layers(&self) -> Vec<Layer> {
        let l = self.layout();
        let mut layers = vec![Layer {
            id: "particles",
            at: l.plot_at,
            size: l.plot_size,
            rgb: self.particle_layer(&l),
        }];
        if let ColorKey::Bar { map, .. } = &self.key {
            let rgb = (0..l.bar_h)
                .flat_map(|row| {
                    let c = map(1.0 - (f64::from(row) + 0.5) / f64::from(l.bar_h));
                    std::iter::repeat_n(c, COLORBAR_W_PX as usize).flatten()
                })
                .collect();
            layers.push(Layer {
                id: "colour-bar",
                at: (l.key_x, l.plot_at.1),
                size: (COLORBAR_W_PX, l.bar_h),
                rgb,
            });
        }
        layers
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let l = self.layout();
        let title = bold(TITLE_PX).pos(Pos::new(HPos::Center, VPos::Top));
        root.draw_text(
            self.title.trim(),
            &title,
            ((l.width / 2) as i32, PAD as i32),
        )?;

        // Axes in metres around the particle layer: the chart's plot area is the layer.
        let (w, h) = l.plot_size;
        let area = root.clone().shrink(
            (l.plot_at.0 - l.y_area, l.plot_at.1),
            (l.y_area + w, h + X_LABEL_AREA_PX),
        );
        let mut chart = ChartBuilder::on(&area)
            .x_label_area_size(X_LABEL_AREA_PX)
            .y_label_area_size(l.y_area)
            .build_cartesian_2d(l.x_m.0..l.x_m.1, l.y_m.0..l.y_m.1)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels((w / X_TICK_SPACING_PX).max(2) as usize)
            .y_labels((h / Y_TICK_SPACING_PX).max(2) as usize)
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .label_style(font(TEXT_PX))
            .axis_desc_style(font(TEXT_PX))
            .x_label_formatter(&|v| compact(*v))
            .y_label_formatter(&|v| compact(*v))
            .axis_style(INK)
            .draw()?;
        let frame = [(l.x_m.0, l.y_m.0), (l.x_m.1, l.y_m.1)];
        chart
            .plotting_area()
            .draw(&Rectangle::new(frame, INK.stroke_width(1)))?;

        let (x, top) = (l.key_x as i32, l.plot_at.1 as i32);
        let mut y = top;
        match &self.key {
            ColorKey::Bar { label, range, .. } => {
                let (bar_w, bar_h) = (COLORBAR_W_PX as i32, l.bar_h as i32);
                root.draw(&Rectangle::new(
                    [(x, top), (x + bar_w, top + bar_h)],
                    INK.stroke_width(1),
                ))?;
                let (lo, hi) = widen(*range);
                let tick = TICK_PX as i32;
                let mut right = x + bar_w;
                for v in bar_ticks(*range, l.bar_h) {
                    let ty = top + ((hi - v) / (hi - lo) * f64::from(bar_h)).round() as i32;
                    root.draw(&PathElement::new(
                        [(x + bar_w, ty), (x + bar_w + tick, ty)],
                        INK,
                    ))?;
                    let style = font(TEXT_PX).pos(Pos::new(HPos::Left, VPos::Center));
                    let text = compact(v);
                    root.draw_text(&text, &style, (x + bar_w + 2 * tick, ty))?;
                    right =
                        right.max(x + bar_w + 2 * tick + text_size(&text, &font(TEXT_PX)).0 as i32);
                }
                let rotated = font(TEXT_PX)
                    .transform(FontTransform::Rotate270)
                    .pos(Pos::new(HPos::Center, VPos::Top));
                root.draw_text(
                    label.trim(),
                    &rotated,
                    (right + SWATCH_GAP_PX as i32, top + bar_h / 2),
                )?;
                y = top + bar_h + SWATCH_GAP_PX as i32 + TEXT_PX as i32 / 2;
            }
            ColorKey::Categories(entries) => {
                y = Self::draw_swatches(root, entries, (x, y))?;
            }
        }
        Self::draw_swatches(root, &self.swatches, (x, y))?;
        Ok(())
    }
}

/// `(lo, hi)` if finite and increasing; a single value widened about itself; else `(0, 1)`.
fn widen((lo, hi): (f64, f64)) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite() && (hi - lo).is_finite()) {
        (0.0, 1.0)
    } else if hi > lo {
        (lo, hi)
    } else {
        let half = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - half, lo + half)
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{read_png, scratch, svg_texts};
    use super::super::{viridis, WALL_GREY};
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
        let img = image(discs, 0.1);
        let l = img.layout();
        // Extent 2.2 m × 1.2 m (one diameter of margin), fitted to 1000 × 700 px.
        assert_eq!(l.plot_size, (1000, 545));
        let (png, svg) = img
            .write_png_and_svg(&scratch("particles").join("p"))
            .unwrap();
        let (width, _, rgb) = read_png(&png);
        let at = |x: u32, y: u32| {
            let i = 3 * (y * width + x) as usize;
            [rgb[i], rgb[i + 1], rgb[i + 2]]
        };
        // The middle of the plot area is the red disc's centre; a disc to the right is not.
        let (cx, cy) = (l.plot_at.0 + 500, l.plot_at.1 + 545 / 2);
        assert_eq!(at(cx, cy), red);
        assert_eq!(at(cx + 45, cy), viridis(0.5));
        let svg = std::fs::read_to_string(svg).unwrap();
        for needle in [r#"<image id="particles""#, r#"<image id="colour-bar""#] {
            assert!(svg.contains(needle), "{needle}");
        }
        let texts = svg_texts(&svg);
        for needle in ["wall", "x (m)"] {
            assert!(
                texts.iter().any(|t| t == needle),
                "{needle} not in {texts:?}"
            );
        }
    }

    #[test]
    fn degenerate_input_still_renders() {
        let disc = |x_m: f64| Disc {
            x_m,
            y_m: 0.0,
            color: WALL_GREY,
        };
        for (k, (discs, d)) in [
            (vec![], 0.1),
            (vec![disc(f64::NAN)], 0.1),
            (vec![disc(0.0)], 0.0),
            (vec![disc(-1e308), disc(1e308)], 1.0),
            (vec![disc(1.0), disc(2.0)], f64::NAN),
        ]
        .into_iter()
        .enumerate()
        {
            let img = image(discs, d);
            let l = img.layout();
            assert!(l.plot_size.0 >= 1 && l.plot_size.1 >= 1);
            img.write_png_and_svg(&scratch("degenerate").join(format!("d{k}")))
                .unwrap();
        }
        let mut flat = image(vec![disc(0.0)], 0.1);
        flat.key = ColorKey::Bar {
            label: String::new(),
            range: (5.0, 5.0),
            map: viridis,
        };
        flat.write_png_and_svg(&scratch("flat").join("f")).unwrap();
    }
}

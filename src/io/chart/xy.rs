//! x–y charts: a [`Chart`] of [`Panel`]s, each with its [`Series`].

use super::{
    bold, compact, font, palette_color, rgb, text_size, ChartError, DrawResult, Figure, Layer, INK,
    TEXT_PX, TITLE_PX,
};
use plotters::chart::SeriesAnno;
use plotters::coord::combinators::{BindKeyPoints, LogCoord, WithKeyPoints};
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// How a [`Series`] is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Style {
    /// A solid line through the points, in order.
    #[default]
    Line,
    /// One filled marker per point, no line.
    Markers,
    /// A solid line with a filled marker at every point.
    LineAndMarkers,
    /// A dashed line through the points, in order.
    Dashed,
}

impl Style {
    fn has_line(self) -> bool {
        self != Style::Markers
    }

    fn has_markers(self) -> bool {
        matches!(self, Style::Markers | Style::LineAndMarkers)
    }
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
    /// Marker shape by index into the cycle circle, square, triangle, cross; None → the next
    /// shape among the series drawn with markers.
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
    /// Linear axis.
    #[default]
    Linear,
    /// Base-10 logarithmic axis; values ≤ 0 are skipped.
    Log10,
}

impl Scale {
    fn admits(self, v: f64) -> bool {
        v.is_finite() && (self == Scale::Linear || v > 0.0)
    }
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
    /// None → the data's range with a margin
    pub x_range: Option<(f64, f64)>,
    /// None → the data's range with a margin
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

    /// The points of `series` the axes can show, split into runs where a point is skipped.
    fn runs(&self, series: &Series) -> Vec<Vec<(f64, f64)>> {
        series
            .points
            .split(|&(x, y)| !(self.x_scale.admits(x) && self.y_scale.admits(y)))
            .filter(|run| !run.is_empty())
            .map(<[_]>::to_vec)
            .collect()
    }

    /// The range of one axis: the given one when usable, else the data's with a margin.
    fn range(&self, vertical: bool) -> (f64, f64) {
        let (scale, given) = if vertical {
            (self.y_scale, self.y_range)
        } else {
            (self.x_scale, self.x_range)
        };
        if let Some((lo, hi)) = given {
            if scale.admits(lo) && scale.admits(hi) && hi > lo {
                return (lo, hi);
            }
        }
        let values = self.series.iter().flat_map(|s| {
            s.points
                .iter()
                .filter(|&&(x, y)| self.x_scale.admits(x) && self.y_scale.admits(y))
                .map(move |&(x, y)| if vertical { y } else { x })
        });
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        padded(scale, lo, hi)
    }
}

/// Fraction of the data span added on each side of an automatic range.
const RANGE_MARGIN: f64 = 0.05;

/// `lo..hi` of the data widened by [`RANGE_MARGIN`] (in decades on a log axis); an empty or
/// single-valued range is widened to something drawable.
fn padded(scale: Scale, lo: f64, hi: f64) -> (f64, f64) {
    match scale {
        _ if !(lo.is_finite() && hi.is_finite()) => match scale {
            Scale::Linear => (0.0, 1.0),
            Scale::Log10 => (1.0, 10.0),
        },
        Scale::Linear => {
            let span = hi - lo;
            let pad = if span > 0.0 {
                RANGE_MARGIN * span
            } else if lo != 0.0 {
                0.1 * lo.abs()
            } else {
                1.0
            };
            (lo - pad, hi + pad)
        }
        Scale::Log10 => {
            // At least one decade, so the axis carries labels to read the values by: within a
            // narrower range plotters labels no point, and the tiniest spread fills the panel.
            let decades = (hi / lo).log10();
            let pad = 10f64.powf((RANGE_MARGIN * decades).max((1.0 - decades) / 2.0));
            (lo / pad, hi * pad)
        }
    }
}

/// A grid of panels under an overall title, written as PNG and SVG.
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

/// Width of series lines [px].
const LINE_WIDTH_PX: u32 = 2;
/// Marker radius [px].
const MARKER_RADIUS_PX: i32 = 5;
/// Dash and gap of a [`Style::Dashed`] line [px].
const DASH_PX: (u32, u32) = (8, 5);
/// Height of one legend row as a fraction of the plot's height (a 20 px row of a plot about
/// 450 px high).
const LEGEND_ROW_FRACTION: f64 = 0.045;
/// Length of a legend entry's line sample [px].
const LEGEND_LINE_PX: u32 = 24;
/// Margin around a panel [px].
const PANEL_MARGIN_PX: u32 = 12;
/// Height of the x tick labels and the x label under the plot [px].
const X_LABEL_AREA_PX: u32 = 52;
/// Space for the y label beside the y tick labels [px].
const Y_DESC_PX: u32 = 30;
/// Offset of an annotation from its point [px].
const ANNOTATION_OFFSET_PX: (i32, i32) = (7, -20);
/// Grid line colours (major, minor).
const GRID: (RGBColor, RGBColor) = (RGBColor(0xDD, 0xDD, 0xDD), RGBColor(0xF2, 0xF2, 0xF2));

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

    /// Writes `stem.png` and `stem.svg` (stem has no extension); returns both paths.
    pub fn write_png_and_svg(&self, stem: &Path) -> Result<(PathBuf, PathBuf), ChartError> {
        super::write_png_and_svg(self, stem)
    }

    fn grid(&self) -> (usize, usize) {
        let columns = self.columns.clamp(1, self.panels.len().max(1));
        (self.panels.len().div_ceil(columns).max(1), columns)
    }

    fn title_height_px(&self) -> u64 {
        if self.title.trim().is_empty() {
            0
        } else {
            u64::from(text_size(&self.title, &bold(TITLE_PX)).1) + 2 * u64::from(PANEL_MARGIN_PX)
        }
    }
}

impl Figure for Chart {
    fn size_px(&self) -> (u64, u64) {
        let (rows, columns) = self.grid();
        let (w, h) = self.panel_size_px;
        (
            columns as u64 * u64::from(w),
            rows as u64 * u64::from(h) + self.title_height_px(),
        )
    }

    fn layers(&self) -> Vec<Layer> {
        Vec::new()
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let (top, cells) = root.split_vertically(self.title_height_px() as i32);
        if !self.title.trim().is_empty() {
            let (w, h) = top.dim_in_pixel();
            let style = bold(TITLE_PX).pos(Pos::new(HPos::Center, VPos::Center));
            top.draw_text(self.title.trim(), &style, ((w / 2) as i32, (h / 2) as i32))?;
        }
        for (panel, area) in self.panels.iter().zip(cells.split_evenly(self.grid())) {
            draw_panel(&area, panel)?;
        }
        Ok(())
    }
}

/// Draws `panel` filling `area`, on the axis types its scales ask for.
fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, panel: &Panel) -> DrawResult<DB> {
    let ((x0, x1), (y0, y1)) = (panel.range(false), panel.range(true));
    match (panel.x_scale, panel.y_scale) {
        (Scale::Linear, Scale::Linear) => plot(area, panel, x0..x1, y0..y1),
        (Scale::Linear, Scale::Log10) => plot(area, panel, x0..x1, log_axis(y0, y1)),
        (Scale::Log10, Scale::Linear) => plot(area, panel, log_axis(x0, x1), y0..y1),
        (Scale::Log10, Scale::Log10) => plot(area, panel, log_axis(x0, x1), log_axis(y0, y1)),
    }
}

/// Most labelled ticks on a log axis.
const MAX_LOG_TICKS: usize = 10;

/// A log axis over `lo..hi` labelled at [`log_ticks`], with the light grid at every integer
/// multiple of the powers of ten (plotters' own choice labels only the ticks of the upper
/// decade of an axis from 0.0029 to 0.03, for example).
fn log_axis(lo: f64, hi: f64) -> WithKeyPoints<LogCoord<f64>> {
    (lo..hi)
        .log_scale()
        .with_key_points(log_ticks(lo, hi))
        .with_light_points(multiples_in(lo, hi, &[1, 2, 3, 4, 5, 6, 7, 8, 9], 1))
}

/// The labelled ticks of a log axis: the densest of every integer multiple, 1-2-5 or the
/// powers of ten alone (then every n-th power) that puts at most [`MAX_LOG_TICKS`] in the range.
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    for mantissas in [&[1, 2, 3, 4, 5, 6, 7, 8, 9][..], &[1, 2, 5], &[1]] {
        let ticks = multiples_in(lo, hi, mantissas, 1);
        if ticks.len() <= MAX_LOG_TICKS {
            return ticks;
        }
    }
    let decades = multiples_in(lo, hi, &[1], 1).len();
    multiples_in(lo, hi, &[1], decades.div_ceil(MAX_LOG_TICKS))
}

/// `m · 10^k` for every mantissa `m` and every `every`-th power `k` with the product in `lo..=hi`.
fn multiples_in(lo: f64, hi: f64, mantissas: &[u32], every: usize) -> Vec<f64> {
    if !(lo > 0.0 && hi >= lo && hi.is_finite()) {
        return Vec::new();
    }
    let (first, last) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    // Rounded through the decimal text, so 3 · 10^-3 is the 0.003 a label shows.
    let value = |m: u32, k: i32| format!("{m}e{k}").parse::<f64>().unwrap_or(f64::NAN);
    (first..=last)
        .step_by(every.max(1))
        .flat_map(|k| mantissas.iter().map(move |&m| value(m, k)))
        .filter(|v| (lo..=hi).contains(v))
        .collect()
}

/// Marker shapes, cycled by index: circle, square, triangle, diamond, inverted triangle, cross.
const MARKER_SHAPES: usize = 6;

/// The outline of marker shape `index` (see [`MARKER_SHAPES`]) around (0, 0) [px].
fn marker_outline(index: usize) -> Vec<(i32, i32)> {
    let r = f64::from(MARKER_RADIUS_PX);
    let polygon = |corners: usize, radius: f64, turn: f64| -> Vec<(i32, i32)> {
        (0..corners)
            .map(|k| {
                let a = std::f64::consts::TAU * (k as f64 / corners as f64 + turn);
                (
                    (radius * a.sin()).round() as i32,
                    (-radius * a.cos()).round() as i32,
                )
            })
            .collect()
    };
    match index % MARKER_SHAPES {
        0 => polygon(16, r, 0.0),
        1 => polygon(4, r * 1.15, 0.125),
        2 => polygon(3, r * 1.3, 0.0),
        3 => polygon(4, r * 1.3, 0.0),
        4 => polygon(3, r * 1.3, 0.5),
        _ => {
            // A diagonal cross: an X of two bars `w` wide.
            let (a, w) = (r.round() as i32, (r / 3.0).round() as i32);
            vec![
                (-a, -a + w),
                (-a + w, -a),
                (0, -w),
                (a - w, -a),
                (a, -a + w),
                (w, 0),
                (a, a - w),
                (a - w, a),
                (0, w),
                (-a + w, a),
                (-a, a - w),
                (-w, 0),
            ]
        }
    }
}

/// The legend place that hides the least data: each series counts the fraction of its points
/// under the legend's box (so a densely sampled line weighs as much as a few markers), the box
/// 40 % of the plot wide and one [`LEGEND_ROW_FRACTION`] high per entry. Corners first, then
/// the middles of the top and bottom edges.
fn legend_corner(panel: &Panel, x: (f64, f64), y: (f64, f64)) -> SeriesLabelPosition {
    let unit = |scale: Scale, (lo, hi): (f64, f64), v: f64| match scale {
        Scale::Linear => (v - lo) / (hi - lo),
        Scale::Log10 => (v / lo).log10() / (hi / lo).log10(),
    };
    let entries = panel
        .series
        .iter()
        .filter(|s| !s.label.trim().is_empty())
        .count();
    let h = (LEGEND_ROW_FRACTION * (entries as f64 + 1.0)).min(0.9);
    let (top, bottom) = ((1.0 - h, 1.0), (0.0, h));
    let (left, middle, right) = ((0.0, 0.4), (0.3, 0.7), (0.6, 1.0));
    let places = [
        (SeriesLabelPosition::UpperRight, right, top),
        (SeriesLabelPosition::UpperLeft, left, top),
        (SeriesLabelPosition::LowerRight, right, bottom),
        (SeriesLabelPosition::LowerLeft, left, bottom),
        (SeriesLabelPosition::LowerMiddle, middle, bottom),
        (SeriesLabelPosition::UpperMiddle, middle, top),
    ];
    let series: Vec<Vec<(f64, f64)>> = panel
        .series
        .iter()
        .map(|s| {
            let points = panel.runs(s).into_iter().flatten();
            points
                .map(|(px, py)| (unit(panel.x_scale, x, px), unit(panel.y_scale, y, py)))
                .collect()
        })
        .collect();
    let inside = |(lo, hi): (f64, f64), v: f64| (lo..=hi).contains(&v);
    let hidden = |bx: (f64, f64), by: (f64, f64)| -> f64 {
        series
            .iter()
            .filter(|points| !points.is_empty())
            .map(|points| {
                let under = points
                    .iter()
                    .filter(|&&(u, v)| inside(bx, u) && inside(by, v));
                under.count() as f64 / points.len() as f64
            })
            .sum()
    };
    places
        .into_iter()
        .map(|(place, bx, by)| (place, hidden(bx, by)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(SeriesLabelPosition::UpperRight, |(place, _)| place)
}

/// Gives the series of `anno` the legend entry `label` (when there is one): its line and/or
/// marker beside the text.
fn add_legend<'a, DB: DrawingBackend + 'a>(
    anno: &mut SeriesAnno<'a, DB>,
    label: Option<&str>,
    style: Style,
    line: ShapeStyle,
    shape: usize,
    color: RGBColor,
) {
    let Some(label) = label else { return };
    let swatch_line = if style.has_line() {
        line
    } else {
        TRANSPARENT.into()
    };
    let swatch_marker: ShapeStyle = if style.has_markers() {
        color.filled()
    } else {
        TRANSPARENT.filled()
    };
    // A solid line is one dash as long as the swatch.
    let (dash, gap) = if style == Style::Dashed {
        DASH_PX
    } else {
        (LEGEND_LINE_PX, 0)
    };
    anno.label(label).legend(move |at| {
        EmptyElement::at(at)
            + plotters::element::DashedPathElement::new(
                [(0, 0), (LEGEND_LINE_PX as i32, 0)],
                dash,
                gap,
                swatch_line,
            )
            + Polygon::new(
                marker_outline(shape)
                    .into_iter()
                    .map(|(x, y)| (x + LEGEND_LINE_PX as i32 / 2, y))
                    .collect::<Vec<_>>(),
                swatch_marker,
            )
    });
}

/// Draws `panel` in `area` on the axes `x` and `y` (linear or logarithmic).
fn plot<DB, X, Y>(area: &DrawingArea<DB, Shift>, panel: &Panel, x: X, y: Y) -> DrawResult<DB>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let (x_range, y_range) = (panel.range(false), panel.range(true));
    let widest_y_label = [y_range.0, y_range.1, (y_range.0 + y_range.1) / 2.0]
        .iter()
        .map(|&v| text_size(&compact(v), &font(TEXT_PX)).0 + 12)
        .max()
        .unwrap_or(0);
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(PANEL_MARGIN_PX)
        .x_label_area_size(X_LABEL_AREA_PX)
        .y_label_area_size(widest_y_label.max(40) + Y_DESC_PX);
    if !panel.title.trim().is_empty() {
        builder.caption(panel.title.trim(), bold(TEXT_PX + 2.0));
    }
    let mut chart = builder.build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .label_style(font(TEXT_PX))
        .axis_desc_style(font(TEXT_PX))
        .x_label_formatter(&|v| compact(*v))
        .y_label_formatter(&|v| compact(*v))
        .bold_line_style(GRID.0)
        .light_line_style(GRID.1)
        .axis_style(INK)
        .draw()?;

    let mut next_marker = 0;
    let mut legend = false;
    for (k, series) in panel.series.iter().enumerate() {
        let color = rgb(series.color.unwrap_or_else(|| palette_color(k)));
        let shape = series.marker.unwrap_or(next_marker);
        if series.style.has_markers() && series.marker.is_none() {
            next_marker += 1;
        }
        let line = color.stroke_width(LINE_WIDTH_PX);
        let mut label = Some(series.label.trim()).filter(|l| !l.is_empty());
        legend |= label.is_some();
        let style = series.style;
        for run in panel.runs(series) {
            // The legend entry goes on the last part drawn of the first run.
            if style == Style::Dashed {
                let anno = chart.draw_series(DashedLineSeries::new(
                    run.clone(),
                    DASH_PX.0,
                    DASH_PX.1,
                    line,
                ))?;
                add_legend(anno, label.take(), style, line, shape, color);
            } else if style.has_line() {
                let anno = chart.draw_series(LineSeries::new(run.clone(), line))?;
                if !style.has_markers() {
                    add_legend(anno, label.take(), style, line, shape, color);
                }
            }
            if style.has_markers() {
                let anno = chart.draw_series(run.iter().map(|&p| {
                    EmptyElement::at(p) + Polygon::new(marker_outline(shape), color.filled())
                }))?;
                add_legend(anno, label.take(), style, line, shape, color);
            }
        }
    }
    let annotations = panel
        .annotations
        .iter()
        .filter(|(ax, ay, _)| panel.x_scale.admits(*ax) && panel.y_scale.admits(*ay));
    chart.draw_series(annotations.map(|(ax, ay, text)| {
        EmptyElement::at((*ax, *ay))
            + Text::new(text.clone(), ANNOTATION_OFFSET_PX, font(TEXT_PX - 2.0))
    }))?;
    if legend {
        chart
            .configure_series_labels()
            .position(legend_corner(panel, x_range, y_range))
            .label_font(font(TEXT_PX))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(0xBB, 0xBB, 0xBB))
            .draw()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::tests::{read_png, scratch, svg_texts};
    use super::*;

    fn panel(style: Style, points: Vec<(f64, f64)>) -> Panel {
        let mut p = Panel::new("density", "x (m)", "rho (kg/m^3)");
        p.series.push(Series::new("sph", points, style));
        p
    }

    #[test]
    fn png_and_svg_name_the_axes_and_series() {
        let dir = scratch("xy");
        let mut p = panel(
            Style::LineAndMarkers,
            vec![(0.0, 1.0), (1.0, 2.0), (2.0, 1.5)],
        );
        p.series.push(Series::new(
            "exact",
            vec![(0.0, 1.1), (2.0, 1.6)],
            Style::Dashed,
        ));
        p.annotations.push((1.0, 2.0, "D/dx = 20".into()));
        let (png, svg) = Chart::new("two panels", 2, vec![p.clone(), p])
            .write_png_and_svg(&dir.join("c"))
            .unwrap();
        let (w, h, pixels) = read_png(&png);
        assert_eq!(w, 2 * DEFAULT_PANEL_SIZE.0);
        assert!(h > DEFAULT_PANEL_SIZE.1);
        // The first series' colour is drawn (the line and the markers).
        let blue = palette_color(0);
        let ink = pixels.chunks_exact(3).filter(|p| *p == blue).count();
        assert!(ink > 200, "{ink} pixels of the series colour");
        let texts = svg_texts(&std::fs::read_to_string(svg).unwrap());
        for needle in [
            "x (m)",
            "rho (kg/m^3)",
            "sph",
            "exact",
            "D/dx = 20",
            "two panels",
        ] {
            assert!(
                texts.iter().any(|t| t == needle),
                "the SVG lacks {needle}: {texts:?}"
            );
        }
    }

    #[test]
    fn bad_data_is_skipped_and_an_empty_panel_still_renders() {
        let dir = scratch("bad");
        let mut p = panel(
            Style::Line,
            vec![
                (0.0, 1.0),
                (f64::NAN, 2.0),
                (1.0, f64::INFINITY),
                (2.0, -1.0),
                (3.0, 3.0),
            ],
        );
        p.y_scale = Scale::Log10;
        assert_eq!(
            p.runs(&p.series[0]),
            vec![vec![(0.0, 1.0)], vec![(3.0, 3.0)]]
        );
        Chart::single(p)
            .write_png_and_svg(&dir.join("bad"))
            .unwrap();
        let mut empty = Panel::new("", "", "");
        empty.x_range = Some((1.0, 1.0));
        Chart::single(empty)
            .write_png_and_svg(&dir.join("empty"))
            .unwrap();
    }

    #[test]
    fn automatic_ranges_have_margins_and_given_ones_are_kept() {
        let mut p = panel(Style::Line, vec![(0.0, 10.0), (10.0, 20.0)]);
        assert_eq!(p.range(false), (-0.5, 10.5));
        p.y_range = Some((0.0, 100.0));
        assert_eq!(p.range(true), (0.0, 100.0));
        p.y_scale = Scale::Log10;
        p.y_range = Some((0.0, 100.0)); // unusable on a log axis: the data's range instead
                                        // Less than a decade of data: widened evenly (in decades) to one decade.
        let (lo, hi) = p.range(true);
        assert!(
            (hi / lo - 10.0).abs() < 1e-9 && (lo * hi - 200.0).abs() < 1e-9,
            "{lo} {hi}"
        );
        // Wider data: the margin alone.
        let (lo, hi) = padded(Scale::Log10, 1.0, 1e4);
        assert!((lo - 10f64.powf(-0.2)).abs() < 1e-12 && (hi - 10f64.powf(4.2)).abs() < 1e-9);
        assert_eq!(padded(Scale::Linear, 3.0, 3.0), (2.7, 3.3));
        assert_eq!(
            padded(Scale::Linear, f64::INFINITY, f64::NEG_INFINITY),
            (0.0, 1.0)
        );
    }

    #[test]
    fn a_log_axis_over_nearly_equal_values_still_has_labels() {
        // Errors equal to three digits (a study whose checks do not move): the y axis must
        // still carry numbers, not a bare line that makes 0.05 % look like the whole panel.
        let mut p = panel(
            Style::LineAndMarkers,
            vec![(98.5, 6.673e-3), (121.3, 6.670e-3), (171.3, 6.670e-3)],
        );
        (p.x_scale, p.y_scale) = (Scale::Log10, Scale::Log10);
        let (_, svg) = Chart::single(p)
            .write_png_and_svg(&scratch("narrow_log").join("c"))
            .unwrap();
        let texts = svg_texts(&std::fs::read_to_string(svg).unwrap());
        let numbers = texts.iter().filter(|t| t.parse::<f64>().is_ok()).count();
        assert!(numbers >= 4, "tick labels on both axes: {texts:?}");
    }

    #[test]
    fn log_ticks_label_every_decade_part_of_the_axis() {
        // 0.0029 to 0.03 (today's Poiseuille chart): labels below 0.01 too.
        let ticks = log_ticks(0.0029, 0.03);
        assert_eq!(ticks.first(), Some(&0.003));
        assert!(ticks.contains(&0.005) && ticks.contains(&0.03), "{ticks:?}");
        assert!(ticks.len() <= MAX_LOG_TICKS);
        // Three decades: 1-2-5; twelve decades: every second power.
        assert_eq!(log_ticks(1.0, 1000.0).len(), 10);
        assert_eq!(log_ticks(1.0, 1.0e-1), Vec::<f64>::new());
        let wide = log_ticks(1.0e-6, 1.0e6);
        assert!(
            wide.len() <= MAX_LOG_TICKS && wide.contains(&1.0e-6),
            "{wide:?}"
        );
        // The chart shows them.
        let mut p = panel(Style::LineAndMarkers, vec![(1.0, 0.0029), (2.0, 0.03)]);
        p.y_scale = Scale::Log10;
        let (_, svg) = Chart::single(p)
            .write_png_and_svg(&scratch("log_ticks").join("c"))
            .unwrap();
        let texts = svg_texts(&std::fs::read_to_string(svg).unwrap());
        assert!(texts.iter().any(|t| t == "0.005"), "{texts:?}");
    }

    #[test]
    fn the_legend_goes_where_the_data_is_not() {
        // Data rising from the lower left to the upper right: an upper-left corner is free.
        let p = panel(
            Style::Line,
            (0..=10).map(|i| (f64::from(i), f64::from(i))).collect(),
        );
        let corner = legend_corner(&p, p.range(false), p.range(true));
        assert!(matches!(
            corner,
            SeriesLabelPosition::UpperLeft | SeriesLabelPosition::LowerRight
        ));
    }

    #[test]
    fn under_arches_the_legend_goes_to_the_bottom_middle() {
        // Profiles that fill every corner (they rise from and fall to zero at both ends) but
        // leave the bottom middle free.
        let arch = |peak: f64| -> Vec<(f64, f64)> {
            (0..=100)
                .map(|i| f64::from(i) / 100.0)
                .map(|x| (x, peak * 4.0 * x * (1.0 - x)))
                .collect()
        };
        let mut p = panel(Style::Line, arch(1.0));
        p.series
            .push(Series::new("half", arch(0.5), Style::Markers));
        let place = legend_corner(&p, p.range(false), p.range(true));
        assert!(
            matches!(place, SeriesLabelPosition::LowerMiddle),
            "{place:?}"
        );
    }

    #[test]
    fn too_large_a_chart_is_refused_naming_the_file() {
        let mut chart = Chart::single(Panel::new("", "", ""));
        chart.panel_size_px = (20_000, 10);
        let e = chart
            .write_png_and_svg(&scratch("large").join("c"))
            .unwrap_err();
        assert!(matches!(e, ChartError::Size { width: 20_000, .. }), "{e}");
        assert!(e.to_string().contains("c.png"), "{e}");
    }
}

//! Tables of coloured cells: [`GridChart`].

use super::{bold, font, rgb, text_size, ChartError, DrawResult, Figure, Layer, TEXT_PX, TITLE_PX};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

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
/// `GRID_MIN_CELL_W`); the image grows with the table and is refused
/// ([`ChartError::Size`]) beyond [`super::MAX_SIDE_PX`] on a side.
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
/// Padding between a cell's text and its edges, and around the image [px].
const PAD: i32 = 10;
/// White gap between neighbouring cells [px].
const GAP: i32 = 2;
/// Height of one line of text, and the side of a legend swatch [px].
const LINE: i32 = 20;

/// Where everything of a [`GridChart`] goes [px].
struct Layout {
    width: i32,
    title_y: i32,
    x_label_y: i32,
    column_label_y: i32,
    /// Top-left corner of the cells.
    grid: (i32, i32),
    cell: (i32, i32),
    legend_y: i32,
    height: i32,
}

impl GridChart {
    /// Writes `stem.png` and `stem.svg` (stem has no extension); returns both paths.
    pub fn write_png_and_svg(&self, stem: &Path) -> Result<(PathBuf, PathBuf), ChartError> {
        super::write_png_and_svg(self, stem)
    }

    fn layout(&self) -> Layout {
        let has = |s: &str| !s.trim().is_empty();
        let widest = |texts: &mut dyn Iterator<Item = &str>, style: &TextStyle| {
            texts
                .map(|t| text_size(t.trim(), style).0 as i32)
                .max()
                .unwrap_or(0)
        };
        let body = font(TEXT_PX);
        let cell_texts = self.columns.iter().map(String::as_str);
        let cell_w = (widest(
            &mut cell_texts.chain(self.cells.iter().map(|c| c.text.as_str())),
            &body,
        ) + 2 * PAD)
            .max(GRID_MIN_CELL_W as i32);
        let row_label_w = widest(&mut self.rows.iter().map(String::as_str), &body).max(widest(
            &mut std::iter::once(self.y_label.as_str()),
            &bold(TEXT_PX),
        ));
        let cell = (cell_w, LINE + 2 * PAD);
        let grid_x = 2 * PAD + row_label_w;
        let title_y = PAD;
        let x_label_y = title_y + if has(&self.title) { LINE + 3 * PAD } else { 0 };
        let column_label_y = x_label_y + if has(&self.x_label) { LINE + PAD } else { 0 };
        let grid_y = column_label_y + LINE + PAD;
        let legend_y = grid_y + self.rows.len() as i32 * cell.1 + 2 * PAD;
        let legend_w = widest(&mut self.legend.iter().map(|(t, _)| t.as_str()), &body) + LINE + PAD;
        let title_w = text_size(self.title.trim(), &bold(TITLE_PX)).0 as i32 + 2 * PAD;
        Layout {
            width: (grid_x + self.columns.len() as i32 * cell.0)
                .max(PAD + legend_w)
                .max(title_w)
                + PAD,
            title_y,
            x_label_y,
            column_label_y,
            grid: (grid_x, grid_y),
            cell,
            legend_y,
            height: legend_y + self.legend.len() as i32 * (LINE + PAD) + PAD,
        }
    }
}

impl Figure for GridChart {
    fn size_px(&self) -> (u64, u64) {
        let l = self.layout();
        (l.width.max(0) as u64, l.height.max(0) as u64)
    }

    fn layers(&self) -> Vec<Layer> {
        Vec::new()
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let l = self.layout();
        let at = |h: HPos| Pos::new(h, VPos::Top);
        let middle = Pos::new(HPos::Center, VPos::Center);
        root.draw_text(
            self.title.trim(),
            &bold(TITLE_PX).pos(at(HPos::Center)),
            (l.width / 2, l.title_y),
        )?;
        let (n_cols, n_rows) = (self.columns.len() as i32, self.rows.len() as i32);
        let grid_mid = l.grid.0 + n_cols * l.cell.0 / 2;
        root.draw_text(
            self.x_label.trim(),
            &bold(TEXT_PX).pos(at(HPos::Center)),
            (grid_mid, l.x_label_y),
        )?;
        let label_right = l.grid.0 - PAD;
        root.draw_text(
            self.y_label.trim(),
            &bold(TEXT_PX).pos(at(HPos::Right)),
            (label_right, l.column_label_y),
        )?;
        for (c, label) in self.columns.iter().enumerate() {
            let x = l.grid.0 + c as i32 * l.cell.0 + l.cell.0 / 2;
            root.draw_text(
                label.trim(),
                &font(TEXT_PX).pos(at(HPos::Center)),
                (x, l.column_label_y),
            )?;
        }
        for (r, label) in self.rows.iter().enumerate() {
            let y = l.grid.1 + r as i32 * l.cell.1 + l.cell.1 / 2;
            let style = font(TEXT_PX).pos(Pos::new(HPos::Right, VPos::Center));
            root.draw_text(label.trim(), &style, (label_right, y))?;
        }
        let cells = self
            .cells
            .iter()
            .take((n_cols * n_rows) as usize)
            .enumerate();
        for (k, cell) in cells {
            let (r, c) = (k as i32 / n_cols.max(1), k as i32 % n_cols.max(1));
            let x0 = l.grid.0 + c * l.cell.0 + GAP / 2;
            let y0 = l.grid.1 + r * l.cell.1 + GAP / 2;
            let (x1, y1) = (x0 + l.cell.0 - GAP, y0 + l.cell.1 - GAP);
            root.draw(&Rectangle::new(
                [(x0, y0), (x1, y1)],
                rgb(cell.color).filled(),
            ))?;
            root.draw_text(
                cell.text.trim(),
                &font(TEXT_PX).pos(middle),
                ((x0 + x1) / 2, (y0 + y1) / 2),
            )?;
        }
        for (k, (text, color)) in self.legend.iter().enumerate() {
            let y = l.legend_y + k as i32 * (LINE + PAD);
            root.draw(&Rectangle::new(
                [(PAD, y), (PAD + LINE, y + LINE)],
                rgb(*color).filled(),
            ))?;
            let style = font(TEXT_PX).pos(Pos::new(HPos::Left, VPos::Center));
            root.draw_text(text.trim(), &style, (2 * PAD + LINE, y + LINE / 2))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{read_png, scratch, svg_texts};
    use super::*;

    fn chart(columns: usize, rows: usize) -> GridChart {
        GridChart {
            title: "sweep: outcome of each run".into(),
            x_label: "spacing".into(),
            y_label: "method".into(),
            columns: (0..columns).map(|c| format!("c{c}")).collect(),
            rows: (0..rows).map(|r| format!("r{r}")).collect(),
            cells: (0..columns * rows)
                .map(|k| GridCell {
                    color: [0xA0 + k as u8, 0xE0, 0x90],
                    text: format!("{k}"),
                })
                .collect(),
            legend: vec![("completed".into(), [0xA0, 0xE0, 0x90])],
        }
    }

    #[test]
    fn cells_are_filled_with_their_colours() {
        let (png, svg) = chart(3, 2)
            .write_png_and_svg(&scratch("grid").join("g"))
            .unwrap();
        let (_, _, pixels) = read_png(&png);
        for k in 0..6u8 {
            let colour = [0xA0 + k, 0xE0, 0x90];
            let n = pixels.chunks_exact(3).filter(|p| *p == colour).count();
            assert!(n > 500, "cell {k}: {n} pixels");
        }
        let texts = svg_texts(&std::fs::read_to_string(svg).unwrap());
        for needle in ["c2", "r1", "method", "completed"] {
            assert!(
                texts.iter().any(|t| t == needle),
                "{needle} not in {texts:?}"
            );
        }
    }

    #[test]
    fn too_large_a_grid_is_refused_and_an_empty_one_renders() {
        let e = chart(400, 1)
            .write_png_and_svg(&scratch("wide").join("g"))
            .unwrap_err();
        assert!(matches!(e, ChartError::Size { .. }), "{e}");
        GridChart::default()
            .write_png_and_svg(&scratch("empty").join("g"))
            .unwrap();
    }
}

//! Text tables: drawn as SVG (header rule, left-aligned first column, right-aligned values) and
//! written as Markdown.

use plotters::prelude::{BLACK, RGBColor};
use plotters::style::text_anchor::{HPos, VPos};

use super::canvas::{LEGEND_PX, OUTER, TITLE_PX, svg_document};
use super::text::width_px;

/// A table of text cells: a header row and rows of the same length.
#[derive(Debug, Clone, PartialEq)]
pub struct TextTable {
    /// File stem, as [`super::Figure::name`].
    pub name: String,
    /// Title drawn above it (and the Markdown heading).
    pub title: String,
    /// A note under the title (sources, error convention).
    pub note: String,
    /// Column names.
    pub header: Vec<String>,
    /// Rows, each as long as `header`.
    pub rows: Vec<Vec<String>>,
}

impl TextTable {
    /// The Markdown document: heading, note, and the table (`|` in cells written as `/`).
    pub fn markdown(&self) -> String {
        let cell = |s: &str| s.replace('|', "/");
        let mut md = format!("# {}\n\n{}\n\n|", self.title, self.note);
        for h in &self.header {
            md.push_str(&format!(" {} |", cell(h)));
        }
        md.push_str("\n|");
        md.push_str(&"---|".repeat(self.header.len()));
        md.push('\n');
        for row in &self.rows {
            md.push('|');
            for c in row {
                md.push_str(&format!(" {} |", cell(c)));
            }
            md.push('\n');
        }
        md
    }

    /// Checks that every row is as long as the header; the message names the row.
    pub(crate) fn check(&self) -> Result<(), String> {
        match self.rows.iter().position(|r| r.len() != self.header.len()) {
            Some(k) => Err(format!("row {k} has {} cells, the header {}", self.rows[k].len(), self.header.len())),
            None => Ok(()),
        }
    }
}

/// Font size of the table's cells, px.
const CELL_PX: f64 = LEGEND_PX;

/// The SVG document of a table.
pub(crate) fn table_svg(table: &TextTable) -> Result<String, String> {
    let pad = 14;
    let row_h = (1.7 * CELL_PX) as i32;
    let widths: Vec<i32> = (0..table.header.len())
        .map(|k| {
            std::iter::once(&table.header[k])
                .chain(table.rows.iter().map(|r| &r[k]))
                .map(|s| width_px(s, CELL_PX).ceil() as i32)
                .max()
                .unwrap_or(0)
        })
        .collect();
    let table_w: i32 = widths.iter().map(|w| w + 2 * pad).sum();
    let width = (2 * OUTER + table_w)
        .max(2 * OUTER + width_px(&table.title, TITLE_PX).ceil() as i32)
        .max(2 * OUTER + width_px(&table.note, CELL_PX).ceil() as i32);
    let top = OUTER + TITLE_PX as i32 + 10 + row_h + 8;
    let height = top + row_h * (table.rows.len() as i32 + 1) + 8 + OUTER;
    svg_document((width as u32, height as u32), |c| {
        c.text(&table.title, (OUTER, OUTER), TITLE_PX, HPos::Left, VPos::Top, false)?;
        c.text(&table.note, (OUTER, OUTER + TITLE_PX as i32 + 10), CELL_PX, HPos::Left, VPos::Top, false)?;
        let right = OUTER + table_w;
        let rule = |y: i32, w: u32| c.polyline(vec![(OUTER, y), (right, y)], BLACK, w);
        rule(top, 2)?;
        let draw_row = |k: i32, cells: &[String]| -> Result<(), String> {
            let y = top + row_h * k + row_h / 2;
            let mut x = OUTER;
            for (j, (cell, w)) in cells.iter().zip(&widths).enumerate() {
                if j == 0 {
                    c.text(cell, (x + pad, y), CELL_PX, HPos::Left, VPos::Center, false)?;
                } else {
                    c.text(cell, (x + pad + w, y), CELL_PX, HPos::Right, VPos::Center, false)?;
                }
                x += w + 2 * pad;
            }
            Ok(())
        };
        draw_row(0, &table.header)?;
        rule(top + row_h, 1)?;
        for (k, row) in table.rows.iter().enumerate() {
            if k % 2 == 1 {
                let y = top + row_h * (k as i32 + 1);
                c.rect((OUTER, y + 1), (right, y + row_h), RGBColor(0xf2, 0xf2, 0xf2), true)?;
            }
            draw_row(k as i32 + 1, row)?;
        }
        rule(top + row_h * (table.rows.len() as i32 + 1), 2)?;
        Ok(())
    })
}

//! Small CSV tables for the summary and FSS outputs (their columns: docs/summary-format.md): a header
//! row, then one record per line; floats in shortest round-trip `{:e}` form, missing values empty.
//! Written atomically.

use std::path::Path;

use crate::table::{TableError, write_bytes_atomic};

/// One cell.
#[derive(Clone, Debug, PartialEq)]
pub enum Cell {
    /// Text (must not contain commas, quotes or newlines).
    Text(String),
    /// An integer.
    Int(u64),
    /// A float; `None` or non-finite values are written empty.
    Float(Option<f64>),
}

impl From<pucker::Layout> for Cell {
    /// A layout is written by its name.
    fn from(v: pucker::Layout) -> Cell {
        Cell::Text(v.name().into())
    }
}

impl From<&pucker::Layout> for Cell {
    fn from(v: &pucker::Layout) -> Cell {
        Cell::from(*v)
    }
}

impl From<f64> for Cell {
    fn from(v: f64) -> Cell {
        Cell::Float(Some(v))
    }
}

impl From<Option<f64>> for Cell {
    fn from(v: Option<f64>) -> Cell {
        Cell::Float(v)
    }
}

impl From<usize> for Cell {
    fn from(v: usize) -> Cell {
        Cell::Int(v as u64)
    }
}

impl From<u64> for Cell {
    fn from(v: u64) -> Cell {
        Cell::Int(v)
    }
}

impl From<&str> for Cell {
    fn from(v: &str) -> Cell {
        Cell::Text(v.to_string())
    }
}

impl From<String> for Cell {
    fn from(v: String) -> Cell {
        Cell::Text(v)
    }
}

fn render(cell: &Cell) -> String {
    match cell {
        Cell::Text(s) => s.clone(),
        Cell::Int(i) => i.to_string(),
        Cell::Float(Some(v)) if v.is_finite() => format!("{v:e}"),
        Cell::Float(_) => String::new(),
    }
}

/// Write `header` and `rows` to `path` atomically.
pub fn write_table(path: &Path, header: &[&str], rows: &[Vec<Cell>]) -> Result<(), TableError> {
    let text = std::iter::once(header.join(","))
        .chain(rows.iter().map(|r| r.iter().map(render).collect::<Vec<_>>().join(",")))
        .collect::<Vec<_>>()
        .join("\n")
        + "\n";
    write_bytes_atomic(path, text.as_bytes())
}

/// A CSV table read back: header and rows of strings.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvTable {
    /// Column names.
    pub header: Vec<String>,
    /// Records.
    pub rows: Vec<Vec<String>>,
    /// Where it came from, for messages.
    pub path: String,
}

impl CsvTable {
    /// Read a table written by [`write_table`].
    pub fn read(path: &Path) -> Result<CsvTable, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut lines = text.lines();
        let header: Vec<String> = lines.next().ok_or_else(|| format!("{}: empty file", path.display()))?
            .split(',').map(str::to_string).collect();
        let rows: Vec<Vec<String>> = lines.filter(|l| !l.is_empty()).map(|l| l.split(',').map(str::to_string).collect()).collect();
        for (i, r) in rows.iter().enumerate() {
            if r.len() != header.len() {
                return Err(format!("{}: line {}: {} fields, the header has {}", path.display(), i + 2, r.len(), header.len()));
            }
        }
        Ok(CsvTable { header, rows, path: path.display().to_string() })
    }

    /// Index of column `name`.
    pub fn column(&self, name: &str) -> Result<usize, String> {
        self.header.iter().position(|h| h == name).ok_or_else(|| format!("{}: no column `{name}`", self.path))
    }

    /// The float in row `row`, column `col` (`None` when empty).
    pub fn float(&self, row: usize, col: usize) -> Result<Option<f64>, String> {
        let s = &self.rows[row][col];
        if s.is_empty() {
            return Ok(None);
        }
        s.parse().map(Some).map_err(|_| format!("{}: line {}: column `{}`: `{s}` is not a number", self.path, row + 2, self.header[col]))
    }
}

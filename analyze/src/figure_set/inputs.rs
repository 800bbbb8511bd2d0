//! The tables the figures read (docs/summary-format.md), through the crate's CSV reader
//! ([`crate::csv::CsvTable`]), with typed accessors whose errors name file, line and column.

use std::collections::BTreeMap;
use std::io;
use std::path::{Path, PathBuf};

use pucker::lattice::Layout;

use super::error::{FigureSetError, Result};
use super::labels::Ordered;
use super::snapshots::{SnapKind, Snapshot, load_snapshots};
use crate::csv::{Comments, CsvTable};
use crate::figures::{Series, SeriesKey};

/// Reads `path` as UTF-8 text; `Ok(None)` if it does not exist.
pub(super) fn read_text(path: &Path) -> Result<Option<String>> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(FigureSetError::io(path, e)),
    };
    match String::from_utf8(bytes) {
        Ok(s) => Ok(Some(s)),
        Err(e) => {
            let good = &e.as_bytes()[..e.utf8_error().valid_up_to()];
            let line = 1 + good.iter().filter(|b| **b == b'\n').count();
            Err(FigureSetError::parse(path, line, None, "not valid UTF-8"))
        }
    }
}

/// One record of a [`Table`]: its index among the rows.
pub(super) type Row = usize;

/// A CSV table with typed field accessors.
#[derive(Debug)]
pub(super) struct Table {
    pub path: PathBuf,
    pub csv: CsvTable,
}

impl Table {
    fn parse(path: &Path, text: &str) -> Result<Self> {
        let csv = CsvTable::parse(path, text, Comments::None)
            .map_err(|e| FigureSetError::parse(path, e.line, e.column, e.message))?;
        Ok(Self { path: path.to_path_buf(), csv })
    }

    /// The rows, in file order.
    pub fn rows(&self) -> std::ops::Range<Row> {
        0..self.csv.rows.len()
    }

    /// The text of a field.
    pub fn field(&self, row: Row, col: usize) -> &str {
        &self.csv.rows[row][col]
    }

    /// 1-based line number of a row.
    pub fn line(&self, row: Row) -> usize {
        self.csv.lines[row]
    }

    pub fn col(&self, name: &str) -> Option<usize> {
        self.csv.header.iter().position(|h| h == name)
    }

    pub fn error(&self, row: Row, col: usize, message: String) -> FigureSetError {
        FigureSetError::parse(&self.path, self.line(row), Some(col + 1), format!("column {}: {message}", self.csv.header[col]))
    }

    /// A float; an empty field is a missing value (NaN).
    pub fn num(&self, row: Row, col: usize) -> Result<f64> {
        let s = self.field(row, col);
        if s.is_empty() {
            return Ok(f64::NAN);
        }
        s.parse().map_err(|_| self.error(row, col, format!("{s:?} is not a number")))
    }

    /// A one-σ error: a float ≥ 0 or missing (NaN).
    pub fn err(&self, row: Row, col: usize) -> Result<f64> {
        let v = self.num(row, col)?;
        if v < 0.0 {
            return Err(self.error(row, col, format!("negative error {v}")));
        }
        Ok(v)
    }

    /// A non-negative integer (written as an integer, or as an integral float such as `2.4e1`).
    pub fn int(&self, row: Row, col: usize) -> Result<u32> {
        let s = self.field(row, col);
        if let Ok(v) = s.parse::<u32>() {
            return Ok(v);
        }
        match s.parse::<f64>() {
            Ok(v) if v.fract() == 0.0 && (0.0..=f64::from(u32::MAX)).contains(&v) => Ok(v as u32),
            _ => Err(self.error(row, col, format!("{s:?} is not a non-negative integer"))),
        }
    }

    pub fn layout(&self, row: Row, col: usize) -> Result<Layout> {
        let s = self.field(row, col);
        Layout::from_name(s).ok_or_else(|| {
            self.error(row, col, format!("unknown layout {s:?} (expected pristine, positive or negative)"))
        })
    }
}

/// A table that may be absent, with the words to say so.
#[derive(Debug)]
pub(super) struct Slot {
    /// File name, e.g. `observables.csv`.
    file: &'static str,
    table: Option<Table>,
    /// Why it is absent, for skip messages.
    absent: String,
}

impl Slot {
    fn load(dir: Option<&Path>, what: &str, file: &'static str) -> Result<Self> {
        let Some(dir) = dir else {
            return Ok(Self { file, table: None, absent: format!("{what} table {file} (no {what} directory given)") });
        };
        let path = dir.join(file);
        let table = read_text(&path)?.map(|t| Table::parse(&path, &t)).transpose()?;
        Ok(Self { file, table, absent: format!("{what} table {file} (not found in {})", dir.display()) })
    }

    /// The table and the indices of `cols`, or what is missing.
    pub fn need(&self, cols: &[&str]) -> std::result::Result<(&Table, Vec<usize>), String> {
        // The figures ask only for columns the one schema of these tables has (a misspelt or
        // retired name fails every test that draws the figure).
        debug_assert!(
            cols.iter().all(|c| crate::summary_schema::table_of(self.file).is_some_and(|t| t.columns.iter().any(|s| s.name == *c))),
            "{}: {cols:?} are not all columns of its schema (crate::summary_schema)",
            self.file
        );
        let table = self.table.as_ref().ok_or_else(|| self.absent.clone())?;
        let idx = cols
            .iter()
            .map(|c| table.col(c).ok_or_else(|| format!("column {c} of {}", self.file)))
            .collect::<std::result::Result<Vec<_>, _>>()?;
        Ok((table, idx))
    }
}

/// Every table the figures read.
pub(super) struct Inputs {
    pub observables: Slot,
    pub alpha_t: Slot,
    pub theory_alpha_t: Slot,
    pub reweighted: Slot,
    pub peaks: Slot,
    pub spectrum: Slot,
    pub harmonic_spectrum: Slot,
    pub phonon_bands: Slot,
    pub traces: Slot,
    pub fits: Slot,
    pub exponents: Slot,
    pub snapshots: Vec<Snapshot>,
    snapshot_dir: PathBuf,
}

impl Inputs {
    pub fn load(summary: &Path, fss: Option<&Path>) -> Result<Self> {
        let s = Some(summary);
        Ok(Self {
            observables: Slot::load(s, "summary", "observables.csv")?,
            alpha_t: Slot::load(s, "summary", "alpha_t.csv")?,
            theory_alpha_t: Slot::load(s, "summary", "theory_alpha_t.csv")?,
            reweighted: Slot::load(s, "summary", "reweighted.csv")?,
            peaks: Slot::load(s, "summary", "peaks.csv")?,
            spectrum: Slot::load(s, "summary", "spectrum.csv")?,
            harmonic_spectrum: Slot::load(s, "summary", "harmonic_spectrum.csv")?,
            phonon_bands: Slot::load(s, "summary", "phonon_bands.csv")?,
            traces: Slot::load(s, "summary", "traces.csv")?,
            fits: Slot::load(fss, "fss", "fits.csv")?,
            exponents: Slot::load(fss, "fss", "exponents.csv")?,
            snapshots: load_snapshots(&summary.join("snapshots"))?,
            snapshot_dir: summary.join("snapshots"),
        })
    }

    /// Snapshots of `layout` and `kind`.
    pub fn snaps(&self, layout: Layout, kind: SnapKind) -> impl Iterator<Item = &Snapshot> {
        self.snapshots.iter().filter(move |s| s.layout == layout && s.kind == kind)
    }

    pub fn no_snapshot(&self, layout: Layout, kind: &str) -> String {
        format!("a snapshot with layout={} and kind={kind} in {}", layout.name(), self.snapshot_dir.display())
    }
}

/// One point `(T, values…)` of a curve.
pub(super) type Point = (f64, Vec<f64>);

/// Points of each (layout, L_N), sorted by T.
pub(super) type Curves = BTreeMap<(Layout, u32), Vec<Point>>;

/// How to read one value column.
#[derive(Clone, Copy)]
pub(super) enum Value<'a> {
    /// A float (missing = NaN).
    Num(&'a str),
    /// A one-σ error (≥ 0 or missing).
    Err(&'a str),
}

impl Value<'_> {
    fn name(&self) -> &str {
        match self {
            Self::Num(n) | Self::Err(n) => n,
        }
    }
}

/// Groups the rows of a table with columns `layout, n_side, temperature` by (layout, L_N), reading
/// `values`; one row per (layout, L_N, T) (a repeated one is an error naming both lines). The inner
/// `Err` names what is missing.
pub(super) fn curves(slot: &Slot, values: &[Value]) -> Result<std::result::Result<Curves, String>> {
    let mut cols = vec!["layout", "n_side", "temperature"];
    cols.extend(values.iter().map(Value::name));
    let (table, idx) = match slot.need(&cols) {
        Ok(v) => v,
        Err(needs) => return Ok(Err(needs)),
    };
    let mut lines: BTreeMap<(Layout, u32, Ordered), usize> = BTreeMap::new();
    let mut out = Curves::new();
    for row in table.rows() {
        let layout = table.layout(row, idx[0])?;
        let n = table.int(row, idx[1])?;
        let t = table.num(row, idx[2])?;
        if let Some(first) = lines.insert((layout, n, Ordered(t)), table.line(row)) {
            return Err(table.error(
                row,
                idx[2],
                format!("second row for this layout, n_side and temperature (first at line {first})"),
            ));
        }
        let mut v = Vec::with_capacity(values.len());
        for (kind, &c) in values.iter().zip(&idx[3..]) {
            v.push(match kind {
                Value::Num(_) => table.num(row, c)?,
                Value::Err(_) => table.err(row, c)?,
            });
        }
        out.entry((layout, n)).or_default().push((t, v));
    }
    for points in out.values_mut() {
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    Ok(Ok(out))
}

/// The curves of one layout.
pub(super) fn of_layout(data: &Curves, layout: Layout) -> impl DoubleEndedIterator<Item = (u32, &Vec<Point>)> {
    data.range((layout, 0)..=(layout, u32::MAX)).map(|((_, n), pts)| (*n, pts))
}

/// The points series of column pair `(k, k+1)` (value, error) of a curve.
pub(super) fn points_of(label: String, key: SeriesKey, pts: &[Point], k: usize) -> Series {
    Series::points(
        label,
        pts.iter().map(|p| p.0).collect(),
        pts.iter().map(|p| p.1[k]).collect(),
        pts.iter().map(|p| p.1[k + 1]).collect(),
    )
    .with_key(key)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg(debug_assertions)]
    #[should_panic(expected = "are not all columns of its schema")]
    fn a_figure_asking_for_a_column_the_schema_lacks_fails_in_tests() {
        let slot = Slot::load(None, "summary", "observables.csv").expect("no directory: an absent slot");
        let _ = slot.need(&["layout", "chi_primee"]);
    }

    #[test]
    fn a_figure_asking_for_schema_columns_is_told_what_is_absent() {
        let slot = Slot::load(None, "summary", "observables.csv").expect("no directory: an absent slot");
        let err = slot.need(&["layout", "chi_prime"]).expect_err("no table");
        assert!(err.contains("observables.csv (no summary directory given)"), "{err}");
    }
}

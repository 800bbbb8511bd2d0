//! The snapshot files `snapshots/*.csv` of the summary (docs/summary-format.md): the columns
//! `layout,n_side,temperature,step,kind,ix,iy,value`, one row per cell (kind spin, height or
//! relaxed_height); and the map panels drawn from them.

use std::io;
use std::path::Path;

use pucker::lattice::Layout;

use super::error::{FigureSetError, Result};
use super::inputs::read_text;
use super::labels::{describe, fmt_t, size_label};
use crate::csv::{Comments, CsvTable};
use crate::figures::MapPanel;

/// What a snapshot map holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum SnapKind {
    /// Spins ±1 on the L_N/2 × L_N/2 spin lattice.
    Spin,
    /// Node height z − mean z at finite T on the L_N × L_N node grid.
    Height,
    /// Node height of the relaxed T = 0 state.
    RelaxedHeight,
}

/// One `snapshots/*.csv` file.
#[derive(Debug)]
pub(super) struct Snapshot {
    pub file: String,
    pub layout: Layout,
    pub n_side: u32,
    /// NaN where the header has none.
    pub temperature: f64,
    pub step: Option<u64>,
    pub kind: SnapKind,
    /// Cells per side (L_N for heights, L_N/2 for spins).
    side: usize,
    /// Row-major values, `values[iy·side + ix]`; NaN for a height cell not given.
    values: Vec<f64>,
}

/// Reads every `*.csv` of `dir` (sorted by file name); none if the directory does not exist.
pub(super) fn load_snapshots(dir: &Path) -> Result<Vec<Snapshot>> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(FigureSetError::io(dir, e)),
    };
    let mut paths = Vec::new();
    for entry in entries {
        let path = entry.map_err(|e| FigureSetError::io(dir, e))?.path();
        if path.extension().is_some_and(|x| x == "csv") && path.is_file() {
            paths.push(path);
        }
    }
    paths.sort();
    let mut out = Vec::with_capacity(paths.len());
    for path in paths {
        let text = read_text(&path)?.ok_or_else(|| {
            FigureSetError::io(&path, io::Error::new(io::ErrorKind::NotFound, "vanished while reading"))
        })?;
        out.push(parse_snapshot(&path, &text)?);
    }
    Ok(out)
}

/// The columns of a snapshot file.
const COLUMNS: [&str; 8] = ["layout", "n_side", "temperature", "step", "kind", "ix", "iy", "value"];

/// Parses a snapshot: the header `layout,n_side,temperature,step,kind,ix,iy,value`, then one row per
/// cell; the map's identity (layout, n_side, kind; temperature and step may be empty) is that of
/// the first row, and every row must repeat it.
fn parse_snapshot(path: &Path, text: &str) -> Result<Snapshot> {
    let err = |line, column, message: String| FigureSetError::parse(path, line, column, message);
    let table = CsvTable::parse(path, text, Comments::None).map_err(|e| err(e.line, e.column, e.message))?;
    if table.header != COLUMNS {
        return Err(err(1, None, format!("expected the header line `{}`", COLUMNS.join(","))));
    }
    let Some(first) = table.rows.first() else { return Err(err(2, None, "no cells".into())) };
    let first_line = table.lines[0];
    let identity: Vec<&str> = first.iter().take(5).collect();
    let err1 = |message: String| err(first_line, None, message);
    let layout = Layout::from_name(identity[0]).ok_or_else(|| err1(format!("unknown layout {:?}", identity[0])))?;
    let n_side: u32 = identity[1]
        .parse()
        .ok()
        .filter(|n| *n >= 2 && n % 2 == 0)
        .ok_or_else(|| err1(format!("n_side {:?} is not an even integer ≥ 2", identity[1])))?;
    let kind = match identity[4] {
        "spin" => SnapKind::Spin,
        "height" => SnapKind::Height,
        "relaxed_height" => SnapKind::RelaxedHeight,
        other => return Err(err1(format!("kind {other:?} is not spin, height or relaxed_height"))),
    };
    let temperature = match identity[2] {
        "" => f64::NAN,
        s => s.parse().map_err(|_| err1(format!("temperature {s:?} is not a number")))?,
    };
    let step = match identity[3] {
        "" => None,
        s => Some(s.parse().map_err(|_| err1(format!("step {s:?} is not an integer")))?),
    };
    let side = if kind == SnapKind::Spin { n_side as usize / 2 } else { n_side as usize };
    let mut values = vec![f64::NAN; side * side];
    let mut seen = vec![0usize; side * side];
    for (all, &line) in table.rows.iter().zip(&table.lines) {
        if !all.iter().take(5).eq(identity.iter().copied()) {
            return Err(err(line, None, format!("the map's layout, n_side, temperature, step and kind differ from line {first_line}")));
        }
        let field = |c: usize| &all[c + 5];
        let index = |c: usize, name: &str| -> Result<usize> {
            field(c).parse::<usize>().ok().filter(|i| *i < side).ok_or_else(|| {
                err(line, Some(c + 6), format!("column {name}: {:?} is not an index in 0..{side}", field(c)))
            })
        };
        let (ix, iy) = (index(0, "ix")?, index(1, "iy")?);
        let v: f64 =
            field(2).parse().map_err(|_| err(line, Some(8), format!("column value: {:?} is not a number", field(2))))?;
        if kind == SnapKind::Spin && v != 1.0 && v != -1.0 {
            return Err(err(line, Some(8), format!("column value: spin {v} is not +1 or −1")));
        }
        let cell = iy * side + ix;
        if seen[cell] != 0 {
            return Err(err(line, None, format!("cell ({ix}, {iy}) given twice (first at line {})", seen[cell])));
        }
        seen[cell] = line;
        values[cell] = v;
    }
    if kind == SnapKind::Spin
        && let Some(cell) = seen.iter().position(|s| *s == 0)
    {
        return Err(err(
            1,
            None,
            format!("spin map lacks cell ({}, {}) of its {side}×{side} lattice", cell % side, cell / side),
        ));
    }
    Ok(Snapshot {
        file: path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
        layout,
        n_side,
        temperature,
        step,
        kind,
        side,
        values,
    })
}

impl Snapshot {
    /// The full map as one panel (cells centred on the nodes or spins).
    fn panel(&self, title: String, values: Vec<f64>) -> MapPanel {
        let s = self.side as f64;
        MapPanel {
            title,
            nx: self.side,
            ny: self.side,
            x_range: (-0.5, s - 0.5),
            y_range: (-0.5, s - 0.5),
            values,
        }
    }

    /// The full height map (x, y in a0).
    pub fn height_panel(&self, title: String) -> MapPanel {
        self.panel(title, self.values.clone())
    }

    /// The staggered spin map `s_ab (−1)^(a+b)` (axes: spin indices a, b).
    pub fn staggered_panel(&self, title: String) -> MapPanel {
        let values = self
            .values
            .iter()
            .enumerate()
            .map(|(k, v)| if (k % self.side + k / self.side).is_multiple_of(2) { *v } else { -*v })
            .collect();
        self.panel(title, values)
    }

    /// Heights in a window of 9 × 9 nodes centred on the dilation site (even i, j) nearest the centre
    /// (the whole map when L_N < 10).
    pub fn dilation_window(&self, title: String) -> MapPanel {
        let mut map = self.height_panel(title);
        if self.side < 10 {
            return map;
        }
        let c = (self.side / 2) & !1;
        let (lo, hi) = (c - 4, c + 4);
        map.nx = hi - lo + 1;
        map.ny = hi - lo + 1;
        map.x_range = (lo as f64 - 0.5, hi as f64 + 0.5);
        map.y_range = map.x_range;
        map.values = (lo..=hi).flat_map(|j| (lo..=hi).map(move |i| (i, j))).map(|(i, j)| self.values[j * self.side + i]).collect();
        map
    }

    /// Layout, size, temperature and step, for titles.
    pub fn describe(&self) -> String {
        let mut s = format!("{}, {}", describe(self.layout), size_label(self.n_side));
        if self.temperature.is_finite() && self.kind != SnapKind::RelaxedHeight {
            s.push_str(&format!(", T = {}", fmt_t(self.temperature)));
        }
        if let Some(step) = self.step {
            s.push_str(&format!(", step {step}"));
        }
        s
    }

    /// What a map drawn from this snapshot needs, for skip messages.
    pub fn needs(&self) -> String {
        format!("cells in snapshots/{}", self.file)
    }
}

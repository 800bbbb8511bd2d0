//! The figure set of docs/model.md §8, drawn from the summary and finite-size-scaling tables of
//! `docs/summary-format.md` (written by `pucker-analyze summarize` and `fss`).
//!
//! [`render_all`] reads `SUMMARY_DIR` (and `FSS_DIR` when given), builds every figure the data allows
//! and draws each through [`render_figure`] / [`render_map`], which write `NAME.svg` and its data
//! `NAME.csv`. Every table is read and checked before the first file is written, so a malformed value
//! stops the run with `file:line:column` and leaves the output directory as it was.
//!
//! A figure whose table or column is absent is returned as [`FigureOutcome::Skipped`] whose `needs`
//! names the table and column (stale files of that name are removed); it is never drawn empty. Empty
//! fields are missing values: such points are not drawn (they stay in the figure's CSV as `NaN`).
//!
//! # Figures
//! Names are file stems; `{l}` is a layout (`pristine`, `positive`, `negative`), `{p}` a puckered one
//! (`positive`, `negative`). All of these except the snapshot maps are always attempted, so the set of
//! names depends only on which snapshots exist.
//!
//! | name | drawn from | content |
//! |---|---|---|
//! | `fig1_relaxed_height_{p}` | `snapshots/` kind=relaxed_height, smallest L_N | T = 0 height in a 9 × 9-node window around the dilation nearest the centre |
//! | `fig1_afm_top_view_{p}` | same, largest L_N | the whole relaxed AFM ground state from above |
//! | `fig2_m2_vs_T` | `observables.csv` m2 | ⟨m_st²⟩ ± err vs T, one series per (layout, L_N) |
//! | `fig2_spins_{l}_L{L_N}_T{T}` | `snapshots/` kind=spin | staggered spins s_ab(−1)^(a+b), one map per (layout, L_N, T), latest step |
//! | `fig3_chi_prime_vs_T_{p}` | `observables.csv` chi_prime, `reweighted.csv` | χ′ per size: points ± err, reweighted curve (line, gaps where not reliable) |
//! | `fig3_heat_capacity_vs_T_{p}` | `observables.csv` heat_capacity, `reweighted.csv` | C per size, as above |
//! | `fig3_snapshot_height_{p}`, `fig3_snapshot_staggered_{p}` | `snapshots/` kind=height / spin; T_c from `peaks.csv` (else the χ′ maximum) | height and staggered spin map of the snapshot nearest T_c(L) of the largest size |
//! | `fig4_area_vs_T` | `observables.csv` area_ratio | ⟨A⟩/A0 per layout, largest size of each |
//! | `fig4_alpha_T` | `alpha_t.csv`, `theory_alpha_t.csv` | α_T per layout and size, and the pristine theory line (docs/model.md §6) |
//! | `figS_equilibration_energy`, `figS_equilibration_mst` | `traces.csv` | E/N and m_st vs step, one line per trace (AFM vs disordered starts) |
//! | `figS_chi_vs_chi_prime_{p}` | `observables.csv` chi, chi_prime | χ and χ′/(1 − 2/π) vs T, largest size (equal above T_c, docs/model.md §5) |
//! | `figS_binder_{p}` | `observables.csv` binder, `reweighted.csv` | U_L vs T per size |
//! | `figS_chi_prime_peak_fit` | `fss/fits.csv` chi_prime_max, `fss/exponents.csv` | log-log χ′_max vs L = L_N/2 with the fitted power law (γ/ν in the legend) |
//! | `figS_heat_capacity_fit` | fits.csv c_max | C_max vs L (log L) with its fit (α/ν) |
//! | `figS_abs_m_fit` | fits.csv abs_m_at_tc | log-log ⟨\|m_st\|⟩(T_c(L)) vs L with its fit (β/ν) |
//! | `figS_tc_fit` | fits.csv tc_l, exponents.csv tc_infinity | T_c(L) vs L with its fit (ν) and T_c(∞) |
//! | `figS_height_spectrum_collapse_{l}` | `spectrum.csv` collapse | log-log collapse vs q/q_th, largest size, ≤ 6 temperatures spread over the range, harmonic line y = 1 |
//! | `tableS_exponents` | fss/exponents.csv | γ/ν, α/ν, β/ν, ν, ν (hyperscaling) per layout ± err beside the 2D Ising values (short reference segments) |
//!
//! Beside `tableS_exponents` the same numbers are written as a Markdown table `exponents.md`
//! (atomically; removed when the figure is skipped). It is not a [`FigureOutcome`].
//!
//! # Conventions
//! Series are ordered by layout (pristine, positive, negative), then L_N, then T; legend labels hold only
//! what varies between the series of a figure, the rest goes into the title. The size axis of the
//! finite-size-scaling figures is L = L_N/2, spins per side (docs/model.md §7). Same inputs give the same
//! bytes.

use std::collections::BTreeMap;
use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

use crate::figures::{
    Figure, FigureError, FigureOutcome, MapFigure, MapKind, Scale, Series, notation, render_figure,
    render_map,
};

/// Errors of building and drawing the figure set.
#[derive(Debug)]
pub enum FigureSetError {
    /// Reading a table or directory, or writing a file, failed.
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        source: io::Error,
    },
    /// A table holds a malformed or inconsistent value.
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// 1-based column (field) number, where the problem is in one field.
        column: Option<usize>,
        /// What is wrong (names the column).
        message: String,
    },
    /// Drawing or writing a figure failed.
    Figure(FigureError),
}

impl fmt::Display for FigureSetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io { path, source } => write!(f, "{}: {source}", path.display()),
            Self::Parse {
                path,
                line,
                column: Some(column),
                message,
            } => write!(f, "{}:{line}:{column}: {message}", path.display()),
            Self::Parse {
                path,
                line,
                column: None,
                message,
            } => write!(f, "{}:{line}: {message}", path.display()),
            Self::Figure(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for FigureSetError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { source, .. } => Some(source),
            Self::Figure(e) => Some(e),
            Self::Parse { .. } => None,
        }
    }
}

impl From<FigureError> for FigureSetError {
    fn from(e: FigureError) -> Self {
        Self::Figure(e)
    }
}

fn io_err(path: &Path, source: io::Error) -> FigureSetError {
    FigureSetError::Io {
        path: path.to_path_buf(),
        source,
    }
}

type Result<T, E = FigureSetError> = std::result::Result<T, E>;

/// Draws every figure of docs/model.md §8 that the tables in `summary_dir` (and `fss_dir`, when given)
/// allow into `out_dir` (created if absent), in the order of the [module table](self#figures).
///
/// Returns one outcome per figure: [`FigureOutcome::Written`], or [`FigureOutcome::Skipped`] naming
/// the missing table or column. Errors: an unreadable file, a malformed table (with file, line and
/// column), or a failed write; nothing is written when a table is malformed.
pub fn render_all(
    summary_dir: &Path,
    fss_dir: Option<&Path>,
    out_dir: &Path,
) -> Result<Vec<FigureOutcome>> {
    let inputs = Inputs::load(summary_dir, fss_dir)?;
    let (planned, markdown) = plan(&inputs)?;
    std::fs::create_dir_all(out_dir).map_err(|e| io_err(out_dir, e))?;
    let mut outcomes = Vec::with_capacity(planned.len());
    for p in &planned {
        outcomes.push(match p {
            Planned::Plot(fig) => render_figure(fig, out_dir)?,
            Planned::Map(map) => render_map(map, out_dir)?,
            Planned::Skip { name, needs } => {
                let mut empty = Figure::new(name.clone(), "", "", "");
                empty.needs = needs.clone();
                render_figure(&empty, out_dir)?
            }
        });
    }
    let md_path = out_dir.join("exponents.md");
    let table_written = outcomes.iter().any(|o| {
        matches!(o, FigureOutcome::Written { svg, .. }
            if svg.file_stem().is_some_and(|s| s == EXPONENTS_FIGURE))
    });
    match markdown {
        Some(md) if table_written => crate::figures::write_atomic(&md_path, md.as_bytes())?,
        _ => match std::fs::remove_file(&md_path) {
            Ok(()) => {}
            Err(e) if e.kind() == io::ErrorKind::NotFound => {}
            Err(e) => return Err(io_err(&md_path, e)),
        },
    }
    Ok(outcomes)
}

/// Name of the exponent figure, beside which `exponents.md` is written.
const EXPONENTS_FIGURE: &str = "tableS_exponents";

// ---------------------------------------------------------------------------------------------------
// Layouts and small formatting helpers

/// The dilation layout of a sheet (docs/model.md §1, §2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Layout {
    /// No dilations.
    Pristine,
    /// ε > 0.
    Positive,
    /// ε < 0.
    Negative,
}

impl Layout {
    const ALL: [Self; 3] = [Self::Pristine, Self::Positive, Self::Negative];
    const PUCKERED: [Self; 2] = [Self::Positive, Self::Negative];

    fn name(self) -> &'static str {
        match self {
            Self::Pristine => "pristine",
            Self::Positive => "positive",
            Self::Negative => "negative",
        }
    }

    fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|l| l.name() == s)
    }

    /// Words for titles.
    fn describe(self) -> &'static str {
        match self {
            Self::Pristine => "pristine sheet",
            Self::Positive => "positive dilations",
            Self::Negative => "negative dilations",
        }
    }
}

/// A temperature for labels and names: at most 3 decimals, trailing zeros dropped (0.2, 0.215).
fn fmt_t(t: f64) -> String {
    if t != 0.0 && t.abs() < 1e-3 {
        return format!("{t:.2e}");
    }
    let s = format!("{t:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// `v ± e` with 3 decimals (`v` alone where `e` is missing).
fn fmt_pm(v: f64, e: f64) -> String {
    if e.is_finite() {
        format!("{v:.3} ± {e:.3}")
    } else {
        format!("{v:.3}")
    }
}

fn size_label(n_side: u32) -> String {
    format!("L_{{N}} = {n_side}")
}

/// Legend labels holding only the parts that differ between series, and the common parts (joined by
/// ", ") for the title. `parts[i]` are the label parts of series `i`, all of equal length.
fn compact(parts: &[Vec<String>]) -> (Vec<String>, String) {
    let width = parts.first().map_or(0, Vec::len);
    let varies: Vec<bool> = (0..width)
        .map(|k| parts.iter().any(|p| p[k] != parts[0][k]))
        .collect();
    let labels = parts
        .iter()
        .map(|p| {
            p.iter()
                .zip(&varies)
                .filter(|(_, v)| **v)
                .map(|(s, _)| s.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        })
        .collect();
    let common = parts.first().map_or(String::new(), |p| {
        p.iter()
            .zip(&varies)
            .filter(|(_, v)| !**v)
            .map(|(s, _)| s.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    });
    (labels, common)
}

/// `title`, with `", " + common` appended when `common` is not empty.
fn with_common(title: &str, common: &str) -> String {
    if common.is_empty() {
        title.to_string()
    } else {
        format!("{title} — {common}")
    }
}

/// At most `max` items spread evenly over `items` (first and last included), in order.
fn spread<T: Clone>(items: &[T], max: usize) -> Vec<T> {
    if items.len() <= max || max < 2 {
        return items.iter().take(max).cloned().collect();
    }
    let n = items.len() - 1;
    (0..max)
        .map(|k| items[(k * n + (max - 1) / 2) / (max - 1)].clone())
        .collect()
}

/// An `f64` ordered by [`f64::total_cmp`], for map keys.
#[derive(Debug, Clone, Copy)]
struct Ordered(f64);

impl PartialEq for Ordered {
    fn eq(&self, other: &Self) -> bool {
        self.0.total_cmp(&other.0).is_eq()
    }
}
impl Eq for Ordered {}
impl PartialOrd for Ordered {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Ordered {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

fn has_finite(v: &[f64]) -> bool {
    v.iter().any(|y| y.is_finite())
}

// ---------------------------------------------------------------------------------------------------
// CSV tables

/// One data line of a table.
#[derive(Debug)]
struct Row {
    /// 1-based line number in the file.
    line: usize,
    fields: Vec<String>,
}

/// A CSV table: header names and data rows, all fields as text.
#[derive(Debug)]
struct Table {
    path: PathBuf,
    header: Vec<String>,
    rows: Vec<Row>,
}

/// Splits one CSV line into fields: `,`-separated, a field may be quoted (RFC 4180, `""` inside for a
/// quote); unquoted fields are trimmed of spaces. Errors give the 1-based field number.
fn split_fields(line: &str) -> std::result::Result<Vec<String>, (usize, String)> {
    let mut fields = Vec::new();
    let mut chars = line.chars().peekable();
    loop {
        let number = fields.len() + 1;
        while chars.peek() == Some(&' ') {
            chars.next();
        }
        let mut field = String::new();
        if chars.peek() == Some(&'"') {
            chars.next();
            loop {
                match chars.next() {
                    Some('"') if chars.peek() == Some(&'"') => {
                        chars.next();
                        field.push('"');
                    }
                    Some('"') => break,
                    Some(c) => field.push(c),
                    None => return Err((number, "unterminated quoted field".into())),
                }
            }
            while chars.peek() == Some(&' ') {
                chars.next();
            }
            match chars.next() {
                None => {
                    fields.push(field);
                    return Ok(fields);
                }
                Some(',') => fields.push(field),
                Some(c) => {
                    return Err((number, format!("unexpected {c:?} after a quoted field")));
                }
            }
        } else {
            loop {
                match chars.next() {
                    None => {
                        fields.push(field.trim_end().to_string());
                        return Ok(fields);
                    }
                    Some(',') => break,
                    Some(c) => field.push(c),
                }
            }
            fields.push(field.trim_end().to_string());
        }
    }
}

/// Reads `path` as UTF-8 text; `Ok(None)` if it does not exist.
fn read_text(path: &Path) -> Result<Option<String>> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io_err(path, e)),
    };
    match String::from_utf8(bytes) {
        Ok(mut s) => {
            if s.starts_with('\u{feff}') {
                s.drain(..'\u{feff}'.len_utf8());
            }
            Ok(Some(s))
        }
        Err(e) => {
            let good = &e.as_bytes()[..e.utf8_error().valid_up_to()];
            let line = 1 + good.iter().filter(|b| **b == b'\n').count();
            Err(FigureSetError::Parse {
                path: path.to_path_buf(),
                line,
                column: None,
                message: "not valid UTF-8".into(),
            })
        }
    }
}

impl Table {
    /// Parses CSV `text`: blank lines and lines starting with `#` are skipped, the first other line is
    /// the header (names unique), every later line a row with as many fields as the header.
    fn parse(path: &Path, text: &str) -> Result<Self> {
        let err = |line, column, message: String| FigureSetError::Parse {
            path: path.to_path_buf(),
            line,
            column,
            message,
        };
        let mut header: Option<Vec<String>> = None;
        let mut rows = Vec::new();
        for (k, raw) in text.lines().enumerate() {
            let line = k + 1;
            if raw.trim().is_empty() || raw.starts_with('#') {
                continue;
            }
            let fields = split_fields(raw).map_err(|(c, m)| err(line, Some(c), m))?;
            match &header {
                None => {
                    for (i, name) in fields.iter().enumerate() {
                        if name.is_empty() {
                            return Err(err(line, Some(i + 1), "empty column name".into()));
                        }
                        if fields[..i].contains(name) {
                            return Err(err(line, Some(i + 1), format!("column {name} twice")));
                        }
                    }
                    header = Some(fields);
                }
                Some(h) => {
                    if fields.len() != h.len() {
                        return Err(err(
                            line,
                            None,
                            format!("{} fields, the header has {}", fields.len(), h.len()),
                        ));
                    }
                    rows.push(Row { line, fields });
                }
            }
        }
        Ok(Self {
            path: path.to_path_buf(),
            header: header.unwrap_or_default(),
            rows,
        })
    }

    fn col(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    fn error(&self, row: &Row, col: usize, message: String) -> FigureSetError {
        FigureSetError::Parse {
            path: self.path.clone(),
            line: row.line,
            column: Some(col + 1),
            message: format!("column {}: {message}", self.header[col]),
        }
    }

    /// A float; an empty field is a missing value (NaN).
    fn num(&self, row: &Row, col: usize) -> Result<f64> {
        let s = &row.fields[col];
        if s.is_empty() {
            return Ok(f64::NAN);
        }
        s.parse()
            .map_err(|_| self.error(row, col, format!("{s:?} is not a number")))
    }

    /// A one-σ error: a float ≥ 0 or missing (NaN).
    fn err(&self, row: &Row, col: usize) -> Result<f64> {
        let v = self.num(row, col)?;
        if v < 0.0 {
            return Err(self.error(row, col, format!("negative error {v}")));
        }
        Ok(v)
    }

    /// A non-negative integer (written as an integer, or as an integral float such as `2.4e1`).
    fn int(&self, row: &Row, col: usize) -> Result<u32> {
        let s = &row.fields[col];
        if let Ok(v) = s.parse::<u32>() {
            return Ok(v);
        }
        match s.parse::<f64>() {
            Ok(v) if v.fract() == 0.0 && (0.0..=f64::from(u32::MAX)).contains(&v) => Ok(v as u32),
            _ => Err(self.error(row, col, format!("{s:?} is not a non-negative integer"))),
        }
    }

    fn layout(&self, row: &Row, col: usize) -> Result<Layout> {
        let s = &row.fields[col];
        Layout::parse(s).ok_or_else(|| {
            self.error(
                row,
                col,
                format!("unknown layout {s:?} (expected pristine, positive or negative)"),
            )
        })
    }
}

/// A table that may be absent, with the words to say so.
#[derive(Debug)]
struct Slot {
    /// File name, e.g. `observables.csv`.
    file: &'static str,
    table: Option<Table>,
    /// Why it is absent, for skip messages.
    absent: String,
}

impl Slot {
    fn load(dir: Option<&Path>, what: &str, file: &'static str) -> Result<Self> {
        let Some(dir) = dir else {
            return Ok(Self {
                file,
                table: None,
                absent: format!("{what} table {file} (no {what} directory given)"),
            });
        };
        let path = dir.join(file);
        let table = read_text(&path)?
            .map(|t| Table::parse(&path, &t))
            .transpose()?;
        Ok(Self {
            file,
            table,
            absent: format!("{what} table {file} (not found in {})", dir.display()),
        })
    }

    /// The table and the indices of `cols`, or what is missing.
    fn need(&self, cols: &[&str]) -> std::result::Result<(&Table, Vec<usize>), String> {
        let table = self.table.as_ref().ok_or_else(|| self.absent.clone())?;
        let idx = cols
            .iter()
            .map(|c| {
                table
                    .col(c)
                    .ok_or_else(|| format!("column {c} of {}", self.file))
            })
            .collect::<std::result::Result<Vec<_>, _>>()?;
        Ok((table, idx))
    }
}

/// One point `(T, values…)` of a curve.
type Point = (f64, Vec<f64>);

/// Points of each (layout, L_N), sorted by T.
type Curves = BTreeMap<(Layout, u32), Vec<Point>>;

/// The points of one (layout, L_N).
type SizeCurve<'a> = (Layout, u32, &'a [Point]);

/// How to read one value column.
#[derive(Clone, Copy)]
enum Value<'a> {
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
/// `values`; one row per (layout, L_N, T) (a repeated one is an error naming both lines).
fn curves(slot: &Slot, values: &[Value]) -> Result<std::result::Result<Curves, String>> {
    let mut cols = vec!["layout", "n_side", "temperature"];
    cols.extend(values.iter().map(Value::name));
    let (table, idx) = match slot.need(&cols) {
        Ok(v) => v,
        Err(needs) => return Ok(Err(needs)),
    };
    let mut lines: BTreeMap<(Layout, u32, Ordered), usize> = BTreeMap::new();
    let mut out = Curves::new();
    for row in &table.rows {
        let layout = table.layout(row, idx[0])?;
        let n = table.int(row, idx[1])?;
        let t = table.num(row, idx[2])?;
        if let Some(first) = lines.insert((layout, n, Ordered(t)), row.line) {
            return Err(table.error(
                row,
                idx[2],
                format!(
                    "second row for this layout, n_side and temperature (first at line {first})"
                ),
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

/// The points series of column pair `(k, k+1)` (value, error) of a curve, labelled `label`.
fn points_of(label: String, pts: &[Point], k: usize) -> Series {
    Series::points(
        label,
        pts.iter().map(|p| p.0).collect(),
        pts.iter().map(|p| p.1[k]).collect(),
        pts.iter().map(|p| p.1[k + 1]).collect(),
    )
}

// ---------------------------------------------------------------------------------------------------
// Snapshots

/// What a snapshot map holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum SnapKind {
    /// Spins ±1 on the L_N/2 × L_N/2 spin lattice.
    Spin,
    /// Node height z − mean z at finite T on the L_N × L_N node grid.
    Height,
    /// Node height of the relaxed T = 0 state.
    RelaxedHeight,
}

/// One `snapshots/*.csv` file.
#[derive(Debug)]
struct Snapshot {
    file: String,
    layout: Layout,
    n_side: u32,
    /// NaN where the header has none.
    temperature: f64,
    step: Option<u64>,
    kind: SnapKind,
    /// Cells per side (L_N for heights, L_N/2 for spins).
    side: usize,
    /// Row-major values, `values[iy·side + ix]`; NaN for a height cell not given.
    values: Vec<f64>,
}

/// Reads every `*.csv` of `dir` (sorted by file name); none if the directory does not exist.
fn load_snapshots(dir: &Path) -> Result<Vec<Snapshot>> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io_err(dir, e)),
    };
    let mut paths = Vec::new();
    for entry in entries {
        let path = entry.map_err(|e| io_err(dir, e))?.path();
        if path.extension().is_some_and(|x| x == "csv") && path.is_file() {
            paths.push(path);
        }
    }
    paths.sort();
    let mut out = Vec::with_capacity(paths.len());
    for path in paths {
        let text = read_text(&path)?.ok_or_else(|| {
            io_err(
                &path,
                io::Error::new(io::ErrorKind::NotFound, "vanished while reading"),
            )
        })?;
        out.push(parse_snapshot(&path, &text)?);
    }
    Ok(out)
}

/// Parses a snapshot: first line `# key=value,…` with layout, n_side, kind (temperature, step
/// optional; other keys ignored), an optional header `ix,iy,value`, then rows `ix,iy,value`.
fn parse_snapshot(path: &Path, text: &str) -> Result<Snapshot> {
    let err = |line, column, message: String| FigureSetError::Parse {
        path: path.to_path_buf(),
        line,
        column,
        message,
    };
    let mut lines = text.lines().enumerate();
    let meta = match lines.next() {
        Some((_, l)) if l.starts_with('#') => &l[1..],
        _ => {
            return Err(err(
                1,
                None,
                "expected a header line `# layout=..,n_side=..,temperature=..,step=..,kind=..`"
                    .into(),
            ));
        }
    };
    let mut keys: BTreeMap<&str, &str> = BTreeMap::new();
    for pair in meta.split(',') {
        let pair = pair.trim();
        if pair.is_empty() {
            continue;
        }
        let (k, v) = pair
            .split_once('=')
            .ok_or_else(|| err(1, None, format!("header entry {pair:?} is not key=value")))?;
        keys.insert(k.trim(), v.trim());
    }
    let get = |k: &str| {
        keys.get(k)
            .copied()
            .ok_or_else(|| err(1, None, format!("header has no {k}=")))
    };
    let layout_s = get("layout")?;
    let layout = Layout::parse(layout_s)
        .ok_or_else(|| err(1, None, format!("unknown layout {layout_s:?}")))?;
    let n_s = get("n_side")?;
    let n_side: u32 = n_s
        .parse()
        .ok()
        .filter(|n| *n >= 2 && n % 2 == 0)
        .ok_or_else(|| {
            err(
                1,
                None,
                format!("n_side {n_s:?} is not an even integer ≥ 2"),
            )
        })?;
    let kind = match get("kind")? {
        "spin" => SnapKind::Spin,
        "height" => SnapKind::Height,
        "relaxed_height" => SnapKind::RelaxedHeight,
        other => {
            return Err(err(
                1,
                None,
                format!("kind {other:?} is not spin, height or relaxed_height"),
            ));
        }
    };
    let temperature = match keys.get("temperature").copied() {
        None | Some("") => f64::NAN,
        Some(s) => s
            .parse()
            .map_err(|_| err(1, None, format!("temperature {s:?} is not a number")))?,
    };
    let step = match keys.get("step").copied() {
        None | Some("") => None,
        Some(s) => Some(
            s.parse()
                .map_err(|_| err(1, None, format!("step {s:?} is not an integer")))?,
        ),
    };
    let side = if kind == SnapKind::Spin {
        n_side as usize / 2
    } else {
        n_side as usize
    };
    let mut values = vec![f64::NAN; side * side];
    let mut seen = vec![0usize; side * side];
    for (k, raw) in lines {
        let line = k + 1;
        if raw.trim().is_empty() || raw.starts_with('#') {
            continue;
        }
        let fields = split_fields(raw).map_err(|(c, m)| err(line, Some(c), m))?;
        if fields.len() != 3 {
            return Err(err(
                line,
                None,
                format!("{} fields, expected ix,iy,value", fields.len()),
            ));
        }
        if fields[0] == "ix" && fields[1] == "iy" && fields[2] == "value" {
            continue;
        }
        let index = |c: usize, name: &str| -> Result<usize> {
            fields[c]
                .parse::<usize>()
                .ok()
                .filter(|i| *i < side)
                .ok_or_else(|| {
                    err(
                        line,
                        Some(c + 1),
                        format!(
                            "column {name}: {:?} is not an index in 0..{side}",
                            fields[c]
                        ),
                    )
                })
        };
        let (ix, iy) = (index(0, "ix")?, index(1, "iy")?);
        let v: f64 = fields[2].parse().map_err(|_| {
            err(
                line,
                Some(3),
                format!("column value: {:?} is not a number", fields[2]),
            )
        })?;
        if kind == SnapKind::Spin && v != 1.0 && v != -1.0 {
            return Err(err(
                line,
                Some(3),
                format!("column value: spin {v} is not +1 or −1"),
            ));
        }
        let cell = iy * side + ix;
        if seen[cell] != 0 {
            return Err(err(
                line,
                None,
                format!(
                    "cell ({ix}, {iy}) given twice (first at line {})",
                    seen[cell]
                ),
            ));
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
            format!(
                "spin map lacks cell ({}, {}) of its {side}×{side} lattice",
                cell % side,
                cell / side
            ),
        ));
    }
    Ok(Snapshot {
        file: path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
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
    /// The full height map (cells centred on the nodes, x, y in a0).
    fn height_map(&self, name: String, title: String) -> MapFigure {
        let s = self.side as f64;
        MapFigure {
            name,
            title,
            x_label: "x/a_{0}".into(),
            y_label: "y/a_{0}".into(),
            kind: MapKind::Height {
                colorbar_label: "h/a_{0}".into(),
            },
            nx: self.side,
            ny: self.side,
            x_range: (-0.5, s - 0.5),
            y_range: (-0.5, s - 0.5),
            values: self.values.clone(),
            needs: format!("cells in snapshots/{}", self.file),
        }
    }

    /// The staggered spin map `s_ab (−1)^(a+b)` (axes: spin indices a, b).
    fn staggered_map(&self, name: String, title: String) -> MapFigure {
        let s = self.side as f64;
        let values = self
            .values
            .iter()
            .enumerate()
            .map(|(k, v)| {
                let (a, b) = (k % self.side, k / self.side);
                if (a + b) % 2 == 0 { *v } else { -*v }
            })
            .collect();
        MapFigure {
            name,
            title,
            x_label: "a".into(),
            y_label: "b".into(),
            kind: MapKind::Spin,
            nx: self.side,
            ny: self.side,
            x_range: (-0.5, s - 0.5),
            y_range: (-0.5, s - 0.5),
            values,
            needs: format!("cells in snapshots/{}", self.file),
        }
    }

    /// Heights in a window of 9 × 9 nodes centred on the dilation site (even i, j) nearest the centre
    /// (the whole map when L_N < 10).
    fn dilation_window(&self, name: String, title: String) -> MapFigure {
        let mut map = self.height_map(name, title);
        if self.side < 10 {
            return map;
        }
        let c = (self.side / 2) & !1;
        let (lo, hi) = (c - 4, c + 4);
        map.nx = hi - lo + 1;
        map.ny = hi - lo + 1;
        map.x_range = (lo as f64 - 0.5, hi as f64 + 0.5);
        map.y_range = map.x_range;
        map.values = (lo..=hi)
            .flat_map(|j| (lo..=hi).map(move |i| (i, j)))
            .map(|(i, j)| self.values[j * self.side + i])
            .collect();
        map
    }

    fn describe(&self) -> String {
        let mut s = format!("{}, {}", self.layout.describe(), size_label(self.n_side));
        if self.temperature.is_finite() && self.kind != SnapKind::RelaxedHeight {
            s.push_str(&format!(", T = {}", fmt_t(self.temperature)));
        }
        if let Some(step) = self.step {
            s.push_str(&format!(", step {step}"));
        }
        s
    }
}

// ---------------------------------------------------------------------------------------------------
// Inputs and the plan

/// Every table the figures read.
struct Inputs {
    observables: Slot,
    alpha_t: Slot,
    theory_alpha_t: Slot,
    reweighted: Slot,
    peaks: Slot,
    spectrum: Slot,
    traces: Slot,
    fits: Slot,
    exponents: Slot,
    snapshots: Vec<Snapshot>,
    snapshot_dir: PathBuf,
}

impl Inputs {
    fn load(summary: &Path, fss: Option<&Path>) -> Result<Self> {
        let s = Some(summary);
        Ok(Self {
            observables: Slot::load(s, "summary", "observables.csv")?,
            alpha_t: Slot::load(s, "summary", "alpha_t.csv")?,
            theory_alpha_t: Slot::load(s, "summary", "theory_alpha_t.csv")?,
            reweighted: Slot::load(s, "summary", "reweighted.csv")?,
            peaks: Slot::load(s, "summary", "peaks.csv")?,
            spectrum: Slot::load(s, "summary", "spectrum.csv")?,
            traces: Slot::load(s, "summary", "traces.csv")?,
            fits: Slot::load(fss, "fss", "fits.csv")?,
            exponents: Slot::load(fss, "fss", "exponents.csv")?,
            snapshots: load_snapshots(&summary.join("snapshots"))?,
            snapshot_dir: summary.join("snapshots"),
        })
    }

    /// Snapshots of `layout` and `kind`.
    fn snaps(&self, layout: Layout, kind: SnapKind) -> impl Iterator<Item = &Snapshot> {
        self.snapshots
            .iter()
            .filter(move |s| s.layout == layout && s.kind == kind)
    }

    fn no_snapshot(&self, layout: Layout, kind: &str) -> String {
        format!(
            "a snapshot with layout={} and kind={kind} in {}",
            layout.name(),
            self.snapshot_dir.display()
        )
    }
}

/// A figure to draw, or the reason it cannot be.
enum Planned {
    Plot(Figure),
    Map(MapFigure),
    Skip { name: String, needs: String },
}

impl Planned {
    fn skip(name: impl Into<String>, needs: impl Into<String>) -> Self {
        Self::Skip {
            name: name.into(),
            needs: needs.into(),
        }
    }

    /// A plot, or a skip naming `needs` when it has no series with a finite value.
    fn plot(mut fig: Figure, needs: impl Into<String>) -> Self {
        fig.needs = needs.into();
        if fig.series.iter().any(|s| has_finite(&s.y)) {
            Self::Plot(fig)
        } else {
            Self::Skip {
                name: fig.name,
                needs: fig.needs,
            }
        }
    }
}

/// Unwraps a `Result<Result<T, needs>>`, returning a skip of `$name` on missing data.
macro_rules! need {
    ($e:expr, $name:expr) => {
        match $e? {
            Ok(v) => v,
            Err(needs) => return Ok(Planned::skip($name, needs)),
        }
    };
}

/// Every figure in the order of the module table, and the Markdown exponent table.
fn plan(inp: &Inputs) -> Result<(Vec<Planned>, Option<String>)> {
    let mut out = Vec::new();
    for layout in Layout::PUCKERED {
        out.push(fig1_relaxed(inp, layout, false));
        out.push(fig1_relaxed(inp, layout, true));
    }
    out.push(fig2_m2(inp)?);
    out.extend(fig2_spins(inp));
    for layout in Layout::PUCKERED {
        out.push(per_size(inp, layout, &PER_SIZE[0])?);
        out.push(per_size(inp, layout, &PER_SIZE[1])?);
    }
    for layout in Layout::PUCKERED {
        out.extend(fig3_snapshots(inp, layout)?);
    }
    out.push(fig4_area(inp)?);
    out.push(fig4_alpha(inp)?);
    out.push(traces(inp, TraceQuantity::Energy)?);
    out.push(traces(inp, TraceQuantity::MSt)?);
    for layout in Layout::PUCKERED {
        out.push(chi_vs_chi_prime(inp, layout)?);
    }
    for layout in Layout::PUCKERED {
        out.push(per_size(inp, layout, &PER_SIZE[2])?);
    }
    for fit in &FITS {
        out.push(fss_fit(inp, fit)?);
    }
    for layout in Layout::ALL {
        out.push(spectrum_collapse(inp, layout)?);
    }
    let (table, markdown) = exponents(inp)?;
    out.push(table);
    Ok((out, markdown))
}

// ---------------------------------------------------------------------------------------------------
// The figures

fn fig1_relaxed(inp: &Inputs, layout: Layout, top_view: bool) -> Planned {
    let name = if top_view {
        format!("fig1_afm_top_view_{}", layout.name())
    } else {
        format!("fig1_relaxed_height_{}", layout.name())
    };
    let snaps = inp.snaps(layout, SnapKind::RelaxedHeight);
    let chosen = if top_view {
        snaps.max_by_key(|s| s.n_side)
    } else {
        snaps.min_by_key(|s| s.n_side)
    };
    let Some(snap) = chosen else {
        return Planned::skip(name, inp.no_snapshot(layout, "relaxed_height"));
    };
    if top_view {
        let title = format!("AFM ground state (T = 0), top view — {}", snap.describe());
        Planned::Map(snap.height_map(name, title))
    } else {
        let title = format!(
            "Relaxed height around one dilation (T = 0) — {}",
            snap.describe()
        );
        Planned::Map(snap.dilation_window(name, title))
    }
}

fn fig2_m2(inp: &Inputs) -> Result<Planned> {
    let name = "fig2_m2_vs_T";
    let data = need!(
        curves(&inp.observables, &[Value::Num("m2"), Value::Err("m2_err")]),
        name
    );
    let kept: Vec<_> = data
        .iter()
        .filter(|(_, pts)| pts.iter().any(|p| p.1[0].is_finite()))
        .collect();
    let parts: Vec<Vec<String>> = kept
        .iter()
        .map(|((l, n), _)| vec![l.name().to_string(), size_label(*n)])
        .collect();
    let (labels, common) = compact(&parts);
    let mut fig = Figure::new(
        name,
        with_common("Staggered magnetisation ⟨m_{st}²⟩ vs T", &common),
        notation::TEMPERATURE,
        notation::M_ST_SQ,
    );
    for (label, (_, pts)) in labels.into_iter().zip(&kept) {
        fig.series.push(points_of(label, pts, 0));
    }
    Ok(Planned::plot(fig, "values in column m2 of observables.csv"))
}

fn fig2_spins(inp: &Inputs) -> Vec<Planned> {
    // The latest step of each (layout, L_N, T).
    let mut latest: BTreeMap<(Layout, u32, Ordered), &Snapshot> = BTreeMap::new();
    for s in inp.snapshots.iter().filter(|s| s.kind == SnapKind::Spin) {
        let key = (s.layout, s.n_side, Ordered(s.temperature));
        match latest.get(&key) {
            Some(prev) if prev.step >= s.step => {}
            _ => {
                latest.insert(key, s);
            }
        }
    }
    latest
        .values()
        .map(|s| {
            let t = if s.temperature.is_finite() {
                fmt_t(s.temperature)
            } else {
                "unknown".into()
            };
            let name = format!("fig2_spins_{}_L{}_T{t}", s.layout.name(), s.n_side);
            let title = format!("Staggered spins s_{{ab}}(−1)^{{a+b}} — {}", s.describe());
            Planned::Map(s.staggered_map(name, title))
        })
        .collect()
}

/// A per-size figure of one observable: points ± err from observables.csv and the reweighted curve.
struct PerSize {
    stem: &'static str,
    column: &'static str,
    title: &'static str,
    y_label: &'static str,
    y_scale: Scale,
}

const PER_SIZE: [PerSize; 3] = [
    PerSize {
        stem: "fig3_chi_prime_vs_T",
        column: "chi_prime",
        title: "Susceptibility χ′ vs T",
        y_label: notation::CHI_PRIME,
        y_scale: Scale::Log,
    },
    PerSize {
        stem: "fig3_heat_capacity_vs_T",
        column: "heat_capacity",
        title: "Specific heat per node C vs T",
        y_label: notation::SPECIFIC_HEAT,
        y_scale: Scale::Linear,
    },
    PerSize {
        stem: "figS_binder",
        column: "binder",
        title: "Binder cumulant U_{L} vs T",
        y_label: notation::BINDER,
        y_scale: Scale::Linear,
    },
];

fn per_size(inp: &Inputs, layout: Layout, spec: &PerSize) -> Result<Planned> {
    let name = format!("{}_{}", spec.stem, layout.name());
    let err_col = format!("{}_err", spec.column);
    let data = need!(
        curves(
            &inp.observables,
            &[Value::Num(spec.column), Value::Err(&err_col)]
        ),
        name
    );
    // The reweighted curve is optional: without it the points are drawn alone.
    let reweighted = curves(
        &inp.reweighted,
        &[Value::Num(spec.column), Value::Num("reliable")],
    )?
    .unwrap_or_default();
    let mut fig = Figure::new(
        name,
        format!("{} — {}", spec.title, layout.describe()),
        notation::TEMPERATURE,
        spec.y_label,
    );
    fig.y_scale = spec.y_scale;
    for ((l, n), pts) in data.range((layout, 0)..=(layout, u32::MAX)) {
        if !pts.iter().any(|p| p.1[0].is_finite()) {
            continue;
        }
        fig.series.push(points_of(size_label(*n), pts, 0));
        if let Some(curve) = reweighted.get(&(*l, *n)) {
            let y: Vec<f64> = curve
                .iter()
                .map(|p| if p.1[1] == 1.0 { p.1[0] } else { f64::NAN })
                .collect();
            if has_finite(&y) {
                fig.series.push(Series::line(
                    format!("{} reweighted", size_label(*n)),
                    curve.iter().map(|p| p.0).collect(),
                    y,
                ));
            }
        }
    }
    Ok(Planned::plot(
        fig,
        format!(
            "rows with layout={} and values in column {} of observables.csv",
            layout.name(),
            spec.column
        ),
    ))
}

/// The temperature of the χ′ peak of the largest size of `layout`: `tc_l` of peaks.csv, else the
/// temperature of the largest χ′ in observables.csv.
fn tc_estimate(inp: &Inputs, layout: Layout) -> Result<Option<f64>> {
    if let Ok((t, idx)) = inp.peaks.need(&["layout", "n_side", "tc_l"]) {
        let mut best: Option<(u32, f64)> = None;
        for row in &t.rows {
            if t.layout(row, idx[0])? != layout {
                continue;
            }
            let (n, tc) = (t.int(row, idx[1])?, t.num(row, idx[2])?);
            if tc.is_finite() && best.is_none_or(|(bn, _)| n > bn) {
                best = Some((n, tc));
            }
        }
        if let Some((_, tc)) = best {
            return Ok(Some(tc));
        }
    }
    if let Ok(data) = curves(&inp.observables, &[Value::Num("chi_prime")])? {
        let largest = data.range((layout, 0)..=(layout, u32::MAX)).next_back();
        if let Some((_, pts)) = largest {
            let peak = pts
                .iter()
                .filter(|p| p.1[0].is_finite())
                .max_by(|a, b| a.1[0].total_cmp(&b.1[0]));
            return Ok(peak.map(|p| p.0));
        }
    }
    Ok(None)
}

/// The snapshot of `kind` and `layout` nearest to `tc` in T; ties go to the larger L_N, then the later
/// step, then the later file name.
fn nearest(inp: &Inputs, layout: Layout, kind: SnapKind, tc: f64) -> Option<&Snapshot> {
    inp.snaps(layout, kind)
        .filter(|s| s.temperature.is_finite())
        .min_by(|a, b| {
            let da = (a.temperature - tc).abs();
            let db = (b.temperature - tc).abs();
            da.total_cmp(&db)
                .then(b.n_side.cmp(&a.n_side))
                .then(b.step.cmp(&a.step))
                .then(b.file.cmp(&a.file))
        })
}

fn fig3_snapshots(inp: &Inputs, layout: Layout) -> Result<[Planned; 2]> {
    let height_name = format!("fig3_snapshot_height_{}", layout.name());
    let spin_name = format!("fig3_snapshot_staggered_{}", layout.name());
    let Some(tc) = tc_estimate(inp, layout)? else {
        let needs = format!(
            "T_c of layout={}: column tc_l of peaks.csv or column chi_prime of observables.csv",
            layout.name()
        );
        return Ok([
            Planned::skip(height_name, needs.clone()),
            Planned::skip(spin_name, needs),
        ]);
    };
    let near = format!("near T_{{c}}(L) ≈ {}", fmt_t(tc));
    let height = match nearest(inp, layout, SnapKind::Height, tc) {
        Some(s) => {
            Planned::Map(s.height_map(height_name, format!("Height {near} — {}", s.describe())))
        }
        None => Planned::skip(height_name, inp.no_snapshot(layout, "height")),
    };
    let spin = match nearest(inp, layout, SnapKind::Spin, tc) {
        Some(s) => Planned::Map(s.staggered_map(
            spin_name,
            format!("Staggered spins {near} — {}", s.describe()),
        )),
        None => Planned::skip(spin_name, inp.no_snapshot(layout, "spin")),
    };
    Ok([height, spin])
}

/// The largest size of each layout in `data`, in layout order.
fn largest_per_layout(data: &Curves) -> Vec<SizeCurve<'_>> {
    Layout::ALL
        .into_iter()
        .filter_map(|l| {
            data.range((l, 0)..=(l, u32::MAX))
                .rev()
                .find(|(_, pts)| pts.iter().any(|p| p.1[0].is_finite()))
                .map(|((_, n), pts)| (l, *n, pts.as_slice()))
        })
        .collect()
}

/// Adds one points series per entry of `largest` (labelled by what varies of layout and size) and
/// returns the title: `title`, the common parts, and a note that each layout shows its largest size.
fn per_layout_series(fig: &mut Figure, largest: &[SizeCurve], title: &str) -> String {
    let parts: Vec<Vec<String>> = largest
        .iter()
        .map(|(l, n, _)| vec![l.name().to_string(), size_label(*n)])
        .collect();
    let (labels, common) = compact(&parts);
    for (label, (_, _, pts)) in labels.into_iter().zip(largest) {
        fig.series.push(points_of(label, pts, 0));
    }
    if largest.len() > 1 && !common.contains("L_{N}") {
        format!("{title} (largest size of each layout)")
    } else {
        with_common(title, &common)
    }
}

fn fig4_area(inp: &Inputs) -> Result<Planned> {
    let name = "fig4_area_vs_T";
    let data = need!(
        curves(
            &inp.observables,
            &[Value::Num("area_ratio"), Value::Err("area_ratio_err")]
        ),
        name
    );
    let mut fig = Figure::new(name, "", notation::TEMPERATURE, notation::AREA_RATIO);
    fig.title = per_layout_series(
        &mut fig,
        &largest_per_layout(&data),
        "Projected area ⟨A⟩/A_{0} vs T",
    );
    Ok(Planned::plot(
        fig,
        "values in column area_ratio of observables.csv",
    ))
}

fn fig4_alpha(inp: &Inputs) -> Result<Planned> {
    let name = "fig4_alpha_T";
    let data = need!(
        curves(
            &inp.alpha_t,
            &[Value::Num("alpha_t"), Value::Err("alpha_t_err")]
        ),
        name
    );
    let mut fig = Figure::new(name, "", notation::TEMPERATURE, notation::ALPHA_T);
    // Every size: the positive peak near T_c is narrow and the finite differences of the largest
    // sheet alone can miss it on a coarse temperature grid.
    let every_size: Vec<SizeCurve<'_>> = data.iter().map(|((l, n), pts)| (*l, *n, pts.as_slice())).collect();
    per_layout_series(&mut fig, &every_size, "");
    fig.title = "Thermal expansion α_{T} = (1/A_{0}) d⟨A⟩/dT".to_string();
    if fig.series.is_empty() {
        return Ok(Planned::skip(
            name,
            "values in column alpha_t of alpha_t.csv",
        ));
    }
    if let Ok((t, idx)) = inp.theory_alpha_t.need(&["temperature", "alpha_t"]) {
        let mut pts = Vec::with_capacity(t.rows.len());
        for row in &t.rows {
            pts.push((t.num(row, idx[0])?, t.num(row, idx[1])?));
        }
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        fig.series.push(Series::line(
            "pristine theory",
            pts.iter().map(|p| p.0).collect(),
            pts.iter().map(|p| p.1).collect(),
        ));
    }
    Ok(Planned::plot(
        fig,
        "values in column alpha_t of alpha_t.csv",
    ))
}

#[derive(Clone, Copy)]
enum TraceQuantity {
    Energy,
    MSt,
}

fn traces(inp: &Inputs, q: TraceQuantity) -> Result<Planned> {
    let (name, column, title, y_label) = match q {
        TraceQuantity::Energy => (
            "figS_equilibration_energy",
            "energy_per_node",
            "Equilibration: potential energy per node",
            "E/N",
        ),
        TraceQuantity::MSt => (
            "figS_equilibration_mst",
            "m_st",
            "Equilibration: staggered magnetisation",
            notation::M_ST,
        ),
    };
    let cols = [
        "layout",
        "n_side",
        "temperature",
        "run",
        "init",
        "step",
        column,
    ];
    let (t, idx) = match inp.traces.need(&cols) {
        Ok(v) => v,
        Err(needs) => return Ok(Planned::skip(name, needs)),
    };
    type Key = (Layout, u32, Ordered, String, u32);
    let mut by_trace: BTreeMap<Key, Vec<(u64, f64, usize)>> = BTreeMap::new();
    for row in &t.rows {
        let key = (
            t.layout(row, idx[0])?,
            t.int(row, idx[1])?,
            Ordered(t.num(row, idx[2])?),
            row.fields[idx[4]].clone(),
            t.int(row, idx[3])?,
        );
        let step = &row.fields[idx[5]];
        let step: u64 = step.parse().map_err(|_| {
            t.error(
                row,
                idx[5],
                format!("{step:?} is not a non-negative integer"),
            )
        })?;
        by_trace
            .entry(key)
            .or_default()
            .push((step, t.num(row, idx[6])?, row.line));
    }
    for points in by_trace.values_mut() {
        points.sort_by_key(|p| (p.0, p.2));
        if let Some(w) = points.windows(2).find(|w| w[0].0 == w[1].0) {
            return Err(FigureSetError::Parse {
                path: t.path.clone(),
                line: w[1].2,
                column: Some(idx[5] + 1),
                message: format!(
                    "column step: step {} of this trace twice (first at line {})",
                    w[1].0, w[0].2
                ),
            });
        }
    }
    let parts: Vec<Vec<String>> = by_trace
        .keys()
        .map(|(l, n, temp, init, run)| {
            vec![
                l.name().to_string(),
                size_label(*n),
                format!("T = {}", fmt_t(temp.0)),
                format!("{} start", init_name(init)),
                format!("run {run}"),
            ]
        })
        .collect();
    let (labels, common) = compact(&parts);
    let mut fig = Figure::new(name, with_common(title, &common), notation::STEP, y_label);
    for (label, points) in labels.into_iter().zip(by_trace.values()) {
        fig.series.push(Series::line(
            label,
            points.iter().map(|p| p.0 as f64).collect(),
            points.iter().map(|p| p.1).collect(),
        ));
    }
    Ok(Planned::plot(
        fig,
        format!("values in column {column} of traces.csv"),
    ))
}

/// The initial state of a trace as docs/model.md §3 names it (AFM, FM, disordered).
fn init_name(init: &str) -> String {
    match init {
        "afm" | "fm" => init.to_ascii_uppercase(),
        other => other.to_string(),
    }
}

fn chi_vs_chi_prime(inp: &Inputs, layout: Layout) -> Result<Planned> {
    let name = format!("figS_chi_vs_chi_prime_{}", layout.name());
    let data = need!(
        curves(
            &inp.observables,
            &[
                Value::Num("chi"),
                Value::Err("chi_err"),
                Value::Num("chi_prime"),
                Value::Err("chi_prime_err"),
            ]
        ),
        name
    );
    let largest = data
        .range((layout, 0)..=(layout, u32::MAX))
        .rev()
        .find(|(_, pts)| pts.iter().any(|p| p.1[0].is_finite() || p.1[2].is_finite()));
    let Some(((_, n), pts)) = largest else {
        return Ok(Planned::skip(
            name,
            format!(
                "rows with layout={} and values in columns chi, chi_prime of observables.csv",
                layout.name()
            ),
        ));
    };
    let factor = 1.0 / (1.0 - 2.0 / std::f64::consts::PI);
    let mut fig = Figure::new(
        name,
        format!(
            "χ and χ′/(1 − 2/π), equal above T_{{c}} — {}, {}",
            layout.describe(),
            size_label(*n)
        ),
        notation::TEMPERATURE,
        "χ, χ′/(1 − 2/π)",
    );
    fig.y_scale = Scale::Log;
    fig.series.push(points_of(notation::CHI.into(), pts, 0));
    let mut scaled = points_of("χ′/(1 − 2/π)".into(), pts, 2);
    scaled.y.iter_mut().for_each(|y| *y *= factor);
    if let Some(err) = scaled.y_err.as_mut() {
        err.iter_mut().for_each(|e| *e *= factor);
    }
    fig.series.push(scaled);
    Ok(Planned::plot(
        fig,
        "values in columns chi, chi_prime of observables.csv",
    ))
}

/// A finite-size-scaling fit figure from fits.csv.
struct FssFit {
    name: &'static str,
    quantity: &'static str,
    title: &'static str,
    y_label: &'static str,
    y_scale: Scale,
    /// Column of exponents.csv with the fitted exponent and its symbol.
    exponent: (&'static str, &'static str),
}

const FITS: [FssFit; 4] = [
    FssFit {
        name: "figS_chi_prime_peak_fit",
        quantity: "chi_prime_max",
        title: "Peak susceptibility χ′_{max} ∝ L^{γ/ν}",
        y_label: "χ′_{max}",
        y_scale: Scale::Log,
        exponent: ("gamma_over_nu", "γ/ν"),
    },
    FssFit {
        name: "figS_heat_capacity_fit",
        quantity: "c_max",
        title: "Peak specific heat C_{max} ∝ L^{α/ν}",
        y_label: "C_{max}",
        y_scale: Scale::Linear,
        exponent: ("alpha_over_nu", "α/ν"),
    },
    FssFit {
        name: "figS_abs_m_fit",
        quantity: "abs_m_at_tc",
        title: "⟨|m_{st}|⟩ at T_{c}(L) ∝ L^{−β/ν}",
        y_label: "⟨|m_{st}|⟩(T_{c}(L))",
        y_scale: Scale::Log,
        exponent: ("beta_over_nu", "β/ν"),
    },
    FssFit {
        name: "figS_tc_fit",
        quantity: "tc_l",
        title: "Pseudo-critical T_{c}(L): L = c_{0}|T_{c}(L) − T_{c}(∞)|^{−ν}",
        y_label: "T_{c}(L)",
        y_scale: Scale::Linear,
        exponent: ("nu", "ν"),
    },
];

/// `(value, error)` of `column` in exponents.csv for each layout.
fn exponent_values(inp: &Inputs, column: &str) -> Result<BTreeMap<Layout, (f64, f64)>> {
    let mut out = BTreeMap::new();
    let err_col = format!("{column}_err");
    if let Ok((t, idx)) = inp.exponents.need(&["layout", column, &err_col]) {
        for row in &t.rows {
            out.insert(
                t.layout(row, idx[0])?,
                (t.num(row, idx[1])?, t.err(row, idx[2])?),
            );
        }
    }
    Ok(out)
}

fn fss_fit(inp: &Inputs, spec: &FssFit) -> Result<Planned> {
    let cols = [
        "layout",
        "quantity",
        "n_side",
        "value",
        "value_err",
        "fit_value",
    ];
    let (t, idx) = match inp.fits.need(&cols) {
        Ok(v) => v,
        Err(needs) => return Ok(Planned::skip(spec.name, needs)),
    };
    // Per layout: (L_N, value, value_err, fit_value, line).
    type FitRow = (u32, f64, f64, f64, usize);
    let mut by_layout: BTreeMap<Layout, Vec<FitRow>> = BTreeMap::new();
    for row in t.rows.iter().filter(|r| r.fields[idx[1]] == spec.quantity) {
        by_layout.entry(t.layout(row, idx[0])?).or_default().push((
            t.int(row, idx[2])?,
            t.num(row, idx[3])?,
            t.err(row, idx[4])?,
            t.num(row, idx[5])?,
            row.line,
        ));
    }
    let exps = exponent_values(inp, spec.exponent.0)?;
    let tc_inf = if spec.quantity == "tc_l" {
        exponent_values(inp, "tc_infinity")?
    } else {
        BTreeMap::new()
    };
    let mut fig = Figure::new(spec.name, spec.title, "L = L_{N}/2", spec.y_label);
    fig.x_scale = Scale::Log;
    fig.y_scale = spec.y_scale;
    let several = by_layout.len() > 1;
    for (layout, pts) in &mut by_layout {
        pts.sort_by_key(|p| (p.0, p.4));
        if let Some(w) = pts.windows(2).find(|w| w[0].0 == w[1].0) {
            return Err(FigureSetError::Parse {
                path: t.path.clone(),
                line: w[1].4,
                column: Some(idx[2] + 1),
                message: format!(
                    "column n_side: second {} row for this layout and size (first at line {})",
                    spec.quantity, w[0].4
                ),
            });
        }
        let prefix = if several {
            format!("{}: ", layout.name())
        } else {
            String::new()
        };
        let x: Vec<f64> = pts.iter().map(|p| f64::from(p.0) / 2.0).collect();
        fig.series.push(Series::points(
            format!("{prefix}data"),
            x.clone(),
            pts.iter().map(|p| p.1).collect(),
            pts.iter().map(|p| p.2).collect(),
        ));
        let fit: Vec<f64> = pts.iter().map(|p| p.3).collect();
        if has_finite(&fit) {
            let label = match exps.get(layout) {
                Some((v, e)) if v.is_finite() => {
                    format!("{prefix}fit, {} = {}", spec.exponent.1, fmt_pm(*v, *e))
                }
                _ => format!("{prefix}fit"),
            };
            fig.series.push(Series::line(label, x.clone(), fit));
        }
        if let (Some((v, e)), Some(lo), Some(hi)) = (
            tc_inf.get(layout),
            x.iter().copied().reduce(f64::min),
            x.iter().copied().reduce(f64::max),
        ) && v.is_finite()
        {
            fig.series.push(Series::line(
                format!("{prefix}T_{{c}}(∞) = {}", fmt_pm(*v, *e)),
                vec![lo, hi],
                vec![*v, *v],
            ));
        }
    }
    if !several && let Some(layout) = by_layout.keys().next() {
        fig.title = format!("{} — {}", spec.title, layout.describe());
    }
    Ok(Planned::plot(
        fig,
        format!("rows with quantity={} in fits.csv", spec.quantity),
    ))
}

/// Most temperatures drawn in one collapse figure.
const COLLAPSE_TEMPERATURES: usize = 6;

fn spectrum_collapse(inp: &Inputs, layout: Layout) -> Result<Planned> {
    let name = format!("figS_height_spectrum_collapse_{}", layout.name());
    let cols = [
        "layout",
        "n_side",
        "temperature",
        "q_over_qth",
        "h2",
        "h2_err",
        "collapse",
    ];
    let (t, idx) = match inp.spectrum.need(&cols) {
        Ok(v) => v,
        Err(needs) => return Ok(Planned::skip(name, needs)),
    };
    // (L_N, T) → points (q/q_th, collapse, error of collapse), of this layout.
    type SpectrumPoint = (f64, f64, f64);
    let mut data: BTreeMap<(u32, Ordered), Vec<SpectrumPoint>> = BTreeMap::new();
    for row in &t.rows {
        if t.layout(row, idx[0])? != layout {
            continue;
        }
        let key = (t.int(row, idx[1])?, Ordered(t.num(row, idx[2])?));
        let (x, h2, h2_err, y) = (
            t.num(row, idx[3])?,
            t.num(row, idx[4])?,
            t.err(row, idx[5])?,
            t.num(row, idx[6])?,
        );
        // collapse = h2 · A κ q⁴/T, so its error is h2_err times the same factor.
        let err = if h2 > 0.0 { h2_err * y / h2 } else { f64::NAN };
        data.entry(key).or_default().push((x, y, err.abs()));
    }
    let Some(&(n_max, _)) = data.keys().next_back() else {
        return Ok(Planned::skip(
            name,
            format!("rows with layout={} in spectrum.csv", layout.name()),
        ));
    };
    let temps: Vec<Ordered> = data
        .range((n_max, Ordered(f64::NEG_INFINITY))..)
        .map(|(k, _)| k.1)
        .collect();
    let mut fig = Figure::new(
        name,
        format!(
            "Height-spectrum collapse — {}, {}",
            layout.describe(),
            size_label(n_max)
        ),
        notation::Q_OVER_Q_TH,
        notation::HEIGHT_SPECTRUM_COLLAPSE,
    );
    fig.x_scale = Scale::Log;
    fig.y_scale = Scale::Log;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for temp in spread(&temps, COLLAPSE_TEMPERATURES) {
        let mut pts = data[&(n_max, temp)].clone();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        for p in pts.iter().filter(|p| p.0 > 0.0 && p.0.is_finite()) {
            lo = lo.min(p.0);
            hi = hi.max(p.0);
        }
        fig.series.push(Series::points(
            format!("T = {}", fmt_t(temp.0)),
            pts.iter().map(|p| p.0).collect(),
            pts.iter().map(|p| p.1).collect(),
            pts.iter().map(|p| p.2).collect(),
        ));
    }
    if lo < hi {
        fig.series
            .push(Series::line("harmonic (= 1)", vec![lo, hi], vec![1.0, 1.0]));
    }
    Ok(Planned::plot(
        fig,
        format!(
            "rows with layout={} and values in column collapse of spectrum.csv",
            layout.name()
        ),
    ))
}

/// The exponents of exponents.csv: (column, symbol for figures, symbol for Markdown, 2D Ising value).
const EXPONENTS: [(&str, &str, &str, f64); 5] = [
    ("gamma_over_nu", "γ/ν", "γ/ν", 7.0 / 4.0),
    ("alpha_over_nu", "α/ν", "α/ν", 0.0),
    ("beta_over_nu", "β/ν", "β/ν", 1.0 / 8.0),
    ("nu", "ν", "ν (T_c(L) fit)", 1.0),
    ("nu_hyperscaling", "ν_{hyp}", "ν = 1/(1 + (α/ν)/2)", 1.0),
];

fn exponents(inp: &Inputs) -> Result<(Planned, Option<String>)> {
    let mut cols = vec!["layout"];
    let err_cols: Vec<String> = EXPONENTS.iter().map(|e| format!("{}_err", e.0)).collect();
    for (e, err) in EXPONENTS.iter().zip(&err_cols) {
        cols.push(e.0);
        cols.push(err);
    }
    let (t, idx) = match inp.exponents.need(&cols) {
        Ok(v) => v,
        Err(needs) => return Ok((Planned::skip(EXPONENTS_FIGURE, needs), None)),
    };
    let mut rows: BTreeMap<Layout, (Vec<(f64, f64)>, usize)> = BTreeMap::new();
    for row in &t.rows {
        let layout = t.layout(row, idx[0])?;
        let mut values = Vec::with_capacity(EXPONENTS.len());
        for k in 0..EXPONENTS.len() {
            values.push((t.num(row, idx[1 + 2 * k])?, t.err(row, idx[2 + 2 * k])?));
        }
        if let Some((_, first)) = rows.insert(layout, (values, row.line)) {
            return Err(t.error(
                row,
                idx[0],
                format!("second row for this layout (first at line {first})"),
            ));
        }
    }
    let x_label = EXPONENTS
        .iter()
        .enumerate()
        .map(|(k, e)| format!("{} {}", k + 1, e.1))
        .collect::<Vec<_>>()
        .join(",  ");
    let mut fig = Figure::new(
        EXPONENTS_FIGURE,
        "Critical exponents beside the 2D Ising model",
        format!("exponent:  {x_label}"),
        "value",
    );
    let sizes = t.col("sizes");
    for (j, (layout, (values, _))) in rows.iter().enumerate() {
        // Layouts side by side around each integer position, so their error bars do not overlap.
        let offset = 0.12 * (j as f64 - (rows.len() as f64 - 1.0) / 2.0);
        fig.series.push(Series::points(
            layout.name(),
            (1..=values.len()).map(|k| k as f64 + offset).collect(),
            values.iter().map(|v| v.0).collect(),
            values.iter().map(|v| v.1).collect(),
        ));
    }
    // The Ising values as short horizontal segments, separated by NaN breaks.
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for (k, e) in EXPONENTS.iter().enumerate() {
        if k > 0 {
            x.push(f64::NAN);
            y.push(f64::NAN);
        }
        let c = (k + 1) as f64;
        x.extend([c - 0.35, c + 0.35]);
        y.extend([e.3, e.3]);
    }
    fig.series.push(Series::line("2D Ising", x, y));

    let mut md = String::from("# Critical exponents beside the 2D Ising model\n\n");
    md.push_str("Finite-size-scaling fits (docs/model.md §7) from fss/exponents.csv; ± one jackknife standard error.\n\n");
    md.push_str("| exponent | 2D Ising |");
    for layout in rows.keys() {
        md.push_str(&format!(" {} |", layout.name()));
    }
    md.push_str("\n|---|---|");
    md.push_str(&"---|".repeat(rows.len()));
    md.push('\n');
    for (k, e) in EXPONENTS.iter().enumerate() {
        md.push_str(&format!("| {} | {} |", e.2, fmt_t(e.3)));
        for (values, _) in rows.values() {
            md.push_str(&format!(" {} |", fmt_pm(values[k].0, values[k].1)));
        }
        md.push('\n');
    }
    if let Ok((t2, i2)) = inp
        .exponents
        .need(&["layout", "tc_infinity", "tc_infinity_err"])
    {
        md.push_str("| T_c(∞) | — |");
        for layout in rows.keys() {
            let mut cell = String::from("—");
            for row in &t2.rows {
                if t2.layout(row, i2[0])? == *layout {
                    cell = fmt_pm(t2.num(row, i2[1])?, t2.err(row, i2[2])?);
                }
            }
            md.push_str(&format!(" {cell} |"));
        }
        md.push('\n');
    }
    if let Some(c) = sizes {
        md.push_str("| sizes L_N | — |");
        for layout in rows.keys() {
            let cell = t
                .rows
                .iter()
                .find(|r| t.layout(r, idx[0]).ok() == Some(*layout))
                .map_or(String::new(), |r| r.fields[c].replace('|', "/"));
            md.push_str(&format!(" {cell} |"));
        }
        md.push('\n');
    }
    Ok((Planned::plot(fig, "values in fss/exponents.csv"), Some(md)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_fields_split_on_commas_with_rfc4180_quotes() {
        assert_eq!(
            split_fields(r#"a, "b,""c""" ,,d "#).unwrap(),
            ["a", r#"b,"c""#, "", "d"]
        );
        assert_eq!(split_fields("").unwrap(), [""]);
        assert_eq!(
            split_fields(r#"x,"open"#).unwrap_err(),
            (2, "unterminated quoted field".to_string())
        );
        assert_eq!(split_fields(r#""a"b"#).unwrap_err().0, 1);
    }

    #[test]
    fn labels_keep_only_what_varies() {
        let parts = |v: &[[&str; 3]]| -> Vec<Vec<String>> {
            v.iter()
                .map(|p| p.iter().map(|s| s.to_string()).collect())
                .collect()
        };
        let (labels, common) = compact(&parts(&[
            ["positive", "L 8", "T 1"],
            ["positive", "L 12", "T 1"],
        ]));
        assert_eq!(labels, ["L 8", "L 12"]);
        assert_eq!(common, "positive, T 1");
        let (labels, common) = compact(&parts(&[["a", "b", "c"]]));
        assert_eq!(labels, [""]);
        assert_eq!(common, "a, b, c");
    }

    #[test]
    fn spread_keeps_both_ends_and_even_spacing() {
        let v: Vec<u32> = (0..11).collect();
        assert_eq!(spread(&v, 6), [0, 2, 4, 6, 8, 10]);
        assert_eq!(spread(&v, 3), [0, 5, 10]);
        assert_eq!(spread(&v[..4], 6), [0, 1, 2, 3]);
        assert_eq!(spread(&v, 1), [0]);
    }

    #[test]
    fn temperatures_print_with_at_most_three_decimals() {
        assert_eq!(fmt_t(0.2), "0.2");
        assert_eq!(fmt_t(0.21000000000000002), "0.21");
        assert_eq!(fmt_t(0.2155), "0.215");
        assert_eq!(fmt_t(0.0), "0");
        assert_eq!(fmt_t(10.0), "10");
        assert_eq!(fmt_t(2e-4), "2.00e-4");
    }
}

//! Figures: a renderer-independent data model (plots, map panels, text tables), deterministic SVG
//! rendering through plotters (PNG through resvg), the data of every figure written beside it as CSV
//! and JSON, and a diff of two figure sets through that data.
//!
//! A figure set is a directory holding, for every figure `NAME`, the drawing `NAME.svg` (or
//! `NAME.png`), its numbers `NAME.csv` and its description `NAME.json` (format in
//! [`data`](self#data-files)). The same [`Figure`] always renders to the same bytes: coordinates are
//! integer pixels, tick labels have a fixed precision, and nothing of the environment (paths, clocks,
//! hash order) enters a file. Files are written under a temporary name in the same directory and
//! renamed into place, so a reader never sees half a figure.
//!
//! Modules: `canvas` (drawing primitives), `plot`, `map` and `table` (the three drawings, each on the
//! canvas), `render` (validation, files; calls the three), `raster` (SVG → PNG), `data` (CSV/JSON),
//! `diff`. None imports a module that imports it.
//!
//! # Labels
//! Titles, axis labels and series labels are Unicode text with a small markup: `_{..}` sets a
//! subscript, `^{..}` a superscript, e.g. `"⟨m_{st}²⟩"`, `"α_{T}"`, `"k_{B}T"`. In the SVG these become
//! `<tspan>` shifts, which every SVG renderer supports; [`notation`] holds the paper's axis labels.
//! Text widths are estimated per character (not per byte) for layout only.
//!
//! # Data files
//! Beside `NAME.svg` (or `NAME.png`) every figure writes `NAME.json`, which describes it, and
//! `NAME.csv`, its numbers; no comment lines, so any CSV reader takes the file with default options.
//! A plot's CSV has one row per point with the columns `series,layout,L_N,T,kind,x,y,y_err`:
//! `series` is the index of the series in the JSON's `series` list, and `layout`, `L_N`, `T`, `kind`
//! identify it (empty where they do not apply; see [`SeriesKey`]). A map's CSV has the columns
//! `panel,ix,iy,value`. Floats are in Rust's shortest round-trip form (`{:e}`), missing or
//! non-finite values empty, so reading the files back gives every finite value bit for bit:
//! ```text
//! {"format":"pucker figure","version":2,"name":"chi_prime","title":"χ′ vs T","x_label":"T",
//!  "y_label":"χ′","kind":"plot","x_scale":"linear","y_scale":"log","series":[{"label":"L_{N} = 16",
//!  "style":"points","has_err":true,"layout":"positive","L_N":16,"T":null,"kind":"data"}]}
//! ```
//! ```text
//! series,layout,L_N,T,kind,x,y,y_err
//! 0,positive,16,,data,1e-1,2.5e0,1e-1
//! ```

mod canvas;
mod data;
mod diff;
mod map;
pub mod notation;
mod plot;
mod raster;
mod render;
mod table;
mod text;
mod ticks;

use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

pub use data::{StoredFigure, read_figure, read_figure_set};
pub use diff::{
    DiffOptions, DiffReport, FigureChange, FigureDiff, MoveUnit, PointAt, PointMove, SeriesChange,
    SeriesDiff, diff,
};
pub use render::{render_figure, render_map, render_overlay, render_table};
pub use table::TextTable;

use pucker::lattice::Layout;

/// Scale of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Linear axis.
    Linear,
    /// Base-10 logarithmic axis; points with a value ≤ 0 on this axis are not drawn (they stay in the
    /// CSV).
    Log,
}

/// The image format of the drawings.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ImageFormat {
    /// `NAME.svg`.
    #[default]
    Svg,
    /// `NAME.png`: the same SVG rasterised by resvg at `scale` device pixels per SVG pixel
    /// (0 < scale ≤ 8; 2 for slides and papers).
    Png {
        /// Device pixels per SVG pixel.
        scale: f32,
    },
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesStyle {
    /// Markers, with error bars where the series has `y_err` (measured data).
    Points,
    /// A line through the points in the given order (theory curves, fits, traces).
    Line,
    /// A line with markers (and error bars where present).
    LinePoints,
    /// A dashed line (a second kind of trace beside [`SeriesStyle::Line`] of the same colour).
    DashedLine,
    /// A thin grey dashed reference line (y = 0, y = 1, reference values), outside the colour cycle.
    Reference,
}

/// What a series is, as columns of the figure's CSV: its layout, size L_N and temperature where they
/// apply, and a `kind` (`data`, `reweighted`, `fit`, `theory`, `afm_start`, …: ASCII letters, digits
/// and `_`). Series of one figure with the same layout, L_N and T share a colour and marker when the
/// figure has series of more than one such identity; otherwise each kind has its own colour.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SeriesKey {
    /// The sheet's layout.
    pub layout: Option<Layout>,
    /// Nodes per side L_N.
    pub n_side: Option<u32>,
    /// Temperature (finite).
    pub temperature: Option<f64>,
    /// What the series is.
    pub kind: String,
}

impl SeriesKey {
    /// A key of `kind` with no layout, size or temperature.
    pub fn new(kind: &str) -> Self {
        Self { kind: kind.to_string(), ..Self::default() }
    }

    /// With the layout.
    pub fn layout(mut self, layout: Layout) -> Self {
        self.layout = Some(layout);
        self
    }

    /// With the size L_N.
    pub fn size(mut self, n_side: u32) -> Self {
        self.n_side = Some(n_side);
        self
    }

    /// With the temperature.
    pub fn temperature(mut self, t: f64) -> Self {
        self.temperature = Some(t);
        self
    }

    /// The colour identity: (layout, L_N, T) as ordered bits.
    pub(crate) fn identity(&self) -> (Option<Layout>, Option<u32>, Option<u64>) {
        (self.layout, self.n_side, self.temperature.map(f64::to_bits))
    }
}

/// One series of a [`Figure`]: points `(x[i], y[i])` with optional symmetric errors `y_err[i]` (one
/// standard error, drawn as `y ± y_err`).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend label (markup allowed); unique within its figure unless empty; empty means no legend
    /// entry.
    pub label: String,
    /// What the series is (columns of the CSV).
    pub key: SeriesKey,
    /// How it is drawn.
    pub style: SeriesStyle,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates, same length as `x`.
    pub y: Vec<f64>,
    /// One-σ errors of `y` (≥ 0), same length as `y`, if the series has them.
    pub y_err: Option<Vec<f64>>,
}

impl Series {
    /// Measured data with error bars, drawn as markers.
    pub fn points(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>, y_err: Vec<f64>) -> Self {
        Self {
            label: label.into(),
            key: SeriesKey::default(),
            style: SeriesStyle::Points,
            x,
            y,
            y_err: Some(y_err),
        }
    }

    /// A curve (theory, fit), drawn as a line, no error bars.
    pub fn line(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            label: label.into(),
            key: SeriesKey::default(),
            style: SeriesStyle::Line,
            x,
            y,
            y_err: None,
        }
    }

    /// A reference line ([`SeriesStyle::Reference`]) of kind `kind`.
    pub fn reference(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>, kind: &str) -> Self {
        Self { style: SeriesStyle::Reference, key: SeriesKey::new(kind), ..Self::line(label, x, y) }
    }

    /// The same series with key `key`.
    pub fn with_key(mut self, key: SeriesKey) -> Self {
        self.key = key;
        self
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether the series has no points.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
}

/// A 2D plot: several series on common axes.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File stem of `NAME.svg` / `NAME.csv`: ASCII letters, digits, `_`, `-`, `.`; not starting with `.`.
    pub name: String,
    /// Title drawn above the plot (markup allowed; may be empty).
    pub title: String,
    /// Label of the x axis (markup allowed).
    pub x_label: String,
    /// Label of the y axis (markup allowed).
    pub y_label: String,
    /// Scale of the x axis.
    pub x_scale: Scale,
    /// Scale of the y axis.
    pub y_scale: Scale,
    /// What the figure is drawn from, for the skip message when it has no data (e.g.
    /// "summary tables with chi_prime for at least one size"). Not written to the CSV.
    pub needs: String,
    /// The series, drawn and listed in the legend in this order.
    pub series: Vec<Series>,
}

impl Figure {
    /// A figure with linear axes and no series yet.
    pub fn new(
        name: impl Into<String>,
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            name: name.into(),
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            needs: String::new(),
            series: Vec::new(),
        }
    }
}

/// What a [`MapFigure`] shows.
#[derive(Debug, Clone, PartialEq)]
pub enum MapKind {
    /// A continuous field (e.g. node height h), drawn with a diverging colour scale symmetric about 0
    /// (blue < 0 < red) and a colour bar labelled `colorbar_label`.
    Height {
        /// Label of the colour bar (markup allowed), e.g. `"h"`.
        colorbar_label: String,
    },
    /// Ising spins: every value must be exactly +1 (drawn red, "up") or −1 (drawn blue, "down").
    Spin,
}

/// One map panel on an `nx × ny` grid of cells: cell `(ix, iy)` holds `values[iy * nx + ix]` and
/// covers `x ∈ [x0 + ix·dx, x0 + (ix+1)·dx]`, `y ∈ [y0 + iy·dy, y0 + (iy+1)·dy]` with
/// `dx = (x1 − x0)/nx`, `dy = (y1 − y0)/ny`; `iy = 0` is the bottom row. Cells are drawn with the
/// aspect ratio of `dx : dy`. A panel without cells is drawn as an empty frame (no data).
#[derive(Debug, Clone, PartialEq)]
pub struct MapPanel {
    /// Title above the panel (markup allowed; may be empty).
    pub title: String,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// `(x0, x1)`: the x extent of the grid, x0 < x1.
    pub x_range: (f64, f64),
    /// `(y0, y1)`: the y extent of the grid, y0 < y1.
    pub y_range: (f64, f64),
    /// Row-major cell values, length `nx · ny`; non-finite height values are drawn grey.
    pub values: Vec<f64>,
}

impl MapPanel {
    /// A panel without cells (a frame with "no data").
    pub fn empty(title: impl Into<String>) -> Self {
        Self { title: title.into(), nx: 0, ny: 0, x_range: (0.0, 1.0), y_range: (0.0, 1.0), values: Vec::new() }
    }
}

/// A figure of map panels in a grid of `columns` per row (reading order), on common colours: one
/// scale symmetric about 0 over all panels for heights.
#[derive(Debug, Clone, PartialEq)]
pub struct MapFigure {
    /// File stem, as [`Figure::name`].
    pub name: String,
    /// Title (markup allowed).
    pub title: String,
    /// Label of the x axes.
    pub x_label: String,
    /// Label of the y axes.
    pub y_label: String,
    /// Height or spin map.
    pub kind: MapKind,
    /// Panels per row (≥ 1).
    pub columns: usize,
    /// The panels.
    pub panels: Vec<MapPanel>,
    /// What the map is drawn from, for the skip message when it has no cells.
    pub needs: String,
}

/// Result of rendering one figure.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FigureOutcome {
    /// The figure was drawn.
    Written {
        /// The drawing (SVG or PNG).
        image: PathBuf,
        /// The CSV data beside it.
        csv: PathBuf,
    },
    /// The figure had no drawable data and was not drawn; stale `NAME.svg` / `NAME.csv` from an earlier
    /// run were removed so the set stays consistent.
    Skipped {
        /// The figure's name.
        name: String,
        /// What it needs (the figure's `needs`, or a description of what was missing).
        needs: String,
    },
}

impl fmt::Display for FigureOutcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Written { image, csv } => {
                write!(f, "wrote {} and {}", image.display(), csv.display())
            }
            Self::Skipped { name, needs } => write!(f, "skipped {name}: needs {needs}"),
        }
    }
}

/// Errors of rendering, reading and diffing figures.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// Reading or writing a file or directory failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        source: io::Error,
    },
    /// A figure name that cannot be a file stem.
    #[error("invalid figure name {name:?}: use ASCII letters, digits, '_', '-', '.', not starting with '.'")]
    InvalidName {
        /// The name given.
        name: String,
    },
    /// Inconsistent figure data (lengths, negative errors, duplicate labels, bad map values).
    #[error("figure {figure}: {message}")]
    Invalid {
        /// The figure's name.
        figure: String,
        /// What is wrong.
        message: String,
    },
    /// The drawing backend failed.
    #[error("figure {figure}: drawing failed: {message}")]
    Render {
        /// The figure's name.
        figure: String,
        /// The backend's message.
        message: String,
    },
    /// A figure data file is malformed.
    #[error("{}:{line}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

impl FigureError {
    fn io(path: &Path, source: io::Error) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Checks that `name` can be used as a file stem.
fn check_name(name: &str) -> Result<(), FigureError> {
    let ok = !name.is_empty()
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    if ok {
        Ok(())
    } else {
        Err(FigureError::InvalidName {
            name: name.to_string(),
        })
    }
}

/// Writes `bytes` to `path` atomically, through the crate's one atomic writer
/// ([`crate::table::write_bytes_atomic`]: `NAME.partial`, fsync, rename).
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FigureError> {
    crate::table::write_bytes_atomic(path, bytes).map_err(|e| match e {
        crate::table::TableError::Io { path, source, .. } => FigureError::io(&path, source),
        other => FigureError::io(path, io::Error::other(other.to_string())),
    })
}

/// Removes `path` if it exists.
fn remove_if_present(path: &Path) -> Result<(), FigureError> {
    match std::fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(FigureError::io(path, e)),
    }
}

#[cfg(test)]
mod tests;

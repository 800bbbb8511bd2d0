//! Comparing two figure sets through their data files: figure by figure, series by series, point by
//! point, with tolerances in units of the error bars.

use std::fmt;
use std::path::{Path, PathBuf};

use super::data::{StoredFigure, read_figure_set};
use super::{Figure, FigureError, MapFigure, Series, render_overlay};

/// Tolerances of [`diff`].
#[derive(Debug, Clone, PartialEq)]
pub struct DiffOptions {
    /// A point with error bars moved if `|y_new − y_old| > k_sigma · √(err_old² + err_new²)`
    /// (a side without errors counts 0). Default 3.
    pub k_sigma: f64,
    /// Where neither side has an error (or both are 0): moved if
    /// `|y_new − y_old| > abs_tol + rel_tol · |y_old|`. Default 1e-12.
    pub abs_tol: f64,
    /// See `abs_tol`. Default 1e-9 (round-off of a recomputed value, not a physics change).
    pub rel_tol: f64,
    /// Points are paired by x: `x_old` and `x_new` are the same abscissa if
    /// `|x_new − x_old| ≤ x_rel_tol · max(1, |x_old|)`. Default 1e-9.
    pub x_rel_tol: f64,
    /// If set, an overlay SVG (`NAME.overlay.svg`, see [`render_overlay`]) is written into this
    /// existing directory for every changed plot present in both sets.
    pub overlay_dir: Option<PathBuf>,
}

impl Default for DiffOptions {
    fn default() -> Self {
        Self {
            k_sigma: 3.0,
            abs_tol: 1e-12,
            rel_tol: 1e-9,
            x_rel_tol: 1e-9,
            overlay_dir: None,
        }
    }
}

/// Unit of a [`PointMove`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MoveUnit {
    /// In standard errors `√(err_old² + err_new²)`.
    Sigma,
    /// In units of y (no error bars).
    Absolute,
}

/// Where a point is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PointAt {
    /// A plot point at this (old) abscissa.
    X(f64),
    /// A map cell.
    Cell(usize, usize),
}

impl fmt::Display for PointAt {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::X(x) => write!(f, "x = {}", num(*x)),
            Self::Cell(ix, iy) => write!(f, "cell ({ix}, {iy})"),
        }
    }
}

/// The move of one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMove {
    /// Where.
    pub at: PointAt,
    /// Old value.
    pub old: f64,
    /// New value.
    pub new: f64,
    /// `|new − old|` in `unit` (∞ where exactly one side is NaN).
    pub size: f64,
    /// Unit of `size`.
    pub unit: MoveUnit,
    /// `|new − old|` over its tolerance; > 1 means moved.
    pub ratio: f64,
}

impl fmt::Display for PointMove {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.unit {
            MoveUnit::Sigma => write!(f, "{:.2}σ", self.size)?,
            MoveUnit::Absolute => write!(f, "{}", num(self.size))?,
        }
        write!(
            f,
            " at {} (old {}, new {})",
            self.at,
            num(self.old),
            num(self.new)
        )
    }
}

/// How one series (or a map's cells) compares.
#[derive(Debug, Clone, PartialEq)]
pub enum SeriesChange {
    /// In the old set only.
    Missing,
    /// In the new set only.
    Added,
    /// In both; compared point by point.
    Compared {
        /// Points paired by x.
        compared: usize,
        /// Of those, how many moved beyond tolerance.
        moved: usize,
        /// The point with the largest move relative to its tolerance.
        largest: Option<PointMove>,
        /// Abscissae of old points with no new partner.
        x_missing: Vec<f64>,
        /// Abscissae of new points with no old partner.
        x_added: Vec<f64>,
        /// The drawing style or presence of error bars differs.
        style_changed: bool,
    },
}

/// Comparison of one series.
#[derive(Debug, Clone, PartialEq)]
pub struct SeriesDiff {
    /// Series label (`"cells"` for a map).
    pub label: String,
    /// What changed.
    pub change: SeriesChange,
}

impl SeriesDiff {
    /// Whether this series is unchanged within tolerance.
    pub fn is_clean(&self) -> bool {
        match &self.change {
            SeriesChange::Compared {
                moved,
                x_missing,
                x_added,
                style_changed,
                ..
            } => *moved == 0 && x_missing.is_empty() && x_added.is_empty() && !style_changed,
            _ => false,
        }
    }
}

/// How one figure compares.
#[derive(Debug, Clone, PartialEq)]
pub enum FigureChange {
    /// In the old set only.
    Missing,
    /// In the new set only.
    Added,
    /// A plot in one set and a map in the other.
    KindChanged,
    /// In both.
    Compared {
        /// Differences of title, labels, scales, map kind or grid, one line each.
        meta: Vec<String>,
        /// Per series (union of both sets: old order, then series only in new).
        series: Vec<SeriesDiff>,
        /// Overlay written for this figure, if asked for and changed.
        overlay: Option<PathBuf>,
    },
}

/// Comparison of one figure.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureDiff {
    /// Figure name.
    pub name: String,
    /// What changed.
    pub change: FigureChange,
}

impl FigureDiff {
    /// Whether this figure is unchanged within tolerance.
    pub fn is_clean(&self) -> bool {
        match &self.change {
            FigureChange::Compared { meta, series, .. } => {
                meta.is_empty() && series.iter().all(SeriesDiff::is_clean)
            }
            _ => false,
        }
    }
}

/// Result of [`diff`]: every figure of either set, sorted by name.
#[derive(Debug, Clone, PartialEq)]
pub struct DiffReport {
    /// Per figure.
    pub figures: Vec<FigureDiff>,
}

impl DiffReport {
    /// Whether nothing moved beyond tolerance and nothing is missing or added.
    pub fn is_clean(&self) -> bool {
        self.figures.iter().all(FigureDiff::is_clean)
    }

    /// The figures that changed.
    pub fn changed(&self) -> impl Iterator<Item = &FigureDiff> {
        self.figures.iter().filter(|f| !f.is_clean())
    }
}

/// A number for reports: plain with up to 4 decimals in [10⁻³, 10⁵), else scientific.
fn num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-3..1e5).contains(&a) {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else if v.is_finite() {
        format!("{v:.3e}")
    } else {
        format!("{v}")
    }
}

impl fmt::Display for DiffReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let changed = self.changed().count();
        writeln!(
            f,
            "{} figures compared, {changed} changed",
            self.figures.len()
        )?;
        for fig in &self.figures {
            let name = &fig.name;
            match &fig.change {
                FigureChange::Missing => writeln!(f, "  {name}: MISSING in new set")?,
                FigureChange::Added => writeln!(f, "  {name}: ADDED in new set")?,
                FigureChange::KindChanged => writeln!(f, "  {name}: CHANGED kind (plot ↔ map)")?,
                FigureChange::Compared {
                    meta,
                    series,
                    overlay,
                } => {
                    let points: usize = series
                        .iter()
                        .map(|s| match &s.change {
                            SeriesChange::Compared { compared, .. } => *compared,
                            _ => 0,
                        })
                        .sum();
                    if fig.is_clean() {
                        writeln!(f, "  {name}: ok ({} series, {points} points)", series.len())?;
                        continue;
                    }
                    writeln!(f, "  {name}: CHANGED")?;
                    for m in meta {
                        writeln!(f, "    {m}")?;
                    }
                    for s in series.iter().filter(|s| !s.is_clean()) {
                        write!(f, "    series {:?}: ", s.label)?;
                        match &s.change {
                            SeriesChange::Missing => writeln!(f, "missing in new set")?,
                            SeriesChange::Added => writeln!(f, "added in new set")?,
                            SeriesChange::Compared {
                                compared,
                                moved,
                                largest,
                                x_missing,
                                x_added,
                                style_changed,
                            } => {
                                let mut parts = Vec::new();
                                if *moved > 0 {
                                    let big = largest
                                        .as_ref()
                                        .map(|m| format!(", largest {m}"))
                                        .unwrap_or_default();
                                    parts.push(format!("{moved} of {compared} points moved{big}"));
                                }
                                let list = |xs: &[f64]| {
                                    xs.iter().map(|x| num(*x)).collect::<Vec<_>>().join(", ")
                                };
                                if !x_missing.is_empty() {
                                    parts.push(format!(
                                        "{} x values missing ({})",
                                        x_missing.len(),
                                        list(x_missing)
                                    ));
                                }
                                if !x_added.is_empty() {
                                    parts.push(format!(
                                        "{} x values added ({})",
                                        x_added.len(),
                                        list(x_added)
                                    ));
                                }
                                if *style_changed {
                                    parts.push("style or error bars changed".into());
                                }
                                writeln!(f, "{}", parts.join("; "))?;
                            }
                        }
                    }
                    if let Some(path) = overlay {
                        writeln!(f, "    overlay: {}", path.display())?;
                    }
                }
            }
        }
        Ok(())
    }
}

/// The move of one pair of values with errors `e_old`, `e_new` (0 where absent).
fn point_move(
    at: PointAt,
    (old, e_old): (f64, f64),
    (new, e_new): (f64, f64),
    opts: &DiffOptions,
) -> PointMove {
    let e_old = if e_old.is_finite() { e_old } else { 0.0 };
    let e_new = if e_new.is_finite() { e_new } else { 0.0 };
    let sigma = e_old.hypot(e_new);
    let delta = (new - old).abs();
    let (size, unit, ratio) = match (old.is_nan(), new.is_nan()) {
        (true, true) => (0.0, MoveUnit::Absolute, 0.0),
        (true, false) | (false, true) => (f64::INFINITY, MoveUnit::Absolute, f64::INFINITY),
        (false, false) if old == new => (
            0.0,
            if sigma > 0.0 {
                MoveUnit::Sigma
            } else {
                MoveUnit::Absolute
            },
            0.0,
        ),
        (false, false) if sigma > 0.0 => (
            delta / sigma,
            MoveUnit::Sigma,
            delta / (opts.k_sigma * sigma),
        ),
        (false, false) => {
            let tol = opts.abs_tol + opts.rel_tol * old.abs();
            let ratio = if tol > 0.0 {
                delta / tol
            } else {
                f64::INFINITY
            };
            (delta, MoveUnit::Absolute, ratio)
        }
    };
    PointMove {
        at,
        old,
        new,
        size,
        unit,
        ratio,
    }
}

/// Folds point moves into a series comparison.
fn summarize(
    moves: impl Iterator<Item = PointMove>,
    x_missing: Vec<f64>,
    x_added: Vec<f64>,
    style_changed: bool,
) -> SeriesChange {
    let (mut compared, mut moved, mut largest): (usize, usize, Option<PointMove>) = (0, 0, None);
    for m in moves {
        compared += 1;
        if m.ratio > 1.0 {
            moved += 1;
        }
        if largest.as_ref().is_none_or(|l| m.ratio > l.ratio) && m.ratio > 0.0 {
            largest = Some(m);
        }
    }
    SeriesChange::Compared {
        compared,
        moved,
        largest,
        x_missing,
        x_added,
        style_changed,
    }
}

/// Compares two series of a plot, pairing points by x (sorted, stable among equal x).
fn diff_series(old: &Series, new: &Series, opts: &DiffOptions) -> SeriesChange {
    let order = |s: &Series| {
        let mut idx: Vec<usize> = (0..s.len()).collect();
        idx.sort_by(|&a, &b| s.x[a].total_cmp(&s.x[b]));
        idx
    };
    let (oi, ni) = (order(old), order(new));
    let err = |s: &Series, i: usize| s.y_err.as_ref().map_or(0.0, |e| e[i]);
    let (mut a, mut b) = (0, 0);
    let (mut moves, mut x_missing, mut x_added) = (Vec::new(), Vec::new(), Vec::new());
    while a < oi.len() || b < ni.len() {
        match (oi.get(a), ni.get(b)) {
            (Some(&i), Some(&j)) => {
                let (xo, xn) = (old.x[i], new.x[j]);
                if (xn - xo).abs() <= opts.x_rel_tol * xo.abs().max(1.0)
                    || (xo.is_nan() && xn.is_nan())
                {
                    moves.push(point_move(
                        PointAt::X(xo),
                        (old.y[i], err(old, i)),
                        (new.y[j], err(new, j)),
                        opts,
                    ));
                    a += 1;
                    b += 1;
                } else if xo.total_cmp(&xn).is_lt() {
                    x_missing.push(xo);
                    a += 1;
                } else {
                    x_added.push(xn);
                    b += 1;
                }
            }
            (Some(&i), None) => {
                x_missing.push(old.x[i]);
                a += 1;
            }
            (None, Some(&j)) => {
                x_added.push(new.x[j]);
                b += 1;
            }
            (None, None) => break,
        }
    }
    let style_changed = old.style != new.style || old.y_err.is_some() != new.y_err.is_some();
    summarize(moves.into_iter(), x_missing, x_added, style_changed)
}

/// A series for the report: its label, or its key where it has none.
fn describe(s: &Series) -> String {
    if !s.label.is_empty() {
        return s.label.clone();
    }
    let k = &s.key;
    let mut parts = vec![k.kind.clone()];
    parts.extend(k.layout.map(|l| l.name().to_string()));
    parts.extend(k.n_side.map(|n| format!("L_N = {n}")));
    parts.extend(k.temperature.map(|t| format!("T = {t}")));
    parts.join(", ")
}

/// Differences of the titles and axis labels of two figures.
fn label_changes(pairs: &[(&str, &str, &str)]) -> Vec<String> {
    pairs
        .iter()
        .filter(|(_, o, n)| o != n)
        .map(|(what, o, n)| format!("{what} changed: {o:?} → {n:?}"))
        .collect()
}

fn diff_plots(old: &Figure, new: &Figure, opts: &DiffOptions) -> (Vec<String>, Vec<SeriesDiff>) {
    let mut meta = label_changes(&[
        ("title", &old.title, &new.title),
        ("x label", &old.x_label, &new.x_label),
        ("y label", &old.y_label, &new.y_label),
    ]);
    if old.x_scale != new.x_scale || old.y_scale != new.y_scale {
        meta.push(format!(
            "axis scales changed: {:?}/{:?} → {:?}/{:?}",
            old.x_scale, old.y_scale, new.x_scale, new.y_scale
        ));
    }
    // Series are paired by label and key (layout, L_N, T, kind).
    let same = |a: &Series, b: &Series| a.label == b.label && a.key == b.key;
    let mut series = Vec::new();
    for o in &old.series {
        let change = match new.series.iter().find(|n| same(o, n)) {
            Some(n) => diff_series(o, n, opts),
            None => SeriesChange::Missing,
        };
        series.push(SeriesDiff { label: describe(o), change });
    }
    for n in new.series.iter().filter(|n| !old.series.iter().any(|o| same(o, n))) {
        series.push(SeriesDiff { label: describe(n), change: SeriesChange::Added });
    }
    (meta, series)
}

fn diff_maps(old: &MapFigure, new: &MapFigure, opts: &DiffOptions) -> (Vec<String>, Vec<SeriesDiff>) {
    let mut meta = label_changes(&[
        ("title", &old.title, &new.title),
        ("x label", &old.x_label, &new.x_label),
        ("y label", &old.y_label, &new.y_label),
    ]);
    if old.kind != new.kind {
        meta.push(format!("map kind changed: {:?} → {:?}", old.kind, new.kind));
    }
    if (old.columns, old.panels.len()) != (new.columns, new.panels.len()) {
        meta.push(format!(
            "panels changed: {} in {} columns → {} in {} columns",
            old.panels.len(),
            old.columns,
            new.panels.len(),
            new.columns
        ));
    }
    let mut series = Vec::new();
    for (p, (o, n)) in old.panels.iter().zip(&new.panels).enumerate() {
        meta.extend(label_changes(&[("panel title", &o.title, &n.title)]));
        if o.x_range != n.x_range || o.y_range != n.y_range {
            meta.push(format!("panel {p}: map extent changed"));
        }
        let change = if (o.nx, o.ny) != (n.nx, n.ny) {
            meta.push(format!("panel {p}: grid changed: {}×{} → {}×{}", o.nx, o.ny, n.nx, n.ny));
            SeriesChange::Compared {
                compared: 0,
                moved: 0,
                largest: None,
                x_missing: Vec::new(),
                x_added: Vec::new(),
                style_changed: false,
            }
        } else {
            let moves = (0..o.values.len()).map(|k| {
                let at = PointAt::Cell(k % o.nx, k / o.nx);
                point_move(at, (o.values[k], 0.0), (n.values[k], 0.0), opts)
            });
            summarize(moves, Vec::new(), Vec::new(), false)
        };
        let label = if old.panels.len() == 1 { "cells".to_string() } else { format!("cells of panel {p} ({})", o.title) };
        series.push(SeriesDiff { label, change });
    }
    (meta, series)
}

/// Compares the figure set in `old_dir` (the baseline) with the one in `new_dir` through their data
/// files (see [`read_figure_set`]): missing, added or re-kinded figures, label and scale changes,
/// missing or added series and x values, and points that moved beyond the tolerances of `opts`.
/// Errors only when a directory or data file cannot be read or parsed.
pub fn diff(old_dir: &Path, new_dir: &Path, opts: &DiffOptions) -> Result<DiffReport, FigureError> {
    let old = read_figure_set(old_dir)?;
    let new = read_figure_set(new_dir)?;
    let mut names: Vec<&str> = old.iter().chain(&new).map(|(_, f)| f.name()).collect();
    names.sort_unstable();
    names.dedup();
    let mut figures = Vec::new();
    for name in names {
        let o = old.iter().find(|(_, f)| f.name() == name).map(|(_, f)| f);
        let n = new.iter().find(|(_, f)| f.name() == name).map(|(_, f)| f);
        let change = match (o, n) {
            (Some(_), None) => FigureChange::Missing,
            (None, Some(_)) | (None, None) => FigureChange::Added,
            (Some(StoredFigure::Plot(o)), Some(StoredFigure::Plot(n))) => {
                let (meta, series) = diff_plots(o, n, opts);
                let changed = !meta.is_empty() || !series.iter().all(SeriesDiff::is_clean);
                let overlay = match (&opts.overlay_dir, changed) {
                    (Some(dir), true) => Some(render_overlay(o, n, dir)?),
                    _ => None,
                };
                FigureChange::Compared {
                    meta,
                    series,
                    overlay,
                }
            }
            (Some(StoredFigure::Map(o)), Some(StoredFigure::Map(n))) => {
                let (meta, series) = diff_maps(o, n, opts);
                FigureChange::Compared {
                    meta,
                    series,
                    overlay: None,
                }
            }
            _ => FigureChange::KindChanged,
        };
        figures.push(FigureDiff {
            name: name.to_string(),
            change,
        });
    }
    Ok(DiffReport { figures })
}

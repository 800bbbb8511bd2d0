//! The data written beside every figure, `NAME.json` (what the figure is) and `NAME.csv` (its
//! numbers), and reading them back (format: module docs of [`figures`](super)).

use std::path::{Path, PathBuf};

use pucker::lattice::Layout;
use serde::{Deserialize, Serialize};

use super::{Figure, FigureError, MapFigure, MapKind, MapPanel, Scale, Series, SeriesKey, SeriesStyle};
use crate::csv::{Comments, CsvTable};

/// The `format` of every figure description.
const FORMAT: &str = "pucker figure";
/// Its version.
const VERSION: u32 = 2;
/// Header of a plot's CSV.
const PLOT_HEADER: [&str; 8] = ["series", "layout", "L_N", "T", "kind", "x", "y", "y_err"];
/// Header of a map's CSV.
const MAP_HEADER: [&str; 4] = ["panel", "ix", "iy", "value"];

/// A figure read back from its data files.
#[derive(Debug, Clone, PartialEq)]
pub enum StoredFigure {
    /// A plot (its `needs` is empty: it is not stored).
    Plot(Figure),
    /// A map (its `needs` is empty).
    Map(MapFigure),
}

impl StoredFigure {
    /// The figure's name.
    pub fn name(&self) -> &str {
        match self {
            Self::Plot(f) => &f.name,
            Self::Map(m) => &m.name,
        }
    }
}

/// `NAME.json`.
#[derive(Serialize, Deserialize)]
struct Meta {
    format: String,
    version: u32,
    name: String,
    title: String,
    x_label: String,
    y_label: String,
    #[serde(flatten)]
    body: Body,
}

#[derive(Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum Body {
    Plot {
        /// How the drawing shows the numbers: absent for a plot, `table` for a text table.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        drawn_as: Option<String>,
        x_scale: ScaleName,
        y_scale: ScaleName,
        series: Vec<SeriesMeta>,
    },
    Map {
        map: MapName,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        colorbar_label: Option<String>,
        columns: usize,
        panels: Vec<PanelMeta>,
    },
}

#[derive(Serialize, Deserialize, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum ScaleName {
    Linear,
    Log,
}

#[derive(Serialize, Deserialize, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum MapName {
    Height,
    Spin,
}

#[derive(Serialize, Deserialize, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum StyleName {
    Points,
    Line,
    LinePoints,
    DashedLine,
    Reference,
}

#[derive(Serialize, Deserialize)]
struct SeriesMeta {
    label: String,
    style: StyleName,
    has_err: bool,
    layout: Option<String>,
    #[serde(rename = "L_N")]
    n_side: Option<u32>,
    #[serde(rename = "T")]
    temperature: Option<f64>,
    kind: String,
}

#[derive(Serialize, Deserialize)]
struct PanelMeta {
    title: String,
    nx: usize,
    ny: usize,
    x_range: [f64; 2],
    y_range: [f64; 2],
}

fn scale_name(s: Scale) -> ScaleName {
    match s {
        Scale::Linear => ScaleName::Linear,
        Scale::Log => ScaleName::Log,
    }
}

fn scale_of(s: ScaleName) -> Scale {
    match s {
        ScaleName::Linear => Scale::Linear,
        ScaleName::Log => Scale::Log,
    }
}

fn style_name(s: SeriesStyle) -> StyleName {
    match s {
        SeriesStyle::Points => StyleName::Points,
        SeriesStyle::Line => StyleName::Line,
        SeriesStyle::LinePoints => StyleName::LinePoints,
        SeriesStyle::DashedLine => StyleName::DashedLine,
        SeriesStyle::Reference => StyleName::Reference,
    }
}

fn style_of(s: StyleName) -> SeriesStyle {
    match s {
        StyleName::Points => SeriesStyle::Points,
        StyleName::Line => SeriesStyle::Line,
        StyleName::LinePoints => SeriesStyle::LinePoints,
        StyleName::DashedLine => SeriesStyle::DashedLine,
        StyleName::Reference => SeriesStyle::Reference,
    }
}

/// A float in Rust's shortest round-trip form (`1.5e-1`); empty when not finite.
fn float(v: f64) -> String {
    if v.is_finite() { format!("{v:e}") } else { String::new() }
}

fn json(meta: &Meta) -> String {
    // Serialising plain structs of strings, integers and finite floats cannot fail.
    serde_json::to_string_pretty(meta).unwrap_or_default() + "\n"
}

/// The CSV and JSON of a plot; `drawn_as` is `Some("table")` for the numbers of a text table.
pub(crate) fn plot_files(fig: &Figure, drawn_as: Option<&str>) -> (String, String) {
    let mut records = Vec::new();
    for (k, s) in fig.series.iter().enumerate() {
        let key = &s.key;
        let prefix = [
            k.to_string(),
            key.layout.map_or("", Layout::name).to_string(),
            key.n_side.map(|n| n.to_string()).unwrap_or_default(),
            key.temperature.map(float).unwrap_or_default(),
            key.kind.clone(),
        ];
        for i in 0..s.len() {
            let err = s.y_err.as_ref().map(|e| float(e[i])).unwrap_or_default();
            records.push(prefix.iter().cloned().chain([float(s.x[i]), float(s.y[i]), err]).collect::<Vec<_>>());
        }
    }
    let csv = crate::csv::write(&PLOT_HEADER, records);
    let meta = Meta {
        format: FORMAT.into(),
        version: VERSION,
        name: fig.name.clone(),
        title: fig.title.clone(),
        x_label: fig.x_label.clone(),
        y_label: fig.y_label.clone(),
        body: Body::Plot {
            drawn_as: drawn_as.map(str::to_string),
            x_scale: scale_name(fig.x_scale),
            y_scale: scale_name(fig.y_scale),
            series: fig
                .series
                .iter()
                .map(|s| SeriesMeta {
                    label: s.label.clone(),
                    style: style_name(s.style),
                    has_err: s.y_err.is_some(),
                    layout: s.key.layout.map(|l| l.name().to_string()),
                    n_side: s.key.n_side,
                    temperature: s.key.temperature,
                    kind: s.key.kind.clone(),
                })
                .collect(),
        },
    };
    (csv, json(&meta))
}

/// The CSV and JSON of a map figure.
pub(crate) fn map_files(map: &MapFigure) -> (String, String) {
    let records = map.panels.iter().enumerate().flat_map(|(p, panel)| {
        (0..panel.ny).flat_map(move |iy| {
            (0..panel.nx).map(move |ix| [p.to_string(), ix.to_string(), iy.to_string(), float(panel.values[iy * panel.nx + ix])])
        })
    });
    let csv = crate::csv::write(&MAP_HEADER, records);
    let (kind, colorbar_label) = match &map.kind {
        MapKind::Height { colorbar_label } => (MapName::Height, Some(colorbar_label.clone())),
        MapKind::Spin => (MapName::Spin, None),
    };
    let meta = Meta {
        format: FORMAT.into(),
        version: VERSION,
        name: map.name.clone(),
        title: map.title.clone(),
        x_label: map.x_label.clone(),
        y_label: map.y_label.clone(),
        body: Body::Map {
            map: kind,
            colorbar_label,
            columns: map.columns,
            panels: map
                .panels
                .iter()
                .map(|p| PanelMeta {
                    title: p.title.clone(),
                    nx: p.nx,
                    ny: p.ny,
                    x_range: [p.x_range.0, p.x_range.1],
                    y_range: [p.y_range.0, p.y_range.1],
                })
                .collect(),
        },
    };
    (csv, json(&meta))
}

fn parse_err(path: &Path, line: usize, message: impl Into<String>) -> FigureError {
    FigureError::Parse { path: path.to_path_buf(), line, message: message.into() }
}

/// Reads a figure back from its description `NAME.json` and the `NAME.csv` beside it (`path` may
/// name either).
pub fn read_figure(path: &Path) -> Result<StoredFigure, FigureError> {
    let json_path = &path.with_extension("json");
    let text = std::fs::read_to_string(json_path).map_err(|e| FigureError::io(json_path, e))?;
    let meta: Meta = serde_json::from_str(&text).map_err(|e| parse_err(json_path, e.line(), e.to_string()))?;
    if meta.format != FORMAT || meta.version != VERSION {
        return Err(parse_err(json_path, 1, format!("not a {FORMAT} v{VERSION} description")));
    }
    let csv_path = json_path.with_extension("csv");
    let csv_text = std::fs::read_to_string(&csv_path).map_err(|e| FigureError::io(&csv_path, e))?;
    let table = CsvTable::parse(&csv_path, &csv_text, Comments::None).map_err(|e| parse_err(&csv_path, e.line, e.message))?;
    let at = |row: usize| table.lines[row];
    let num = |row: usize, col: usize, what: &str| -> Result<f64, FigureError> {
        let s = &table.rows[row][col];
        if s.is_empty() {
            return Ok(f64::NAN);
        }
        s.parse().map_err(|_| parse_err(&csv_path, at(row), format!("{what}: {s:?} is not a number")))
    };
    let index = |row: usize, col: usize, what: &str, below: usize| -> Result<usize, FigureError> {
        let s = &table.rows[row][col];
        s.parse::<usize>()
            .ok()
            .filter(|v| *v < below)
            .ok_or_else(|| parse_err(&csv_path, at(row), format!("{what}: {s:?} is not an index below {below}")))
    };
    let expect_header = |h: &[&str]| {
        if table.header == h {
            Ok(())
        } else {
            Err(parse_err(&csv_path, 1, format!("expected header row {}, found {:?}", h.join(","), table.header.join(","))))
        }
    };
    match meta.body {
        Body::Plot { x_scale, y_scale, series, .. } => {
            expect_header(&PLOT_HEADER)?;
            let mut out = Vec::with_capacity(series.len());
            for m in series {
                let layout = match &m.layout {
                    Some(l) => Some(Layout::from_name(l).ok_or_else(|| parse_err(json_path, 1, format!("unknown layout {l:?}")))?),
                    None => None,
                };
                out.push(Series {
                    label: m.label,
                    key: SeriesKey { layout, n_side: m.n_side, temperature: m.temperature, kind: m.kind },
                    style: style_of(m.style),
                    x: Vec::new(),
                    y: Vec::new(),
                    y_err: m.has_err.then(Vec::new),
                });
            }
            let n = out.len();
            for row in 0..table.rows.len() {
                let s = &mut out[index(row, 0, "series", n)?];
                s.x.push(num(row, 5, "x")?);
                s.y.push(num(row, 6, "y")?);
                let err = &table.rows[row][7];
                match &mut s.y_err {
                    Some(e) => e.push(num(row, 7, "y_err")?),
                    None if err.is_empty() => {}
                    None => return Err(parse_err(&csv_path, at(row), format!("series {:?} has no y_err", s.label))),
                }
            }
            Ok(StoredFigure::Plot(Figure {
                name: meta.name,
                title: meta.title,
                x_label: meta.x_label,
                y_label: meta.y_label,
                x_scale: scale_of(x_scale),
                y_scale: scale_of(y_scale),
                needs: String::new(),
                series: out,
            }))
        }
        Body::Map { map, colorbar_label, columns, panels } => {
            expect_header(&MAP_HEADER)?;
            let kind = match map {
                MapName::Height => MapKind::Height { colorbar_label: colorbar_label.unwrap_or_default() },
                MapName::Spin => MapKind::Spin,
            };
            let mut out: Vec<MapPanel> = Vec::with_capacity(panels.len());
            let mut seen: Vec<Vec<bool>> = Vec::with_capacity(panels.len());
            for p in panels {
                let cells = p.nx.checked_mul(p.ny).ok_or_else(|| parse_err(json_path, 1, "nx·ny overflows"))?;
                let cells_here = table.rows.len();
                if cells > cells_here {
                    return Err(parse_err(&csv_path, 1, format!("a {}×{} panel, but only {cells_here} rows", p.nx, p.ny)));
                }
                out.push(MapPanel {
                    title: p.title,
                    nx: p.nx,
                    ny: p.ny,
                    x_range: (p.x_range[0], p.x_range[1]),
                    y_range: (p.y_range[0], p.y_range[1]),
                    values: vec![f64::NAN; cells],
                });
                seen.push(vec![false; cells]);
            }
            let n = out.len();
            for row in 0..table.rows.len() {
                let p = index(row, 0, "panel", n)?;
                let (nx, ny) = (out[p].nx, out[p].ny);
                let (ix, iy) = (index(row, 1, "ix", nx)?, index(row, 2, "iy", ny)?);
                let k = iy * nx + ix;
                if std::mem::replace(&mut seen[p][k], true) {
                    return Err(parse_err(&csv_path, at(row), format!("panel {p}: cell ({ix}, {iy}) given twice")));
                }
                out[p].values[k] = num(row, 3, "value")?;
            }
            for (p, s) in seen.iter().enumerate() {
                if let Some(k) = s.iter().position(|s| !s) {
                    let nx = out[p].nx;
                    return Err(parse_err(&csv_path, 1, format!("panel {p}: cell ({}, {}) missing", k % nx, k / nx)));
                }
            }
            Ok(StoredFigure::Map(MapFigure {
                name: meta.name,
                title: meta.title,
                x_label: meta.x_label,
                y_label: meta.y_label,
                kind,
                columns,
                panels: out,
                needs: String::new(),
            }))
        }
    }
}

/// Whether `text` is a figure description (JSON whose `format` is that of the figures).
fn is_description(text: &str) -> bool {
    serde_json::from_str::<serde_json::Value>(text).is_ok_and(|v| v.get("format").and_then(|f| f.as_str()) == Some(FORMAT))
}

/// Reads every figure (`*.json` descriptions of format "pucker figure" and their CSVs) of the
/// directory `dir`, sorted by file name; other files are ignored. Returns the CSV paths.
pub fn read_figure_set(dir: &Path) -> Result<Vec<(PathBuf, StoredFigure)>, FigureError> {
    let entries = std::fs::read_dir(dir).map_err(|e| FigureError::io(dir, e))?;
    let mut paths = Vec::new();
    for entry in entries {
        let path = entry.map_err(|e| FigureError::io(dir, e))?.path();
        if path.extension().is_some_and(|e| e == "json") && path.is_file() {
            paths.push(path);
        }
    }
    paths.sort();
    let mut figures = Vec::new();
    for path in paths {
        let text = std::fs::read_to_string(&path).map_err(|e| FigureError::io(&path, e))?;
        if is_description(&text) {
            let fig = read_figure(&path)?;
            figures.push((path.with_extension("csv"), fig));
        }
    }
    Ok(figures)
}

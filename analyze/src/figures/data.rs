//! The CSV data written beside every figure, and reading it back (format: module docs of
//! [`figures`](super)).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::{Figure, FigureError, MapFigure, MapKind, Scale, Series, SeriesStyle};

/// First line of every figure data file.
const MAGIC: &str = "# pucker figure v1";

/// A figure read back from its data file.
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

/// Escapes `\` and line breaks so a label fits on one comment line.
fn escape(s: &str) -> String {
    s.replace('\\', "\\\\")
        .replace('\n', "\\n")
        .replace('\r', "\\r")
}

/// Inverse of [`escape`].
fn unescape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut chars = s.chars();
    while let Some(c) = chars.next() {
        if c != '\\' {
            out.push(c);
            continue;
        }
        match chars.next() {
            Some('n') => out.push('\n'),
            Some('r') => out.push('\r'),
            Some(other) => out.push(other),
            None => out.push('\\'),
        }
    }
    out
}

/// A CSV field, quoted (RFC 4180) when it holds a comma, quote or line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A float in Rust's shortest round-trip form (`1.5e-1`, `NaN`, `inf`).
fn float(v: f64) -> String {
    format!("{v:e}")
}

fn scale_name(s: Scale) -> &'static str {
    match s {
        Scale::Linear => "linear",
        Scale::Log => "log",
    }
}

fn style_name(s: SeriesStyle) -> &'static str {
    match s {
        SeriesStyle::Points => "points",
        SeriesStyle::Line => "line",
        SeriesStyle::LinePoints => "line_points",
    }
}

/// The data file of a plot.
pub(crate) fn plot_csv(fig: &Figure) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "{MAGIC}\n# kind: plot\n# name: {}", fig.name);
    let _ = writeln!(out, "# title: {}", escape(&fig.title));
    let _ = writeln!(
        out,
        "# x_label: {}\n# y_label: {}",
        escape(&fig.x_label),
        escape(&fig.y_label)
    );
    let _ = writeln!(
        out,
        "# x_scale: {}\n# y_scale: {}",
        scale_name(fig.x_scale),
        scale_name(fig.y_scale)
    );
    for s in &fig.series {
        let err = if s.y_err.is_some() { "err" } else { "noerr" };
        let _ = writeln!(
            out,
            "# series: {} {err} {}",
            style_name(s.style),
            escape(&s.label)
        );
    }
    out.push_str("series,x,y,y_err\n");
    for s in &fig.series {
        let label = csv_field(&s.label);
        for i in 0..s.len() {
            let err = s.y_err.as_ref().map(|e| float(e[i])).unwrap_or_default();
            let _ = writeln!(out, "{label},{},{},{err}", float(s.x[i]), float(s.y[i]));
        }
    }
    out
}

/// The data file of a map.
pub(crate) fn map_csv(map: &MapFigure) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "{MAGIC}\n# kind: map\n# name: {}", map.name);
    let _ = writeln!(out, "# title: {}", escape(&map.title));
    let _ = writeln!(
        out,
        "# x_label: {}\n# y_label: {}",
        escape(&map.x_label),
        escape(&map.y_label)
    );
    match &map.kind {
        MapKind::Height { colorbar_label } => {
            let _ = writeln!(
                out,
                "# map: height\n# colorbar_label: {}",
                escape(colorbar_label)
            );
        }
        MapKind::Spin => out.push_str("# map: spin\n"),
    }
    let _ = writeln!(out, "# nx: {}\n# ny: {}", map.nx, map.ny);
    let _ = writeln!(
        out,
        "# x_range: {} {}",
        float(map.x_range.0),
        float(map.x_range.1)
    );
    let _ = writeln!(
        out,
        "# y_range: {} {}",
        float(map.y_range.0),
        float(map.y_range.1)
    );
    out.push_str("ix,iy,value\n");
    for iy in 0..map.ny {
        for ix in 0..map.nx {
            let _ = writeln!(out, "{ix},{iy},{}", float(map.values[iy * map.nx + ix]));
        }
    }
    out
}

/// Splits one CSV record into fields (RFC 4180 quoting; no line breaks inside fields).
fn split_record(line: &str) -> Result<Vec<String>, String> {
    let mut fields = Vec::new();
    let mut field = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    let mut at_start = true;
    while let Some(c) = chars.next() {
        if quoted {
            if c == '"' {
                if chars.peek() == Some(&'"') {
                    field.push('"');
                    chars.next();
                } else {
                    quoted = false;
                }
            } else {
                field.push(c);
            }
        } else if c == '"' && at_start {
            quoted = true;
            at_start = false;
        } else if c == ',' {
            fields.push(std::mem::take(&mut field));
            at_start = true;
        } else {
            field.push(c);
            at_start = false;
        }
    }
    if quoted {
        return Err("unterminated quoted field".into());
    }
    fields.push(field);
    Ok(fields)
}

/// Reader state of one data file, for error positions.
struct Parser<'a> {
    path: &'a Path,
    line: usize,
}

impl Parser<'_> {
    fn err(&self, message: impl Into<String>) -> FigureError {
        FigureError::Parse {
            path: self.path.to_path_buf(),
            line: self.line,
            message: message.into(),
        }
    }

    fn float(&self, s: &str, what: &str) -> Result<f64, FigureError> {
        s.parse::<f64>()
            .map_err(|_| self.err(format!("{what}: {s:?} is not a number")))
    }

    fn usize(&self, s: &str, what: &str) -> Result<usize, FigureError> {
        s.parse::<usize>()
            .map_err(|_| self.err(format!("{what}: {s:?} is not a non-negative integer")))
    }

    fn scale(&self, s: &str) -> Result<Scale, FigureError> {
        match s {
            "linear" => Ok(Scale::Linear),
            "log" => Ok(Scale::Log),
            _ => Err(self.err(format!("unknown scale {s:?} (linear, log)"))),
        }
    }

    fn range(&self, s: &str, what: &str) -> Result<(f64, f64), FigureError> {
        match s.split_once(' ') {
            Some((a, b)) => Ok((self.float(a, what)?, self.float(b, what)?)),
            None => Err(self.err(format!("{what}: expected two numbers"))),
        }
    }
}

/// Whether `text` is a figure data file (starts with the magic line).
pub(crate) fn is_figure_data(text: &str) -> bool {
    text.lines().next().map(str::trim_end) == Some(MAGIC)
}

/// Reads a figure back from its data file `path`.
pub fn read_figure(path: &Path) -> Result<StoredFigure, FigureError> {
    let text = std::fs::read_to_string(path).map_err(|e| FigureError::io(path, e))?;
    parse_figure(path, &text)
}

/// Parses the text of a figure data file; `path` names it in errors.
pub(crate) fn parse_figure(path: &Path, text: &str) -> Result<StoredFigure, FigureError> {
    let mut p = Parser { path, line: 0 };
    let mut lines = text.lines();
    p.line = 1;
    if lines.next().map(str::trim_end) != Some(MAGIC) {
        return Err(p.err(format!(
            "not a figure data file: first line must be {MAGIC:?}"
        )));
    }
    let mut meta: Vec<(String, String)> = Vec::new();
    let mut series: Vec<Series> = Vec::new();
    let header = loop {
        p.line += 1;
        let Some(line) = lines.next() else {
            return Err(p.err("missing header row"));
        };
        let line = line.strip_suffix('\r').unwrap_or(line);
        let Some(comment) = line.strip_prefix("# ") else {
            break line;
        };
        let Some((key, value)) = comment
            .split_once(": ")
            .or_else(|| comment.strip_suffix(':').map(|k| (k, "")))
        else {
            return Err(p.err(format!("expected '# key: value', found {line:?}")));
        };
        if key == "series" {
            let mut parts = value.splitn(3, ' ');
            let style = match parts.next() {
                Some("points") => SeriesStyle::Points,
                Some("line") => SeriesStyle::Line,
                Some("line_points") => SeriesStyle::LinePoints,
                other => return Err(p.err(format!("unknown series style {other:?}"))),
            };
            let y_err = match parts.next() {
                Some("err") => Some(Vec::new()),
                Some("noerr") => None,
                other => return Err(p.err(format!("expected err or noerr, found {other:?}"))),
            };
            let label = unescape(parts.next().unwrap_or(""));
            series.push(Series {
                label,
                style,
                x: Vec::new(),
                y: Vec::new(),
                y_err,
            });
        } else {
            meta.push((key.to_string(), unescape(value)));
        }
    };
    let get = |key: &str| meta.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str());
    let need = |key: &str| get(key).ok_or_else(|| p.err(format!("missing '# {key}:' line")));
    let name = need("name")?.to_string();
    let title = need("title")?.to_string();
    let x_label = need("x_label")?.to_string();
    let y_label = need("y_label")?.to_string();
    match need("kind")? {
        "plot" => {
            let x_scale = p.scale(need("x_scale")?)?;
            let y_scale = p.scale(need("y_scale")?)?;
            if header != "series,x,y,y_err" {
                return Err(p.err(format!(
                    "expected header row series,x,y,y_err, found {header:?}"
                )));
            }
            for line in lines {
                p.line += 1;
                let line = line.strip_suffix('\r').unwrap_or(line);
                if line.is_empty() {
                    continue;
                }
                let fields = split_record(line).map_err(|m| p.err(m))?;
                let [label, x, y, err] = fields.as_slice() else {
                    return Err(p.err(format!("expected 4 fields, found {}", fields.len())));
                };
                let Some(s) = series.iter_mut().find(|s| &s.label == label) else {
                    return Err(p.err(format!("series {label:?} has no '# series:' line")));
                };
                s.x.push(p.float(x, "x")?);
                s.y.push(p.float(y, "y")?);
                match (&mut s.y_err, err.is_empty()) {
                    (Some(e), false) => e.push(p.float(err, "y_err")?),
                    (None, true) => {}
                    (Some(_), true) => return Err(p.err(format!("series {label:?} needs y_err"))),
                    (None, false) => return Err(p.err(format!("series {label:?} has no y_err"))),
                }
            }
            Ok(StoredFigure::Plot(Figure {
                name,
                title,
                x_label,
                y_label,
                x_scale,
                y_scale,
                needs: String::new(),
                series,
            }))
        }
        "map" => {
            let kind = match need("map")? {
                "height" => MapKind::Height {
                    colorbar_label: need("colorbar_label")?.to_string(),
                },
                "spin" => MapKind::Spin,
                other => return Err(p.err(format!("unknown map kind {other:?} (height, spin)"))),
            };
            let nx = p.usize(need("nx")?, "nx")?;
            let ny = p.usize(need("ny")?, "ny")?;
            let x_range = p.range(need("x_range")?, "x_range")?;
            let y_range = p.range(need("y_range")?, "y_range")?;
            if header != "ix,iy,value" {
                return Err(p.err(format!("expected header row ix,iy,value, found {header:?}")));
            }
            let cells = nx.checked_mul(ny).ok_or_else(|| p.err("nx·ny overflows"))?;
            let mut values = vec![f64::NAN; cells];
            let mut seen = vec![false; cells];
            for line in lines {
                p.line += 1;
                let line = line.strip_suffix('\r').unwrap_or(line);
                if line.is_empty() {
                    continue;
                }
                let fields: Vec<&str> = line.split(',').collect();
                let [ix, iy, v] = fields.as_slice() else {
                    return Err(p.err(format!("expected 3 fields, found {}", fields.len())));
                };
                let (ix, iy) = (p.usize(ix, "ix")?, p.usize(iy, "iy")?);
                if ix >= nx || iy >= ny {
                    return Err(p.err(format!("cell ({ix}, {iy}) outside the {nx}×{ny} grid")));
                }
                let k = iy * nx + ix;
                if std::mem::replace(&mut seen[k], true) {
                    return Err(p.err(format!("cell ({ix}, {iy}) given twice")));
                }
                values[k] = p.float(v, "value")?;
            }
            if let Some(k) = seen.iter().position(|s| !s) {
                return Err(p.err(format!("cell ({}, {}) missing", k % nx, k / nx)));
            }
            Ok(StoredFigure::Map(MapFigure {
                name,
                title,
                x_label,
                y_label,
                kind,
                nx,
                ny,
                x_range,
                y_range,
                values,
                needs: String::new(),
            }))
        }
        other => Err(p.err(format!("unknown kind {other:?} (plot, map)"))),
    }
}

/// Reads every figure data file (`*.csv` starting with `# pucker figure v1`) of the directory `dir`,
/// sorted by file name; other files are ignored.
pub fn read_figure_set(dir: &Path) -> Result<Vec<(PathBuf, StoredFigure)>, FigureError> {
    let entries = std::fs::read_dir(dir).map_err(|e| FigureError::io(dir, e))?;
    let mut paths = Vec::new();
    for entry in entries {
        let path = entry.map_err(|e| FigureError::io(dir, e))?.path();
        if path.extension().is_some_and(|e| e == "csv") && path.is_file() {
            paths.push(path);
        }
    }
    paths.sort();
    let mut figures = Vec::new();
    for path in paths {
        let text = std::fs::read_to_string(&path).map_err(|e| FigureError::io(&path, e))?;
        if is_figure_data(&text) {
            let fig = parse_figure(&path, &text)?;
            figures.push((path, fig));
        }
    }
    Ok(figures)
}

//! Public rendering entry points: validation, then the drawing (SVG, or PNG through [`raster`]) and
//! the data files, written atomically.

use std::path::{Path, PathBuf};

use super::map::{map_svg, validate_map};
use super::ticks;
use super::table::table_svg;
use super::{Figure, FigureError, FigureOutcome, ImageFormat, MapFigure, TextTable, check_name, data, plot, raster, remove_if_present, write_atomic};

fn invalid(figure: &str, message: impl Into<String>) -> FigureError {
    FigureError::Invalid {
        figure: figure.to_string(),
        message: message.into(),
    }
}

/// Checks lengths, errors and labels of a plot.
fn validate_plot(fig: &Figure) -> Result<(), FigureError> {
    check_name(&fig.name)?;
    for (i, s) in fig.series.iter().enumerate() {
        if s.label.contains(['\n', '\r']) {
            return Err(invalid(
                &fig.name,
                format!("series {:?}: label holds a line break", s.label),
            ));
        }
        if !s.label.is_empty() && fig.series[..i].iter().any(|o| o.label == s.label) {
            return Err(invalid(
                &fig.name,
                format!("series label {:?} used twice", s.label),
            ));
        }
        if !s.key.kind.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(invalid(&fig.name, format!("series {:?}: kind {:?} is not ASCII letters, digits and _", s.label, s.key.kind)));
        }
        if s.key.temperature.is_some_and(|t| !t.is_finite()) {
            return Err(invalid(&fig.name, format!("series {:?}: temperature is not finite", s.label)));
        }
        if s.x.len() != s.y.len() {
            return Err(invalid(
                &fig.name,
                format!(
                    "series {:?}: {} x values but {} y values",
                    s.label,
                    s.x.len(),
                    s.y.len()
                ),
            ));
        }
        if let Some(err) = &s.y_err {
            if err.len() != s.y.len() {
                return Err(invalid(
                    &fig.name,
                    format!(
                        "series {:?}: {} y values but {} errors",
                        s.label,
                        s.y.len(),
                        err.len()
                    ),
                ));
            }
            if let Some(i) = err.iter().position(|e| *e < 0.0) {
                return Err(invalid(
                    &fig.name,
                    format!("series {:?}: negative error at point {i}", s.label),
                ));
            }
        }
    }
    Ok(())
}

/// The reason a plot cannot be drawn, if it has no drawable point.
fn missing_data(fig: &Figure) -> Option<String> {
    if fig.series.iter().all(|s| s.is_empty()) {
        return Some(if fig.needs.is_empty() {
            "data: every series is empty".into()
        } else {
            fig.needs.clone()
        });
    }
    let drawable = fig.series.iter().any(|s| {
        s.x.iter().zip(&s.y).any(|(&x, &y)| {
            ticks::to_axis(fig.x_scale, x).is_some() && ticks::to_axis(fig.y_scale, y).is_some()
        })
    });
    (!drawable).then(|| {
        let what = "finite points (positive on log axes)";
        if fig.needs.is_empty() {
            what.to_string()
        } else {
            format!("{} ({what})", fig.needs)
        }
    })
}

/// Every file a figure `name` may have in `dir`: its drawings and data.
fn files(dir: &Path, name: &str) -> [PathBuf; 4] {
    ["svg", "png", "csv", "json"].map(|ext| dir.join(format!("{name}.{ext}")))
}

/// Removes stale files of a skipped figure and returns the outcome.
fn skip(dir: &Path, name: &str, needs: String) -> Result<FigureOutcome, FigureError> {
    for path in files(dir, name) {
        remove_if_present(&path)?;
    }
    Ok(FigureOutcome::Skipped { name: name.to_string(), needs })
}

fn render_err(name: &str) -> impl Fn(String) -> FigureError + '_ {
    move |message| FigureError::Render { figure: name.to_string(), message }
}

/// Writes the drawing `svg` as `format`, `NAME.csv` and `NAME.json` atomically; removes a drawing of
/// the other format left from an earlier run.
fn write_files(dir: &Path, name: &str, svg: &str, (csv, json): (String, String), format: ImageFormat) -> Result<FigureOutcome, FigureError> {
    let [svg_path, png_path, csv_path, json_path] = files(dir, name);
    write_atomic(&csv_path, csv.as_bytes())?;
    write_atomic(&json_path, json.as_bytes())?;
    let (image, other) = match format {
        ImageFormat::Svg => {
            write_atomic(&svg_path, svg.as_bytes())?;
            (svg_path, png_path)
        }
        ImageFormat::Png { scale } => {
            let png = raster::svg_to_png(svg, scale).map_err(render_err(name))?;
            write_atomic(&png_path, &png)?;
            (png_path, svg_path)
        }
    };
    remove_if_present(&other)?;
    Ok(FigureOutcome::Written { image, csv: csv_path })
}

/// Draws `fig` to `dir/NAME.svg` (or `.png`) and writes its data to `dir/NAME.csv` and
/// `dir/NAME.json` (the directory must exist).
///
/// A figure without a drawable point (no series, all series empty, or nothing finite and positive on
/// its log axes) is not drawn: the result is [`FigureOutcome::Skipped`] with `fig.needs`, and stale
/// files of that name are removed. Inconsistent data (length mismatch, negative errors, duplicate
/// series labels, a kind that is not an identifier) is an error.
pub fn render_figure(fig: &Figure, dir: &Path, format: ImageFormat) -> Result<FigureOutcome, FigureError> {
    validate_plot(fig)?;
    if let Some(needs) = missing_data(fig) {
        return skip(dir, &fig.name, needs);
    }
    let svg = plot::plot_svg(fig, None).map_err(render_err(&fig.name))?;
    write_files(dir, &fig.name, &svg, data::plot_files(fig, None), format)
}

/// Draws `table` as a text table to `dir/NAME.svg` (or `.png`), and writes `data`, its numbers as a
/// plot, as the figure's data (so a diff of two figure sets compares them in error bars).
pub fn render_table(data: &Figure, table: &TextTable, dir: &Path, format: ImageFormat) -> Result<FigureOutcome, FigureError> {
    validate_plot(data)?;
    table.check().map_err(|m| invalid(&table.name, m))?;
    if data.name != table.name {
        return Err(invalid(&table.name, format!("its data is named {:?}", data.name)));
    }
    let svg = table_svg(table).map_err(render_err(&table.name))?;
    write_files(dir, &table.name, &svg, data::plot_files(data, Some("table")), format)
}

/// Draws `new` over `old` (old: grey, dashed lines and open markers; new: coloured) to
/// `dir/NAME.overlay.svg`, `NAME` from `new`; axes, labels and scales are `new`'s, ranges cover both.
/// No data file is written: the two data files are the data.
pub fn render_overlay(old: &Figure, new: &Figure, dir: &Path) -> Result<PathBuf, FigureError> {
    validate_plot(old)?;
    validate_plot(new)?;
    let svg = plot::plot_svg(new, Some(old)).map_err(render_err(&new.name))?;
    let path = dir.join(format!("{}.overlay.svg", new.name));
    write_atomic(&path, svg.as_bytes())?;
    Ok(path)
}

/// Draws the map figure `map` to `dir/NAME.svg` (or `.png`) and writes its cells to `dir/NAME.csv`
/// and its description to `dir/NAME.json`.
///
/// A map whose panels have no cells is [`FigureOutcome::Skipped`]. Height maps use one colour scale
/// symmetric about 0 from −max|h| to +max|h| over all panels, with a colour bar; spin maps must hold
/// only ±1.
pub fn render_map(map: &MapFigure, dir: &Path, format: ImageFormat) -> Result<FigureOutcome, FigureError> {
    if !validate_map(map)? {
        let needs = if map.needs.is_empty() { "cells: the grid is empty".to_string() } else { map.needs.clone() };
        return skip(dir, &map.name, needs);
    }
    let svg = map_svg(map).map_err(render_err(&map.name))?;
    write_files(dir, &map.name, &svg, data::map_files(map), format)
}

//! Public rendering entry points, data validation, drawing primitives shared by plots and maps, and
//! the map renderer.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontTransform;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::text::{encode, finish_svg, width_px};
use super::ticks::{self, Ticks};
use super::{
    Figure, FigureError, FigureOutcome, MapFigure, MapKind, check_name, data, plot,
    remove_if_present, write_atomic,
};

/// Font size of titles, px.
pub(crate) const TITLE_PX: f64 = 20.0;
/// Font size of axis labels, px.
pub(crate) const LABEL_PX: f64 = 18.0;
/// Font size of tick labels, px.
pub(crate) const TICK_PX: f64 = 15.0;
/// Font size of legend entries, px.
pub(crate) const LEGEND_PX: f64 = 15.0;
/// Blank border around everything, px.
pub(crate) const OUTER: i32 = 14;

/// A pixel position on the canvas.
pub(crate) type Px = (i32, i32);

/// A drawing surface with the few primitives figures use; errors are backend messages.
pub(crate) struct Canvas<'a, 'b> {
    area: &'a DrawingArea<SVGBackend<'b>, Shift>,
}

fn backend_err<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

impl<'a, 'b> Canvas<'a, 'b> {
    pub(crate) fn new(area: &'a DrawingArea<SVGBackend<'b>, Shift>) -> Self {
        Self { area }
    }

    /// A polyline of the given colour and stroke width.
    pub(crate) fn polyline(
        &self,
        points: Vec<Px>,
        color: RGBColor,
        width: u32,
    ) -> Result<(), String> {
        if points.len() < 2 {
            return Ok(());
        }
        self.area
            .draw(&PathElement::new(points, color.stroke_width(width)))
            .map_err(backend_err)
    }

    /// A dashed polyline (dashes 8 px, gaps 5 px).
    pub(crate) fn dashed(
        &self,
        points: Vec<Px>,
        color: RGBColor,
        width: u32,
    ) -> Result<(), String> {
        if points.len() < 2 {
            return Ok(());
        }
        self.area
            .draw(&plotters::element::DashedPathElement::new(
                points,
                8,
                5,
                color.stroke_width(width),
            ))
            .map_err(backend_err)
    }

    /// An axis-aligned rectangle with corners `a`, `b`, filled or outlined (1 px).
    pub(crate) fn rect(&self, a: Px, b: Px, color: RGBColor, filled: bool) -> Result<(), String> {
        let style = if filled {
            color.filled()
        } else {
            color.stroke_width(1)
        };
        self.area
            .draw(&Rectangle::new([a, b], style))
            .map_err(backend_err)
    }

    /// A closed polygon, filled or outlined.
    pub(crate) fn polygon(
        &self,
        points: Vec<Px>,
        color: RGBColor,
        filled: bool,
    ) -> Result<(), String> {
        if filled {
            self.area
                .draw(&Polygon::new(points, color.filled()))
                .map_err(backend_err)
        } else {
            let mut closed = points;
            if let Some(&first) = closed.first() {
                closed.push(first);
            }
            self.polyline(closed, color, 1)
        }
    }

    /// A circle of radius `r`, filled or outlined.
    pub(crate) fn circle(
        &self,
        c: Px,
        r: i32,
        color: RGBColor,
        filled: bool,
    ) -> Result<(), String> {
        let style = if filled {
            color.filled()
        } else {
            color.stroke_width(1)
        };
        self.area
            .draw(&Circle::new(c, r, style))
            .map_err(backend_err)
    }

    /// Text (with label markup) of `px` pixels anchored at `at`; `rotate` turns it to read upwards.
    pub(crate) fn text(
        &self,
        label: &str,
        at: Px,
        px: f64,
        h: HPos,
        v: VPos,
        rotate: bool,
    ) -> Result<(), String> {
        if label.is_empty() {
            return Ok(());
        }
        // plotters writes font-size = size / 1.24.
        let font = ("sans-serif", px * 1.24).into_font();
        let font = if rotate {
            font.transform(FontTransform::Rotate270)
        } else {
            font
        };
        let style = font.color(&BLACK).pos(Pos::new(h, v));
        self.area
            .draw(&Text::new(encode(label), at, style))
            .map_err(backend_err)
    }
}

/// A pixel interval of one axis and the axis-space interval it shows.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AxisMap {
    /// Axis-space interval `[lo, hi]`.
    pub lo: f64,
    /// Upper end of the axis-space interval.
    pub hi: f64,
    /// Pixel of `lo`.
    pub p_lo: i32,
    /// Pixel of `hi`.
    pub p_hi: i32,
}

impl AxisMap {
    /// Pixel of axis-space position `t` (linear interpolation, rounded).
    pub(crate) fn px(&self, t: f64) -> i32 {
        let f = (t - self.lo) / (self.hi - self.lo);
        (f64::from(self.p_lo) + f * f64::from(self.p_hi - self.p_lo)).round() as i32
    }
}

/// Width of the widest label of `ticks` at [`TICK_PX`].
pub(crate) fn widest(ticks: &Ticks) -> f64 {
    ticks
        .major
        .iter()
        .map(|(_, l)| width_px(l, TICK_PX))
        .fold(0.0, f64::max)
}

/// The x label centred under the frame at height `x_label_y`, and the y label rotated beside it at
/// the left margin; `(left, right, top, bottom)` are the frame's pixel edges.
pub(crate) fn axis_labels(
    canvas: &Canvas,
    (x_label, y_label): (&str, &str),
    x_label_y: i32,
    (left, right, top, bottom): (i32, i32, i32, i32),
) -> Result<(), String> {
    canvas.text(x_label, ((left + right) / 2, x_label_y), LABEL_PX, HPos::Center, VPos::Top, false)?;
    let y_label_x = OUTER + (0.6 * LABEL_PX) as i32;
    canvas.text(y_label, (y_label_x, (top + bottom) / 2), LABEL_PX, HPos::Center, VPos::Center, true)
}

/// Ticks and tick labels of a frame: x ticks on the bottom and y ticks on the left edge (labelled),
/// mirrored unlabelled on top and right when `mirror`; `inward` ticks point into the plot.
pub(crate) fn draw_axes(
    canvas: &Canvas,
    (x, y): (&AxisMap, &AxisMap),
    (x_ticks, y_ticks): (&Ticks, &Ticks),
    inward: bool,
    mirror: bool,
) -> Result<(), String> {
    let (left, right, bottom, top) = (x.p_lo, x.p_hi, y.p_lo, y.p_hi);
    let dir = if inward { 1 } else { -1 };
    let in_x = |t: f64| t >= x.lo - 1e-9 && t <= x.hi + 1e-9;
    let in_y = |t: f64| t >= y.lo - 1e-9 && t <= y.hi + 1e-9;
    let all_x = x_ticks
        .major
        .iter()
        .map(|(t, _)| (*t, 7))
        .chain(x_ticks.minor.iter().map(|t| (*t, 4)));
    for (t, len) in all_x.filter(|(t, _)| in_x(*t)) {
        let px = x.px(t);
        canvas.polyline(vec![(px, bottom), (px, bottom - dir * len)], BLACK, 1)?;
        if mirror {
            canvas.polyline(vec![(px, top), (px, top + dir * len)], BLACK, 1)?;
        }
    }
    let all_y = y_ticks
        .major
        .iter()
        .map(|(t, _)| (*t, 7))
        .chain(y_ticks.minor.iter().map(|t| (*t, 4)));
    for (t, len) in all_y.filter(|(t, _)| in_y(*t)) {
        let py = y.px(t);
        canvas.polyline(vec![(left, py), (left + dir * len, py)], BLACK, 1)?;
        if mirror {
            canvas.polyline(vec![(right, py), (right - dir * len, py)], BLACK, 1)?;
        }
    }
    let gap = if inward { 8 } else { 14 };
    for (t, label) in x_ticks.major.iter().filter(|(t, _)| in_x(*t)) {
        canvas.text(
            label,
            (x.px(*t), bottom + gap),
            TICK_PX,
            HPos::Center,
            VPos::Top,
            false,
        )?;
    }
    for (t, label) in y_ticks.major.iter().filter(|(t, _)| in_y(*t)) {
        canvas.text(
            label,
            (left - gap, y.px(*t)),
            TICK_PX,
            HPos::Right,
            VPos::Center,
            false,
        )?;
    }
    Ok(())
}

/// Renders `draw` on an SVG canvas of `size` pixels into a finished SVG document.
pub(crate) fn svg_document(
    size: (u32, u32),
    draw: impl FnOnce(&Canvas) -> Result<(), String>,
) -> Result<String, String> {
    let mut svg = String::new();
    {
        let backend = SVGBackend::with_string(&mut svg, size);
        let area = backend.into_drawing_area();
        area.fill(&WHITE).map_err(backend_err)?;
        draw(&Canvas::new(&area))?;
        area.present().map_err(backend_err)?;
    }
    Ok(finish_svg(&svg))
}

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
        if fig.series[..i].iter().any(|o| o.label == s.label) {
            return Err(invalid(
                &fig.name,
                format!("series label {:?} used twice", s.label),
            ));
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

/// Removes stale files of a skipped figure and returns the outcome.
fn skip(dir: &Path, name: &str, needs: String) -> Result<FigureOutcome, FigureError> {
    remove_if_present(&dir.join(format!("{name}.svg")))?;
    remove_if_present(&dir.join(format!("{name}.csv")))?;
    Ok(FigureOutcome::Skipped {
        name: name.to_string(),
        needs,
    })
}

/// Writes `NAME.svg` and `NAME.csv` atomically.
fn write_pair(dir: &Path, name: &str, svg: &str, csv: &str) -> Result<FigureOutcome, FigureError> {
    let svg_path = dir.join(format!("{name}.svg"));
    let csv_path = dir.join(format!("{name}.csv"));
    write_atomic(&csv_path, csv.as_bytes())?;
    write_atomic(&svg_path, svg.as_bytes())?;
    Ok(FigureOutcome::Written {
        svg: svg_path,
        csv: csv_path,
    })
}

/// Draws `fig` to `dir/NAME.svg` and writes its data to `dir/NAME.csv` (the directory must exist).
///
/// A figure without a drawable point (no series, all series empty, or nothing finite and positive on
/// its log axes) is not drawn: the result is [`FigureOutcome::Skipped`] with `fig.needs`, and stale
/// files of that name are removed. Inconsistent data (length mismatch, negative errors, duplicate
/// series labels) is an error.
pub fn render_figure(fig: &Figure, dir: &Path) -> Result<FigureOutcome, FigureError> {
    validate_plot(fig)?;
    if let Some(needs) = missing_data(fig) {
        return skip(dir, &fig.name, needs);
    }
    let svg = plot::plot_svg(fig, None).map_err(|message| FigureError::Render {
        figure: fig.name.clone(),
        message,
    })?;
    write_pair(dir, &fig.name, &svg, &data::plot_csv(fig))
}

/// Draws `new` over `old` (old: grey, dashed lines and open markers; new: coloured) to
/// `dir/NAME.overlay.svg`, `NAME` from `new`; axes, labels and scales are `new`'s, ranges cover both.
/// No CSV is written: the two data files are the data.
pub fn render_overlay(old: &Figure, new: &Figure, dir: &Path) -> Result<PathBuf, FigureError> {
    validate_plot(old)?;
    validate_plot(new)?;
    let svg = plot::plot_svg(new, Some(old)).map_err(|message| FigureError::Render {
        figure: new.name.clone(),
        message,
    })?;
    let path = dir.join(format!("{}.overlay.svg", new.name));
    write_atomic(&path, svg.as_bytes())?;
    Ok(path)
}

/// Colour of a spin +1 ("up") cell.
const SPIN_UP: RGBColor = RGBColor(0xb2, 0x18, 0x2b);
/// Colour of a spin −1 ("down") cell.
const SPIN_DOWN: RGBColor = RGBColor(0x21, 0x66, 0xac);
/// Colour of a non-finite height cell.
const MISSING: RGBColor = RGBColor(0xbb, 0xbb, 0xbb);

/// Diverging colour scale (ColorBrewer RdBu, blue → white → red) at `s ∈ [−1, 1]`, linear between its
/// 11 stops.
fn diverging(s: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 11] = [
        (0x05, 0x30, 0x61),
        (0x21, 0x66, 0xac),
        (0x43, 0x93, 0xc3),
        (0x92, 0xc5, 0xde),
        (0xd1, 0xe5, 0xf0),
        (0xf7, 0xf7, 0xf7),
        (0xfd, 0xdb, 0xc7),
        (0xf4, 0xa5, 0x82),
        (0xd6, 0x60, 0x4d),
        (0xb2, 0x18, 0x2b),
        (0x67, 0x00, 0x1f),
    ];
    let f = ((s.clamp(-1.0, 1.0) + 1.0) / 2.0) * 10.0;
    let i = (f.floor() as usize).min(9);
    let w = f - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + w * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Checks the grid, extent and values of a map; `Ok(false)` when it has no cells.
fn validate_map(map: &MapFigure) -> Result<bool, FigureError> {
    check_name(&map.name)?;
    let cells = map
        .nx
        .checked_mul(map.ny)
        .ok_or_else(|| invalid(&map.name, "nx·ny overflows"))?;
    if map.values.len() != cells {
        return Err(invalid(
            &map.name,
            format!(
                "{} values for a {}×{} grid",
                map.values.len(),
                map.nx,
                map.ny
            ),
        ));
    }
    let ordered = |(a, b): (f64, f64)| a.is_finite() && b.is_finite() && a < b;
    if !ordered(map.x_range) || !ordered(map.y_range) {
        return Err(invalid(
            &map.name,
            "x_range and y_range must be finite with lower < upper",
        ));
    }
    if map.kind == MapKind::Spin
        && let Some(k) = map.values.iter().position(|v| *v != 1.0 && *v != -1.0)
    {
        return Err(invalid(
            &map.name,
            format!(
                "spin map cell ({}, {}) is {}, not ±1",
                k % map.nx,
                k / map.nx,
                map.values[k]
            ),
        ));
    }
    Ok(cells > 0)
}

/// Draws the map `map` to `dir/NAME.svg` and writes its cells to `dir/NAME.csv`.
///
/// A map with no cells is [`FigureOutcome::Skipped`]. Height maps use a colour scale symmetric about 0
/// from −max|h| to +max|h| with a colour bar; spin maps must hold only ±1.
pub fn render_map(map: &MapFigure, dir: &Path) -> Result<FigureOutcome, FigureError> {
    if !validate_map(map)? {
        let needs = if map.needs.is_empty() {
            "cells: the grid is empty".to_string()
        } else {
            map.needs.clone()
        };
        return skip(dir, &map.name, needs);
    }
    let svg = map_svg(map).map_err(|message| FigureError::Render {
        figure: map.name.clone(),
        message,
    })?;
    write_pair(dir, &map.name, &svg, &data::map_csv(map))
}

/// The SVG document of a (validated, non-empty) map.
fn map_svg(map: &MapFigure) -> Result<String, String> {
    const SIDE: f64 = 520.0;
    let (x0, x1) = map.x_range;
    let (y0, y1) = map.y_range;
    let scale = SIDE / (x1 - x0).max(y1 - y0);
    let pw = (((x1 - x0) * scale).round() as i32).max(60);
    let ph = (((y1 - y0) * scale).round() as i32).max(60);
    let x_ticks = ticks::linear(x0, x1);
    let y_ticks = ticks::linear(y0, y1);
    let vmax = map
        .values
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0_f64, |m, v| m.max(v.abs()));
    let vmax = if vmax > 0.0 { vmax } else { 1.0 };
    let bar_ticks = ticks::linear(-vmax, vmax);

    let top = OUTER
        + if map.title.is_empty() {
            6
        } else {
            TITLE_PX as i32 + 16
        };
    let left = OUTER + (1.2 * LABEL_PX) as i32 + 10 + widest(&y_ticks).ceil() as i32 + 14;
    let bottom_margin = 14 + (1.2 * TICK_PX) as i32 + 10 + (1.2 * LABEL_PX) as i32 + OUTER;
    let side_w = match &map.kind {
        MapKind::Height { .. } => {
            24 + 22 + 8 + widest(&bar_ticks).ceil() as i32 + 12 + (1.2 * LABEL_PX) as i32
        }
        MapKind::Spin => 24 + 18 + 8 + width_px("−1 (down)", LEGEND_PX).ceil() as i32,
    };
    let width =
        (left + pw + side_w + OUTER).max(OUTER * 2 + width_px(&map.title, TITLE_PX).ceil() as i32);
    let height = top + ph + bottom_margin;
    let (right, bottom) = (left + pw, top + ph);

    svg_document((width as u32, height as u32), |c| {
        c.text(
            &map.title,
            (width / 2, OUTER),
            TITLE_PX,
            HPos::Center,
            VPos::Top,
            false,
        )?;
        // Cells, merging equal neighbours of a row into one rectangle.
        let color = |v: f64| match map.kind {
            MapKind::Spin if v > 0.0 => SPIN_UP,
            MapKind::Spin => SPIN_DOWN,
            MapKind::Height { .. } if v.is_finite() => diverging(v / vmax),
            MapKind::Height { .. } => MISSING,
        };
        let cx = |ix: usize| left + (ix as f64 * f64::from(pw) / map.nx as f64).round() as i32;
        let cy = |iy: usize| bottom - (iy as f64 * f64::from(ph) / map.ny as f64).round() as i32;
        for iy in 0..map.ny {
            let row = &map.values[iy * map.nx..(iy + 1) * map.nx];
            let mut start = 0;
            while start < map.nx {
                let col = color(row[start]);
                let mut end = start + 1;
                while end < map.nx && color(row[end]) == col {
                    end += 1;
                }
                c.rect((cx(start), cy(iy + 1)), (cx(end), cy(iy)), col, true)?;
                start = end;
            }
        }
        c.rect((left, top), (right, bottom), BLACK, false)?;
        let xm = AxisMap {
            lo: x0,
            hi: x1,
            p_lo: left,
            p_hi: right,
        };
        let ym = AxisMap {
            lo: y0,
            hi: y1,
            p_lo: bottom,
            p_hi: top,
        };
        draw_axes(c, (&xm, &ym), (&x_ticks, &y_ticks), false, false)?;
        axis_labels(c, (&map.x_label, &map.y_label), bottom + 14 + (1.2 * TICK_PX) as i32 + 10, (left, right, top, bottom))?;
        match &map.kind {
            MapKind::Height { colorbar_label } => {
                let (bl, br) = (right + 24, right + 24 + 22);
                const SEGMENTS: i32 = 128;
                for k in 0..SEGMENTS {
                    let ya = bottom
                        - (f64::from(k) * f64::from(ph) / f64::from(SEGMENTS)).round() as i32;
                    let yb = bottom
                        - (f64::from(k + 1) * f64::from(ph) / f64::from(SEGMENTS)).round() as i32;
                    let s = (f64::from(k) + 0.5) / f64::from(SEGMENTS) * 2.0 - 1.0;
                    c.rect((bl, yb), (br, ya), diverging(s), true)?;
                }
                c.rect((bl, top), (br, bottom), BLACK, false)?;
                let bar = AxisMap {
                    lo: -vmax,
                    hi: vmax,
                    p_lo: bottom,
                    p_hi: top,
                };
                for (t, label) in bar_ticks
                    .major
                    .iter()
                    .filter(|(t, _)| t.abs() <= vmax + 1e-12 * vmax)
                {
                    let py = bar.px(*t);
                    c.polyline(vec![(br, py), (br + 5, py)], BLACK, 1)?;
                    c.text(
                        label,
                        (br + 8, py),
                        TICK_PX,
                        HPos::Left,
                        VPos::Center,
                        false,
                    )?;
                }
                let label_x =
                    br + 8 + widest(&bar_ticks).ceil() as i32 + 12 + (0.6 * LABEL_PX) as i32;
                c.text(
                    colorbar_label,
                    (label_x, (top + bottom) / 2),
                    LABEL_PX,
                    HPos::Center,
                    VPos::Center,
                    true,
                )?;
            }
            MapKind::Spin => {
                let x = right + 24;
                for (k, (label, col)) in [("+1 (up)", SPIN_UP), ("−1 (down)", SPIN_DOWN)]
                    .into_iter()
                    .enumerate()
                {
                    let y = top + 4 + k as i32 * 28;
                    c.rect((x, y), (x + 18, y + 18), col, true)?;
                    c.rect((x, y), (x + 18, y + 18), BLACK, false)?;
                    c.text(
                        label,
                        (x + 26, y + 9),
                        LEGEND_PX,
                        HPos::Left,
                        VPos::Center,
                        false,
                    )?;
                }
            }
        }
        Ok(())
    })
}

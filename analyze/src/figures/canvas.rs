//! Drawing primitives shared by plots, maps and tables: a canvas over plotters' SVG backend, axis
//! mapping, ticks and axis labels, and the finished SVG document.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontTransform;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::text::{encode, finish_svg, width_px};
use super::ticks::Ticks;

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


//! Drawing of plots (and of old-vs-new overlays): frame, ticks, series, error bars, legend.

use plotters::prelude::{BLACK, RGBColor};
use plotters::style::text_anchor::{HPos, VPos};

use super::canvas::{
    AxisMap, Canvas, LABEL_PX, LEGEND_PX, OUTER, Px, TICK_PX, TITLE_PX, axis_labels, draw_axes, svg_document,
    widest,
};
use super::text::width_px;
use super::ticks::{self, to_axis};
use super::{Figure, Series, SeriesStyle};

/// One colour per series, in order (the "Tableau 10" palette), repeating after ten.
const PALETTE: [RGBColor; 10] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0x7f, 0x7f, 0x7f),
    RGBColor(0xbc, 0xbd, 0x22),
    RGBColor(0x17, 0xbe, 0xcf),
];
/// Colour of the old series in an overlay.
const GHOST: RGBColor = RGBColor(0x99, 0x99, 0x99);
/// Colour of reference lines.
const REFERENCE: RGBColor = RGBColor(0x66, 0x66, 0x66);
/// Marker radius, px.
const MARKER_R: i32 = 4;
/// Canvas width without legend, px.
const BASE_WIDTH: i32 = 720;
/// Canvas height, px.
const HEIGHT: i32 = 540;

/// The colour (and marker) slot of each series, `None` for reference lines: series of one (layout,
/// L_N, T) share a slot when the figure has more than one such identity, else each kind has its own.
fn slots(series: &[Series]) -> Vec<Option<usize>> {
    let drawn = || series.iter().filter(|s| s.style != SeriesStyle::Reference);
    let mut identities = Vec::new();
    let mut kinds: Vec<&str> = Vec::new();
    for s in drawn() {
        if !identities.contains(&s.key.identity()) {
            identities.push(s.key.identity());
        }
        if !kinds.contains(&s.key.kind.as_str()) {
            kinds.push(&s.key.kind);
        }
    }
    let by_identity = identities.len() > 1;
    // Without any key (hand-made figures), one slot per series.
    let keyless = series.iter().all(|s| s.key == super::SeriesKey::default());
    let mut next = 0;
    series
        .iter()
        .map(|s| {
            if s.style == SeriesStyle::Reference {
                return None;
            }
            let slot = if keyless {
                next
            } else if by_identity {
                identities.iter().position(|i| *i == s.key.identity()).unwrap_or(0)
            } else {
                kinds.iter().position(|k| *k == s.key.kind).unwrap_or(0)
            };
            next += 1;
            Some(slot)
        })
        .collect()
}

fn slot_color(slot: Option<usize>) -> RGBColor {
    slot.map_or(REFERENCE, |k| PALETTE[k % PALETTE.len()])
}

/// A series as drawn: its colour, marker shape and whether it is the old side of an overlay.
struct Layer<'a> {
    series: &'a Series,
    color: RGBColor,
    marker: usize,
    ghost: bool,
}

/// Draws marker `shape` (0 circle, 1 square, 2 triangle up, 3 diamond, 4 triangle down) at `c`.
fn marker(
    canvas: &Canvas,
    shape: usize,
    c: Px,
    color: RGBColor,
    filled: bool,
) -> Result<(), String> {
    let r = MARKER_R;
    let (x, y) = c;
    match shape % 5 {
        0 => canvas.circle(c, r, color, filled),
        1 => canvas.polygon(
            vec![
                (x - r, y - r),
                (x + r, y - r),
                (x + r, y + r),
                (x - r, y + r),
            ],
            color,
            filled,
        ),
        2 => canvas.polygon(
            vec![(x, y - r - 1), (x + r + 1, y + r), (x - r - 1, y + r)],
            color,
            filled,
        ),
        3 => canvas.polygon(
            vec![
                (x, y - r - 1),
                (x + r + 1, y),
                (x, y + r + 1),
                (x - r - 1, y),
            ],
            color,
            filled,
        ),
        _ => canvas.polygon(
            vec![(x, y + r + 1), (x + r + 1, y - r), (x - r - 1, y - r)],
            color,
            filled,
        ),
    }
}

/// One legend entry: a sample of the series' look and its label.
struct Entry<'a> {
    label: &'a str,
    color: RGBColor,
    line: bool,
    marker: Option<usize>,
    dashed: bool,
}

/// The SVG of `fig`, with `old` drawn underneath as an overlay when given.
pub(crate) fn plot_svg(fig: &Figure, old: Option<&Figure>) -> Result<String, String> {
    let slots = slots(&fig.series);
    let mut layers = Vec::new();
    if let Some(old) = old {
        // An old series keeps the marker shape of the new series of the same label.
        layers.extend(old.series.iter().map(|s| {
            Layer {
                series: s,
                color: GHOST,
                marker: fig
                    .series
                    .iter()
                    .position(|n| n.label == s.label)
                    .and_then(|i| slots[i])
                    .unwrap_or(0),
                ghost: true,
            }
        }));
    }
    layers.extend(fig.series.iter().zip(&slots).map(|(s, slot)| Layer {
        series: s,
        color: slot_color(*slot),
        marker: slot.unwrap_or(0),
        ghost: false,
    }));

    // Axis-space extent of everything drawable, error bars included.
    let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for layer in &layers {
        let s = layer.series;
        for i in 0..s.len() {
            let (Some(tx), Some(_)) = (to_axis(fig.x_scale, s.x[i]), to_axis(fig.y_scale, s.y[i]))
            else {
                continue;
            };
            x_lo = x_lo.min(tx);
            x_hi = x_hi.max(tx);
            let e = s.y_err.as_ref().map_or(0.0, |e| e[i]);
            let e = if e.is_finite() { e } else { 0.0 };
            for v in [s.y[i] - e, s.y[i], s.y[i] + e] {
                if let Some(t) = to_axis(fig.y_scale, v) {
                    y_lo = y_lo.min(t);
                    y_hi = y_hi.max(t);
                }
            }
        }
    }
    if !(x_lo.is_finite() && y_lo.is_finite()) {
        return Err("no drawable point".into());
    }
    let (x_lo, x_hi) = ticks::padded(fig.x_scale, x_lo, x_hi);
    let (y_lo, y_hi) = ticks::padded(fig.y_scale, y_lo, y_hi);
    let x_ticks = ticks::ticks(fig.x_scale, x_lo, x_hi);
    let y_ticks = ticks::ticks(fig.y_scale, y_lo, y_hi);

    let mut entries: Vec<Entry> = fig
        .series
        .iter()
        .zip(&slots)
        .filter(|(s, _)| !s.label.is_empty())
        .map(|(s, slot)| Entry {
            label: &s.label,
            color: slot_color(*slot),
            line: s.style != SeriesStyle::Points,
            marker: matches!(s.style, SeriesStyle::Points | SeriesStyle::LinePoints).then(|| slot.unwrap_or(0)),
            dashed: matches!(s.style, SeriesStyle::DashedLine | SeriesStyle::Reference),
        })
        .collect();
    if old.is_some() {
        entries.push(Entry {
            label: "baseline",
            color: GHOST,
            line: true,
            marker: Some(0),
            dashed: true,
        });
    }
    const SAMPLE: i32 = 32;
    let row_h = (1.6 * LEGEND_PX) as i32;
    let legend_w = entries
        .iter()
        .map(|e| width_px(e.label, LEGEND_PX))
        .fold(0.0, f64::max)
        .ceil() as i32;
    let legend_total = if entries.is_empty() {
        0
    } else {
        16 + 10 + SAMPLE + 8 + legend_w + 10
    };

    // Wide enough for the title.
    let title_w = width_px(&fig.title, TITLE_PX).ceil() as i32;
    let width = (BASE_WIDTH + legend_total).max(title_w + 2 * OUTER);
    let top = OUTER
        + if fig.title.is_empty() {
            6
        } else {
            TITLE_PX as i32 + 16
        };
    let left = OUTER + (1.2 * LABEL_PX) as i32 + 12 + widest(&y_ticks).ceil() as i32 + 8;
    let bottom = HEIGHT - (8 + (1.2 * TICK_PX) as i32 + 12 + (1.2 * LABEL_PX) as i32 + OUTER);
    let right = width - OUTER - 10 - legend_total;
    let xm = AxisMap {
        lo: x_lo,
        hi: x_hi,
        p_lo: left,
        p_hi: right,
    };
    let ym = AxisMap {
        lo: y_lo,
        hi: y_hi,
        p_lo: bottom,
        p_hi: top,
    };

    // The canvas grows downwards where a long legend would leave it.
    let height = HEIGHT.max(top + row_h * entries.len() as i32 + 12 + OUTER);
    svg_document((width as u32, height as u32), |c| {
        c.text(
            &fig.title,
            (((left + right) / 2).max(OUTER + title_w / 2), OUTER),
            TITLE_PX,
            HPos::Center,
            VPos::Top,
            false,
        )?;
        // Lines first, so that data points lie on top of theory curves.
        for layer in &layers {
            draw_line(c, fig, layer, &xm, &ym)?;
        }
        for layer in &layers {
            draw_points(c, fig, layer, &xm, &ym)?;
        }
        c.rect((left, top), (right, bottom), BLACK, false)?;
        draw_axes(c, (&xm, &ym), (&x_ticks, &y_ticks), true, true)?;
        axis_labels(c, (&fig.x_label, &fig.y_label), bottom + 8 + (1.2 * TICK_PX) as i32 + 12, (left, right, top, bottom))?;
        if !entries.is_empty() {
            let (lx, ly) = (right + 16, top);
            let box_h = row_h * entries.len() as i32 + 12;
            c.rect(
                (lx, ly),
                (width - OUTER, ly + box_h),
                RGBColor(0xcc, 0xcc, 0xcc),
                false,
            )?;
            for (k, e) in entries.iter().enumerate() {
                let y = ly + 6 + row_h * k as i32 + row_h / 2;
                let (s0, s1) = (lx + 10, lx + 10 + SAMPLE);
                if e.line {
                    let pts = vec![(s0, y), (s1, y)];
                    if e.dashed {
                        c.dashed(pts, e.color, 2)?
                    } else {
                        c.polyline(pts, e.color, 2)?
                    }
                }
                if let Some(m) = e.marker {
                    marker(c, m, ((s0 + s1) / 2, y), e.color, e.color != GHOST)?;
                }
                c.text(
                    e.label,
                    (s1 + 8, y),
                    LEGEND_PX,
                    HPos::Left,
                    VPos::Center,
                    false,
                )?;
            }
        }
        Ok(())
    })
}

/// Pixel position of point `i` of `s`, `None` where the axes cannot show it.
fn point_px(fig: &Figure, s: &Series, i: usize, xm: &AxisMap, ym: &AxisMap) -> Option<Px> {
    Some((
        xm.px(to_axis(fig.x_scale, s.x[i])?),
        ym.px(to_axis(fig.y_scale, s.y[i])?),
    ))
}

/// Draws the line of a series (none for [`SeriesStyle::Points`]), broken where a point cannot be shown.
fn draw_line(
    c: &Canvas,
    fig: &Figure,
    layer: &Layer,
    xm: &AxisMap,
    ym: &AxisMap,
) -> Result<(), String> {
    let s = layer.series;
    if s.style == SeriesStyle::Points {
        return Ok(());
    }
    let mut run: Vec<Px> = Vec::new();
    for i in 0..=s.len() {
        match (i < s.len()).then(|| point_px(fig, s, i, xm, ym)).flatten() {
            Some(p) => run.push(p),
            None => {
                let pts = std::mem::take(&mut run);
                match (layer.ghost, s.style) {
                    (_, SeriesStyle::Reference) => c.dashed(pts, layer.color, 1)?,
                    (true, _) | (false, SeriesStyle::DashedLine) => c.dashed(pts, layer.color, 2)?,
                    _ => c.polyline(pts, layer.color, 2)?,
                }
            }
        }
    }
    Ok(())
}

/// Draws the error bars (clipped to the frame) and markers of a series (none for
/// [`SeriesStyle::Line`]).
fn draw_points(
    c: &Canvas,
    fig: &Figure,
    layer: &Layer,
    xm: &AxisMap,
    ym: &AxisMap,
) -> Result<(), String> {
    let s = layer.series;
    if !matches!(s.style, SeriesStyle::Points | SeriesStyle::LinePoints) {
        return Ok(());
    }
    if let Some(err) = &s.y_err {
        for (i, &e) in err.iter().enumerate() {
            let Some((px, _)) = point_px(fig, s, i, xm, ym) else {
                continue;
            };
            if !(e.is_finite() && e > 0.0) {
                continue;
            }
            let clip = |t: Option<f64>, fallback: f64| t.unwrap_or(fallback).clamp(ym.lo, ym.hi);
            let lo = ym.px(clip(to_axis(fig.y_scale, s.y[i] - e), ym.lo));
            let hi = ym.px(clip(to_axis(fig.y_scale, s.y[i] + e), ym.hi));
            c.polyline(vec![(px, lo), (px, hi)], layer.color, 1)?;
            c.polyline(vec![(px - 3, lo), (px + 3, lo)], layer.color, 1)?;
            c.polyline(vec![(px - 3, hi), (px + 3, hi)], layer.color, 1)?;
        }
    }
    for i in 0..s.len() {
        if let Some(p) = point_px(fig, s, i, xm, ym) {
            marker(c, layer.marker, p, layer.color, !layer.ghost)?;
        }
    }
    Ok(())
}

//! The map renderer: panels of height or spin maps in a grid, with a colour bar or a spin legend.

use plotters::prelude::{BLACK, RGBColor};
use plotters::style::text_anchor::{HPos, VPos};

use super::canvas::{AxisMap, LABEL_PX, LEGEND_PX, OUTER, TICK_PX, TITLE_PX, draw_axes, svg_document, widest};
use super::text::width_px;
use super::ticks;
use super::{FigureError, MapFigure, MapKind, MapPanel, check_name};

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

fn invalid(map: &MapFigure, message: impl Into<String>) -> FigureError {
    FigureError::Invalid { figure: map.name.clone(), message: message.into() }
}

/// Checks the grid, extent and values of every panel; `Ok(false)` when no panel has cells.
pub(crate) fn validate_map(map: &MapFigure) -> Result<bool, FigureError> {
    check_name(&map.name)?;
    if map.columns == 0 {
        return Err(invalid(map, "columns must be ≥ 1"));
    }
    let mut cells_total = 0;
    for (p, panel) in map.panels.iter().enumerate() {
        let cells = panel.nx.checked_mul(panel.ny).ok_or_else(|| invalid(map, format!("panel {p}: nx·ny overflows")))?;
        if panel.values.len() != cells {
            return Err(invalid(map, format!("panel {p}: {} values for a {}×{} grid", panel.values.len(), panel.nx, panel.ny)));
        }
        let ordered = |(a, b): (f64, f64)| a.is_finite() && b.is_finite() && a < b;
        if !ordered(panel.x_range) || !ordered(panel.y_range) {
            return Err(invalid(map, format!("panel {p}: x_range and y_range must be finite with lower < upper")));
        }
        if panel.title.contains(['\n', '\r']) {
            return Err(invalid(map, format!("panel {p}: title holds a line break")));
        }
        if map.kind == MapKind::Spin
            && let Some(k) = panel.values.iter().position(|v| *v != 1.0 && *v != -1.0)
        {
            return Err(invalid(
                map,
                format!("panel {p}: spin map cell ({}, {}) is {}, not ±1", k % panel.nx, k / panel.nx, panel.values[k]),
            ));
        }
        cells_total += cells;
    }
    Ok(cells_total > 0)
}

/// Ticks of a panel axis from `lo` to `hi` over `cells` cells: where the cells are unit-sized
/// (lattice indices) and the plain ticks would fall between them, one labelled tick per index.
fn cell_ticks(lo: f64, hi: f64, cells: usize) -> ticks::Ticks {
    let plain = ticks::linear(lo, hi);
    let unit = ((hi - lo) - cells as f64).abs() < 1e-9;
    if unit && plain.major.iter().any(|(v, _)| v.fract() != 0.0) {
        let (first, last) = (lo.ceil() as i64, hi.floor() as i64);
        ticks::Ticks { major: (first..=last).map(|k| (k as f64, k.to_string())).collect(), minor: Vec::new() }
    } else {
        plain
    }
}

/// Pixel side of the longer edge of a panel: one panel large, a grid smaller.
fn panel_side(columns: usize) -> f64 {
    if columns == 1 { 520.0 } else { 200.0 }
}

/// The SVG document of a (validated, non-empty) map figure.
pub(crate) fn map_svg(map: &MapFigure) -> Result<String, String> {
    let side = panel_side(map.columns);
    let columns = map.columns.min(map.panels.len()).max(1);
    let rows = map.panels.len().div_ceil(columns);
    let pixel = |p: &MapPanel| {
        let (x0, x1) = p.x_range;
        let (y0, y1) = p.y_range;
        let scale = side / (x1 - x0).max(y1 - y0);
        ((((x1 - x0) * scale).round() as i32).max(60), (((y1 - y0) * scale).round() as i32).max(60))
    };
    let vmax = map.panels.iter().flat_map(|p| &p.values).filter(|v| v.is_finite()).fold(0.0_f64, |m, v| m.max(v.abs()));
    let vmax = if vmax > 0.0 { vmax } else { 1.0 };
    let bar_ticks = ticks::linear(-vmax, vmax);
    let y_tick_w = map.panels.iter().map(|p| widest(&cell_ticks(p.y_range.0, p.y_range.1, p.ny)).ceil() as i32).max().unwrap_or(0);
    let side_px = side.round() as i32;
    let titled = map.panels.iter().any(|p| !p.title.is_empty());
    let panel_title_h = if titled { (1.2 * TICK_PX) as i32 + 6 } else { 0 };
    let tick_band = 14 + (1.2 * TICK_PX) as i32;

    let top0 = OUTER + if map.title.is_empty() { 6 } else { TITLE_PX as i32 + 16 };
    let left0 = OUTER + (1.2 * LABEL_PX) as i32 + 10;
    let cell_w = y_tick_w + 14 + side_px + 18;
    let cell_h = panel_title_h + side_px + tick_band + 10;
    let grid_right = left0 + columns as i32 * cell_w;
    let grid_bottom = top0 + rows as i32 * cell_h;
    let side_w = match &map.kind {
        MapKind::Height { .. } => 22 + 8 + widest(&bar_ticks).ceil() as i32 + 12 + (1.2 * LABEL_PX) as i32,
        MapKind::Spin => 18 + 8 + width_px("−1 (down)", LEGEND_PX).ceil() as i32,
    };
    let width = (grid_right + 6 + side_w + OUTER).max(OUTER * 2 + width_px(&map.title, TITLE_PX).ceil() as i32);
    let height = grid_bottom + (1.2 * LABEL_PX) as i32 + OUTER;

    svg_document((width as u32, height as u32), |c| {
        c.text(&map.title, (width / 2, OUTER), TITLE_PX, HPos::Center, VPos::Top, false)?;
        let color = |v: f64| match map.kind {
            MapKind::Spin if v > 0.0 => SPIN_UP,
            MapKind::Spin => SPIN_DOWN,
            MapKind::Height { .. } if v.is_finite() => diverging(v / vmax),
            MapKind::Height { .. } => MISSING,
        };
        let mut first_frame = None;
        for (k, panel) in map.panels.iter().enumerate() {
            let (r, col) = ((k / columns) as i32, (k % columns) as i32);
            let left = left0 + col * cell_w + y_tick_w + 14;
            let top = top0 + r * cell_h + panel_title_h;
            if panel.values.is_empty() {
                let (right, bottom) = (left + side_px, top + side_px);
                c.text(&panel.title, ((left + right) / 2, top - 4), TICK_PX, HPos::Center, VPos::Bottom, false)?;
                c.rect((left, top), (right, bottom), RGBColor(0xcc, 0xcc, 0xcc), false)?;
                c.text("no snapshot", ((left + right) / 2, (top + bottom) / 2), TICK_PX, HPos::Center, VPos::Center, false)?;
                continue;
            }
            let (pw, ph) = pixel(panel);
            let (right, bottom) = (left + pw, top + ph);
            first_frame.get_or_insert((top, bottom));
            c.text(&panel.title, ((left + right) / 2, top - 4), TICK_PX, HPos::Center, VPos::Bottom, false)?;
            // Cells, merging equal neighbours of a row into one rectangle.
            let cx = |ix: usize| left + (ix as f64 * f64::from(pw) / panel.nx as f64).round() as i32;
            let cy = |iy: usize| bottom - (iy as f64 * f64::from(ph) / panel.ny as f64).round() as i32;
            for iy in 0..panel.ny {
                let row = &panel.values[iy * panel.nx..(iy + 1) * panel.nx];
                let mut start = 0;
                while start < panel.nx {
                    let col = color(row[start]);
                    let mut end = start + 1;
                    while end < panel.nx && color(row[end]) == col {
                        end += 1;
                    }
                    c.rect((cx(start), cy(iy + 1)), (cx(end), cy(iy)), col, true)?;
                    start = end;
                }
            }
            c.rect((left, top), (right, bottom), BLACK, false)?;
            let (x0, x1) = panel.x_range;
            let (y0, y1) = panel.y_range;
            let xm = AxisMap { lo: x0, hi: x1, p_lo: left, p_hi: right };
            let ym = AxisMap { lo: y0, hi: y1, p_lo: bottom, p_hi: top };
            draw_axes(c, (&xm, &ym), (&cell_ticks(x0, x1, panel.nx), &cell_ticks(y0, y1, panel.ny)), false, false)?;
        }
        let grid_left = left0 + y_tick_w + 14;
        let grid_x_mid = (grid_left + grid_right - 18) / 2;
        c.text(&map.x_label, (grid_x_mid, grid_bottom - 6), LABEL_PX, HPos::Center, VPos::Top, false)?;
        c.text(&map.y_label, (OUTER + (0.6 * LABEL_PX) as i32, (top0 + grid_bottom) / 2), LABEL_PX, HPos::Center, VPos::Center, true)?;
        let (top, bottom) = first_frame.unwrap_or((top0, top0 + side_px));
        let x = grid_right + 6;
        match &map.kind {
            MapKind::Height { colorbar_label } => {
                let (bl, br) = (x, x + 22);
                let ph = bottom - top;
                const SEGMENTS: i32 = 128;
                for k in 0..SEGMENTS {
                    let ya = bottom - (f64::from(k) * f64::from(ph) / f64::from(SEGMENTS)).round() as i32;
                    let yb = bottom - (f64::from(k + 1) * f64::from(ph) / f64::from(SEGMENTS)).round() as i32;
                    let s = (f64::from(k) + 0.5) / f64::from(SEGMENTS) * 2.0 - 1.0;
                    c.rect((bl, yb), (br, ya), diverging(s), true)?;
                }
                c.rect((bl, top), (br, bottom), BLACK, false)?;
                let bar = AxisMap { lo: -vmax, hi: vmax, p_lo: bottom, p_hi: top };
                for (t, label) in bar_ticks.major.iter().filter(|(t, _)| t.abs() <= vmax + 1e-12 * vmax) {
                    let py = bar.px(*t);
                    c.polyline(vec![(br, py), (br + 5, py)], BLACK, 1)?;
                    c.text(label, (br + 8, py), TICK_PX, HPos::Left, VPos::Center, false)?;
                }
                let label_x = br + 8 + widest(&bar_ticks).ceil() as i32 + 12 + (0.6 * LABEL_PX) as i32;
                c.text(colorbar_label, (label_x, (top + bottom) / 2), LABEL_PX, HPos::Center, VPos::Center, true)?;
            }
            MapKind::Spin => {
                for (k, (label, col)) in [("+1 (up)", SPIN_UP), ("−1 (down)", SPIN_DOWN)].into_iter().enumerate() {
                    let y = top + 4 + k as i32 * 28;
                    c.rect((x, y), (x + 18, y + 18), col, true)?;
                    c.rect((x, y), (x + 18, y + 18), BLACK, false)?;
                    c.text(label, (x + 26, y + 9), LEGEND_PX, HPos::Left, VPos::Center, false)?;
                }
            }
        }
        Ok(())
    })
}

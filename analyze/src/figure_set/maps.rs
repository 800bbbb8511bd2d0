//! The map figures: relaxed heights (fig. 1), spin panels per size and temperature (fig. 2), and
//! the snapshots nearest T_c (fig. 3).

use std::collections::BTreeMap;

use pucker::lattice::Layout;

use super::Planned;
use super::error::Result;
use super::inputs::{Inputs, Value, curves, of_layout};
use super::labels::{Ordered, describe, fmt_t, size_label, spread};
use super::snapshots::{SnapKind, Snapshot};
use crate::figures::{MapFigure, MapKind, MapPanel};

/// Most temperature columns of the spin panels.
const SPIN_TEMPERATURES: usize = 4;

/// A map figure of `panels`, `columns` per row.
fn map(name: &str, title: String, kind: MapKind, spin_axes: bool, columns: usize, panels: Vec<MapPanel>, needs: String) -> MapFigure {
    let (x_label, y_label) = if spin_axes { ("a", "b") } else { ("x/a_{0}", "y/a_{0}") };
    MapFigure { name: name.to_string(), title, x_label: x_label.into(), y_label: y_label.into(), kind, columns, panels, needs }
}

fn height_kind() -> MapKind {
    MapKind::Height { colorbar_label: "h/a_{0}".into() }
}

/// The relaxed snapshot of `layout`, smallest or largest L_N.
fn relaxed(inp: &Inputs, layout: Layout, largest: bool) -> Option<&Snapshot> {
    let snaps = inp.snaps(layout, SnapKind::RelaxedHeight);
    if largest { snaps.max_by_key(|s| s.n_side) } else { snaps.min_by_key(|s| s.n_side) }
}

pub(super) fn relaxed_window(inp: &Inputs, name: &str, layout: Layout) -> Result<Planned> {
    let Some(snap) = relaxed(inp, layout, false) else {
        return Ok(Planned::skip(name, inp.no_snapshot(layout, "relaxed_height")));
    };
    let title = format!("Relaxed height around one dilation (T = 0) — {}", snap.describe());
    let panel = snap.dilation_window(String::new());
    Ok(Planned::Map(map(name, title, height_kind(), false, 1, vec![panel], snap.needs())))
}

pub(super) fn top_view(inp: &Inputs, name: &str, layout: Layout) -> Result<Planned> {
    let Some(snap) = relaxed(inp, layout, true) else {
        return Ok(Planned::skip(name, inp.no_snapshot(layout, "relaxed_height")));
    };
    let title = format!("AFM ground state (T = 0), top view — {}", snap.describe());
    let panel = snap.height_panel(String::new());
    Ok(Planned::Map(map(name, title, height_kind(), false, 1, vec![panel], snap.needs())))
}

/// One row of staggered-spin panels per L_N, one column per temperature: at most
/// [`SPIN_TEMPERATURES`] spread over the temperatures that every size has (else over those of the
/// largest size; a size without a temperature's snapshot leaves its cell out), latest step of each.
pub(super) fn spins(inp: &Inputs, name: &str, layout: Layout) -> Result<Planned> {
    let mut latest: BTreeMap<(u32, Ordered), &Snapshot> = BTreeMap::new();
    for s in inp.snaps(layout, SnapKind::Spin).filter(|s| s.temperature.is_finite()) {
        let key = (s.n_side, Ordered(s.temperature));
        match latest.get(&key) {
            Some(prev) if prev.step >= s.step => {}
            _ => {
                latest.insert(key, s);
            }
        }
    }
    let sizes: Vec<u32> = {
        let mut v: Vec<u32> = latest.keys().map(|k| k.0).collect();
        v.dedup();
        v
    };
    let Some(&largest) = sizes.last() else {
        return Ok(Planned::skip(name, inp.no_snapshot(layout, "spin")));
    };
    let temps_of = |n: u32| -> Vec<Ordered> { latest.keys().filter(|k| k.0 == n).map(|k| k.1).collect() };
    let common: Vec<Ordered> = temps_of(largest).into_iter().filter(|t| sizes.iter().all(|&n| latest.contains_key(&(n, *t)))).collect();
    let temps = spread(if common.is_empty() { temps_of(largest) } else { common }.as_slice(), SPIN_TEMPERATURES);
    let mut panels = Vec::new();
    for &n in &sizes {
        for t in &temps {
            let title = format!("{}, T = {}", size_label(n), fmt_t(t.0));
            panels.push(match latest.get(&(n, *t)) {
                Some(s) => s.staggered_panel(title),
                None => MapPanel::empty(title),
            });
        }
    }
    let title = format!("Staggered spins s_{{ab}}(−1)^{{a+b}} — {}, latest step", describe(layout));
    let needs = inp.no_snapshot(layout, "spin");
    Ok(Planned::Map(map(name, title, MapKind::Spin, true, temps.len(), panels, needs)))
}

/// The temperature of the χ′ peak of the largest size of `layout`: `tc_l` of peaks.csv, else the
/// temperature of the largest χ′ in observables.csv.
fn tc_estimate(inp: &Inputs, layout: Layout) -> Result<Option<f64>> {
    if let Ok((t, idx)) = inp.peaks.need(&["layout", "n_side", "tc_l"]) {
        let mut best: Option<(u32, f64)> = None;
        for row in t.rows() {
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
    if let Ok(data) = curves(&inp.observables, &[Value::Num("chi_prime")])?
        && let Some((_, pts)) = of_layout(&data, layout).next_back()
    {
        let peak = pts.iter().filter(|p| p.1[0].is_finite()).max_by(|a, b| a.1[0].total_cmp(&b.1[0]));
        return Ok(peak.map(|p| p.0));
    }
    Ok(None)
}

/// The snapshot of `kind` and `layout` nearest to `tc` in T; ties go to the larger L_N, then the later
/// step, then the later file name.
fn nearest(inp: &Inputs, layout: Layout, kind: SnapKind, tc: f64) -> Option<&Snapshot> {
    inp.snaps(layout, kind).filter(|s| s.temperature.is_finite()).min_by(|a, b| {
        let (da, db) = ((a.temperature - tc).abs(), (b.temperature - tc).abs());
        da.total_cmp(&db).then(b.n_side.cmp(&a.n_side)).then(b.step.cmp(&a.step)).then(b.file.cmp(&a.file))
    })
}

/// The snapshot of `kind` nearest T_c(L) and the title words for it, or the skip.
fn near_tc<'a>(inp: &'a Inputs, name: &str, layout: Layout, kind: SnapKind, words: &str) -> Result<Result<(&'a Snapshot, String), Planned>> {
    let Some(tc) = tc_estimate(inp, layout)? else {
        let needs = format!("T_c of layout={}: column tc_l of peaks.csv or column chi_prime of observables.csv", layout.name());
        return Ok(Err(Planned::skip(name, needs)));
    };
    let kind_name = if kind == SnapKind::Spin { "spin" } else { "height" };
    Ok(match nearest(inp, layout, kind, tc) {
        Some(s) => Ok((s, format!("{words} near T_{{c}}(L) ≈ {} — {}", fmt_t(tc), s.describe()))),
        None => Err(Planned::skip(name, inp.no_snapshot(layout, kind_name))),
    })
}

pub(super) fn height_near_tc(inp: &Inputs, name: &str, layout: Layout) -> Result<Planned> {
    Ok(match near_tc(inp, name, layout, SnapKind::Height, "Height")? {
        Ok((s, title)) => Planned::Map(map(name, title, height_kind(), false, 1, vec![s.height_panel(String::new())], s.needs())),
        Err(skip) => skip,
    })
}

pub(super) fn spins_near_tc(inp: &Inputs, name: &str, layout: Layout) -> Result<Planned> {
    Ok(match near_tc(inp, name, layout, SnapKind::Spin, "Staggered spins")? {
        Ok((s, title)) => Planned::Map(map(name, title, MapKind::Spin, true, 1, vec![s.staggered_panel(String::new())], s.needs())),
        Err(skip) => skip,
    })
}

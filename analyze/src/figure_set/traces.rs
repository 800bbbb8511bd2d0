//! The equilibration figures: traces from random (disordered) starts beside AFM-start traces.

use std::collections::BTreeMap;

use pucker::lattice::Layout;

use super::Planned;
use super::error::{FigureSetError, Result};
use super::inputs::Inputs;
use super::labels::{LAYOUTS, Ordered, compact, fmt_t, size_label, with_common};
use crate::figures::{Figure, Series, SeriesKey, SeriesStyle, notation};

pub(super) fn energy(inp: &Inputs, name: &str) -> Result<Planned> {
    traces(inp, name, "energy_per_node", "Equilibration: potential energy per node", "E/N")
}

pub(super) fn m_st(inp: &Inputs, name: &str) -> Result<Planned> {
    traces(inp, name, "m_st", "Equilibration: staggered magnetisation", notation::M_ST)
}

/// Whether `init` is an ordered start (AFM or FM) rather than a disordered one.
fn ordered_start(init: &str) -> bool {
    matches!(init, "afm" | "fm")
}

/// The initial state of a trace as docs/model.md §3 names it (AFM, FM, random).
fn init_name(init: &str) -> String {
    if ordered_start(init) { init.to_ascii_uppercase() } else { init.to_string() }
}

/// The series kind of a trace from `init`: `afm_start`, `random_start`, … (`other_start` for a name
/// that is not a plain identifier).
fn start_kind(init: &str) -> String {
    if !init.is_empty() && init.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        format!("{init}_start")
    } else {
        "other_start".into()
    }
}

/// One trace: (layout, L_N, T, init, run).
type Key = (Layout, u32, Ordered, String, u32);

/// For each layout, its largest size, and there every temperature with a disordered start: that
/// trace (dashed) and the ordered-start trace at the nearest temperature (solid). Without any
/// disordered start, the ordered-start traces of the largest size at up to 4 temperatures.
fn traces(inp: &Inputs, name: &str, column: &str, title: &str, y_label: &str) -> Result<Planned> {
    let cols = ["layout", "n_side", "temperature", "run", "init", "step", column];
    let (t, idx) = match inp.traces.need(&cols) {
        Ok(v) => v,
        Err(needs) => return Ok(Planned::skip(name, needs)),
    };
    let mut by_trace: BTreeMap<Key, Vec<(u64, f64, usize)>> = BTreeMap::new();
    for row in t.rows() {
        let key = (
            t.layout(row, idx[0])?,
            t.int(row, idx[1])?,
            Ordered(t.num(row, idx[2])?),
            t.field(row, idx[4]).to_string(),
            t.int(row, idx[3])?,
        );
        let step = t.field(row, idx[5]);
        let step: u64 = step.parse().map_err(|_| t.error(row, idx[5], format!("{step:?} is not a non-negative integer")))?;
        by_trace.entry(key).or_default().push((step, t.num(row, idx[6])?, t.line(row)));
    }
    for points in by_trace.values_mut() {
        points.sort_by_key(|p| (p.0, p.2));
        if let Some(w) = points.windows(2).find(|w| w[0].0 == w[1].0) {
            return Err(FigureSetError::parse(
                &t.path,
                w[1].2,
                Some(idx[5] + 1),
                format!("column step: step {} of this trace twice (first at line {})", w[1].0, w[0].2),
            ));
        }
    }
    let mut chosen: Vec<&Key> = Vec::new();
    for layout in LAYOUTS {
        let Some(n) = by_trace.keys().filter(|k| k.0 == layout).map(|k| k.1).max() else { continue };
        // The first run of each (T, start).
        let mut of_size: Vec<&Key> = by_trace.keys().filter(|k| k.0 == layout && k.1 == n).collect();
        of_size.dedup_by(|b, a| (a.2, &a.3) == (b.2, &b.3));
        let (ordered, disordered): (Vec<&Key>, Vec<&Key>) = of_size.iter().partition(|k| ordered_start(&k.3));
        if disordered.is_empty() {
            chosen.extend(super::labels::spread(&ordered, 4));
            continue;
        }
        let mut picked: Vec<&Key> = Vec::new();
        for d in &disordered {
            let near = ordered.iter().min_by(|a, b| (a.2.0 - d.2.0).abs().total_cmp(&(b.2.0 - d.2.0).abs()));
            if let Some(o) = near
                && !picked.contains(o)
            {
                picked.push(o);
            }
            picked.push(d);
        }
        picked.sort();
        chosen.extend(picked);
    }
    let parts: Vec<Vec<String>> = chosen
        .iter()
        .map(|(l, n, temp, init, _)| {
            vec![l.name().to_string(), size_label(*n), format!("T = {}", fmt_t(temp.0)), format!("{} start", init_name(init))]
        })
        .collect();
    let (labels, common) = compact(&parts);
    let mut fig = Figure::new(name, with_common(title, &common), notation::STEP, y_label);
    for (label, key) in labels.into_iter().zip(&chosen) {
        let points = &by_trace[*key];
        let (l, n, temp, init, _) = key;
        let mut s = Series::line(label, points.iter().map(|p| p.0 as f64).collect(), points.iter().map(|p| p.1).collect())
            .with_key(SeriesKey::new(&start_kind(init)).layout(*l).size(*n).temperature(temp.0));
        if !ordered_start(init) {
            s.style = SeriesStyle::DashedLine;
        }
        fig.series.push(s);
    }
    Ok(Planned::plot(fig, format!("values in column {column} of traces.csv")))
}

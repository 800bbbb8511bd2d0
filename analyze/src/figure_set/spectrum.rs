//! The height-spectrum collapse (docs/model.md §5).

use std::collections::BTreeMap;

use pucker::lattice::Layout;

use super::Planned;
use super::error::Result;
use super::inputs::Inputs;
use super::labels::{Ordered, describe, fmt_t, size_label, spread};
use crate::figures::{Figure, Scale, Series, SeriesKey, notation};

/// Most temperatures drawn in one collapse figure.
const COLLAPSE_TEMPERATURES: usize = 6;

/// The radial bin (docs of `observables::spectrum`: bin b holds the modes with
/// `√(n_x² + n_y²)` nearest b) of the Bragg peak of the puckered ground state: the staggered buckling
/// of the dilation sites (2a, 2b) has period 4 a0 along both axes with the sign (−1)^(a+b), so its
/// height modes inside the Brillouin zone are q = (±π/2, ±π/2), wavenumbers (±L_N/4, ±L_N/4), in bin
/// round(L_N √2/4). Its power is that of the static pattern, not of thermal undulations.
pub(super) fn bragg_bin(n_side: u32) -> usize {
    (f64::from(n_side) * std::f64::consts::SQRT_2 / 4.0).round() as usize
}

/// Removes bin `bin` (1-based) from the points of one spectrum sorted by q: every bin from 1 up is
/// filled on the square grid, so the i-th point is bin i.
fn drop_bin<T>(points: &mut Vec<T>, bin: Option<usize>) {
    if let Some(b) = bin
        && b >= 1
        && b <= points.len()
    {
        points.remove(b - 1);
    }
}

pub(super) fn collapse(inp: &Inputs, name: &str, layout: Layout) -> Result<Planned> {
    let cols = ["layout", "n_side", "temperature", "q_over_qth", "h2", "h2_err", "collapse"];
    let (t, idx) = match inp.spectrum.need(&cols) {
        Ok(v) => v,
        Err(needs) => return Ok(Planned::skip(name, needs)),
    };
    // (L_N, T) → points (q/q_th, collapse, error of collapse), of this layout.
    type SpectrumPoint = (f64, f64, f64);
    let mut data: BTreeMap<(u32, Ordered), Vec<SpectrumPoint>> = BTreeMap::new();
    for row in t.rows() {
        if t.layout(row, idx[0])? != layout {
            continue;
        }
        let key = (t.int(row, idx[1])?, Ordered(t.num(row, idx[2])?));
        let (x, h2, h2_err, y) = (t.num(row, idx[3])?, t.num(row, idx[4])?, t.err(row, idx[5])?, t.num(row, idx[6])?);
        // collapse = h2 · A κ q⁴/T, so its error is h2_err times the same factor.
        let err = if h2 > 0.0 { h2_err * y / h2 } else { f64::NAN };
        data.entry(key).or_default().push((x, y, err.abs()));
    }
    let Some(&(n_max, _)) = data.keys().next_back() else {
        return Ok(Planned::skip(name, format!("rows with layout={} in spectrum.csv", layout.name())));
    };
    let temps: Vec<Ordered> = data.range((n_max, Ordered(f64::NEG_INFINITY))..).map(|(k, _)| k.1).collect();
    // The harmonic reference (crate::phonons) is optional: without it the points are drawn alone.
    let mut harmonic: BTreeMap<(u32, Ordered), Vec<(f64, f64)>> = BTreeMap::new();
    if let Ok((t, idx)) = inp.harmonic_spectrum.need(&["layout", "n_side", "temperature", "q_over_qth", "collapse"]) {
        for row in t.rows() {
            if t.layout(row, idx[0])? == layout {
                let key = (t.int(row, idx[1])?, Ordered(t.num(row, idx[2])?));
                harmonic.entry(key).or_default().push((t.num(row, idx[3])?, t.num(row, idx[4])?));
            }
        }
    }
    let bragg = (layout != Layout::Pristine).then(|| bragg_bin(n_max));
    let mut title = format!("Height-spectrum collapse — {}, {}", describe(layout), size_label(n_max));
    if bragg.is_some() {
        title.push_str("; Bragg bin |q| ≈ π/√2 of the buckling left out");
    }
    if harmonic.keys().any(|k| k.0 == n_max) {
        title.push_str("; lines: harmonic phonons of the T = 0 state");
    }
    let mut fig = Figure::new(name, title, notation::Q_OVER_Q_TH, notation::HEIGHT_SPECTRUM_COLLAPSE);
    fig.x_scale = Scale::Log;
    fig.y_scale = Scale::Log;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for temp in spread(&temps, COLLAPSE_TEMPERATURES) {
        let mut pts = data[&(n_max, temp)].clone();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        drop_bin(&mut pts, bragg);
        for p in pts.iter().filter(|p| p.0 > 0.0 && p.0.is_finite()) {
            lo = lo.min(p.0);
            hi = hi.max(p.0);
        }
        let key = SeriesKey::new("data").layout(layout).size(n_max).temperature(temp.0);
        fig.series.push(
            Series::points(
                format!("T = {}", fmt_t(temp.0)),
                pts.iter().map(|p| p.0).collect(),
                pts.iter().map(|p| p.1).collect(),
                pts.iter().map(|p| p.2).collect(),
            )
            .with_key(key.clone()),
        );
        // The same bins as the points.
        if let Some(line) = harmonic.get(&(n_max, temp)) {
            let mut line = line.clone();
            line.sort_by(|a, b| a.0.total_cmp(&b.0));
            drop_bin(&mut line, bragg);
            let (x, y) = line.into_iter().unzip();
            fig.series.push(Series::line("", x, y).with_key(SeriesKey { kind: "phonons".into(), ..key }));
        }
    }
    if lo < hi {
        fig.series.push(Series::reference("harmonic (= 1)", vec![lo, hi], vec![1.0, 1.0], "harmonic"));
    }
    Ok(Planned::plot(fig, format!("rows with layout={} and values in column collapse of spectrum.csv", layout.name())))
}

/// The phonon bands of the relaxed T = 0 state along Γ–X–M–Γ (`phonon_bands.csv`, docs/model.md
/// §5.5): one line per branch (ascending ω), thin lines at the corners X and M.
pub(super) fn bands(inp: &Inputs, name: &str, layout: Layout) -> Result<Planned> {
    let (t, idx) = match inp.phonon_bands.need(&["layout", "path", "corner", "branch", "omega"]) {
        Ok(v) => v,
        Err(needs) => return Ok(Planned::skip(name, needs)),
    };
    let mut branches: BTreeMap<u32, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    let mut corners: Vec<(String, f64)> = Vec::new();
    for row in t.rows() {
        if t.layout(row, idx[0])? != layout {
            continue;
        }
        let (path, corner, branch, omega) = (t.num(row, idx[1])?, t.field(row, idx[2]), t.int(row, idx[3])?, t.num(row, idx[4])?);
        let line = branches.entry(branch).or_default();
        line.0.push(path);
        line.1.push(omega);
        if branch == 0 && (corner == "X" || corner == "M") {
            corners.push((corner.to_string(), path));
        }
    }
    let top = branches.values().flat_map(|b| b.1.iter().copied()).filter(|w| w.is_finite()).fold(0.0, f64::max);
    // Under the screw symmetry q is the twisted Bloch vector (docs/model.md §5.5).
    let title = match layout {
        Layout::Pristine => format!("Phonon bands — {}, relaxed T = 0 state, 2 × 2 cell", describe(layout)),
        _ => format!("Phonon bands — {}, T = 0; heights at q + (π/2, π/2)", describe(layout)),
    };
    let mut fig = Figure::new(name, title, notation::BAND_PATH, notation::OMEGA);
    for (branch, (x, y)) in branches {
        fig.series.push(Series::line("", x, y).with_key(SeriesKey::new(&format!("branch_{}", branch + 1)).layout(layout)));
    }
    for (corner, x) in corners {
        fig.series.push(Series::reference("", vec![x, x], vec![0.0, top], &format!("corner_{corner}")));
    }
    Ok(Planned::plot(fig, format!("rows with layout={} in phonon_bands.csv", layout.name())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bragg_bins_of_the_ci_sizes() {
        // L_N = 8: |n| = 2√2 ≈ 2.83 → bin 3; L_N = 12: 3√2 ≈ 4.24 → bin 4 (where the CI study's
        // spectra peak at 29× the harmonic value); L_N = 160: 40√2 ≈ 56.6 → bin 57.
        assert_eq!([bragg_bin(8), bragg_bin(12), bragg_bin(160)], [3, 4, 57]);
    }
}

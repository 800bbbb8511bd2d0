//! Oracles of the spin reduction on hand-built sheets (docs/model.md §4): perfect checkerboards on
//! tilted, undulating sheets, and random spin fields.

use super::{EnergySource, FrameSeries, FrameView};
use pucker::geometry::{PeriodicBox, Vec3};
use pucker::init::Rng;
use pucker::lattice::{Lattice, Layout, ModelParams};
use std::f64::consts::TAU;

const LAYOUTS: [Layout; 2] = [Layout::Positive, Layout::Negative];

/// A sheet `z = f(x, y)` with `f = B (cos(2π x/L) + sin(2π y/L) + ½ cos(2π (x + y)/L))` on the grid
/// of an `L × L` box, every node jittered in plane by up to ±`jitter`, and every spin site moved
/// by `pucker(site) · 0.3` along the surface's unit normal `(−f_x, −f_y, 1)/√(1 + |∇f|²)`.
fn sheet(lat: &Lattice, amplitude: f64, jitter: f64, rng: &mut Rng, pucker: impl Fn(usize, i8) -> f64) -> (Vec<Vec3>, PeriodicBox) {
    let l = lat.n_side() as f64;
    let k = TAU / l;
    let f = |x: f64, y: f64| amplitude * ((k * x).cos() + (k * y).sin() + 0.5 * (k * (x + y)).cos());
    let grad = |x: f64, y: f64| {
        let s = -0.5 * amplitude * k * (k * (x + y)).sin();
        [-amplitude * k * (k * x).sin() + s, amplitude * k * (k * y).cos() + s]
    };
    let mut pos: Vec<Vec3> = lat
        .reference_positions()
        .into_iter()
        .map(|r| {
            let (x, y) = (r[0] + jitter * (2.0 * rng.uniform() - 1.0), r[1] + jitter * (2.0 * rng.uniform() - 1.0));
            [x, y, f(x, y)]
        })
        .collect();
    for (index, site) in lat.spin_sites.iter().enumerate() {
        let r = &mut pos[site.node as usize];
        let g = grad(r[0], r[1]);
        let norm = (1.0 + g[0] * g[0] + g[1] * g[1]).sqrt();
        let d = 0.3 * pucker(index, site.stagger);
        *r = [r[0] - d * g[0] / norm, r[1] - d * g[1] / norm, r[2] + d / norm];
    }
    (pos, PeriodicBox::new(l, l))
}

fn reduce(lat: &Lattice, frames: &[(Vec<Vec3>, PeriodicBox)]) -> super::FramesTable {
    let mut series = FrameSeries::new(lat.clone(), EnergySource::Recomputed);
    for (step, (pos, cell)) in frames.iter().enumerate() {
        let view = FrameView { step: step as u64, time: None, cell, positions: pos, logged_energy: None };
        series.feed(&view).expect("valid frame");
    }
    series.finish()
}

#[test]
fn checkerboards_on_tilted_undulating_sheets_have_unit_staggered_magnetization() {
    let mut rng = Rng::new(5);
    for layout in LAYOUTS {
        let lat = Lattice::new(ModelParams::paper(24, layout)).expect("valid");
        // Amplitude 2.5 on L = 24: local tilts up to ≈ 45°, height range ≈ 9 a0 ≫ the 0.3 pucker.
        let frames: Vec<_> = [(0.0, 0.0, 1.0), (2.5, 0.05, 1.0), (2.5, 0.05, -1.0)]
            .into_iter()
            .map(|(amplitude, jitter, sign)| sheet(&lat, amplitude, jitter, &mut rng, |_, st| sign * f64::from(st)))
            .collect();
        let t = reduce(&lat, &frames);
        // Every spin must come out right: exact.
        assert_eq!(t.m_st, vec![1.0, 1.0, -1.0], "{layout}");
        assert_eq!(t.abs_m_st, vec![1.0; 3]);
        assert_eq!(t.m_uniform, vec![0.0; 3]);
        assert_eq!(t.ties, vec![0; 3]);
        // The buckling amplitude is the pucker displacement up to the surface's curvature:
        // |∇²f|·d²/4 ≤ 0.2 for d ≤ √2 here; exact on the flat sheet.
        assert!((t.h0[0] - 0.3).abs() < 1e-12, "{}", t.h0[0]);
        assert!((t.h0[1] - 0.3).abs() < 0.1, "{}", t.h0[1]);
    }
}

#[test]
fn random_spin_fields_have_staggered_magnetization_of_order_one_over_root_n() {
    // Independent ±1 spins: N_I·m_st² has mean exactly 1 and variance 2 − 2/N_I, and
    // √N_I·|m_st| has mean → √(2/π) and variance → 1 − 2/π.
    const FRAMES: usize = 400;
    let mut rng = Rng::new(2024);
    for layout in LAYOUTS {
        let lat = Lattice::new(ModelParams::paper(24, layout)).expect("valid");
        let n_i = lat.spin_sites.len() as f64;
        let mut frames = Vec::with_capacity(FRAMES);
        let mut planted = Vec::with_capacity(FRAMES);
        for _ in 0..FRAMES {
            let signs: Vec<f64> = (0..lat.spin_sites.len()).map(|_| if rng.next_u64() & 1 == 0 { 1.0 } else { -1.0 }).collect();
            planted.push(lat.spin_sites.iter().zip(&signs).map(|(s, v)| v * f64::from(s.stagger)).sum::<f64>() / n_i);
            frames.push(sheet(&lat, 0.0, 0.0, &mut rng, |index, _| signs[index]));
        }
        let t = reduce(&lat, &frames);
        // The planted field is recovered spin for spin: m_st is an exact multiple of 1/N_I.
        assert_eq!(t.m_st, planted, "{layout}");
        let m2: f64 = t.m_st.iter().map(|m| n_i * m * m).sum::<f64>() / FRAMES as f64;
        let sigma = ((2.0 - 2.0 / n_i) / FRAMES as f64).sqrt();
        assert!((m2 - 1.0).abs() < 4.0 * sigma, "{layout}: <m²>·N_I = {m2}, σ = {sigma}");
        let m1: f64 = t.abs_m_st.iter().map(|m| n_i.sqrt() * m).sum::<f64>() / FRAMES as f64;
        let sigma1 = ((1.0 - 2.0 / std::f64::consts::PI) / FRAMES as f64).sqrt();
        // 4σ plus the O(1/N_I) lattice correction of the mean.
        assert!((m1 - (2.0 / std::f64::consts::PI).sqrt()).abs() < 4.0 * sigma1 + 1.0 / n_i, "{layout}: {m1}");
    }
}

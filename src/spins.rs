//! Local-frame spin assignment and staggered magnetization (MODEL.md §4).
//!
//! A spin is the sign of the site's displacement from the plane of its four reference neighbours:
//! `s = sign((r_site − c)·n̂)` with `c` their centroid and `n̂ ∝ (r_p0 − r_p1) × (r_q0 − r_q1)` the
//! lattice-oriented normal of the quadrilateral they span (see [`SpinSite`]), all separations by
//! minimum image. The staggered magnetization per spin is `m_st = (1/N_I) Σ s_ab (−1)^(a+b)`.
//! A displacement of exactly zero is a tie: its spin is 0 and it is counted.

use crate::geometry::{PeriodicBox, Vec3, cross, dot, norm, scale, sub};
use crate::lattice::{Lattice, SpinSite};
use rayon::prelude::*;

/// Name and version of the spin rule, recorded in every result.
pub const SPIN_RULE: &str = "local-plane-4/1";

/// Spins of one frame, summarised.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpinSummary {
    /// Staggered magnetization per spin `m_st`.
    pub staggered_magnetization: f64,
    /// Uniform magnetization per spin `(1/N_I) Σ s_ab`.
    pub magnetization: f64,
    /// Sites whose displacement from the local plane is exactly zero (spin 0).
    pub ties: usize,
    /// Buckling amplitude `h0`: mean `|(r_site − c)·n̂|` over the spin sites (a0).
    pub mean_abs_displacement: f64,
}

/// Signed displacement `(r_site − c)·n̂` of one spin site from its local plane (a0).
#[inline]
pub fn local_displacement(site: &SpinSite, positions: &[Vec3], cell: &PeriodicBox) -> f64 {
    let r0 = positions[site.node as usize];
    let d = site.neighbours.map(|nb| cell.separation(r0, positions[nb as usize]));
    // Site relative to the centroid: −(d0 + d1 + d2 + d3)/4.
    let centroid = scale(0.25, [
        d[0][0] + d[1][0] + d[2][0] + d[3][0],
        d[0][1] + d[1][1] + d[2][1] + d[3][1],
        d[0][2] + d[1][2] + d[2][2] + d[3][2],
    ]);
    let n = cross(sub(d[0], d[1]), sub(d[2], d[3]));
    let len = norm(n);
    if len == 0.0 {
        return 0.0;
    }
    -dot(centroid, n) / len
}

/// Sites per block of the parallel spin pass; fixed, so the sums do not depend on the thread count.
const BLOCK: usize = 2048;

/// Assign every spin of one frame into `spins` (length `N_I`, values −1, 0, +1) and summarise them.
/// Large sheets are split into fixed blocks done in parallel; integer counts are exact and the
/// amplitude is summed block by block in order, so the result does not depend on the thread count.
pub fn assign_spins(lattice: &Lattice, positions: &[Vec3], cell: &PeriodicBox, spins: &mut [i8]) -> SpinSummary {
    let sites = &lattice.spin_sites;
    debug_assert_eq!(spins.len(), sites.len());
    let block = |(sites, spins): (&[SpinSite], &mut [i8])| {
        let (mut stag, mut uniform, mut ties, mut amplitude) = (0i64, 0i64, 0usize, 0.0);
        for (site, s) in sites.iter().zip(spins.iter_mut()) {
            let h = local_displacement(site, positions, cell);
            *s = if h > 0.0 { 1 } else if h < 0.0 { -1 } else { 0 };
            ties += usize::from(*s == 0);
            stag += i64::from(*s) * i64::from(site.stagger);
            uniform += i64::from(*s);
            amplitude += h.abs();
        }
        (stag, uniform, ties, amplitude)
    };
    let partials: Vec<(i64, i64, usize, f64)> = if sites.len() > BLOCK {
        sites.par_chunks(BLOCK).zip(spins.par_chunks_mut(BLOCK)).map(block).collect()
    } else {
        vec![block((sites, spins))]
    };
    let (stag, uniform, ties, amplitude) =
        partials.iter().fold((0, 0, 0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1, a.2 + p.2, a.3 + p.3));
    let n = sites.len() as f64;
    SpinSummary {
        staggered_magnetization: stag as f64 / n,
        magnetization: uniform as f64 / n,
        ties,
        mean_abs_displacement: amplitude / n,
    }
}

/// Staggered magnetization `m_st = (1/N_I) Σ s_ab (−1)^(a+b)` of a spin field in site order.
pub fn staggered_magnetization(lattice: &Lattice, spins: &[i8]) -> f64 {
    let sum: i64 = lattice.spin_sites.iter().zip(spins).map(|(s, &v)| i64::from(v) * i64::from(s.stagger)).sum();
    sum as f64 / lattice.spin_sites.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::{Layout, ModelParams};

    /// Spin sites displaced by `±h` (pattern given per site) along z on top of a long-wavelength
    /// undulation of amplitude `big` that tilts the sheet locally by up to `2π·big/L_N`.
    fn sheet(lat: &Lattice, pattern: impl Fn(&SpinSite) -> f64, big: f64) -> (Vec<Vec3>, PeriodicBox) {
        let l = lat.n_side() as f64;
        let q = std::f64::consts::TAU / l;
        let mut pos = lat.reference_positions();
        for r in &mut pos {
            r[2] = big * ((q * r[0]).cos() + (q * r[1]).sin());
        }
        for site in &lat.spin_sites {
            pos[site.node as usize][2] += 0.3 * pattern(site);
        }
        (pos, PeriodicBox::new(l, l))
    }

    #[test]
    fn checkerboard_gives_unit_staggered_magnetization() {
        for layout in [Layout::Positive, Layout::Negative] {
            for big in [0.0, 2.0] {
                let lat = Lattice::new(ModelParams::paper(24, layout)).expect("valid");
                let (pos, cell) = sheet(&lat, |s| f64::from(s.stagger), big);
                let mut spins = vec![0; lat.spin_sites.len()];
                let sum = assign_spins(&lat, &pos, &cell, &mut spins);
                assert_eq!(sum.staggered_magnetization, 1.0, "{layout}, undulation {big}");
                assert_eq!(sum.ties, 0);
                assert_eq!(staggered_magnetization(&lat, &spins), 1.0);
                // Flip every spin: m_st = −1.
                let (pos, _) = sheet(&lat, |s| -f64::from(s.stagger), big);
                assert_eq!(assign_spins(&lat, &pos, &cell, &mut spins).staggered_magnetization, -1.0);
            }
        }
    }

    #[test]
    fn uniform_state_has_zero_staggered_magnetization() {
        for layout in [Layout::Positive, Layout::Negative] {
            let lat = Lattice::new(ModelParams::paper(12, layout)).expect("valid");
            let (pos, cell) = sheet(&lat, |_| 1.0, 1.0);
            let mut spins = vec![0; lat.spin_sites.len()];
            let sum = assign_spins(&lat, &pos, &cell, &mut spins);
            assert_eq!(sum.staggered_magnetization, 0.0);
            assert_eq!(sum.magnetization, 1.0);
        }
    }

    #[test]
    fn flat_sheet_is_all_ties() {
        let lat = Lattice::new(ModelParams::paper(8, Layout::Positive)).expect("valid");
        let pos = lat.reference_positions();
        let mut spins = vec![9; lat.spin_sites.len()];
        let sum = assign_spins(&lat, &pos, &PeriodicBox::new(8.0, 8.0), &mut spins);
        assert_eq!(sum.ties, 16);
        assert!(spins.iter().all(|&s| s == 0));
    }

    #[test]
    fn displacement_is_measured_from_the_local_plane() {
        // A site raised by 0.3 on a uniformly flat sheet: displacement exactly 0.3 along +n̂ = +z,
        // even when the whole sheet is lifted by 5.
        let lat = Lattice::new(ModelParams::paper(8, Layout::Negative)).expect("valid");
        let mut pos: Vec<Vec3> = lat.reference_positions().into_iter().map(|r| [r[0], r[1], 5.0]).collect();
        let site = lat.spin_sites[5];
        pos[site.node as usize][2] += 0.3;
        let h = local_displacement(&site, &pos, &PeriodicBox::new(8.0, 8.0));
        assert!((h - 0.3).abs() < 1e-12, "{h}");
    }
}

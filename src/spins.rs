//! Local-frame spin assignment and staggered magnetization (docs/model.md §4).
//!
//! A spin is the sign of the site's displacement from the plane of its four reference neighbours:
//! `s = sign((r_site − c)·n̂)` with `c` their centroid and `n̂ ∝ (r_p0 − r_p1) × (r_q0 − r_q1)` the
//! lattice-oriented normal of the quadrilateral they span (see [`SpinSite`]), all separations by
//! minimum image. The staggered magnetization per spin is `m_st = (1/N_I) Σ s_ab (−1)^(a+b)`.
//! A displacement of exactly zero is a tie: its spin is 0 and it is counted.

use crate::geometry::{PeriodicBox, Vec3, add, cross, dot, norm, scale, sub};
use crate::simd::{Isa, MinImage};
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
///
/// The definition, one site at a time; [`assign_spins`] computes the same numbers, bit for bit,
/// with the sites in vector lanes.
pub fn local_displacement(site: &SpinSite, positions: &[Vec3], cell: &PeriodicBox) -> f64 {
    let image = MinImage::new(cell);
    let r0 = positions[site.node as usize];
    let [p0, p1, q0, q1] = site.neighbours.map(|nb| image.sep(r0, positions[nb as usize]));
    plane_displacement(p0, p1, q0, q1)
}

/// `(r_site − c)·n̂` from the minimum-image separations `d_k = r_k − r_site` of the four
/// reference neighbours `[p0, p1, q0, q1]`: the site relative to the centroid is
/// `−(d0 + d1 + d2 + d3)/4` and `n ∝ (d0 − d1) × (d2 − d3)`; 0 when the neighbours are degenerate
/// (`n = 0`).
#[inline(always)]
fn plane_displacement(d0: Vec3, d1: Vec3, d2: Vec3, d3: Vec3) -> f64 {
    let centroid = scale(0.25, add(add(add(d0, d1), d2), d3));
    let n = cross(sub(d0, d1), sub(d2, d3));
    let len = norm(n);
    if len == 0.0 { 0.0 } else { -dot(centroid, n) / len }
}

/// Sites per block of the spin pass; fixed, so the sums do not depend on the thread count.
const BLOCK: usize = 2048;

/// Sites from which the blocks are done in parallel (L_N ≥ 256). A smaller sheet is faster on the
/// calling thread: its pass takes ~0.1 ms, and handing the frame to another core costs about as
/// much again in cache transfers (measured in `pucker-analyze reduce` at L_N = 192).
const PARALLEL_SITES: usize = 8 * BLOCK;

/// Sites per lane group of the vector pass (fixed, whatever the instruction set).
const LANES: usize = 8;

/// Lane groups per chunk: a chunk's separations (24 KiB) stay in L1.
const GROUPS: usize = 32;

/// Separations `r_k − r_site` (before the minimum image) of a group's sites to their reference
/// neighbours: `[3k + c][lane]` is component c for neighbour k.
type Group = [[f64; LANES]; 12];

/// Gather the separations of `sites` into groups of [`LANES`]; lanes past the last site are
/// zero (and ignored by the caller).
fn gather(sites: &[SpinSite], positions: &[Vec3], groups: &mut [Group]) {
    for (group, sites) in groups.iter_mut().zip(sites.chunks(LANES)) {
        if sites.len() < LANES {
            *group = [[0.0; LANES]; 12];
        }
        for (lane, site) in sites.iter().enumerate() {
            let r0 = positions[site.node as usize];
            for (k, &nb) in site.neighbours.iter().enumerate() {
                let d = sub(positions[nb as usize], r0);
                for (c, dc) in d.into_iter().enumerate() {
                    group[3 * k + c][lane] = dc;
                }
            }
        }
    }
}

/// Displacements of every lane of `groups` from its local plane.
#[inline(always)]
fn displacements(image: MinImage<f64>, groups: &[Group], h: &mut [[f64; LANES]]) {
    for (g, h) in groups.iter().zip(h.iter_mut()) {
        for (lane, h) in h.iter_mut().enumerate() {
            let d = |k: usize| image.image([g[3 * k][lane], g[3 * k + 1][lane], g[3 * k + 2][lane]]);
            *h = plane_displacement(d(0), d(1), d(2), d(3));
        }
    }
}

/// Copies of [`displacements`] compiled for each instruction set.
mod compiled {
    use super::*;

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    pub(super) fn displacements_avx512(image: MinImage<f64>, groups: &[Group], h: &mut [[f64; LANES]]) {
        displacements(image, groups, h)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    pub(super) fn displacements_avx2(image: MinImage<f64>, groups: &[Group], h: &mut [[f64; LANES]]) {
        displacements(image, groups, h)
    }
}

impl Isa {
    fn displacements(self, image: MinImage<f64>, groups: &[Group], h: &mut [[f64; LANES]]) {
        match self {
            // SAFETY: these variants are only constructed by `Isa::detect`, after
            // `is_x86_feature_detected!` confirmed the instruction set on this CPU.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { compiled::displacements_avx512(image, groups, h) },
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { compiled::displacements_avx2(image, groups, h) },
            Isa::Portable => displacements(image, groups, h),
        }
    }
}

/// Assign every spin of one frame into `spins` (length `N_I`, values −1, 0, +1) and summarise them.
///
/// Sites are taken in chunks: their neighbour separations are gathered into planes and the
/// displacements computed in vector lanes ([`local_displacement`]'s arithmetic). Sites are summed
/// in fixed blocks, done in parallel on large sheets; integer counts are exact and the amplitude
/// is summed site by site in order within a block and then block by block, so the result does
/// not depend on the thread count or the instruction set.
pub fn assign_spins(lattice: &Lattice, positions: &[Vec3], cell: &PeriodicBox, spins: &mut [i8]) -> SpinSummary {
    let sites = &lattice.spin_sites;
    debug_assert_eq!(spins.len(), sites.len());
    let (isa, image) = (Isa::detect(), MinImage::new(cell));
    let block = |(sites, spins): (&[SpinSite], &mut [i8])| {
        let (mut stag, mut uniform, mut ties, mut amplitude) = (0i64, 0i64, 0usize, 0.0);
        let mut groups = [[[0.0; LANES]; 12]; GROUPS];
        let mut h = [[0.0; LANES]; GROUPS];
        for (sites, spins) in sites.chunks(GROUPS * LANES).zip(spins.chunks_mut(GROUPS * LANES)) {
            let used = sites.len().div_ceil(LANES);
            gather(sites, positions, &mut groups[..used]);
            isa.displacements(image, &groups[..used], &mut h[..used]);
            for ((s, &h), site) in spins.iter_mut().zip(h.as_flattened()).zip(sites) {
                *s = i8::from(h > 0.0) - i8::from(h < 0.0);
                ties += usize::from(*s == 0);
                stag += i64::from(*s) * i64::from(site.stagger);
                uniform += i64::from(*s);
                amplitude += h.abs();
            }
        }
        (stag, uniform, ties, amplitude)
    };
    let partials: Vec<(i64, i64, usize, f64)> = if sites.len() >= PARALLEL_SITES {
        sites.par_chunks(BLOCK).zip(spins.par_chunks_mut(BLOCK)).map(block).collect()
    } else {
        sites.chunks(BLOCK).zip(spins.chunks_mut(BLOCK)).map(block).collect()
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

    /// A jittered, buckled sheet shifted by half a box (so neighbours straddle the boundary).
    fn rough_sheet(lat: &Lattice, seed: u64) -> (Vec<Vec3>, PeriodicBox) {
        let mut rng = crate::init::Rng::new(seed);
        let l = lat.n_side() as f64;
        let pos = lat
            .reference_positions()
            .into_iter()
            .map(|r| [r[0] + 0.5 * l + 0.1 * rng.normal(), r[1] - 0.5 * l + 0.1 * rng.normal(), 0.3 * rng.normal()])
            .collect();
        (pos, PeriodicBox::new(l * 1.01, l * 0.99))
    }

    #[test]
    fn vector_pass_equals_the_site_by_site_definition() {
        // 4 sites (part of one lane group), 36 (four groups and a part), 1156 (several chunks, a
        // partial group), 16384 (the parallel path); both layouts.
        for l in [4, 12, 68, 256] {
            for layout in [Layout::Positive, Layout::Negative] {
                let lat = Lattice::new(ModelParams::paper(l, layout)).expect("valid");
                let (pos, cell) = rough_sheet(&lat, l as u64);
                let mut spins = vec![9; lat.spin_sites.len()];
                let sum = assign_spins(&lat, &pos, &cell, &mut spins);
                let h: Vec<f64> = lat.spin_sites.iter().map(|s| local_displacement(s, &pos, &cell)).collect();
                let expected: Vec<i8> = h.iter().map(|&h| if h > 0.0 { 1 } else if h < 0.0 { -1 } else { 0 }).collect();
                assert_eq!(spins, expected, "L_N = {l}, {layout}");
                // The amplitude summed in the documented order: in order within blocks, then blocks.
                let amplitude = h.chunks(BLOCK).map(|b| b.iter().fold(0.0, |a, h| a + h.abs())).fold(0.0, |a, b| a + b);
                assert_eq!(sum.mean_abs_displacement, amplitude / h.len() as f64, "L_N = {l}, {layout}");
                assert_eq!(sum.staggered_magnetization, staggered_magnetization(&lat, &spins));
            }
        }
    }

    #[test]
    fn every_instruction_set_computes_the_same_displacements() {
        let lat = Lattice::new(ModelParams::paper(40, Layout::Negative)).expect("valid");
        let (pos, cell) = rough_sheet(&lat, 5);
        let sites = &lat.spin_sites[..GROUPS * LANES - 3];
        let mut groups = [[[0.0; LANES]; 12]; GROUPS];
        gather(sites, &pos, &mut groups);
        let (mut portable, mut detected) = ([[0.0; LANES]; GROUPS], [[0.0; LANES]; GROUPS]);
        Isa::Portable.displacements(MinImage::new(&cell), &groups, &mut portable);
        Isa::detect().displacements(MinImage::new(&cell), &groups, &mut detected);
        assert_eq!(portable, detected);
        assert!(portable.as_flattened()[..sites.len()].iter().all(|h| h.abs() > 0.0));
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

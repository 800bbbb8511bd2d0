//! The 2D Ising sampler of `src/ising.rs` against exact results, and the statistics chain of
//! `pucker_analyze::stats` recovering the 2D Ising exponents from it.

use pucker_validation::ising;

use ising::{
    Ising, Schedule, critical_temperature, onsager_energy_per_spin, staggered,
    staggered_magnetization,
};
use pucker_analyze::stats::{
    Averages, Estimate, JackknifeEstimate, MultiHistogram, Run, Sample, StatsError, crossings,
    find_peak, fit_power_law, fit_tc_scaling, integrated_autocorrelation, jackknife_vec,
    merge_groups, nu_from_hyperscaling, single_histogram, split_into_blocks, steepest_crossing,
};

/// Frames of an `l × l` lattice at temperature `t` as `(E, m)` samples, m per spin, measured as the
/// staggered magnetization of the antiferromagnetic image (the toolkit's order parameter).
fn samples(l: usize, t: f64, schedule: Schedule, seed: u64) -> Vec<Sample> {
    let mut out = Vec::with_capacity(schedule.frames);
    Ising::new(l, seed).run(t, schedule, |s| {
        out.push(Sample {
            energy: s.measure().energy as f64,
            m: staggered_magnetization(&staggered(s.spins(), l), l),
        })
    });
    out
}

/// Jackknife over `n_blocks` blocks of ⟨E⟩, ⟨m²⟩, ⟨|m|⟩ of one run; checks the blocks are longer than
/// 10 τ_int of E and |m| (so the block means are independent).
fn block_averages(frames: &[Sample], n_blocks: usize) -> Vec<JackknifeEstimate> {
    for series in [
        frames.iter().map(|s| s.energy).collect::<Vec<_>>(),
        frames.iter().map(|s| s.m.abs()).collect(),
    ] {
        let tau = integrated_autocorrelation(&series).unwrap();
        assert!(
            tau.window_converged && tau.max_blocks() >= n_blocks,
            "τ_int = {} too long for {n_blocks} blocks",
            tau.tau_int
        );
    }
    let blocks: Vec<&[Sample]> = frames
        .chunks(frames.len() / n_blocks)
        .take(n_blocks)
        .collect();
    jackknife_vec(&blocks, |g: &[&[Sample]]| {
        let a = Averages::of_groups(g)?;
        Ok::<_, StatsError>(vec![a.energy, a.m2, a.abs_m])
    })
    .unwrap()
}

/// Exact ⟨E⟩, ⟨m²⟩, ⟨|m|⟩ of the 4 × 4 periodic lattice by enumerating its 2^16 states; spins from the
/// bits of the state, energy counted independently of the sampler (bit tricks on rows and columns).
fn exact_l4(t: f64) -> [f64; 3] {
    let (mut z, mut e1, mut m2, mut m1) = (0.0, 0.0, 0.0, 0.0);
    for state in 0u32..1 << 16 {
        let spin = |a: u32, b: u32| {
            if state >> ((a % 4) + 4 * (b % 4)) & 1 == 1 {
                1i32
            } else {
                -1
            }
        };
        let mut e = 0;
        let mut m = 0;
        for b in 0..4 {
            for a in 0..4 {
                e -= spin(a, b) * (spin(a + 1, b) + spin(a, b + 1));
                m += spin(a, b);
            }
        }
        let w = (-(e as f64 + 32.0) / t).exp(); // shifted by the ground-state energy −32
        let m = m as f64 / 16.0;
        z += w;
        e1 += w * e as f64;
        m2 += w * m * m;
        m1 += w * m.abs();
    }
    [e1 / z, m2 / z, m1 / z]
}

#[test]
fn l4_matches_exact_enumeration() {
    // 40 000 frames (one Wolff sweep and one Metropolis sweep each), 50 blocks of 800 frames ≥ 10 τ:
    // each average within 4 jackknife σ of the exact value (a 4σ miss has probability 6e-5 per check).
    let schedule = Schedule {
        equilibration: 1000,
        frames: 40_000,
        sweeps_per_frame: 1.0,
        metropolis_per_frame: 1,
    };
    for (t, seed) in [(2.0, 1), (3.0, 2)] {
        let exact = exact_l4(t);
        let est = block_averages(&samples(4, t, schedule, seed), 50);
        for (name, e, x) in [
            ("⟨E⟩", est[0], exact[0]),
            ("⟨m²⟩", est[1], exact[1]),
            ("⟨|m|⟩", est[2], exact[2]),
        ] {
            assert!(
                (e.value - x).abs() < 4.0 * e.error,
                "T = {t}: {name} = {} ± {} vs exact {x}",
                e.value,
                e.error
            );
        }
    }
}

#[test]
fn l32_energy_matches_onsager_far_below_tc() {
    // T = 1.5 ≈ 0.66 T_c: the correlation length is below one spacing, so finite-size corrections at
    // L = 32 are ~e^{−32/ξ}, far below the statistical error. Metropolis sweeps decorrelate the energy
    // (a Wolff cluster is nearly the whole lattice here). Tolerance: 4 jackknife σ.
    let l = 32;
    let schedule = Schedule {
        equilibration: 1000,
        frames: 6000,
        sweeps_per_frame: 1.0,
        metropolis_per_frame: 1,
    };
    let est = block_averages(&samples(l, 1.5, schedule, 3), 30);
    let u = est[0].value / (l * l) as f64;
    let err = est[0].error / (l * l) as f64;
    let exact = onsager_energy_per_spin(1.5);
    assert!(
        (u - exact).abs() < 4.0 * err,
        "u = {u} ± {err} vs Onsager {exact}"
    );
    // Onsager's formula itself: u → −√2 at T_c (K(k) diverges as k → 1 but is multiplied by zero;
    // 1e-6 above T_c the remainder is O(ΔT ln ΔT) < 1e-4), and u = −2 + 8e^{−8/T} + … at low T.
    assert!((onsager_energy_per_spin(critical_temperature() + 1e-6) + 2f64.sqrt()).abs() < 1e-4);
    assert!((onsager_energy_per_spin(0.5) - (-2.0 + 8.0 * (-16.0f64).exp())).abs() < 1e-9);
}

#[test]
fn staggered_image_of_a_ferromagnet_is_a_checkerboard() {
    // The all-up state maps to the perfect checkerboard: |m_st| = 1 with alternating signs.
    let l = 4;
    let up = Ising::new(l, 0);
    let image = staggered(up.spins(), l);
    assert_eq!(&image[..5], &[1, -1, 1, -1, -1]);
    assert_eq!(staggered_magnetization(&image, l), 1.0);
    assert_eq!(staggered_magnetization(up.spins(), l), 0.0);
    assert_eq!(staggered(&image, l), up.spins(), "the map is an involution");
    assert_eq!(up.measure().energy, -2 * (l * l) as i64);
}

#[test]
fn single_histogram_reproduces_a_direct_run_at_a_nearby_temperature() {
    // L = 8: frames at T0 = 2.30 reweighted to T = 2.34 against a direct run at 2.34. Both errors are
    // block jackknife errors; the difference must be below 4 √(σ_rw² + σ_direct²).
    let (l, t0, t) = (8, 2.30, 2.34);
    let schedule = Schedule {
        equilibration: 1000,
        frames: 20_000,
        sweeps_per_frame: 1.0,
        metropolis_per_frame: 0,
    };
    let at_t0 = samples(l, t0, schedule, 10);
    let direct = block_averages(&samples(l, t, schedule, 11), 40);
    let blocks: Vec<&[Sample]> = at_t0.chunks(at_t0.len() / 40).collect();
    let rw = jackknife_vec(&blocks, |g: &[&[Sample]]| {
        let pooled: Vec<Sample> = g.iter().flat_map(|b| b.iter().copied()).collect();
        let a = single_histogram(&pooled, 1.0 / t0, 1.0 / t)?.averages;
        Ok::<_, StatsError>(vec![a.energy, a.m2, a.abs_m])
    })
    .unwrap();
    for (r, d) in rw.iter().zip(&direct) {
        let sigma = (r.error.powi(2) + d.error.powi(2)).sqrt();
        assert!(
            (r.value - d.value).abs() < 4.0 * sigma,
            "reweighted {r:?} vs direct {d:?}"
        );
    }
}

/// What one size contributes to finite-size scaling, per jackknife subset.
const PER_SIZE: usize = 5; // T_c(L), χ'_max, ⟨|m|⟩(T_c(L)), C_max, ⟨|m|⟩(T_c)

/// Reweighted peak quantities of one size: `[T_c(L), χ'_max, ⟨|m|⟩(T_c(L)), C_max, ⟨|m|⟩(T_c)]`, with
/// T_c(L) the χ' peak and T_c the exact infinite-lattice value.
fn peak_quantities(
    mh: &MultiHistogram,
    l: usize,
    t_lo: f64,
    t_hi: f64,
) -> Result<Vec<f64>, StatsError> {
    let n = (l * l) as f64;
    let chi = find_peak(
        |t| Ok::<_, StatsError>(mh.at_temperature(t)?.averages.chi_prime(n, t)),
        t_lo,
        t_hi,
        21,
    )?;
    let c = find_peak(
        |t| Ok::<_, StatsError>(mh.at_temperature(t)?.averages.specific_heat(n, t)),
        t_lo,
        t_hi,
        21,
    )?;
    assert!(
        chi.interior && c.interior,
        "L = {l}: a peak sits on the end of [{t_lo}, {t_hi}]"
    );
    let at_peak = mh.at_temperature(chi.x)?;
    let at_tc = mh.at_temperature(critical_temperature())?;
    Ok(vec![
        chi.x,
        chi.value,
        at_peak.averages.abs_m,
        c.value,
        at_tc.averages.abs_m,
    ])
}

/// The temperature grid of size `l`: 8 temperatures from 2.22 to T_c + 2.8/L, which holds the χ' peak
/// (at ≈ T_c + 2.1/L) and the C peak, with spacing shrinking like the energy histograms narrow.
fn grid(l: usize) -> Vec<f64> {
    let (lo, hi) = (2.22, critical_temperature() + 2.8 / l as f64);
    (0..8).map(|k| lo + (hi - lo) * k as f64 / 7.0).collect()
}

#[test]
#[ignore = "validation suite (about a minute in debug): cargo test -p pucker-validation --test ising_mc -- --ignored"]
fn ising_exponents_from_multi_histogram_finite_size_scaling() {
    // Wolff MC at L = 8 … 48 on a temperature grid around T_c; per size, multi-histogram reweighting
    // gives χ'(T), C(T) and U_L(T) as continuous curves; errors by the jackknife over 10 blocks (block j
    // of every run of every size is group j, so the Binder crossings get errors too).
    let sizes = [8usize, 12, 16, 24, 32, 48];
    let schedule = Schedule {
        equilibration: 2000,
        frames: 8000,
        sweeps_per_frame: 1.0,
        metropolis_per_frame: 0,
    };
    let n_blocks = 10;
    let runs: Vec<Vec<Run>> = sizes
        .iter()
        .enumerate()
        .map(|(s, &l)| {
            grid(l)
                .iter()
                .enumerate()
                .map(|(k, &t)| Run {
                    beta: 1.0 / t,
                    samples: samples(l, t, schedule, 1000 + 100 * s as u64 + k as u64),
                })
                .collect()
        })
        .collect();
    let range = |s: usize| {
        let g = grid(sizes[s]);
        (g[0], g[g.len() - 1])
    };
    // Diagnostics on the full data: neighbouring runs overlap and the peaks carry many frames.
    for (s, r) in runs.iter().enumerate() {
        let mh = MultiHistogram::solve(r).unwrap();
        let min_overlap = mh
            .neighbour_overlaps()
            .iter()
            .map(|o| o.overlap)
            .fold(1.0, f64::min);
        let (lo, hi) = range(s);
        let q = peak_quantities(&mh, sizes[s], lo, hi).unwrap();
        let n_eff = mh.at_temperature(q[0]).unwrap().effective_samples;
        eprintln!(
            "L = {:2}: min neighbour overlap {min_overlap:.3}, n_eff at T_c(L) {n_eff:.0}",
            sizes[s]
        );
        assert!(
            min_overlap > 0.03 && n_eff > 1000.0,
            "reweighting unreliable for L = {}",
            sizes[s]
        );
    }
    let blocks: Vec<Vec<Vec<Run>>> = runs
        .iter()
        .map(|r| split_into_blocks(r, n_blocks).unwrap())
        .collect();
    let groups: Vec<Vec<&[Run]>> = (0..n_blocks)
        .map(|j| blocks.iter().map(|b| b[j].as_slice()).collect())
        .collect();
    let pairs = [(2, 4), (3, 5)]; // Binder crossings (16, 32) and (24, 48), searched on the larger size's grid
    let est = jackknife_vec(&groups, |g: &[Vec<&[Run]>]| {
        let mut out = Vec::new();
        let mut mhs = Vec::new();
        for (s, &l) in sizes.iter().enumerate() {
            let runs_s: Vec<&[Run]> = g.iter().map(|gr| gr[s]).collect();
            let mh = MultiHistogram::solve(&merge_groups(&runs_s))?;
            let (lo, hi) = range(s);
            out.extend(peak_quantities(&mh, l, lo, hi)?);
            mhs.push(mh);
        }
        for (a, b) in pairs {
            let u = |mh: &MultiHistogram, t: f64| mh.at_temperature(t).map(|r| r.averages.binder());
            let (lo, hi) = range(b);
            let found = crossings(|t| u(&mhs[a], t), |t| u(&mhs[b], t), lo, hi, 15)?;
            out.push(steepest_crossing(&found, lo, hi)?.x);
        }
        Ok::<_, StatsError>(out)
    })
    .unwrap();
    for (s, l) in sizes.iter().enumerate() {
        let e = &est[s * PER_SIZE..(s + 1) * PER_SIZE];
        eprintln!(
            "L = {l:2}: T_c(L) = {:.4} ± {:.4}, χ'_max = {:.3} ± {:.3}, ⟨|m|⟩ = {:.4} ± {:.4}, C_max = {:.4} ± {:.4}",
            e[0].value,
            e[0].error,
            e[1].value,
            e[1].error,
            e[2].value,
            e[2].error,
            e[3].value,
            e[3].error
        );
    }
    let fit = |q: usize, from: usize| {
        let pick = |f: &dyn Fn(&JackknifeEstimate) -> f64| -> Vec<f64> {
            (from..sizes.len())
                .map(|s| f(&est[s * PER_SIZE + q]))
                .collect()
        };
        let ls: Vec<f64> = sizes[from..].iter().map(|&l| l as f64).collect();
        fit_power_law(&ls, &pick(&|e| e.value), &pick(&|e| e.error)).unwrap()
    };
    for from in 0..3 {
        let (g, b, a, b_tc) = (fit(1, from), fit(2, from), fit(3, from), fit(4, from));
        eprintln!(
            "sizes {:?}: γ/ν = {:.4} ± {:.4} (χ²/dof {:.2}), β/ν = {:.4} ± {:.4} (χ²/dof {:.2}), α/ν = {:.4} ± {:.4}, β/ν at T_c {:.4} ± {:.4} (χ²/dof {:.2})",
            &sizes[from..],
            g.exponent,
            g.exponent_err,
            g.line.chi2 / g.line.dof as f64,
            -b.exponent,
            b.exponent_err,
            b.line.chi2 / b.line.dof as f64,
            a.exponent,
            a.exponent_err,
            -b_tc.exponent,
            b_tc.exponent_err,
            b_tc.line.chi2 / b_tc.line.dof as f64
        );
    }
    let crossing = &est[sizes.len() * PER_SIZE..];
    eprintln!(
        "Binder crossings (16, 32): {:?}\n                 (24, 48): {:?}",
        crossing[0], crossing[1]
    );
    let tc_fit = |from: usize| {
        let ls: Vec<f64> = sizes[from..].iter().map(|&l| l as f64).collect();
        let (tc, err): (Vec<f64>, Vec<f64>) = (from..sizes.len())
            .map(|s| (est[s * PER_SIZE].value, est[s * PER_SIZE].error))
            .unzip();
        fit_tc_scaling(&ls, &tc, &err).unwrap()
    };
    for from in [0, 2] {
        let f = tc_fit(from);
        eprintln!(
            "T_c(L) fit over {:?}: T_c(∞) = {:?}, ν = {:?}, c0 = {:?}, χ²/dof = {:.2}",
            &sizes[from..],
            f.tc_infinity,
            f.nu,
            f.c0,
            f.chi2 / f.dof as f64
        );
    }
    let nu = nu_from_hyperscaling(Estimate {
        value: fit(3, 2).exponent,
        error: fit(3, 2).exponent_err,
    })
    .unwrap();
    eprintln!(
        "ν from hyperscaling with the α/ν of C_max (16–48): {nu:?} (2D Ising: α = 0 is a logarithm)"
    );

    // The assertions use the four largest sizes, as the original study excluded the two smallest.
    let tc = critical_temperature();
    let g = fit(1, 2);
    assert!(
        (g.exponent - 1.75).abs() < 3.0 * g.exponent_err,
        "γ/ν = {} ± {}",
        g.exponent,
        g.exponent_err
    );
    // ⟨|m|⟩ at T_c itself has only small (analytic, ~L^{−7/4}) corrections: 3σ.
    let b_tc = fit(4, 2);
    assert!(
        (-b_tc.exponent - 0.125).abs() < 3.0 * b_tc.exponent_err,
        "β/ν at T_c = {} ± {}",
        -b_tc.exponent,
        b_tc.exponent_err
    );
    // ⟨|m|⟩ at T_c(L), i.e. at L(T_c(L) − T_c)/T_c ≈ 0.9, carries O(1/L) corrections to scaling: the
    // local exponents between successive sizes fall from 0.164 (8→12) to 0.137 (32→48), so 3σ plus a
    // stated systematic allowance of 0.02.
    let b = fit(2, 2);
    assert!(
        (-b.exponent - 0.125).abs() < 3.0 * b.exponent_err + 0.02,
        "β/ν at T_c(L) = {} ± {}",
        -b.exponent,
        b.exponent_err
    );
    for c in crossing {
        assert!(
            (c.value - tc).abs() < 3.0 * c.error,
            "Binder crossing {c:?} vs T_c = {tc}"
        );
    }
    let f = tc_fit(2);
    assert!(
        (f.tc_infinity.value - tc).abs() < 3.0 * f.tc_infinity.error,
        "{f:?}"
    );
    assert!((f.nu.value - 1.0).abs() < 3.0 * f.nu.error, "{f:?}");
}

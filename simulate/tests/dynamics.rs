//! Physics regressions of the integrators, named by physics. Seeds fixed; tolerances by source of error.

use pucker::energy::{Compute, ForceField};
use pucker::geometry::PeriodicBox;
use pucker::init::{INITIAL_JITTER, InitialState, Rng, initial_positions};
use pucker::lattice::{Lattice, Layout, ModelParams};
use pucker::spins::assign_spins;
use pucker_simulate::md::{Ensemble, Integrator, IntegratorSettings, State, maxwell_boltzmann};
use pucker_simulate::relax::{MinimizerSettings, relax};

fn field(n: usize, layout: Layout) -> ForceField {
    ForceField::new(Lattice::new(ModelParams::paper(n, layout)).expect("valid parameters"))
}

fn relaxed(n: usize, layout: Layout, init: InitialState) -> (ForceField, Vec<[f64; 3]>, PeriodicBox, f64) {
    relaxed_with_jitter(n, layout, init, INITIAL_JITTER)
}

fn relaxed_with_jitter(n: usize, layout: Layout, init: InitialState, jitter: f64) -> (ForceField, Vec<[f64; 3]>, PeriodicBox, f64) {
    let mut ff = field(n, layout);
    let mut pos = initial_positions(ff.lattice(), init, jitter, &mut Rng::new(1));
    let mut cell = PeriodicBox::new(n as f64, n as f64);
    let r = relax(&mut ff, &mut pos, &mut cell, &MinimizerSettings::default());
    assert!(r.converged, "{layout} {init:?} L={n}: {r:?}");
    (ff, pos, cell, r.evaluation.energy)
}

#[test]
fn afm_is_the_ground_state_for_both_signs_of_eps() {
    for layout in [Layout::Positive, Layout::Negative] {
        // The FM state is a saddle: with the ±0.02 jitter (or mere rounding at L_N = 24) FIRE leaves it.
        // Its stationary point is found on L_N = 4 without jitter, where the symmetry is exact, and
        // tiled onto larger sheets, where it is checked to be stationary.
        let (_, fm4, fm4_cell, _) = relaxed_with_jitter(4, layout, InitialState::Fm, 0.0);
        for n in [4, 24] {
            let (mut ff, pos, cell, e_afm) = relaxed(n, layout, InitialState::Afm);
            let reps = n / 4;
            let fm: Vec<[f64; 3]> = (0..n * n).map(|node| {
                let (i, j) = (node % n, node / n);
                let r = fm4[(i % 4) + 4 * (j % 4)];
                [r[0] + (i / 4) as f64 * fm4_cell.lx, r[1] + (j / 4) as f64 * fm4_cell.ly, r[2]]
            }).collect();
            let fm_cell = PeriodicBox::new(fm4_cell.lx * reps as f64, fm4_cell.ly * reps as f64);
            let mut forces = vec![[0.0; 3]; fm.len()];
            let ev = ff.evaluate(&fm, &fm_cell, &mut forces);
            let fmax = forces.iter().flatten().fold(0.0f64, |m, f| m.max(f.abs()));
            assert!(fmax < 1e-5, "tiled FM is stationary: max force {fmax}");
            let mut spins = vec![0; ff.lattice().spin_sites.len()];
            assert_eq!(assign_spins(ff.lattice(), &fm, &fm_cell, &mut spins).magnetization.abs(), 1.0);
            let e_fm = ev.energy;
            assert!(e_afm < e_fm, "{layout} L={n}: E_afm {e_afm} E_fm {e_fm}");
            let s = assign_spins(ff.lattice(), &pos, &cell, &mut spins);
            assert_eq!(s.staggered_magnetization.abs(), 1.0, "relaxed AFM stays a perfect checkerboard");
            let per = |e: f64| e / (n * n) as f64;
            eprintln!("{layout} L={n}: E/N afm {:.9} fm {:.9}; relaxed box {:.6}, h0 {:.4}", per(e_afm), per(e_fm), cell.lx, s.mean_abs_displacement);
        }
    }
}

#[test]
fn pristine_sheet_relaxes_to_the_flat_lattice() {
    let (_, pos, cell, e) = relaxed(8, Layout::Pristine, InitialState::Fm);
    // Tolerance: FIRE stops at rms force 1e-6 ⇒ displacements ~1e-6/k scale, energies ~1e-10.
    assert!(e.abs() < 1e-8, "E = {e}");
    assert!((cell.area() / 64.0 - 1.0).abs() < 1e-6, "A0 = {}", cell.area());
    assert!(pos.iter().all(|r| (r[2] - pos[0][2]).abs() < 1e-4));
}

#[test]
fn nve_conserves_energy_and_is_time_reversible() {
    let n = 16;
    let (ff, pos, cell, _) = relaxed(n, Layout::Positive, InitialState::Afm);
    let mut rng = Rng::new(3);
    let v = maxwell_boltzmann(pos.len(), 0.2, &mut rng);
    let mut state = State::new(pos, v, cell, 3);
    let start = state.clone();
    let mut md = Integrator::new(IntegratorSettings::new(Ensemble::Nve, 0.001, 0.2), ff, &state);
    let e0 = md.thermo(&state).conserved;
    let mut worst: f64 = 0.0;
    for _ in 0..100_000 {
        md.step(&mut state);
        worst = worst.max((md.thermo(&state).conserved - e0).abs());
    }
    let kinetic = 1.5 * state.positions.len() as f64 * 0.2;
    // Velocity Verlet: bounded O(dt²) fluctuation, no secular drift; stated bound 1e-4 of K.
    assert!(worst / kinetic < 1e-4, "max |ΔE|/K = {}", worst / kinetic);
    eprintln!("NVE L=16 dt=0.001 1e5 steps: max |ΔE|/|E| = {:e}, /K = {:e}", worst / e0.abs(), worst / kinetic);

    // Reverse: 2000 steps forward, flip velocities, 2000 back.
    let mut state = start;
    let mut md = Integrator::new(IntegratorSettings::new(Ensemble::Nve, 0.001, 0.2), md_field(16), &state);
    let origin = state.positions.clone();
    for _ in 0..2000 {
        md.step(&mut state);
    }
    state.set_velocities(state.velocities().iter().map(|v| v.map(|c| -c)).collect());
    for _ in 0..2000 {
        md.step(&mut state);
    }
    let err = state.positions.iter().zip(&origin).map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0, f64::max)).fold(0.0, f64::max);
    // Rounding only: chaotic amplification over 4000 steps keeps it far below 1e-6.
    assert!(err < 1e-8, "reversibility error {err}");
}

fn md_field(n: usize) -> ForceField {
    field(n, Layout::Positive)
}

#[test]
fn npt_is_time_reversible() {
    let n = 8;
    let (ff, pos, cell, _) = relaxed(n, Layout::Positive, InitialState::Afm);
    let v = maxwell_boltzmann(pos.len(), 0.2, &mut Rng::new(4));
    let mut state = State::new(pos, v, cell, 3);
    let mut md = Integrator::new(IntegratorSettings::new(Ensemble::Npt, 0.002, 0.2), ff, &state);
    for _ in 0..500 {
        md.step(&mut state);
    }
    let mid = state.clone();
    for _ in 0..500 {
        md.step(&mut state);
    }
    let flip = |s: &mut State| {
        s.set_velocities(s.velocities().iter().map(|v| v.map(|c| -c)).collect());
        s.nu = s.nu.map(|c| -c);
        s.thermostat.xi.iter_mut().for_each(|c| *c = -*c);
        s.barostat_chain.xi.iter_mut().for_each(|c| *c = -*c);
    };
    flip(&mut state);
    let mut md = Integrator::new(md.settings, field(n, Layout::Positive), &state);
    for _ in 0..500 {
        md.step(&mut state);
    }
    let err = state.positions.iter().zip(&mid.positions).map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0, f64::max)).fold(0.0, f64::max);
    assert!(err < 1e-8, "reversibility error {err}");
    assert!((state.cell.lx - mid.cell.lx).abs() < 1e-10);
}

/// Mean and naive standard error over blocks of a series.
fn block_mean(x: &[f64], blocks: usize) -> (f64, f64) {
    let m = x.len() / blocks;
    let means: Vec<f64> = (0..blocks).map(|b| x[b * m..(b + 1) * m].iter().sum::<f64>() / m as f64).collect();
    let mean = means.iter().sum::<f64>() / blocks as f64;
    let var = means.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (blocks - 1) as f64;
    (mean, (var / blocks as f64).sqrt())
}

#[test]
fn npt_samples_temperature_zero_pressure_and_equipartition() {
    let n = 12;
    let t = 0.01;
    let ff = field(n, Layout::Pristine);
    let pos = ff.lattice().reference_positions();
    let cell = PeriodicBox::new(n as f64, n as f64);
    let v = maxwell_boltzmann(pos.len(), t, &mut Rng::new(5));
    let mut state = State::new(pos, v, cell, 3);
    let mut md = Integrator::new(IntegratorSettings::new(Ensemble::Npt, 0.005, t), ff, &state);
    let c0 = md.thermo(&state).conserved;
    let (mut temps, mut press, mut upot) = (vec![], vec![], vec![]);
    let mut worst: f64 = 0.0;
    for step in 0..60_000 {
        md.step(&mut state);
        let th = md.thermo(&state);
        worst = worst.max((th.conserved - c0).abs());
        if step >= 10_000 && step % 10 == 0 {
            temps.push(th.kinetic_temperature);
            press.push(0.5 * (th.pressure[0] + th.pressure[1]));
            upot.push(th.potential_energy / (n * n) as f64);
        }
    }
    let (tm, te) = block_mean(&temps, 20);
    let (pm, pe) = block_mean(&press, 20);
    let (um, ue) = block_mean(&upot, 20);
    eprintln!("T_kin {tm} ± {te}; P {pm} ± {pe}; U/N {um} ± {ue} (3T/2 = {}); max |ΔH'| {worst:e}", 1.5 * t);
    // k·σ with k = 4 (block errors over 20 blocks of 2500 steps).
    assert!((tm - t).abs() < 4.0 * te, "kinetic temperature");
    assert!(pm.abs() < 4.0 * pe, "mean in-plane pressure");
    // Equipartition within 2 % (anharmonicity at T = 0.01 is far smaller) and 4σ.
    assert!((um / (1.5 * t) - 1.0).abs() < 0.02 + 4.0 * ue / (1.5 * t), "equipartition");
    // Bounded conserved quantity: at dt = 0.005 (5× the original study's) the largest excursion of H'
    // over 6e4 steps stays below 1 % of the thermal energy N_f T (measured 0.28 %; it scales as dt²).
    assert!(worst < 1e-2 * md.dof() * t, "H' drift {worst}");
}

/// Largest |F32 − F64| component, the rms F64 component, and the energy and largest virial
/// differences per node, of `pos`.
fn f32_against_f64(n: usize, layout: Layout, pos: &[[f64; 3]], cell: &PeriodicBox) -> (f64, f64, f64, f64) {
    let lattice = Lattice::new(ModelParams::paper(n, layout)).expect("valid parameters");
    let mut f64_field = ForceField::new(lattice.clone());
    let mut f32_field = ForceField::with_compute(lattice, Compute::F32);
    let (mut a, mut b) = (vec![[0.0; 3]; pos.len()], vec![[0.0; 3]; pos.len()]);
    let (ea, eb) = (f64_field.evaluate(pos, cell, &mut a), f32_field.evaluate(pos, cell, &mut b));
    let max_diff = a.iter().flatten().zip(b.iter().flatten()).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    let rms = (a.iter().flatten().map(|x| x * x).sum::<f64>() / (3 * pos.len()) as f64).sqrt();
    let nodes = pos.len() as f64;
    let virial = (0..3).fold(0.0f64, |m, c| m.max((ea.virial[c] - eb.virial[c]).abs()));
    (max_diff, rms, (ea.energy - eb.energy).abs() / nodes, virial / nodes)
}

#[test]
fn f32_forces_agree_with_f64_on_relaxed_and_thermal_sheets() {
    // f32 rounds each term to a relative 6e-8: with k = 100 and O(1) separations a force component
    // is off by a few 1e-5 (measured at most 3.3e-5 over these six states), the energy, summed in
    // f64, by about 1e-7 per node and the virial by about 2e-6 per node. Bounds: about 6× those.
    let check = |what: &str, n: usize, layout: Layout, pos: &[[f64; 3]], cell: &PeriodicBox| {
        let (d, rms, de, dw) = f32_against_f64(n, layout, pos, cell);
        eprintln!("{layout} {what}: max |ΔF| {d:.3e} (rms F {rms:.3e}), |ΔE|/N {de:.3e}, |ΔW|/N {dw:.3e}");
        assert!(d < 2e-4 && de < 6e-7 && dw < 1e-5, "{layout} {what}: max |ΔF| {d:.3e}, |ΔE|/N {de:.3e}, |ΔW|/N {dw:.3e}");
    };
    for layout in [Layout::Positive, Layout::Negative, Layout::Pristine] {
        let n = 24;
        let (ff, pos, cell, _) = relaxed(n, layout, InitialState::Afm);
        check("relaxed", n, layout, &pos, &cell);
        // Thermal: 400 NPT steps at T = 0.4, positions unwrapped and shifted by whole boxes (the
        // f32 path takes them relative to their lattice sites by minimum image).
        let settings = IntegratorSettings::new(Ensemble::Npt, 0.002, 0.4);
        let mut state = State::new(pos.clone(), maxwell_boltzmann(pos.len(), 0.4, &mut Rng::new(3)), cell, 3);
        let mut md = Integrator::new(settings, ff, &state);
        for _ in 0..400 {
            md.step(&mut state);
        }
        let shifted: Vec<[f64; 3]> = state.positions.iter().enumerate()
            .map(|(i, r)| [r[0] + (i % 3) as f64 * state.cell.lx, r[1] - (i % 2) as f64 * state.cell.ly, r[2]])
            .collect();
        check("thermal", n, layout, &shifted, &state.cell);
    }
}

#[test]
fn f32_relaxation_reaches_the_f64_ground_state() {
    // FIRE cannot push the rms force below the f32 force noise (about 1e-5 rms, see above), nor
    // the energy change per iteration below the f32 energy noise (about 1e-8 per node): the f32
    // relaxation stops at force tolerance 3e-5 and energy change 1e-7 per node, and both relax
    // in the box L_N × L_N. (With box relaxation, the f32 virial noise, about 1e-3 in
    // all at L_N = 24, keeps FIRE from converging: relaxations stay f64, see docs/accuracy.md. The
    // negative layout in the L_N × L_N box, compressed flat, stalls at rms force 7e-4 in f32.)
    let layout = Layout::Positive;
    let n = 24;
    let cell = PeriodicBox::new(n as f64, n as f64);
    let fixed_box = |compute: Compute| {
        let mut ff = ForceField::with_compute(Lattice::new(ModelParams::paper(n, layout)).expect("valid parameters"), compute);
        let mut pos = initial_positions(ff.lattice(), InitialState::Afm, INITIAL_JITTER, &mut Rng::new(1));
        let mut cell = cell;
        let settings = MinimizerSettings { force_tolerance: 3e-5, energy_tolerance: 1e-7, max_iterations: 20_000, box_relaxation: None, ..MinimizerSettings::default() };
        let r = relax(&mut ff, &mut pos, &mut cell, &settings);
        assert!(r.converged, "{layout} {compute:?}: {r:?}");
        (pos, r.iterations)
    };
    let mut ff64 = field(n, layout);
    let (pos64, _) = fixed_box(Compute::F64);
    let (pos32, iterations) = fixed_box(Compute::F32);
    let nodes = (n * n) as f64;
    // Both states evaluated in f64, per node.
    let (e64, e32) = (ff64.energy(&pos64, &cell) / nodes, ff64.energy(&pos32, &cell) / nodes);
    let dr = pos32.iter().zip(&pos64).map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)).fold(0.0, f64::max);
    eprintln!("{layout}: E/N {e32:.12} (f32 relaxed) vs {e64:.12} (f64), Δ {:.2e}, max |Δr| {dr:.2e}, {iterations} iterations", e32 - e64);
    // At rms force 3e-5 the soft bending modes are still a few 1e-3 from the minimum (either
    // precision: measured ΔE/N ≈ 1e-8, max |Δr| ≈ 3e-3), so the bounds are 5e-8 and 1e-2.
    assert!((e32 - e64).abs() < 5e-8 && dr < 1e-2, "{layout}: ΔE/N {:.2e}, max |Δr| {dr:.2e}", e32 - e64);
    let mut spins = vec![0; ff64.lattice().spin_sites.len()];
    assert_eq!(assign_spins(ff64.lattice(), &pos32, &cell, &mut spins).staggered_magnetization.abs(), 1.0);
}

#[test]
fn npt_trajectory_has_the_same_bits_on_one_two_and_three_threads() {
    // L_N = 64 (4096 nodes): the node passes and the kernel's blocks run in parallel on the rayon
    // pool the integrator steps in. Every block computes and sums the same numbers whichever thread
    // runs it, so positions, velocities, box and chains agree bit for bit.
    let n = 64;
    let lattice = Lattice::new(ModelParams::paper(n, Layout::Positive)).expect("valid parameters");
    let pos = initial_positions(&lattice, InitialState::Afm, INITIAL_JITTER, &mut Rng::new(1));
    let start = State::new(pos.clone(), maxwell_boltzmann(pos.len(), 0.3, &mut Rng::new(2)), PeriodicBox::new(n as f64, n as f64), 3);
    for compute in [Compute::F64, Compute::F32] {
        let trajectory = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
            pool.install(|| {
                let mut state = start.clone();
                let mut md = Integrator::new(IntegratorSettings::new(Ensemble::Npt, 0.002, 0.3), ForceField::with_compute(lattice.clone(), compute), &state);
                for _ in 0..20 {
                    md.step(&mut state);
                }
                let thermo = md.thermo(&state);
                (state, (md.virial(), thermo))
            })
        };
        let (one, e1) = trajectory(1);
        assert!(one.positions != start.positions && one.nu != start.nu, "the state moved");
        for threads in [2, 3] {
            let (other, e) = trajectory(threads);
            assert!(other == one && e == e1, "{compute:?}: {threads} threads differ from 1");
        }
    }
}

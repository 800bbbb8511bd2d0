//! The harmonic reference of the height spectrum (`pucker_analyze::phonons`, docs/model.md §5.5)
//! against molecular dynamics of the full force field at low temperature, through the data path
//! (`HeightSpectrum`, the FFT and radial bins of docs/model.md §5.3) instead of the module's own sums.
//!
//! The thermostatted (Nosé–Hoover) runs are not ergodic at such T: the modes barely exchange energy,
//! and at T = 0.005 one NPT run of 10⁶ steps (L_N = 8, positive) put bins at 0.50–1.24 of the
//! harmonic value, far outside their block errors. So the ensemble is made by the initial
//! conditions: K runs in NVE from the relaxed T = 0 state (at rest in every mode) with
//! Maxwell–Boltzmann velocities at 2T give every normal mode a mean energy T, the canonical one
//! (half of it potential on time average), which a harmonic mode keeps; the mean over runs of the
//! time-averaged `|h(q)|²` is then `k_B T/ω²` up to anharmonic O(T) terms. These are large at
//! fixed box: the thermal excess area puts the sheet under tension, which stiffens the longest
//! waves (at T = 0.005 the pristine bin 1 is 0.78 of harmonic), so T = 0.001, where the ratios are
//! 0.95–1.07 with errors of 2–10 %. Per radial bin (the Bragg bin of the puckered state left out:
//! the data hold the static pattern there) the mean over runs ± its standard error must hold the
//! harmonic value within 4σ plus 2 %.
//!
//! Opt-in (about 30 s in debug, a few in release): `cargo test -p pucker-validation --release --test phonons_md -- --ignored`.

use pucker::energy::ForceField;
use pucker::init::Rng;
use pucker::lattice::{Layout, ModelParams};
use pucker_analyze::observables::{FrameView, HeightSpectrum};
use pucker_analyze::phonons::{Phonons, relaxed_state};
use pucker_simulate::md::{Ensemble, Integrator, IntegratorSettings, State, maxwell_boltzmann};

/// Independent runs per layout.
const RUNS: u64 = 128;
/// Steps per run (dt = 0.002: 10 time units, about one period of the slowest mode).
const STEPS: u64 = 5_000;
const SAMPLE_EVERY: u64 = 10;

fn check(layout: Layout, seed: u64) {
    let (l, t, dt) = (8, 0.001, 0.002);
    let (mut field, positions, cell) = relaxed_state(ModelParams::paper(l, layout)).expect("relaxes");
    let harmonic = Phonons::from_state(&mut field, &positions, &cell).expect("phonons").height_spectrum(l).expect("spectrum").radial(t);
    let lattice = std::sync::Arc::new(field.lattice().clone());
    let mut runs: Vec<Vec<f64>> = Vec::new();
    for run in 0..RUNS {
        let velocities = maxwell_boltzmann(positions.len(), 2.0 * t, &mut Rng::new(seed + run));
        let mut state = State::new(positions.clone(), velocities, cell, 3);
        let mut md = Integrator::new(IntegratorSettings::new(Ensemble::Nve, dt, t), ForceField::new(lattice.clone()), &state);
        let mut spectrum = HeightSpectrum::new(&lattice);
        for step in 0..STEPS {
            md.step(&mut state);
            if step % SAMPLE_EVERY == 0 {
                let view = FrameView { step, time: None, cell: &state.cell, positions: &state.positions, logged_energy: None };
                spectrum.feed(&view).expect("finite frame");
            }
        }
        let radial = spectrum.finish().radial;
        assert_eq!(radial.iter().map(|b| b.bin).collect::<Vec<_>>(), harmonic.iter().map(|b| b.bin).collect::<Vec<_>>());
        runs.push(radial.iter().map(|b| b.power).collect());
    }
    let bragg = (l as f64 * std::f64::consts::SQRT_2 / 4.0).round() as u64;
    let mut failed = Vec::new();
    for (i, h) in harmonic.iter().enumerate() {
        if layout != Layout::Pristine && h.bin == bragg {
            continue;
        }
        let values: Vec<f64> = runs.iter().map(|b| b[i]).collect();
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let sigma = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n * (n - 1.0))).sqrt();
        println!("{layout} bin {}: MD {mean:.4e} ± {sigma:.1e}, harmonic {:.4e}, ratio {:.4}", h.bin, h.power, mean / h.power);
        if (mean - h.power).abs() > 4.0 * sigma + 0.02 * h.power {
            failed.push(format!("{layout} bin {}: MD {mean:e} ± {sigma:e} vs harmonic {:e}", h.bin, h.power));
        }
    }
    assert!(failed.is_empty(), "{failed:#?}");
}

#[test]
#[ignore = "low-T MD validation (a few seconds in release): cargo test -p pucker-validation --release --test phonons_md -- --ignored"]
fn low_temperature_md_follows_the_harmonic_spectrum() {
    check(Layout::Positive, 100);
    check(Layout::Pristine, 1000);
}

//! The whole analysis chain recovers a known universality class (issue 5).
//!
//! A 2D Ising model sampled by our own Wolff Monte Carlo is written as synthetic puckered sheets —
//! flat lattice, spin sites (2a, 2b) raised or lowered by 0.3 a0 so that the sheet's staggered spin is
//! the Ising spin's antiferromagnetic image, the Ising energy logged as the potential energy — and
//! passed through `reduce → summarize → fss`. It must give γ/ν = 7/4, β/ν = 1/8 and a Binder crossing
//! at T_c = 2/ln(1+√2) within the error bars (temperatures here are in Ising units: any consistent unit
//! works). Opt-in: `cargo test --release --test ising_chain -- --ignored` (a few minutes).

#[path = "support/ising.rs"]
mod ising;

use ising::{Ising, Schedule, critical_temperature, staggered};
use pucker_analyze::fss::{FssOptions, fss};
use pucker_analyze::reduce::{EnergyChoice, ReduceOptions, reduce};
use pucker_analyze::summarize::{SummarizeOptions, summarize};
use pucker_schema::{Frame, PositionPrecision, RunInfo, Thermo, TrajectoryWriter};
use std::path::Path;

/// Write one Ising run at temperature `t` as a pucker trajectory of an `L_N = 2L` sheet.
fn write_run(path: &Path, l: usize, t: f64, seed: u64, schedule: Schedule) {
    let n = 2 * l;
    let mut info = RunInfo {
        n_side: n as u32,
        eps: 0.1,
        k: 100.0,
        kappa: 1.0,
        temperature: t,
        seed,
        ensemble: "ising-wolff".into(),
        topology_rule: pucker_schema::TOPOLOGY_RULE.into(),
        tool_name: "ising_chain test".into(),
        ..RunInfo::default()
    };
    info.set_layout(pucker_schema::Layout::Positive);
    let mut w = TrajectoryWriter::create_file(path, &info, &Default::default()).expect("create");
    let mut positions: Vec<f64> = (0..n * n).flat_map(|k| [(k % n) as f64, (k / n) as f64, 0.0]).collect();
    let mut step = 0u64;
    Ising::new(l, seed).run(t, schedule, |s| {
        let sheet = staggered(s.spins(), l);
        for b in 0..l {
            for a in 0..l {
                positions[3 * (2 * a + n * 2 * b) + 2] = 0.3 * f64::from(sheet[a + l * b]);
            }
        }
        let energy = s.measure().energy as f64;
        w.write_thermo(&Thermo { step, potential_energy: energy, area: (n * n) as f64, ..Thermo::default() }).expect("thermo");
        w.write_frame(&Frame::from_positions(step, step as f64, n as f64, n as f64, &positions, PositionPrecision::F32)).expect("frame");
        step += 1;
        if step.is_multiple_of(500) {
            w.flush().expect("flush");
        }
    });
    w.finish_file().expect("finish");
}

fn grid(l: usize) -> Vec<f64> {
    let (lo, hi) = (2.22, critical_temperature() + 2.8 / l as f64);
    (0..8).map(|k| lo + (hi - lo) * k as f64 / 7.0).collect()
}

#[test]
#[ignore = "validation suite (minutes): cargo test --release --test ising_chain -- --ignored"]
fn reduce_summarize_fss_recovers_2d_ising() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sizes = [8usize, 12, 16, 24, 32, 48];
    let schedule = Schedule { equilibration: 2000, frames: 6000, sweeps_per_frame: 1.0, metropolis_per_frame: 0 };
    let traj = dir.path().join("traj");
    std::fs::create_dir_all(&traj).expect("mkdir");
    let mut files = Vec::new();
    for (s, &l) in sizes.iter().enumerate() {
        for (k, &t) in grid(l).iter().enumerate() {
            let path = traj.join(format!("ising_L{l}_{k}.mcap"));
            write_run(&path, l, t, 1000 + 100 * s as u64 + k as u64, schedule);
            files.push(path);
        }
    }
    let reduced = dir.path().join("reduced");
    let opts = ReduceOptions { energy: EnergyChoice::Logged, spectrum: false, ..ReduceOptions::new(&reduced) };
    reduce(&files, &opts).expect("reduce");
    let summary = dir.path().join("summary");
    // The Ising runs start equilibrated (the sampler's own equilibration), so nothing is discarded.
    let report = summarize(&[reduced], &summary, &SummarizeOptions { discard: 0.0, ..SummarizeOptions::default() }).expect("summarize");
    eprintln!("{report:?}");
    // The two smallest sizes are left out, as in the original study: at L = 8–24 the corrections to
    // scaling shift γ/ν by several σ (measured 1.786 ± 0.005).
    let ex = fss(&summary, &dir.path().join("fss"), &FssOptions { sizes: vec![], exclude_smallest: 2 }).expect("fss");
    let e = &ex[0];
    eprintln!("{e:?}");
    // k·σ with k = 3 on the jackknife-propagated fit errors.
    assert!((e.gamma_over_nu - 1.75).abs() < 3.0 * e.gamma_over_nu_err, "γ/ν = {} ± {}", e.gamma_over_nu, e.gamma_over_nu_err);
    // β/ν at T_c(L) drifts with L (0.164 → 0.137 between successive sizes up to 48, measured with
    // the stats module alone): 3σ plus a stated systematic allowance of 0.02.
    assert!((e.beta_over_nu - 0.125).abs() < 3.0 * e.beta_over_nu_err + 0.02, "β/ν = {} ± {}", e.beta_over_nu, e.beta_over_nu_err);
    let tc = critical_temperature();
    assert!((e.tc_infinity - tc).abs() < 3.0 * e.tc_infinity_err, "T_c(∞) = {} ± {} vs {tc}", e.tc_infinity, e.tc_infinity_err);
}

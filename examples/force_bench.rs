//! Throughput of the core's two hot loops, each beside its plain reference, measured back to back:
//! - one energy + force + virial evaluation: the lattice-structured kernel (`ForceField::evaluate`)
//!   against the triangle-list reference (`evaluate_reference`), for L_N = 48, 96, 192, pristine and
//!   ε = +0.1, on 1 thread and on 2, and the kernel's energy-only path (`ForceField::energy`, what
//!   `pucker-analyze reduce` recomputes per frame) beside it;
//! - the spin pass (`assign_spins`, vector lanes) against `local_displacement` site by site, for
//!   L_N = 96, 192, 384, both signs of ε, on 1 thread.
//!
//! `cargo run --release --example force_bench [seconds per case]` (default 0.5 s). The machine may be
//! shared and noisy: compare the ratios printed on one line, measured back to back.

use pucker::energy::ForceField;
use pucker::geometry::{PeriodicBox, Vec3};
use pucker::init::Rng;
use pucker::lattice::{Lattice, Layout, ModelParams};
use pucker::spins::{assign_spins, local_displacement};
use std::time::Instant;

/// Evaluations per second of `eval`, repeated for at least `seconds` (best of three rounds).
fn rate(seconds: f64, mut eval: impl FnMut()) -> f64 {
    eval();
    let mut best = 0.0f64;
    for _ in 0..3 {
        let start = Instant::now();
        let mut count = 0u64;
        while start.elapsed().as_secs_f64() < seconds / 3.0 {
            eval();
            count += 1;
        }
        best = best.max(count as f64 / start.elapsed().as_secs_f64());
    }
    best
}

/// A thermal-looking sheet: reference lattice with ±0.05 in-plane noise, heights ±0.2.
fn thermal_sheet(lattice: &Lattice) -> Vec<Vec3> {
    let mut rng = Rng::new(12345);
    lattice.reference_positions().into_iter().map(|r| {
        [r[0] + 0.05 * (2.0 * rng.uniform() - 1.0), r[1] + 0.05 * (2.0 * rng.uniform() - 1.0),
         0.2 * (2.0 * rng.uniform() - 1.0)]
    }).collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seconds: f64 = match std::env::args().nth(1) {
        Some(arg) => arg.parse().map_err(|e| format!("seconds per case {arg:?}: {e}"))?,
        None => 0.5,
    };
    println!("{:>4} {:>9} {:>7} | {:>12} {:>14} | {:>12} {:>14} | {:>6} | {:>14} {:>8}", "L_N", "layout", "threads",
        "ref eval/s", "ref node/s", "fast eval/s", "fast node/s", "ratio", "energy node/s", "vs fast");
    for n in [48, 96, 192] {
        for layout in [Layout::Pristine, Layout::Positive] {
            let lattice = Lattice::new(ModelParams::paper(n, layout))?;
            let positions = thermal_sheet(&lattice);
            let cell = PeriodicBox::new(n as f64, n as f64);
            let mut field = ForceField::new(lattice);
            let mut forces = vec![[0.0; 3]; positions.len()];
            for threads in [1, 2] {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
                let (reference, fast, energy) = pool.install(|| {
                    let reference = rate(seconds, || {
                        field.evaluate_reference(&positions, &cell, &mut forces);
                    });
                    let fast = rate(seconds, || {
                        field.evaluate(&positions, &cell, &mut forces);
                    });
                    let energy = rate(seconds, || {
                        std::hint::black_box(field.energy(&positions, &cell));
                    });
                    (reference, fast, energy)
                });
                let nodes = (n * n) as f64;
                println!("{n:>4} {:>9} {threads:>7} | {reference:>12.0} {:>12.2} M | {fast:>12.0} {:>12.2} M | {:>6.2} | {:>12.2} M {:>8.2}",
                    layout.name(), reference * nodes / 1e6, fast * nodes / 1e6, fast / reference, energy * nodes / 1e6, energy / fast);
            }
        }
    }
    println!();
    println!("{:>4} {:>9} {:>7} | {:>16} | {:>16} | {:>6}", "L_N", "layout", "threads", "ref ns/site", "vector ns/site", "ratio");
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    for n in [96, 192, 384] {
        for layout in [Layout::Positive, Layout::Negative] {
            let lattice = Lattice::new(ModelParams::paper(n, layout))?;
            let positions = thermal_sheet(&lattice);
            let cell = PeriodicBox::new(n as f64, n as f64);
            let mut spins = vec![0; lattice.spin_sites.len()];
            let (reference, vector) = pool.install(|| {
                let reference = rate(seconds, || {
                    let h: f64 = lattice.spin_sites.iter().map(|s| local_displacement(s, &positions, &cell).abs()).sum();
                    std::hint::black_box(h);
                });
                let vector = rate(seconds, || {
                    std::hint::black_box(assign_spins(&lattice, &positions, &cell, &mut spins));
                });
                (reference, vector)
            });
            let ns = |rate: f64| 1e9 / (rate * lattice.spin_sites.len() as f64);
            println!("{n:>4} {:>9} {:>7} | {:>16.2} | {:>16.2} | {:>6.2}", layout.name(), 1, ns(reference), ns(vector), vector / reference);
        }
    }
    Ok(())
}

//! `pucker-simulate bench`: throughput of the force evaluation and of whole MD steps.
//!
//! Prints, for each size and layout, energy+force evaluations per second, node-evaluations per
//! second and NPT node-steps per second on 1 thread and on all threads, measured back to back in
//! the same run so that their ratios are meaningful on a shared machine, and the peak resident
//! memory of the process.

use pucker::energy::ForceField;
use pucker::geometry::PeriodicBox;
use pucker::init::{INITIAL_JITTER, InitialState, Rng, initial_positions};
use pucker::lattice::{Lattice, Layout, ModelParams};
use std::time::Instant;

use crate::md::{Ensemble, Integrator, IntegratorSettings, State, maxwell_boltzmann};

/// One line of the benchmark.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BenchRow {
    /// L_N.
    pub n_side: usize,
    /// Layout.
    pub layout: Layout,
    /// Threads used.
    pub threads: usize,
    /// Energy+force evaluations per second.
    pub evaluations_per_s: f64,
    /// Node-evaluations per second (N × evaluations/s).
    pub node_evaluations_per_s: f64,
    /// NPT MD node-steps per second.
    pub node_steps_per_s: f64,
}

/// Time `f` repeatedly for about `seconds`; returns calls per second.
fn rate(seconds: f64, mut f: impl FnMut()) -> f64 {
    f();
    let start = Instant::now();
    let mut calls = 0u64;
    while start.elapsed().as_secs_f64() < seconds {
        for _ in 0..10 {
            f();
        }
        calls += 10;
    }
    calls as f64 / start.elapsed().as_secs_f64()
}

/// Peak resident set size of this process (kB), from /proc/self/status, if available.
pub fn peak_rss_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Run the benchmark over `sizes`, spending about `seconds` per measurement.
pub fn bench(sizes: &[usize], seconds: f64) -> Result<Vec<BenchRow>, String> {
    let max_threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let mut thread_counts = vec![1];
    if max_threads > 1 {
        thread_counts.push(max_threads);
    }
    let mut rows = Vec::new();
    for &n in sizes {
        for layout in [Layout::Pristine, Layout::Positive] {
            let lattice = Lattice::new(ModelParams::paper(n, layout)).map_err(|e| e.to_string())?;
            let mut rng = Rng::new(1);
            let positions = initial_positions(&lattice, InitialState::Afm, INITIAL_JITTER, &mut rng);
            let cell = PeriodicBox::new(n as f64, n as f64);
            for &threads in &thread_counts {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| e.to_string())?;
                let row = pool.install(|| {
                    let mut field = ForceField::new(lattice.clone());
                    let mut forces = vec![[0.0; 3]; positions.len()];
                    let evals = rate(seconds, || {
                        field.evaluate(&positions, &cell, &mut forces);
                    });
                    let settings = IntegratorSettings::new(Ensemble::Npt, 0.005, 0.2);
                    let velocities = maxwell_boltzmann(positions.len(), 0.2, &mut Rng::new(2));
                    let mut state = State::new(positions.clone(), velocities, cell, 3);
                    let mut md = Integrator::new(settings, field, &state);
                    let steps = rate(seconds, || md.step(&mut state));
                    let nodes = (n * n) as f64;
                    BenchRow {
                        n_side: n,
                        layout,
                        threads,
                        evaluations_per_s: evals,
                        node_evaluations_per_s: evals * nodes,
                        node_steps_per_s: steps * nodes,
                    }
                });
                rows.push(row);
            }
        }
    }
    Ok(rows)
}

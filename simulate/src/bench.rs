//! `pucker-simulate bench`: throughput of the force evaluation, of whole MD steps, and of a study's
//! runs side by side.
//!
//! For each size and layout: force evaluations per second (forces and virial, as a step evaluates
//! them) and NPT node-steps per second on each thread count, the thread counts interleaved and each
//! measured `rounds` times (best kept), so that their ratios are meaningful on a shared machine;
//! then the study throughput, node-steps/s summed over one single-threaded run per core running
//! side by side. Each row also gives the floating-point rate from the kernel's operation count
//! ([`ForceField::flops_per_node`] and [`FLOPS_PER_NODE_PASSES`]) and its fraction of the CPU's peak
//! ([`peak_flops_per_s`]).

use pucker::energy::{Compute, ForceField};
use pucker::geometry::PeriodicBox;
use pucker::init::{INITIAL_JITTER, InitialState, Rng, initial_positions};
use pucker::lattice::{Lattice, Layout, ModelParams};
use std::sync::Barrier;
use std::time::Instant;

use crate::md::{Ensemble, Integrator, IntegratorSettings, State, maxwell_boltzmann};
use crate::threads::{cores, default_threads, pool};

/// Floating-point operations per node of the integrator's two passes (the pending thermostat
/// scaling, kick and drift 21; kick with the kinetic tensor 15), besides the force evaluation.
pub const FLOPS_PER_NODE_PASSES: f64 = 36.0;

/// One measurement: one size, layout and thread count (`"kind": "run"` in `--json`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BenchRow {
    /// Always `"run"`.
    pub kind: &'static str,
    /// L_N.
    pub l_n: usize,
    /// Layout name.
    pub layout: &'static str,
    /// Threads of the run.
    pub threads: usize,
    /// Precision of the force kernel.
    pub compute: &'static str,
    /// Whether `threads` is the default of `run` for this size ([`default_threads`]).
    pub default_threads: bool,
    /// Energy+force evaluations per second.
    pub evaluations_per_s: f64,
    /// Node-evaluations per second (N × evaluations/s).
    pub node_evaluations_per_s: f64,
    /// NPT MD node-steps per second.
    pub node_steps_per_s: f64,
    /// Floating-point operations per node-step (kernel + integrator passes).
    pub flops_per_node_step: f64,
    /// Floating-point rate of the MD steps (GFLOP/s).
    pub gflops: f64,
    /// Fraction of the peak of `threads` cores (in the precision measured) reached by the force
    /// evaluation alone.
    pub kernel_peak_fraction: f64,
    /// Fraction of the peak of `threads` cores reached by the MD steps.
    pub step_peak_fraction: f64,
}

/// The study throughput of one size (`"kind": "study"` in `--json`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StudyRow {
    /// Always `"study"`.
    pub kind: &'static str,
    /// L_N.
    pub l_n: usize,
    /// Layout name.
    pub layout: &'static str,
    /// Runs side by side (one per core).
    pub runs: usize,
    /// Threads of each run.
    pub threads_per_run: usize,
    /// Precision of the force kernel.
    pub compute: &'static str,
    /// Node-steps per second summed over the runs.
    pub node_steps_per_s: f64,
    /// That sum over the best single run of the same size (any thread count).
    pub vs_best_single_run: f64,
}

/// What `bench` measures.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchSettings {
    /// Sizes L_N.
    pub sizes: Vec<usize>,
    /// Layouts.
    pub layouts: Vec<Layout>,
    /// Thread counts of single runs.
    pub threads: Vec<usize>,
    /// Kernel precisions, measured back to back.
    pub computes: Vec<Compute>,
    /// Seconds per measurement, split over the rounds.
    pub seconds: f64,
    /// Rounds per measurement (the best is kept).
    pub rounds: usize,
}

/// Everything `bench` measured.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchReport {
    /// Single runs.
    pub rows: Vec<BenchRow>,
    /// Side by side.
    pub study: Vec<StudyRow>,
}

/// Calls per second of `f`, repeated for about `seconds`.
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

/// Clock of this CPU (Hz): the first `cpu MHz` of /proc/cpuinfo, if available.
pub fn clock_hz() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("cpu MHz"))?;
    Some(line.split(':').nth(1)?.trim().parse::<f64>().ok()? * 1e6)
}

/// Double-precision operations per cycle and core at the peak: two vector FMA units, each doing a
/// multiply and an add on every lane (8 lanes with AVX-512F, 4 with AVX2, 2 otherwise).
pub fn flops_per_cycle() -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return 32.0;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return 16.0;
        }
    }
    8.0
}

/// Peak double-precision rate of `threads` cores (FLOP/s), if the clock is known.
pub fn peak_flops_per_s(threads: usize) -> Option<f64> {
    Some(clock_hz()? * flops_per_cycle() * threads as f64)
}

/// A sheet to measure: the AFM start with its jitter, velocities at T = 0.2, NPT at dt = 0.002.
struct Sheet {
    lattice: Lattice,
    state: State,
    settings: IntegratorSettings,
}

impl Sheet {
    fn new(n: usize, layout: Layout) -> Result<Sheet, String> {
        let lattice = Lattice::new(ModelParams::paper(n, layout)).map_err(|e| e.to_string())?;
        let positions = initial_positions(&lattice, InitialState::Afm, INITIAL_JITTER, &mut Rng::new(1));
        let velocities = maxwell_boltzmann(positions.len(), 0.2, &mut Rng::new(2));
        let state = State::new(positions, velocities, PeriodicBox::new(n as f64, n as f64), 3);
        Ok(Sheet { lattice, state, settings: IntegratorSettings::new(Ensemble::Npt, 0.002, 0.2) })
    }

    /// Evaluations per second and MD steps per second, each for about `seconds`, on the current pool.
    fn measure(&self, compute: Compute, seconds: f64) -> (f64, f64) {
        let mut field = ForceField::with_compute(self.lattice.clone(), compute);
        let mut forces = vec![[0.0; 3]; self.state.positions.len()];
        let evals = rate(seconds, || {
            field.forces(&self.state.positions, &self.state.cell, &mut forces);
        });
        let mut state = self.state.clone();
        let mut md = Integrator::new(self.settings, field, &state);
        (evals, rate(seconds, || md.step(&mut state)))
    }

    /// MD steps per second of one run per `runs` threads side by side, each on a one-thread pool,
    /// summed; all start together.
    fn side_by_side(&self, compute: Compute, runs: usize, seconds: f64) -> Result<f64, String> {
        let start = Barrier::new(runs);
        let rates: Vec<Result<f64, String>> = std::thread::scope(|scope| {
            let handles: Vec<_> = (0..runs)
                .map(|_| {
                    scope.spawn(|| {
                        let pool = pool(1).map_err(|e| e.to_string())?;
                        pool.install(|| {
                            let mut state = self.state.clone();
                            let mut md = Integrator::new(self.settings, ForceField::with_compute(self.lattice.clone(), compute), &state);
                            start.wait();
                            Ok(rate(seconds, || md.step(&mut state)))
                        })
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap_or_else(|_| Err("a bench thread panicked".into()))).collect()
        });
        rates.into_iter().sum()
    }
}

/// Run the benchmark.
pub fn bench(b: &BenchSettings) -> Result<BenchReport, String> {
    let cores = cores();
    let rounds = b.rounds.max(1);
    let per_round = b.seconds / rounds as f64;
    let pools: Vec<(usize, rayon::ThreadPool)> =
        b.threads.iter().map(|&t| pool(t).map(|p| (t, p)).map_err(|e| e.to_string())).collect::<Result<_, _>>()?;
    let mut report = BenchReport { rows: Vec::new(), study: Vec::new() };
    for &n in &b.sizes {
        for &layout in &b.layouts {
            let sheet = Sheet::new(n, layout)?;
            let nodes = (n * n) as f64;
            let kernel_flops = ForceField::new(sheet.lattice.clone()).flops_per_node();
            let flops = kernel_flops + FLOPS_PER_NODE_PASSES;
            // Best of `rounds`, the thread counts and precisions interleaved within each round.
            let cases: Vec<(usize, Compute)> = b.computes.iter().flat_map(|&c| (0..pools.len()).map(move |p| (p, c))).collect();
            let mut best = vec![(0.0f64, 0.0f64); cases.len()];
            for _ in 0..rounds {
                for (&(p, compute), best) in cases.iter().zip(best.iter_mut()) {
                    let (e, s) = pools[p].1.install(|| sheet.measure(compute, per_round));
                    *best = (best.0.max(e), best.1.max(s));
                }
            }
            let mut best_single = vec![0.0f64; b.computes.len()];
            for (&(p, compute), &(evals, steps)) in cases.iter().zip(&best) {
                let threads = pools[p].0;
                // The peak of the precision measured: f32 has twice the lanes.
                let peak = peak_flops_per_s(threads).unwrap_or(f64::NAN) * if compute == Compute::F32 { 2.0 } else { 1.0 };
                let slot = b.computes.iter().position(|&c| c == compute).unwrap_or(0);
                best_single[slot] = best_single[slot].max(steps * nodes);
                report.rows.push(BenchRow {
                    kind: "run",
                    l_n: n,
                    layout: layout.name(),
                    threads,
                    compute: compute.name(),
                    default_threads: threads == default_threads(n, cores),
                    evaluations_per_s: evals,
                    node_evaluations_per_s: evals * nodes,
                    node_steps_per_s: steps * nodes,
                    flops_per_node_step: flops,
                    gflops: steps * nodes * flops / 1e9,
                    kernel_peak_fraction: evals * nodes * kernel_flops / peak,
                    step_peak_fraction: steps * nodes * flops / peak,
                });
            }
            for (&compute, &best_single) in b.computes.iter().zip(&best_single) {
                if cores < 2 {
                    break;
                }
                let mut sum = 0.0f64;
                for _ in 0..rounds {
                    sum = sum.max(sheet.side_by_side(compute, cores, per_round)? * nodes);
                }
                report.study.push(StudyRow {
                    kind: "study",
                    l_n: n,
                    layout: layout.name(),
                    runs: cores,
                    threads_per_run: 1,
                    compute: compute.name(),
                    node_steps_per_s: sum,
                    vs_best_single_run: sum / best_single,
                });
            }
        }
    }
    Ok(report)
}

impl BenchReport {
    /// One JSON object per line: the rows, then the study lines.
    pub fn json_lines(&self) -> String {
        let mut out = String::new();
        for r in &self.rows {
            out += &serde_json::to_string(r).unwrap_or_default();
            out.push('\n');
        }
        for r in &self.study {
            out += &serde_json::to_string(r).unwrap_or_default();
            out.push('\n');
        }
        out
    }

    /// The table `bench` prints: per size the rows, the default thread count marked `*` and its
    /// distance from the best, then the study throughput.
    pub fn table(&self) -> String {
        let mut out = String::from(
            "L_N  layout    compute threads  M node-evals/s  M node-steps/s  GFLOP/s  peak (kernel, step)\n",
        );
        for r in &self.rows {
            out += &format!(
                "{:<4} {:<9} {:<7} {:<8} {:<15.2} {:<15.2} {:<8.2} {:.1}%, {:.1}%\n",
                r.l_n, r.layout, r.compute, format!("{}{}", r.threads, if r.default_threads { "*" } else { "" }),
                r.node_evaluations_per_s / 1e6, r.node_steps_per_s / 1e6, r.gflops,
                100.0 * r.kernel_peak_fraction, 100.0 * r.step_peak_fraction
            );
        }
        out += "(* = the default of `run` for the size)\n";
        let mut seen = Vec::new();
        for r in &self.rows {
            let key = (r.l_n, r.layout, r.compute);
            if seen.contains(&key) {
                continue;
            }
            seen.push(key);
            let same: Vec<&BenchRow> = self.rows.iter().filter(|s| (s.l_n, s.layout, s.compute) == key).collect();
            let best = same.iter().map(|s| s.node_steps_per_s).fold(0.0, f64::max);
            if let Some(d) = same.iter().find(|s| s.default_threads) {
                out += &format!(
                    "default threads, L_N = {} {} {}: {} thread(s), {:.1}% of the best of the thread counts measured\n",
                    r.l_n, r.layout, r.compute, d.threads, 100.0 * d.node_steps_per_s / best
                );
            }
        }
        for s in &self.study {
            out += &format!(
                "study throughput, L_N = {} {} {}: {} runs side by side, {} thread each: {:.2} M node-steps/s ({:.2}× the best single run)\n",
                s.l_n, s.layout, s.compute, s.runs, s.threads_per_run, s.node_steps_per_s / 1e6, s.vs_best_single_run
            );
        }
        if let Some(hz) = clock_hz() {
            out += &format!(
                "peak: {:.2} GHz × {} FLOP/cycle per core (two FMA units; the kernel uses no FMA, so its own ceiling is half)\n",
                hz / 1e9, flops_per_cycle()
            );
        }
        out
    }
}

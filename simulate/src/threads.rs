//! How many threads a run uses, and how a batch of runs fills the cores.
//!
//! One run of a small sheet runs on one thread: below [`PARALLEL_FROM_L_N`] nothing in its step runs
//! in parallel (the force kernel and the node passes have their own thresholds), so a second thread
//! would only wait. From [`PARALLEL_FROM_L_N`] on, one run uses every core. Results do not
//! depend on the thread count (fixed blocks, sums in block order), so the choice changes speed only.
//!
//! Many runs (a study) are faster side by side, one thread each, than one after the other on all
//! threads: [`fill_cores`] runs them so, on plain threads that each own a rayon pool, so nothing ever
//! waits inside a pool for work queued behind it.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use crate::error::SimError;

/// Smallest L_N whose runs use every core by default (`--threads` unset): L_N = 32, the first size
/// whose force kernel runs its blocks in parallel (1024 nodes); below it nothing in a step runs in
/// parallel, so a second thread could only wait.
///
/// Measured (`pucker-simulate bench`, node-steps/s, best of three, other work paused; see
/// docs/performance.md) on the 2-core AMD EPYC (AVX2) machine: 2 threads beat 1 from L_N = 32 on
/// (f64 at L_N = 32: 29.8 vs 19.0 M; 48: 27.9 vs 17.8 M; 64: 38.8 vs 21.1 M) and tie at 24 (13.2 vs
/// 13.2 M). (On the Xeon of earlier measurements, 1 thread won up to L_N = 48.) `bench` marks the
/// default of each size and the best, so the choice can be checked on another machine.
pub const PARALLEL_FROM_L_N: usize = 32;

/// Cores available to this process.
pub fn cores() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// The default thread count of one run of a sheet with L_N nodes per side, on `cores` cores.
pub fn default_threads(n_side: usize, cores: usize) -> usize {
    if n_side >= PARALLEL_FROM_L_N { cores.max(1) } else { 1 }
}

/// A rayon pool of `threads` threads.
pub fn pool(threads: usize) -> Result<rayon::ThreadPool, SimError> {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| SimError::Config(format!("--threads {threads}: {e}")))
}

/// Run `job` on every item, filling `cores` cores: with at least as many items as cores, `cores`
/// items at a time on one thread each; with fewer, all at once, each on `cores / items` threads but
/// at most `max_threads(item)` (its size's default). Every job runs on its own plain thread inside
/// its own pool. After a failure no new item starts; the error of the first failed item (in item
/// order) is returned.
pub fn fill_cores<T: Sync>(
    items: &[T],
    cores: usize,
    max_threads: impl Fn(&T) -> usize + Sync,
    job: impl Fn(&T) -> Result<(), SimError> + Sync,
) -> Result<(), SimError> {
    let cores = cores.max(1);
    let workers = cores.min(items.len());
    let share = (cores / workers.max(1)).max(1);
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let first_error: Mutex<Option<(usize, SimError)>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                while !failed.load(Ordering::Relaxed) {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(item) = items.get(i) else { break };
                    let result = pool(share.min(max_threads(item)).max(1)).and_then(|p| p.install(|| job(item)));
                    if let Err(e) = result {
                        failed.store(true, Ordering::Relaxed);
                        let mut slot = first_error.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
                        if slot.as_ref().is_none_or(|(j, _)| i < *j) {
                            *slot = Some((i, e));
                        }
                    }
                }
            });
        }
    });
    match first_error.into_inner().unwrap_or_else(|poisoned| poisoned.into_inner()) {
        Some((_, e)) => Err(e),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_sheets_run_on_one_thread_large_ones_on_all() {
        assert_eq!(default_threads(24, 2), 1);
        assert_eq!(default_threads(PARALLEL_FROM_L_N, 2), 2);
        assert_eq!(default_threads(192, 16), 16);
        assert_eq!(default_threads(192, 0), 1);
    }

    #[test]
    fn fill_cores_runs_everything_side_by_side_and_reports_the_first_failure() {
        // Four items on two cores: one thread each, two at a time (both must be running at once for
        // the rendezvous to pass).
        let running = AtomicUsize::new(0);
        let peak = AtomicUsize::new(0);
        let done = Mutex::new(Vec::new());
        fill_cores(&[0, 1, 2, 3], 2, |_| 2, |&i| {
            let now = running.fetch_add(1, Ordering::SeqCst) + 1;
            peak.fetch_max(now, Ordering::SeqCst);
            assert_eq!(rayon::current_num_threads(), 1);
            while peak.load(Ordering::SeqCst) < 2 {
                std::thread::yield_now();
            }
            running.fetch_sub(1, Ordering::SeqCst);
            done.lock().expect("lock").push(i);
            Ok(())
        })
        .expect("all run");
        let mut done = done.into_inner().expect("lock");
        done.sort();
        assert_eq!(done, [0, 1, 2, 3]);
        // One item on two cores gets both threads, unless its size says one.
        fill_cores(&[0], 2, |_| 2, |_| { assert_eq!(rayon::current_num_threads(), 2); Ok(()) }).expect("two threads");
        fill_cores(&[0], 2, |_| 1, |_| { assert_eq!(rayon::current_num_threads(), 1); Ok(()) }).expect("one thread");
        let e = fill_cores(&[0, 1, 2], 1, |_| 1, |&i| if i >= 1 { Err(SimError::Config(format!("item {i}"))) } else { Ok(()) });
        assert!(matches!(e, Err(SimError::Config(m)) if m == "item 1"));
    }
}

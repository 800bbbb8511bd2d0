//! Error bars calibrated against independent runs (issue 11).
//!
//! Many independent MD runs of one state (positive layout, L_N = 8, T = 0.3, dt = 0.005, fixed
//! seeds) go through `reduce → summarize`. Each estimate `x_i ± σ_i` (one run alone: block
//! jackknife; one set of runs: jackknife over its runs) is compared with the pooled mean of the
//! others, `z_i = (x_i − x̄_{−i}) / √(σ_i² + s_{−i}²/(K − 1))` (`s_{−i}` the standard deviation of the
//! other estimates, so the second term is the pooled mean's own error). With honest error bars the z
//! spread is 1; the test asks for 0.75–1.33 for A/A0, E/N and ⟨m²⟩. The spread is the normal-consistent
//! robust one, `1.4826 · median |z|`: an error estimated from g groups makes z Student-t with about
//! g − 1 degrees of freedom, whose standard deviation is √((g−1)/(g−3)) even for exact errors,
//! while its robust spread stays within 10 % of 1 for g ≥ 5 (1.10 at g = 5, 1.06 at g = 7).

use pucker_analyze::summary_schema::OBSERVABLES;
use pucker_analyze::table::{optional_f64s, read_csv, texts, u64s};
use pucker_analyze::reduce::{EnergyChoice, ReduceOptions, reduce};
use pucker_analyze::summarize::{SummarizeOptions, summarize};
use pucker::Layout;
use pucker_simulate::config::{MdSettings, RunConfig, Settings, SheetSettings};
use pucker_simulate::run::run_command;
use std::path::{Path, PathBuf};

/// The three observables checked, as columns of observables.csv.
const CHECKED: [&str; 3] = ["area_ratio", "energy_per_node", "m2"];

/// One MD run of the calibration state, written to `dir/run{seed}.mcap`.
fn simulate(dir: &Path, seed: u64, steps: u64, frame_every: u64) -> PathBuf {
    let out = dir.join(format!("run{seed}.mcap"));
    let sheet = SheetSettings { n_side: Some(8), layout: Some(Layout::Positive), seed: Some(seed), out: Some(out.clone()), ..SheetSettings::default() };
    let md = MdSettings {
        temperature: Some(0.3),
        steps: Some(steps),
        dt: Some(0.005),
        frame_every: Some(frame_every),
        thermo_every: Some(frame_every),
        checkpoint_every: Some(steps),
        ..MdSettings::default()
    };
    let settings = Settings { sheet, md, ..Settings::default() };
    let cfg = RunConfig::resolve(settings, false).expect("configuration");
    run_command(&cfg, false).expect("MD run");
    out
}

/// `reduce → summarize` of `files` as one (layout, L_N, T) group: each value with its error and the
/// error method and groups summarize used.
fn summarize_group(dir: &Path, files: &[PathBuf]) -> (Vec<(f64, f64)>, String, usize) {
    let reduced = dir.join("reduced");
    let opts = ReduceOptions { energy: EnergyChoice::Logged, spectrum: false, ..ReduceOptions::new(&reduced) };
    reduce(files, &opts).expect("reduce");
    let summary = dir.join("summary");
    summarize(&[reduced], &summary, &SummarizeOptions { discard: 0.25, ..SummarizeOptions::default() }).expect("summarize");
    let path = summary.join("observables.csv");
    let t = read_csv(&path, &OBSERVABLES).expect("observables.csv");
    assert_eq!(t.height(), 1, "one group");
    let value = |name: &str| optional_f64s(&path, &t, name).expect("a float column")[0].expect("a value");
    let est = CHECKED.iter().map(|c| (value(c), value(&format!("{c}_err")))).collect();
    let method = texts(&path, &t, "error_method").expect("text")[0].clone();
    let groups = u64s(&path, &t, "n_groups").expect("integers")[0] as usize;
    (est, method, groups)
}

/// `1.4826 · median |z_i|` of the leave-one-out z-scores (module docs) of estimates `x_i ± σ_i`.
fn robust_z_spread(est: &[(f64, f64)]) -> f64 {
    let k = est.len() as f64;
    let mut z: Vec<f64> = (0..est.len())
        .map(|i| {
            let others: Vec<f64> = est.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, e)| e.0).collect();
            let mean = others.iter().sum::<f64>() / (k - 1.0);
            let var = others.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (k - 2.0);
            ((est[i].0 - mean) / (est[i].1.powi(2) + var / (k - 1.0)).sqrt()).abs()
        })
        .collect();
    z.sort_by(f64::total_cmp);
    let n = z.len();
    let median = if n % 2 == 1 { z[n / 2] } else { 0.5 * (z[n / 2 - 1] + z[n / 2]) };
    1.4826 * median
}

/// Summarize `sets` groups of runs (each a folder of its own) and check the z spread of every
/// observable; `expect` is the error method summarize must have used.
fn check_calibration(sets: Vec<Vec<PathBuf>>, root: &Path, expect: &str) {
    let mut per_obs: Vec<Vec<(f64, f64)>> = vec![Vec::new(); CHECKED.len()];
    for (s, files) in sets.iter().enumerate() {
        let (est, method, groups) = summarize_group(&root.join(format!("set{s}")), files);
        assert_eq!(method, expect);
        assert!(groups >= 5, "{groups} jackknife groups: too few for the t-distribution argument");
        eprintln!("set {s}: {groups} groups ({method})");
        for (o, e) in est.into_iter().enumerate() {
            per_obs[o].push(e);
        }
    }
    for (name, est) in CHECKED.iter().zip(&per_obs) {
        let spread = robust_z_spread(est);
        eprintln!("{name}: z spread {spread:.3} over {} estimates", est.len());
    }
    for (name, est) in CHECKED.iter().zip(&per_obs) {
        let spread = robust_z_spread(est);
        assert!((0.75..=1.33).contains(&spread), "{name}: z spread {spread} outside 0.75–1.33");
    }
}

#[test]
#[ignore = "calibration (about 20 s in release): cargo test -p pucker-validation --release --test error_calibration -- --ignored"]
fn single_run_block_errors_match_the_scatter_of_independent_runs() {
    // 32 runs of 150 000 steps, a frame every 50: 2250 frames after the discard, cut into blocks of
    // ≥ 10 τ_int of the slowest observable (m², τ_int ≈ 600 steps = 12 frames here, its estimate
    // scattering by ±50 % between runs), at most 10.
    let dir = tempfile::tempdir().expect("tempdir");
    let sets: Vec<Vec<PathBuf>> = (0..32).map(|k| vec![simulate(dir.path(), 5101 + k, 150_000, 50)]).collect();
    check_calibration(sets, dir.path(), "blocks");
}

#[test]
#[ignore = "calibration (about 20 s in release): cargo test -p pucker-validation --release --test error_calibration -- --ignored"]
fn run_jackknife_errors_match_the_scatter_of_independent_sets() {
    // 32 sets of 8 independent runs of 20 000 steps (≈ 30 τ_int of m² each; the run jackknife needs
    // independent runs, not long ones): each set's jackknife over its 8 runs.
    let dir = tempfile::tempdir().expect("tempdir");
    let sets: Vec<Vec<PathBuf>> = (0..32).map(|s| (0..8).map(|k| simulate(dir.path(), 6101 + 8 * s + k, 20_000, 50)).collect()).collect();
    check_calibration(sets, dir.path(), "runs");
}

//! `pucker-analyze summarize`: ensemble statistics of reduced runs (docs/model.md §5–§7).
//!
//! Runs are grouped by (layout, L_N, T) from their metadata. The first `discard` fraction of every
//! run is dropped. Errors are delete-one jackknife errors over independent runs when a group has at
//! least two, else over blocks of the one run, each block longer than the integrated
//! autocorrelation time (reported, in frames, for m_st² and E). Per size, multi-histogram
//! reweighting in the potential energy gives χ′(T), C(T), U_L(T) on a fine grid (`reliable = 0`
//! where fewer than [`MIN_EFFECTIVE_FRAMES`] frames effectively carry a point or neighbouring
//! temperatures' histograms barely overlap); the peaks and Binder crossings get jackknife errors over
//! blocks. α_T = (1/A0) d⟨A⟩/dT by finite differences (central inside, one-sided at the ends).
//! Output tables: docs/summary-format.md.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::csv::{Cell, write_table};
use crate::error::AnalyzeError;
use crate::observables::{RadialBin, ThermalScale};
use crate::stats::{
    Averages, MultiHistogram, Run, Sample, StatsError, crossings, find_peak, finite_difference,
    integrated_autocorrelation, jackknife_vec, merge_groups, split_into_blocks, steepest_crossing,
};
use crate::observables::FramesTable;
use crate::table::{self, RunMetadata};

/// Reweighted points carried by fewer effective frames than this are marked unreliable.
pub const MIN_EFFECTIVE_FRAMES: f64 = 100.0;
/// Neighbouring runs whose energy histograms overlap less than this disconnect the reweighting.
pub const MIN_OVERLAP: f64 = 0.03;
/// Flory exponent η of the anharmonic height fluctuations (docs/model.md §5–§6).
pub const ETA: f64 = 0.8;

/// Options of `summarize`.
#[derive(Clone, Debug, PartialEq)]
pub struct SummarizeOptions {
    /// Fraction of each run discarded as equilibration (0 ≤ f < 1).
    pub discard: f64,
    /// A0 for runs whose metadata has none (external files).
    pub a0: Option<f64>,
    /// Jackknife blocks when a group has a single run, and for reweighted peaks.
    pub blocks: usize,
    /// Points of the reweighted curves per size.
    pub grid_points: usize,
}

impl Default for SummarizeOptions {
    fn default() -> Self {
        SummarizeOptions { discard: 0.5, a0: None, blocks: 10, grid_points: 61 }
    }
}

/// One reduced run, equilibrated part.
struct RunData {
    meta: RunMetadata,
    a0: Option<f64>,
    temperature: f64,
    samples: Vec<Sample>,
    area: Vec<f64>,
    frames: FramesTable,
    spectrum: Option<Vec<RadialBin>>,
}

/// Group key: layout, L_N and T (ordered by T's value).
#[derive(Clone, Debug, PartialEq)]
struct Key(String, usize, f64);

impl Eq for Key {}
impl Ord for Key {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        (&self.0, self.1).cmp(&(&other.0, other.1)).then(self.2.total_cmp(&other.2))
    }
}
impl PartialOrd for Key {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

/// One jackknife group: frames and their areas.
type Group<'a> = (&'a [Sample], &'a [f64]);
/// Blocks of two sizes' runs, paired for a joint jackknife.
type PairedBlocks = (Vec<Run>, Vec<Run>);

/// What `summarize` did, for the command to print.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SummaryReport {
    /// Runs read.
    pub runs: usize,
    /// (layout, L_N, T) groups.
    pub groups: usize,
    /// Things that could not be computed, with the reason.
    pub notes: Vec<String>,
}

/// Every `STEM.meta.json` under the given folders (one level deep), sorted.
fn find_runs(dirs: &[PathBuf]) -> Result<Vec<PathBuf>, AnalyzeError> {
    let mut found = Vec::new();
    for dir in dirs {
        let entries = std::fs::read_dir(dir).map_err(|e| AnalyzeError::Usage(format!("{}: {e}", dir.display())))?;
        for entry in entries.flatten() {
            let p = entry.path();
            if p.to_string_lossy().ends_with(".meta.json") {
                found.push(p);
            }
        }
    }
    found.sort();
    if found.is_empty() {
        return Err(AnalyzeError::Data("no reduced runs (*.meta.json) in the given folders; run `pucker-analyze reduce` first".into()));
    }
    Ok(found)
}

fn load_run(meta_path: &Path, opts: &SummarizeOptions) -> Result<Option<RunData>, AnalyzeError> {
    let meta = table::read_run_metadata(meta_path)?;
    let dir = meta_path.parent().unwrap_or(Path::new("."));
    let stem = meta_path.file_name().map(|n| n.to_string_lossy().trim_end_matches(".meta.json").to_string()).unwrap_or_default();
    let Some(temperature) = meta.temperature else {
        return Err(AnalyzeError::Data(format!("{}: the run's temperature is unknown; give it to `reduce` (--temperature or a manifest)", meta_path.display())));
    };
    if temperature <= 0.0 {
        return Ok(None); // a relaxed T = 0 state: snapshots only
    }
    let frames_path = dir.join(format!("{stem}.frames.parquet"));
    let frames = table::read_frames_table(&frames_path)?;
    table::check_against_metadata(&meta, meta_path, table::FRAMES_TABLE.name, &frames_path, frames.len())?;
    let skip = ((frames.len() as f64) * opts.discard).floor() as usize;
    if frames.len() - skip < 2 {
        return Err(AnalyzeError::Data(format!("{}: {} frames, {} after discarding {}: too few", meta_path.display(), frames.len(), frames.len() - skip, opts.discard)));
    }
    let samples = (skip..frames.len()).map(|i| Sample { energy: frames.energy[i], m: frames.m_st[i] }).collect();
    let area = frames.area[skip..].to_vec();
    let spectrum_path = dir.join(format!("{stem}.spectrum.parquet"));
    let spectrum = if spectrum_path.exists() {
        let bins = table::read_spectrum_table(&spectrum_path)?;
        table::check_against_metadata(&meta, meta_path, table::SPECTRUM_TABLE.name, &spectrum_path, bins.len())?;
        Some(bins)
    } else {
        None
    };
    let a0 = meta.relaxed_area.or(opts.a0);
    Ok(Some(RunData { meta, a0, temperature, samples, area, frames, spectrum }))
}

/// Per-group observables in a fixed order (see [`OBSERVABLES`]).
fn observables(groups: &[Group<'_>], n_spins: f64, n_nodes: f64, t: f64, a0: Option<f64>) -> Result<Vec<f64>, StatsError> {
    let samples: Vec<&[Sample]> = groups.iter().map(|g| g.0).collect();
    let avg = Averages::of_groups(&samples)?;
    let (sum_a, count): (f64, usize) = groups.iter().fold((0.0, 0), |(s, c), g| (s + g.1.iter().sum::<f64>(), c + g.1.len()));
    let area_ratio = a0.map_or(f64::NAN, |a0| sum_a / count as f64 / a0);
    Ok(vec![
        avg.m2,
        avg.abs_m,
        avg.m4,
        avg.chi(n_spins, t),
        avg.chi_prime(n_spins, t),
        avg.specific_heat(n_nodes, t),
        avg.binder(),
        area_ratio,
        avg.energy / n_nodes,
    ])
}

const OBSERVABLES: [&str; 9] = ["m2", "abs_m", "m4", "chi", "chi_prime", "heat_capacity", "binder", "area_ratio", "energy_per_node"];

/// Contiguous blocks of one run, each longer than its autocorrelation time where possible.
fn blocks_of(run: &RunData, wanted: usize) -> Vec<Group<'_>> {
    let m2: Vec<f64> = run.samples.iter().map(|s| s.m * s.m).collect();
    let n_blocks = integrated_autocorrelation(&m2).map(|t| t.max_blocks()).unwrap_or(wanted).clamp(2, wanted.max(2));
    let len = run.samples.len() / n_blocks;
    (0..n_blocks).map(|b| (&run.samples[b * len..(b + 1) * len], &run.area[b * len..(b + 1) * len])).collect()
}

/// Summarize the reduced runs under `dirs` into `out`.
pub fn summarize(dirs: &[PathBuf], out: &Path, opts: &SummarizeOptions) -> Result<SummaryReport, AnalyzeError> {
    if !(0.0..1.0).contains(&opts.discard) {
        return Err(AnalyzeError::Usage(format!("--discard must be in [0, 1), got {}", opts.discard)));
    }
    let _lock = crate::lock::lock_output(out)?;
    let mut report = SummaryReport::default();
    let mut groups: BTreeMap<Key, Vec<RunData>> = BTreeMap::new();
    let mut disordered: BTreeMap<Key, Vec<RunData>> = BTreeMap::new();
    let mut exported = Vec::new();
    for meta_path in find_runs(dirs)? {
        export_snapshots(&meta_path, &out.join("snapshots"), &mut exported)?;
        if let Some(run) = load_run(&meta_path, opts)? {
            report.runs += 1;
            let key = Key(run.meta.layout.clone(), run.meta.n_side, run.temperature);
            // A disordered start below T_c does not equilibrate in a run's time (domains): such runs
            // feed the equilibration traces only, not the ensemble averages.
            if run.meta.init_state.as_deref() == Some("random") {
                disordered.entry(key).or_default().push(run);
            } else {
                groups.entry(key).or_default().push(run);
            }
        }
    }
    if groups.is_empty() {
        return Err(AnalyzeError::Data("no finite-temperature runs to summarize".into()));
    }
    report.groups = groups.len();

    // Ensemble averages per (layout, L_N, T).
    let mut header = vec!["layout", "n_side", "temperature", "n_runs", "n_frames"];
    let err_names: Vec<String> = OBSERVABLES.iter().map(|o| format!("{o}_err")).collect();
    for (o, e) in OBSERVABLES.iter().zip(&err_names) {
        header.push(o);
        header.push(e);
    }
    header.extend(["tau_int_m2", "tau_int_energy", "a0"]);
    let mut rows = Vec::new();
    // (layout, L_N) → (T, ⟨A⟩/A0, error) points.
    let mut area_series: BTreeMap<(String, usize), Vec<[f64; 3]>> = BTreeMap::new();
    for (Key(layout, n_side, t), runs) in &groups {
        let (n_spins, n_nodes) = ((n_side * n_side) as f64 / 4.0, (n_side * n_side) as f64);
        let a0 = runs[0].a0;
        let jk_groups: Vec<Group<'_>> = if runs.len() >= 2 {
            runs.iter().map(|r| (r.samples.as_slice(), r.area.as_slice())).collect()
        } else {
            blocks_of(&runs[0], opts.blocks)
        };
        let est = jackknife_vec(&jk_groups, |g: &[Group<'_>]| observables(g, n_spins, n_nodes, *t, a0))?;
        let tau = |f: &dyn Fn(&Sample) -> f64| {
            let taus: Vec<f64> = runs.iter().filter_map(|r| integrated_autocorrelation(&r.samples.iter().map(f).collect::<Vec<_>>()).ok().map(|a| a.tau_int)).collect();
            (!taus.is_empty()).then(|| taus.iter().sum::<f64>() / taus.len() as f64)
        };
        let mut row: Vec<Cell> = vec![layout.as_str().into(), (*n_side).into(), (*t).into(), runs.len().into(), runs.iter().map(|r| r.samples.len()).sum::<usize>().into()];
        for e in &est {
            row.push(e.value.into());
            row.push(e.error.into());
        }
        row.push(tau(&|s| s.m * s.m).into());
        row.push(tau(&|s| s.energy).into());
        row.push(a0.into());
        rows.push(row);
        if a0.is_some() {
            area_series.entry((layout.clone(), *n_side)).or_default().push([*t, est[7].value, est[7].error]);
        }
    }
    write_table(&out.join("observables.csv"), &header, &rows)?;

    // α_T by finite differences of ⟨A⟩/A0 over each size's temperature grid.
    let mut alpha_rows = Vec::new();
    for ((layout, n_side), pts) in &area_series {
        if pts.len() < 2 {
            report.notes.push(format!("alpha_t: {layout} L_N = {n_side} has one temperature; α_T needs two"));
            continue;
        }
        let (t, y, s): (Vec<f64>, Vec<f64>, Vec<f64>) = pts.iter().fold((vec![], vec![], vec![]), |mut acc, p| {
            acc.0.push(p[0]);
            acc.1.push(p[1]);
            acc.2.push(p[2].max(f64::MIN_POSITIVE));
            acc
        });
        for (ti, d) in t.iter().zip(finite_difference(&t, &y, &s)?) {
            alpha_rows.push(vec![layout.as_str().into(), (*n_side).into(), (*ti).into(), d.value.into(), d.error.into()]);
        }
    }
    write_table(&out.join("alpha_t.csv"), &["layout", "n_side", "temperature", "alpha_t", "alpha_t_err"], &alpha_rows)?;

    // Pristine theory curve (docs/model.md §6) over the data's temperature range.
    let any = groups.values().next().map(|r| &r[0].meta);
    let pristine = groups.iter().find(|(k, _)| k.0 == "pristine").map(|(_, r)| &r[0].meta).or(any);
    let (t_min, t_max) = groups.keys().fold((f64::INFINITY, 0.0f64), |(lo, hi), k| (lo.min(k.2), hi.max(k.2)));
    if let Some(m) = pristine {
        let theory: Vec<Vec<Cell>> = (0..50).map(|i| {
            let t = t_min + (t_max - t_min) * i as f64 / 49.0;
            vec![t.into(), pristine_alpha_t(m.k, m.kappa, t).into()]
        }).collect();
        write_table(&out.join("theory_alpha_t.csv"), &["temperature", "alpha_t"], &theory)?;
    }

    reweighted_tables(&groups, out, opts, &mut report)?;
    spectrum_table(&groups, out)?;
    traces_table(&groups, &disordered, out)?;
    Ok(report)
}

/// Copy the last snapshot of the first run of each (layout, L_N, T) into `dir` as
/// `LAYOUT_L{L_N}_T{T}_{kind}.csv` with a `# layout=…,n_side=…,temperature=…,step=…,kind=…` line and
/// `ix,iy,value` rows: kind `relaxed_height` (T = 0 states) or `height`, and `spin`.
fn export_snapshots(meta_path: &Path, dir: &Path, exported: &mut Vec<(String, usize, u64)>) -> Result<(), AnalyzeError> {
    let meta = table::read_run_metadata(meta_path)?;
    let t = meta.temperature.unwrap_or(f64::NAN);
    let key = (meta.layout.clone(), meta.n_side, t.to_bits());
    let base = meta_path.parent().unwrap_or(Path::new("."));
    let heights = base.join(format!("{}.height_maps.parquet", meta.run_id));
    let spins = base.join(format!("{}.spin_maps.parquet", meta.run_id));
    if exported.contains(&key) || !heights.exists() || !spins.exists() {
        return Ok(());
    }
    exported.push(key);
    crate::lock::create_output_dir(dir)?;
    let as_u64 = |c: &table::ColumnData| match c { table::ColumnData::U64(v) => v.clone(), _ => Vec::new() };
    let as_f64 = |c: &table::ColumnData| match c {
        table::ColumnData::F64(v) => v.clone(),
        table::ColumnData::I64(v) => v.iter().map(|&x| x as f64).collect(),
        _ => Vec::new(),
    };
    let relaxed = t == 0.0;
    for (path, spec, kind) in [(&heights, &table::HEIGHT_MAPS_TABLE, if relaxed { "relaxed_height" } else { "height" }), (&spins, &table::SPIN_MAPS_TABLE, "spin")] {
        let data = table::read_parquet(path, spec)?;
        let (step, ix, iy, value) = (as_u64(&data.columns[0]), as_u64(&data.columns[1]), as_u64(&data.columns[2]), as_f64(&data.columns[3]));
        let Some(&last) = step.iter().max() else { continue };
        // No spin maps of pristine sheets (no puckers) or of T = 0 states (fig. 1 shows their heights);
        // a tied spin has no colour on a ±1 map (the tie count is in the frames table).
        if kind == "spin" && (meta.layout == "pristine" || relaxed || (0..step.len()).any(|r| step[r] == last && value[r] == 0.0)) {
            continue;
        }
        let mut text = format!("# layout={},n_side={},temperature={t},step={last},kind={kind}\nix,iy,value\n", meta.layout, meta.n_side);
        for r in (0..step.len()).filter(|&r| step[r] == last) {
            text += &format!("{},{},{:e}\n", ix[r], iy[r], value[r]);
        }
        let name = format!("{}_L{}_T{t}_{kind}.csv", meta.layout, meta.n_side);
        table::write_bytes_atomic(&dir.join(name), text.as_bytes())?;
    }
    Ok(())
}

/// Pristine α_T ≈ −(1/(4πκ)) [ln(l_th/a0) + 1/η − 1/2] with `l_th = √(16π³κ²/(3 Y T))`, `Y = 4k/3`,
/// `κ = κ̂` (docs/model.md §6; k_B = 1, a0 = 1).
pub fn pristine_alpha_t(k: f64, kappa: f64, t: f64) -> f64 {
    let l_th = ThermalScale::from_lattice_constants(k, kappa, t).l_th();
    -(1.0 / (4.0 * std::f64::consts::PI * kappa)) * (l_th.ln() + 1.0 / ETA - 0.5)
}

/// Peak quantities of one size's reweighted curves: T_c(L) (χ′ peak), χ′_max, C_max, ⟨|m|⟩(T_c(L)).
fn peak_quantities(mh: &MultiHistogram, n_side: usize, lo: f64, hi: f64) -> Result<Vec<f64>, StatsError> {
    let (n_spins, n_nodes) = ((n_side * n_side) as f64 / 4.0, (n_side * n_side) as f64);
    let chi = find_peak(|t| Ok::<_, StatsError>(mh.at_temperature(t)?.averages.chi_prime(n_spins, t)), lo, hi, 41)?;
    let c = find_peak(|t| Ok::<_, StatsError>(mh.at_temperature(t)?.averages.specific_heat(n_nodes, t)), lo, hi, 41)?;
    if !chi.interior {
        return Err(StatsError::InvalidValue { what: "χ′ peak inside the temperature range (it sits on an end)", value: chi.x });
    }
    let at = mh.at_temperature(chi.x)?;
    Ok(vec![chi.x, chi.value, c.value, at.averages.abs_m])
}

fn runs_of(data: &[&RunData]) -> Vec<Run> {
    data.iter().map(|r| Run { beta: 1.0 / r.temperature, samples: r.samples.clone() }).collect()
}

/// Reweighted curves, peaks and Binder crossings per layout and size.
fn reweighted_tables(groups: &BTreeMap<Key, Vec<RunData>>, out: &Path, opts: &SummarizeOptions, report: &mut SummaryReport) -> Result<(), AnalyzeError> {
    let mut by_size: BTreeMap<(String, usize), Vec<&RunData>> = BTreeMap::new();
    for (k, runs) in groups {
        by_size.entry((k.0.clone(), k.1)).or_default().extend(runs.iter());
    }
    let (mut curve_rows, mut peak_rows) = (Vec::new(), Vec::new());
    let mut solved: BTreeMap<(String, usize), (Vec<Run>, f64, f64)> = BTreeMap::new();
    for ((layout, n_side), data) in &by_size {
        if layout == "pristine" {
            continue; // no puckers, no spins: nothing to reweight for χ′ or U_L
        }
        let temps: Vec<f64> = data.iter().map(|r| r.temperature).collect();
        let (lo, hi) = temps.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &t| (a.min(t), b.max(t)));
        if lo == hi {
            report.notes.push(format!("reweighting: {layout} L_N = {n_side} has one temperature"));
            continue;
        }
        let runs = runs_of(data);
        let mh = MultiHistogram::solve(&runs)?;
        let weak: Vec<(f64, f64)> = mh.neighbour_overlaps().iter().filter(|o| o.overlap < MIN_OVERLAP).map(|o| (1.0 / o.beta_lo, 1.0 / o.beta_hi)).collect();
        let (n_spins, n_nodes) = ((n_side * n_side) as f64 / 4.0, (n_side * n_side) as f64);
        for i in 0..opts.grid_points {
            let t = lo + (hi - lo) * i as f64 / (opts.grid_points - 1) as f64;
            let r = mh.at_temperature(t)?;
            let in_gap = weak.iter().any(|&(a, b)| t > a.min(b) && t < a.max(b));
            let reliable = r.effective_samples >= MIN_EFFECTIVE_FRAMES && !in_gap;
            let a = r.averages;
            curve_rows.push(vec![layout.as_str().into(), (*n_side).into(), t.into(), a.chi_prime(n_spins, t).into(), a.specific_heat(n_nodes, t).into(),
                a.binder().into(), a.abs_m.into(), a.m2.into(), u64::from(reliable).into()]);
        }
        let blocks = split_into_blocks(&runs, opts.blocks)?;
        let est = jackknife_vec(&blocks, |g: &[Vec<Run>]| {
            let refs: Vec<&[Run]> = g.iter().map(Vec::as_slice).collect();
            peak_quantities(&MultiHistogram::solve(&merge_groups(&refs))?, *n_side, lo, hi)
        });
        match est {
            Ok(e) => peak_rows.push(vec![layout.as_str().into(), (*n_side).into(), e[0].value.into(), e[0].error.into(), e[1].value.into(), e[1].error.into(),
                e[2].value.into(), e[2].error.into(), e[3].value.into(), e[3].error.into()]),
            Err(e) => report.notes.push(format!("peaks: {layout} L_N = {n_side}: {e}")),
        }
        solved.insert((layout.clone(), *n_side), (runs, lo, hi));
    }
    write_table(&out.join("reweighted.csv"), &["layout", "n_side", "temperature", "chi_prime", "heat_capacity", "binder", "abs_m", "m2", "reliable"], &curve_rows)?;
    write_table(&out.join("peaks.csv"), &["layout", "n_side", "tc_l", "tc_l_err", "chi_prime_max", "chi_prime_max_err", "c_max", "c_max_err", "abs_m_at_tc", "abs_m_at_tc_err"], &peak_rows)?;

    // Binder crossings of consecutive sizes of one layout, searched where both grids overlap.
    let mut crossing_rows = Vec::new();
    let keys: Vec<&(String, usize)> = solved.keys().collect();
    for pair in keys.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        if a.0 != b.0 {
            continue;
        }
        let (ra, lo_a, hi_a) = &solved[a];
        let (rb, lo_b, hi_b) = &solved[b];
        let (lo, hi) = (lo_a.max(*lo_b), hi_a.min(*hi_b));
        let (ba, bb) = (split_into_blocks(ra, opts.blocks)?, split_into_blocks(rb, opts.blocks)?);
        let joint: Vec<PairedBlocks> = ba.into_iter().zip(bb).collect();
        let est = jackknife_vec(&joint, |g: &[PairedBlocks]| {
            let pick = |f: &dyn Fn(&PairedBlocks) -> &Vec<Run>| g.iter().map(|x| f(x).as_slice()).collect::<Vec<_>>();
            let mha = MultiHistogram::solve(&merge_groups(&pick(&|x| &x.0)))?;
            let mhb = MultiHistogram::solve(&merge_groups(&pick(&|x| &x.1)))?;
            let u = |mh: &MultiHistogram, t: f64| mh.at_temperature(t).map(|r| r.averages.binder());
            let found = crossings(|t| u(&mha, t), |t| u(&mhb, t), lo, hi, 31)?;
            Ok::<_, StatsError>(vec![steepest_crossing(&found, lo, hi)?.x])
        });
        match est {
            Ok(e) => crossing_rows.push(vec![a.0.as_str().into(), a.1.into(), b.1.into(), e[0].value.into(), e[0].error.into()]),
            Err(e) => report.notes.push(format!("Binder crossing {} L_N = {} and {}: {e}", a.0, a.1, b.1)),
        }
    }
    write_table(&out.join("crossings.csv"), &["layout", "n_side_1", "n_side_2", "temperature", "temperature_err"], &crossing_rows)?;
    Ok(())
}

/// Radially binned height spectra averaged over the runs of each group, with the collapse.
fn spectrum_table(groups: &BTreeMap<Key, Vec<RunData>>, out: &Path) -> Result<(), AnalyzeError> {
    let mut rows = Vec::new();
    for (Key(layout, n_side, t), runs) in groups {
        let spectra: Vec<&Vec<RadialBin>> = runs.iter().filter_map(|r| r.spectrum.as_ref()).collect();
        let Some(first) = spectra.first() else { continue };
        let m = &runs[0].meta;
        let scale = ThermalScale::from_lattice_constants(m.k, m.kappa, *t);
        for (b, bin) in first.iter().enumerate() {
            let vals: Vec<(f64, f64, f64)> = spectra.iter().filter_map(|s| s.get(b)).map(|x| (x.q, x.power, x.area_q4_power)).collect();
            let n = vals.len() as f64;
            let mean = |f: &dyn Fn(&(f64, f64, f64)) -> f64| vals.iter().map(f).sum::<f64>() / n;
            let (q, power, aq4) = (mean(&|v| v.0), mean(&|v| v.1), mean(&|v| v.2));
            let err = (vals.len() >= 2).then(|| (vals.iter().map(|v| (v.1 - power).powi(2)).sum::<f64>() / (n * (n - 1.0))).sqrt());
            let _ = bin;
            rows.push(vec![layout.as_str().into(), (*n_side).into(), (*t).into(), q.into(), (q / scale.q_th()).into(), power.into(), err.into(), (aq4 * m.kappa / t).into()]);
        }
    }
    write_table(&out.join("spectrum.csv"), &["layout", "n_side", "temperature", "q", "q_over_qth", "h2", "h2_err", "collapse"], &rows)?;
    Ok(())
}

/// Every frame (before the discard) of the first run of each group and initial state; `run` is the
/// run's index within its group.
fn traces_table(groups: &BTreeMap<Key, Vec<RunData>>, disordered: &BTreeMap<Key, Vec<RunData>>, out: &Path) -> Result<(), AnalyzeError> {
    let mut rows = Vec::new();
    let mut all: BTreeMap<&Key, Vec<&RunData>> = BTreeMap::new();
    for (k, runs) in groups.iter().chain(disordered) {
        all.entry(k).or_default().extend(runs);
    }
    for (Key(layout, n_side, t), runs) in all {
        let mut seen = Vec::new();
        for (k, r) in runs.iter().enumerate() {
            let init = r.meta.init_state.clone().unwrap_or_else(|| "unknown".into());
            if seen.contains(&init) {
                continue;
            }
            seen.push(init.clone());
            let n = (n_side * n_side) as f64;
            for i in 0..r.frames.len() {
                rows.push(vec![layout.as_str().into(), (*n_side).into(), (*t).into(), k.into(), init.as_str().into(),
                    r.frames.step[i].into(), (r.frames.energy[i] / n).into(), r.frames.m_st[i].into()]);
            }
        }
    }
    write_table(&out.join("traces.csv"), &["layout", "n_side", "temperature", "run", "init", "step", "energy_per_node", "m_st"], &rows)?;
    Ok(())
}

//! `pucker-analyze reduce`: stream each trajectory once through the per-frame reducers and write
//! its tables (frames, height spectrum, snapshots, run metadata) into the output folder.
//!
//! Model parameters come from the file when it carries them (our MCAP run info); otherwise from a
//! manifest row (`--manifest`, CSV or TOML with the columns file, L_N, layout, eps, T, run) or the
//! flags. `L_N` is inferred from the particle count and checked against the first frame's
//! positions. Files are reduced in parallel; memory is a few frames per file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use pucker::geometry::PeriodicBox;
use pucker::lattice::{Lattice, Layout, ModelParams};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use crate::error::AnalyzeError;
use crate::formats::{self, Frame, OpenOptions};
use crate::observables::{EnergySource, FrameSeries, FrameView, HeightSpectrum, Snapshots};
use crate::table::{self, OutputOptions, Reduction, RunMetadata, RunSource};

/// What is known about a run besides its frames; every field optional.
#[derive(Clone, Debug, Default, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunParams {
    /// Trajectory path (manifest rows only).
    #[serde(default)]
    pub file: Option<PathBuf>,
    /// Nodes per side.
    #[serde(default, rename = "L_N")]
    pub n_side: Option<usize>,
    /// Layout name.
    #[serde(default)]
    pub layout: Option<String>,
    /// Dilation strain.
    #[serde(default)]
    pub eps: Option<f64>,
    /// Spring constant.
    #[serde(default)]
    pub k: Option<f64>,
    /// Bending rigidity κ̂.
    #[serde(default)]
    pub kappa: Option<f64>,
    /// Temperature.
    #[serde(default, rename = "T")]
    pub temperature: Option<f64>,
    /// Run identifier (output file stem).
    #[serde(default)]
    pub run: Option<String>,
    /// Relaxed area A0.
    #[serde(default)]
    pub a0: Option<f64>,
}

impl RunParams {
    /// `self` with unset fields from `base`.
    pub fn or(self, base: &RunParams) -> RunParams {
        RunParams {
            file: self.file.or(base.file.clone()),
            n_side: self.n_side.or(base.n_side),
            layout: self.layout.or(base.layout.clone()),
            eps: self.eps.or(base.eps),
            k: self.k.or(base.k),
            kappa: self.kappa.or(base.kappa),
            temperature: self.temperature.or(base.temperature),
            run: self.run.or(base.run.clone()),
            a0: self.a0.or(base.a0),
        }
    }
}

/// How energies are obtained.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EnergyChoice {
    /// Logged when the first frame has a logged energy, else recomputed.
    Auto,
    /// From the file only.
    Logged,
    /// Recomputed from positions with the model.
    Recompute,
    /// Both, failing beyond the relative tolerance.
    CrossCheck(f64),
}

/// Options of `reduce`.
#[derive(Clone, Debug)]
pub struct ReduceOptions {
    /// Output folder.
    pub out: PathBuf,
    /// Format name, when extensions do not say.
    pub format: Option<String>,
    /// Parameters from flags (apply to every file).
    pub flags: RunParams,
    /// Manifest rows by file.
    pub manifest: Option<PathBuf>,
    /// Energy source.
    pub energy: EnergyChoice,
    /// CSV copies of every table.
    pub csv: bool,
    /// Accumulate the height spectrum (one FFT per frame).
    pub spectrum: bool,
    /// Write the full-grid spectrum too.
    pub spectrum_grid: bool,
    /// Extra snapshot steps (the first and last frames are always kept).
    pub snapshot_steps: Vec<u64>,
    /// Time step for formats that store only steps.
    pub dt: Option<f64>,
}

/// Read a manifest: CSV with a header naming columns among file, L_N, layout, eps, k, kappa, T,
/// run, a0; or TOML with `[[run]]` tables of the same keys. Relative file paths are relative to
/// the manifest. Every listed file must exist.
pub fn read_manifest(path: &Path) -> Result<Vec<RunParams>, AnalyzeError> {
    let text = std::fs::read_to_string(path).map_err(|e| AnalyzeError::Usage(format!("manifest {}: {e}", path.display())))?;
    let base = path.parent().unwrap_or(Path::new(""));
    let mut rows: Vec<RunParams> = if path.extension().is_some_and(|e| e == "toml") {
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Manifest {
            run: Vec<RunParams>,
        }
        toml::from_str::<Manifest>(&text).map_err(|e| AnalyzeError::Usage(format!("manifest {}: {}", path.display(), e.message().trim())))?.run
    } else {
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
        let Some((_, header)) = lines.next() else { return Err(AnalyzeError::Usage(format!("manifest {}: empty", path.display()))) };
        let cols: Vec<&str> = header.split(',').map(str::trim).collect();
        let mut rows = Vec::new();
        for (i, line) in lines {
            let mut row = RunParams::default();
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            if fields.len() != cols.len() {
                return Err(AnalyzeError::Usage(format!("manifest {}: line {}: {} fields, the header has {}", path.display(), i + 1, fields.len(), cols.len())));
            }
            for (c, v) in cols.iter().zip(fields) {
                let num = |v: &str| v.parse::<f64>().map_err(|_| AnalyzeError::Usage(format!("manifest {}: line {}: column {c}: `{v}` is not a number", path.display(), i + 1)));
                match *c {
                    "file" => row.file = Some(PathBuf::from(v)),
                    "L_N" => row.n_side = Some(v.parse().map_err(|_| AnalyzeError::Usage(format!("manifest {}: line {}: column L_N: `{v}` is not an integer", path.display(), i + 1)))?),
                    "layout" => row.layout = Some(v.to_string()),
                    "eps" => row.eps = Some(num(v)?),
                    "k" => row.k = Some(num(v)?),
                    "kappa" => row.kappa = Some(num(v)?),
                    "T" => row.temperature = Some(num(v)?),
                    "run" => row.run = Some(v.to_string()),
                    "a0" => row.a0 = Some(num(v)?),
                    other => return Err(AnalyzeError::Usage(format!("manifest {}: unknown column `{other}` (known: file, L_N, layout, eps, k, kappa, T, run, a0)", path.display()))),
                }
            }
            rows.push(row);
        }
        rows
    };
    for (i, row) in rows.iter_mut().enumerate() {
        let Some(file) = &row.file else { return Err(AnalyzeError::Usage(format!("manifest {}: entry {} has no file", path.display(), i + 1))) };
        let resolved = if file.is_relative() { base.join(file) } else { file.clone() };
        if !resolved.exists() {
            return Err(AnalyzeError::Usage(format!("manifest {}: entry {}: file {} does not exist", path.display(), i + 1, resolved.display())));
        }
        row.file = Some(resolved);
    }
    Ok(rows)
}

fn layout_of(info: i32) -> Option<&'static str> {
    match pucker_schema::Layout::try_from(info).ok()? {
        pucker_schema::Layout::Pristine => Some("pristine"),
        pucker_schema::Layout::Positive => Some("positive"),
        pucker_schema::Layout::Negative => Some("negative"),
        pucker_schema::Layout::Unspecified => None,
    }
}

/// The reducers' view of a decoded frame whose box is `cell` (made by the caller from `lx`, `ly`).
fn view_of<'a>(frame: &'a Frame, cell: &'a PeriodicBox) -> FrameView<'a> {
    FrameView { step: frame.step, time: frame.time, cell, positions: &frame.positions, logged_energy: frame.potential_energy }
}

/// Reduce one trajectory; returns its metadata. `progress` counts its frames: its length grows
/// by the file's frame count when the format knows it, else frame by frame.
pub fn reduce_file(path: &Path, given: &RunParams, opts: &ReduceOptions, progress: Option<&ProgressBar>) -> Result<RunMetadata, AnalyzeError> {
    let mut reader = formats::open_with(path, opts.format.as_deref(), &OpenOptions { dt: opts.dt })?;
    let counted = reader.frame_count();
    if let (Some(bar), Some(n)) = (progress, counted) {
        bar.inc_length(n);
    }
    let mut p = given.clone();
    let (mut init_state, mut seed) = (None, None);
    if let Some(info) = reader.run_info() {
        let from_file = RunParams {
            file: None,
            n_side: Some(info.n_side as usize),
            layout: layout_of(info.layout).map(str::to_string),
            eps: Some(info.eps),
            k: Some(info.k),
            kappa: Some(info.kappa),
            temperature: Some(info.temperature),
            run: None,
            a0: (info.relaxed_area > 0.0).then_some(info.relaxed_area),
        };
        p = from_file.or(&p);
        init_state = Some(info.init_state.clone());
        seed = Some(info.seed);
    }
    let mut frame = Frame::new();
    if !reader.read_next(&mut frame)? {
        return Err(AnalyzeError::Data(format!("{}: no frames", path.display())));
    }
    let fit = formats::infer_lattice(path, &frame)?;
    if let Some(n) = p.n_side.filter(|&n| n != fit.l_n) {
        return Err(AnalyzeError::Usage(format!("{}: L_N = {n} was given but the file holds {} = {}² nodes", path.display(), fit.l_n * fit.l_n, fit.l_n)));
    }
    let layout_name = p.layout.clone().ok_or_else(|| AnalyzeError::Usage(format!("{}: the layout is unknown: give --layout or a manifest row", path.display())))?;
    let layout = Layout::from_name(&layout_name).ok_or_else(|| AnalyzeError::Usage(format!("{}: unknown layout `{layout_name}` (pristine, positive or negative)", path.display())))?;
    let mut params = ModelParams::paper(fit.l_n, layout);
    params.eps = p.eps.unwrap_or(params.eps);
    params.k = p.k.unwrap_or(params.k);
    params.kappa = p.kappa.unwrap_or(params.kappa);
    let lattice = Lattice::new(params).map_err(|e| AnalyzeError::Usage(format!("{}: {e}", path.display())))?;
    let source = match opts.energy {
        EnergyChoice::Auto if frame.potential_energy.is_some() => EnergySource::Logged,
        EnergyChoice::Auto | EnergyChoice::Recompute => EnergySource::Recomputed,
        EnergyChoice::Logged => EnergySource::Logged,
        EnergyChoice::CrossCheck(tolerance) => EnergySource::CrossCheck { tolerance },
    };
    let mut series = FrameSeries::new(lattice.clone(), source);
    let mut spectrum = opts.spectrum.then(|| HeightSpectrum::new(&lattice));
    let mut steps = vec![frame.step];
    steps.extend(&opts.snapshot_steps);
    let mut snapshots = Snapshots::new(lattice.clone(), &steps);
    let observe = |e: crate::observables::ObservableError| AnalyzeError::Observable(format!("{}: {e}", path.display()));
    let format_name = reader.metadata().name;
    // Two stages, one frame apart: a reader thread decodes a frame and feeds the series and the
    // snapshots while it is still in that core's cache; this thread then feeds the spectrum. At
    // most two frames queue between them, and frames come back to the reader to be refilled (no
    // allocation per frame). A frame's data crosses between cores once; splitting each frame's
    // series and spectrum between two threads instead moved it twice and was slower (issue 4 notes).
    let (to_spectrum, frames_in) = std::sync::mpsc::sync_channel::<Frame>(2);
    let (recycle, recycled) = std::sync::mpsc::channel::<Frame>();
    let mut last = Frame::new();
    let consumed = std::thread::scope(|scope| {
        let (series, snapshots) = (&mut series, &mut snapshots);
        let producer = scope.spawn(move || -> Result<(), AnalyzeError> {
            loop {
                let cell = PeriodicBox::new(frame.lx, frame.ly);
                let view = view_of(&frame, &cell);
                series.feed(&view).map_err(observe)?;
                snapshots.feed(&view).map_err(observe)?;
                if let Some(bar) = progress {
                    if counted.is_none() {
                        bar.inc_length(1);
                    }
                    bar.inc(1);
                }
                // A send fails only once the spectrum stage has stopped on an error of its own.
                if to_spectrum.send(frame).is_err() {
                    return Ok(());
                }
                frame = recycled.try_recv().unwrap_or_default();
                if !reader.read_next(&mut frame)? {
                    return Ok(());
                }
            }
        });
        let mut result = Ok(());
        for next in &frames_in {
            if let Some(s) = spectrum.as_mut() {
                let cell = PeriodicBox::new(next.lx, next.ly);
                result = s.feed(&view_of(&next, &cell)).map_err(observe);
            }
            // A send fails only once the reader has stopped, and then the frame is not needed.
            let _ = recycle.send(std::mem::replace(&mut last, next));
            if result.is_err() {
                break;
            }
        }
        drop(frames_in);
        let produced = producer.join().unwrap_or_else(|_| Err(AnalyzeError::Data(format!("{}: the reader thread failed", path.display()))));
        produced.and(result)
    });
    consumed?;
    // The last frame (now in `last`) is always a snapshot: the most equilibrated picture.
    let mut snaps = snapshots.finish();
    if !snaps.snapshots.iter().any(|s| s.step == last.step) {
        let mut final_snap = Snapshots::new(lattice.clone(), &[last.step]);
        let cell = PeriodicBox::new(last.lx, last.ly);
        final_snap.feed(&view_of(&last, &cell)).map_err(observe)?;
        snaps.snapshots.extend(final_snap.finish().snapshots);
    }
    let frames = series.finish();
    let spectrum = spectrum.map(HeightSpectrum::finish);
    let stem = p.run.clone().unwrap_or_else(|| path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "run".into()));
    let run_source = RunSource {
        run_id: stem.clone(),
        source_file: path.display().to_string(),
        format: format_name.to_string(),
        temperature: p.temperature,
        relaxed_area: p.a0,
        init_state,
        seed,
    };
    let reduction = Reduction { params: &params, energy_source: source, frames: &frames, spectrum: spectrum.as_ref(), snapshots: Some(&snaps) };
    Ok(table::write_reduction(&opts.out, &stem, &run_source, &reduction, OutputOptions { csv: opts.csv, spectrum_grid: opts.spectrum_grid })?)
}

/// Reduce every file (and every manifest row) in parallel, in input order.
pub fn reduce(files: &[PathBuf], opts: &ReduceOptions) -> Result<Vec<RunMetadata>, AnalyzeError> {
    let mut jobs: Vec<(PathBuf, RunParams)> = files.iter().map(|f| (f.clone(), opts.flags.clone())).collect();
    if let Some(m) = &opts.manifest {
        for row in read_manifest(m)? {
            let file = row.file.clone().unwrap_or_default();
            jobs.push((file, row.or(&opts.flags)));
        }
    }
    reduce_jobs(jobs, opts)
}

/// Reduce `(file, parameters)` jobs in parallel; the first error (in input order) is returned after
/// all finish.
pub fn reduce_jobs(jobs: Vec<(PathBuf, RunParams)>, opts: &ReduceOptions) -> Result<Vec<RunMetadata>, AnalyzeError> {
    std::fs::create_dir_all(&opts.out).map_err(|e| AnalyzeError::Usage(format!("{}: {e}", opts.out.display())))?;
    if jobs.is_empty() {
        return Err(AnalyzeError::Usage("no input files: give trajectories or --manifest".into()));
    }
    // Two inputs must not write the same run id.
    let mut stems = BTreeMap::new();
    for (f, p) in &jobs {
        let stem = p.run.clone().unwrap_or_else(|| f.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default());
        if let Some(other) = stems.insert(stem.clone(), f.clone()) {
            return Err(AnalyzeError::Usage(format!("{} and {} would both be written as run `{stem}`: give run ids (manifest column run)", other.display(), f.display())));
        }
    }
    let bar = std::io::IsTerminal::is_terminal(&std::io::stderr()).then(|| {
        let b = ProgressBar::new(0);
        b.set_style(ProgressStyle::with_template("reduce: {bar:40} {pos}/{len} frames  {per_sec}  ETA {eta}").unwrap_or_else(|_| ProgressStyle::default_bar()));
        b
    });
    let results: Vec<Result<RunMetadata, AnalyzeError>> = jobs.par_iter().map(|(f, p)| reduce_file(f, p, opts, bar.as_ref())).collect();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    results.into_iter().collect()
}

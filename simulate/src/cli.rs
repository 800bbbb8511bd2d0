//! Command-line interface of `pucker-simulate`.

use clap::{Parser, Subcommand};
use std::path::PathBuf;

use crate::config::{RunConfig, Settings};
use crate::error::SimError;

/// Zero-temperature relaxation and zero-pressure NPT molecular dynamics of puckered sheets.
#[derive(Debug, Parser)]
#[command(name = "pucker-simulate", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Sub-commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Relax positions and box to zero force and stress (FIRE or L-BFGS) and write the relaxed state.
    Relax {
        /// TOML file with the same keys as the flags.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Print the summary as one JSON object.
        #[arg(long)]
        json: bool,
        /// Settings.
        #[command(flatten)]
        settings: Settings,
    },
    /// Relax (or read --from), then run NPT at zero in-plane pressure (or NVE) and write MCAP.
    Run {
        /// TOML file with the same keys as the flags.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Continue a killed run from its last checkpoint (skip it if it is complete).
        #[arg(long)]
        resume: bool,
        /// Overwrite an existing --out (without it, an existing trajectory is never replaced).
        #[arg(long, conflicts_with = "resume")]
        force: bool,
        /// Worker threads (results do not depend on it) [default: all cores].
        #[arg(long)]
        threads: Option<usize>,
        /// Settings.
        #[command(flatten)]
        settings: Settings,
    },
    /// Write one run (the flags of `run`) as input for another engine: LAMMPS or HOOMD-blue 4.
    Export {
        /// Engine to write for.
        #[arg(long, value_enum)]
        engine: crate::export::Engine,
        /// TOML file with the same keys as the flags.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Print the summary as one JSON object.
        #[arg(long)]
        json: bool,
        /// Settings; `--out` is the folder to write [default: out/export-ENGINE].
        #[command(flatten)]
        settings: Settings,
    },
    /// Run every simulation of a study file (skips complete runs, resumes killed ones), or write
    /// it as a job array for a cluster (`--emit slurm`).
    Study {
        /// Study file (TOML), e.g. studies/quick.toml.
        file: PathBuf,
        /// Write a job array (array.slurm, task.sh, manifest.csv) instead of running.
        #[arg(long, value_enum)]
        emit: Option<Emit>,
        /// Engine of the emitted tasks.
        #[arg(long, value_enum, default_value = "pucker")]
        engine: crate::cluster::StudyEngine,
        /// Output folder [default: the study's, `out/NAME`].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Resources of each emitted task.
        #[command(flatten)]
        resources: crate::cluster::Resources,
    },
    /// Print force-evaluation and MD throughput (node-steps/s) and peak memory.
    Bench {
        /// Sizes L_N to measure.
        #[arg(long, value_delimiter = ',', default_value = "48,96,192")]
        sizes: Vec<usize>,
        /// Seconds per measurement.
        #[arg(long, default_value_t = 2.0)]
        seconds: f64,
    },
}

/// What `study --emit` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Emit {
    /// A Slurm job array, one task per run.
    Slurm,
}

fn settings_with_file(settings: Settings, config: Option<&PathBuf>) -> Result<Settings, SimError> {
    Ok(match config {
        Some(path) => settings.or(Settings::from_file(path)?),
        None => settings,
    })
}

/// Run the command line; returns what to print on success.
pub fn run(cli: Cli) -> Result<String, SimError> {
    match cli.command {
        Command::Relax { config, json, settings } => {
            let cfg = RunConfig::resolve(settings_with_file(settings, config.as_ref())?, true)?;
            let s = crate::run::relax_command(&cfg, true)?;
            Ok(if json {
                serde_json::to_string(&s).unwrap_or_default()
            } else {
                format!(
                    "relaxed {} sheet, L_N = {}: E/N = {:.9}, E/N_I = {:.9}, box {:.6} × {:.6}, A0 = {:.6}, h0 = {:.5}, m_st = {}, {} {} iterations{}\nwrote {}",
                    cfg.model.layout, cfg.model.n_side, s.energy_per_node, s.energy_per_spin, s.lx, s.ly, s.area, s.h0, s.m_st, s.iterations, s.minimizer,
                    s.hessian_min_eigenvalue.map_or(String::new(), |l| format!(", lowest Hessian eigenvalue {l:.6e}")), cfg.out.display()
                )
            })
        }
        Command::Run { config, resume, force, threads, settings } => {
            let cfg = RunConfig::resolve(settings_with_file(settings, config.as_ref())?.with_relaxed_state()?, false)?;
            if cfg.out.exists() && !resume && !force {
                return Err(SimError::Config(format!("{} exists: give --force to overwrite it, or --resume to check that it is complete", cfg.out.display())));
            }
            let go = || crate::run::run_command(&cfg, resume);
            let s = match threads {
                Some(t) => rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build()
                    .map_err(|e| SimError::Config(format!("--threads {t}: {e}")))?
                    .install(go)?,
                None => go()?,
            };
            if s.complete_already {
                return Ok(format!("{} is complete already ({} steps, A0 = {:.6}): nothing to do", s.out, s.steps, s.relaxed_area));
            }
            Ok(format!("{} {} steps, A0 = {:.6}\nwrote {}", if s.resumed { "resumed;" } else { "ran" }, s.steps, s.relaxed_area, s.out))
        }
        Command::Export { engine, config, json, settings } => {
            let settings = settings_with_file(settings, config.as_ref())?;
            let dir = settings.out.clone().unwrap_or_else(|| PathBuf::from(format!("out/export-{}", engine.name())));
            let cfg = RunConfig::resolve(settings, false)?;
            let s = crate::export::export_command(&cfg, engine, &dir, &crate::export::run_id(&dir))?;
            Ok(if json {
                serde_json::to_string(&s).unwrap_or_default()
            } else {
                format!(
                    "exported {} sheet, L_N = {}, T = {} for {}: E/N = {:.12}, A0 = {:.9}\nwrote {}\nrun it with: (cd {} && {})",
                    cfg.model.layout, cfg.model.n_side, cfg.temperature, engine.name(), s.energy_per_node, s.a0,
                    s.files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(", "), dir.display(), engine.command()
                )
            })
        }
        Command::Study { file, emit, engine, out, resources } => {
            let mut study = crate::study::Study::from_file(&file)?;
            if out.is_some() {
                study.out = out;
            }
            match emit {
                Some(Emit::Slurm) => {
                    let e = crate::cluster::emit_slurm(&study, engine, &study.out_dir(), &resources)?;
                    let d = e.dir.display();
                    Ok(format!(
                        "study {}: {} tasks\nwrote {d}/array.slurm, {d}/task.sh, {d}/manifest.csv\nsubmit: sbatch {d}/array.slurm   (or: seq 0 {} | parallel bash {d}/task.sh {{}})",
                        study.name, e.tasks, e.tasks.saturating_sub(1)
                    ))
                }
                None if engine != crate::cluster::StudyEngine::Pucker => {
                    Err(SimError::Config("--engine lammps or hoomd needs --emit slurm: the local runner uses pucker's own engine".into()))
                }
                None => {
                    let computed = crate::study::run_study(&study)?;
                    Ok(format!("study {}: {} runs computed, {} in all\nwrote {}", study.name, computed, study.runs().len(), study.out_dir().join("runs").display()))
                }
            }
        }
        Command::Bench { sizes, seconds } => {
            let rows = crate::bench::bench(&sizes, seconds).map_err(SimError::Config)?;
            let mut out = String::from("L_N  layout    threads  evals/s    M node-evals/s  M node-steps/s\n");
            for r in rows {
                out += &format!(
                    "{:<4} {:<9} {:<8} {:<10.0} {:<15.2} {:.2}\n",
                    r.n_side, r.layout, r.threads, r.evaluations_per_s, r.node_evaluations_per_s / 1e6, r.node_steps_per_s / 1e6
                );
            }
            if let Some(kb) = crate::bench::peak_rss_kb() {
                out += &format!("peak resident memory: {:.1} MB\n", kb as f64 / 1024.0);
            }
            Ok(out)
        }
    }
}

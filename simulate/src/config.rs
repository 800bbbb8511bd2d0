//! Run configuration: defaults ← study/config file (TOML) ← command-line flags.
//!
//! Every key of the TOML file has a flag of the same name (with `-` for `_`); unknown keys are an
//! error naming the file and the key. The resolved configuration is written, as TOML, into every
//! output (`RunInfo.config_toml`), so a run can be repeated from its file alone.

use pucker::energy::Compute;
use pucker::init::InitialState;
use pucker::lattice::{Layout, ModelParams};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::error::SimError;
use crate::md::{Coupling, Ensemble, IntegratorSettings};
use crate::relax::{Minimizer, MinimizerSettings};

/// Every setting of a run; each `None` falls back to the next source (file, then default).
///
/// The settings come in three groups, so that each command takes (and its `--help` lists) only
/// its own: [`SheetSettings`] (every command), [`RelaxSettings`] (FIRE: `relax`, and `run` and
/// `export` when they relax first) and [`MdSettings`] (`run`, `export`). A TOML file holds the keys
/// of all three in one flat table (see [`Settings::from_table`]).
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
pub struct Settings {
    /// The sheet, its start and the output.
    #[serde(flatten)]
    pub sheet: SheetSettings,
    /// The molecular dynamics.
    #[serde(flatten)]
    pub md: MdSettings,
    /// The FIRE relaxation.
    #[serde(flatten)]
    pub relax: RelaxSettings,
}

/// The sheet, its initial state and the output file: the settings of every command.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq, clap::Args)]
#[command(next_help_heading = "Sheet")]
pub struct SheetSettings {
    /// Nodes per side L_N (even, ≥ 4; a multiple of 4 for puckered layouts) [default: 24].
    #[arg(long, alias = "size")]
    #[serde(alias = "size", alias = "L_N")]
    pub n_side: Option<usize>,
    /// Dilation layout [default: positive].
    #[arg(long, value_enum)]
    pub layout: Option<Layout>,
    /// Dilation strain ε [default: +0.1 for positive, −0.1 for negative, 0 for pristine].
    #[arg(long, allow_hyphen_values = true)]
    pub eps: Option<f64>,
    /// Spring constant k [default: 100].
    #[arg(long)]
    pub k: Option<f64>,
    /// Bending rigidity κ̂ [default: 1].
    #[arg(long)]
    pub kappa: Option<f64>,
    /// Random seed for the jitter and the velocities [default: 1].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Initial state: afm, fm or random [default: afm].
    #[arg(long)]
    pub init: Option<String>,
    /// Box coupling: coupled (Lx = Ly) or independent, in FIRE and the barostat [default: coupled].
    #[arg(long)]
    pub coupling: Option<String>,
    /// Output trajectory (MCAP) [default: out/run.mcap, or out/relaxed.mcap for relax].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Stored position precision: f32 or f64 [default: f32; relax writes f64].
    #[arg(long)]
    pub precision: Option<String>,
    /// Chunk compression: zstd or none [default: zstd].
    #[arg(long)]
    pub compression: Option<String>,
}

/// Molecular dynamics: the settings of `run` and `export`.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq, clap::Args)]
#[command(next_help_heading = "Molecular dynamics")]
pub struct MdSettings {
    /// Temperature T (k_B = 1) [default: 0.2].
    #[arg(long)]
    #[serde(alias = "T")]
    pub temperature: Option<f64>,
    /// MD steps after the start [default: 100000].
    #[arg(long)]
    pub steps: Option<u64>,
    /// MD time step [default: 0.001, whose α_T and T_c(L) biases are below 0.005 and the error of
    /// T_c(L) in docs/accuracy.md; 0.002 is twice as fast, for exploring].
    #[arg(long)]
    pub dt: Option<f64>,
    /// Start from the relaxed state in this MCAP file instead of relaxing first.
    #[arg(long)]
    pub from: Option<PathBuf>,
    /// Steps between frames [default: 1000].
    #[arg(long)]
    pub frame_every: Option<u64>,
    /// Steps between thermo samples [default: 100].
    #[arg(long)]
    pub thermo_every: Option<u64>,
    /// Steps between checkpoints (each ends a chunk; a kill loses at most this much) [default: 10000].
    #[arg(long)]
    pub checkpoint_every: Option<u64>,
    /// Ensemble: npt or nve [default: npt].
    #[arg(long)]
    pub ensemble: Option<String>,
    /// Thermostat time constant τ [default: 0.2].
    #[arg(long)]
    pub tau: Option<f64>,
    /// Barostat time constant τ_P [default: 1.0].
    #[arg(long)]
    pub tau_p: Option<f64>,
    /// Length of each Nosé–Hoover chain [default: 3].
    #[arg(long)]
    pub chain_length: Option<usize>,
    /// Precision of the force kernel of the dynamics: f64 or f32 (16 lanes, positions relative to
    /// their lattice sites, sums in f64; docs/accuracy.md) [default: f64]; relaxations are f64.
    /// Left out of the stored configuration when f64.
    #[arg(long)]
    #[serde(default, skip_serializing_if = "is_f64_compute")]
    pub compute: Option<String>,
}

/// Whether the stored configuration may leave `compute` out: unset or the default f64.
fn is_f64_compute(compute: &Option<String>) -> bool {
    compute.as_deref().is_none_or(|c| c == "f64")
}

/// The relaxation of positions and box (FIRE or L-BFGS).
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq, clap::Args)]
#[command(next_help_heading = "Relaxation (FIRE or L-BFGS)")]
pub struct RelaxSettings {
    /// Relaxation algorithm: fire or lbfgs [default: fire].
    #[arg(long)]
    pub minimizer: Option<String>,
    /// FIRE initial time step [default: 0.005].
    #[arg(long)]
    pub fire_dt: Option<f64>,
    /// Relaxation force and stress tolerance [default: 1e-6].
    #[arg(long)]
    pub force_tolerance: Option<f64>,
    /// Relaxation energy-change tolerance per node [default: 1e-10].
    #[arg(long)]
    pub energy_tolerance: Option<f64>,
    /// Relaxation iteration limit [default: 1000000].
    #[arg(long)]
    pub max_iterations: Option<u64>,
}

/// Each group's `or`: `self` with every unset key taken from `base`.
macro_rules! or_each {
    ($t:ident { $($f:ident),* }) => {
        impl $t {
            /// `self` with every unset key taken from `base`.
            pub fn or(self, base: $t) -> $t {
                $t { $($f: self.$f.or(base.$f)),* }
            }
        }
    };
}
or_each!(SheetSettings { n_side, layout, eps, k, kappa, seed, init, coupling, out, precision, compression });
or_each!(MdSettings { temperature, steps, dt, from, frame_every, thermo_every, checkpoint_every, ensemble, tau, tau_p, chain_length, compute });
or_each!(RelaxSettings { minimizer, fire_dt, force_tolerance, energy_tolerance, max_iterations });

/// The keys (and their old spellings) a configuration table may hold: the ids of the flags.
fn known_keys() -> Vec<String> {
    use clap::Args;
    let cmd = MdSettings::augment_args(RelaxSettings::augment_args(SheetSettings::augment_args(clap::Command::new("settings"))));
    cmd.get_arguments().map(|a| a.get_id().to_string()).collect()
}

/// The older spellings of keys, still read (docs/vocabulary.md).
const OLD_KEYS: [&str; 3] = ["size", "L_N", "T"];

impl Settings {
    /// Read a TOML configuration file.
    pub fn from_file(path: &Path) -> Result<Settings, SimError> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::Config(format!("{}: {e}", path.display())))?;
        let table: toml::Table = toml::from_str(&text).map_err(|e| SimError::Config(format!("{}: {}", path.display(), e.message().trim())))?;
        Settings::from_table(table).map_err(|e| SimError::Config(format!("{}: {e}", path.display())))
    }

    /// Settings from a flat TOML table whose keys are the flags' names with `_` for `-`; an
    /// unknown key is an error naming it (serde's `deny_unknown_fields` does not combine with the
    /// flattened groups, so the keys are checked here).
    pub fn from_table(table: toml::Table) -> Result<Settings, String> {
        let known = known_keys();
        if let Some(key) = table.keys().find(|k| !known.contains(k) && !OLD_KEYS.contains(&k.as_str())) {
            return Err(format!("unknown key `{key}` (expected one of {})", known.join(", ")));
        }
        Settings::deserialize(toml::Value::Table(table)).map_err(|e| e.message().trim().to_string())
    }

    /// With `from` set, the sheet's keys (n_side, layout, eps, k, kappa) that are unset taken from
    /// the relaxed-state file's run info, so `run --from relaxed.mcap` needs no other flag; a key
    /// that is set and contradicts the file is an error naming both values.
    pub fn with_relaxed_state(mut self) -> Result<Settings, SimError> {
        let Some(path) = self.md.from.clone() else { return Ok(self) };
        let reader = pucker_schema::TrajectoryReader::open(&path)?;
        let info = reader.run_info();
        let layout = info.model_layout().ok_or_else(|| SimError::Config(format!("{}: the file records no layout", path.display())))?;
        let clash = |key: &str, given: &dyn std::fmt::Display, recorded: &dyn std::fmt::Display| {
            SimError::Config(format!("{key} = {given} contradicts --from {}, which is a relaxed state with {key} = {recorded}", path.display()))
        };
        let sheet = &mut self.sheet;
        let n_side = info.n_side as usize;
        match sheet.n_side {
            Some(n) if n != n_side => return Err(clash("n_side", &n, &n_side)),
            _ => sheet.n_side = Some(n_side),
        }
        match sheet.layout {
            Some(l) if l != layout => return Err(clash("layout", &l, &layout)),
            _ => sheet.layout = Some(layout),
        }
        for (key, slot, recorded) in [("eps", &mut sheet.eps, info.eps), ("k", &mut sheet.k, info.k), ("kappa", &mut sheet.kappa, info.kappa)] {
            match *slot {
                Some(v) if v != recorded => return Err(clash(key, &v, &recorded)),
                _ => *slot = Some(recorded),
            }
        }
        Ok(self)
    }

    /// `self` with every unset key taken from `base`.
    pub fn or(self, base: Settings) -> Settings {
        Settings { sheet: self.sheet.or(base.sheet), md: self.md.or(base.md), relax: self.relax.or(base.relax) }
    }
}

/// The fully resolved configuration of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunConfig {
    /// Model parameters.
    pub model: ModelParams,
    /// Temperature.
    pub temperature: f64,
    /// MD steps.
    pub steps: u64,
    /// Seed.
    pub seed: u64,
    /// Initial state.
    pub init: InitialState,
    /// Relaxed-state file to start from.
    pub from: Option<PathBuf>,
    /// Output path.
    pub out: PathBuf,
    /// Positions stored as f64.
    pub f64_positions: bool,
    /// Frame stride.
    pub frame_every: u64,
    /// Thermo stride.
    pub thermo_every: u64,
    /// Checkpoint stride.
    pub checkpoint_every: u64,
    /// Integrator settings.
    pub integrator: IntegratorSettings,
    /// Relaxation settings.
    pub relax: MinimizerSettings,
    /// zstd chunks.
    pub zstd: bool,
    /// Precision of the force kernel.
    pub compute: Compute,
    /// The resolved settings, every key filled (written into outputs as TOML).
    pub resolved: Settings,
}

fn bad(key: &str, value: impl std::fmt::Display, allowed: &str) -> SimError {
    SimError::Config(format!("invalid {key} = {value}: expected {allowed}"))
}

impl RunConfig {
    /// Resolve settings against the defaults; `relax` selects the relax defaults (f64 output,
    /// out/relaxed.mcap).
    pub fn resolve(settings: Settings, relax: bool) -> Result<RunConfig, SimError> {
        let layout = settings.sheet.layout.unwrap_or(Layout::Positive);
        let default_eps = ModelParams::paper(4, layout).eps;
        // dt = 0.001: the step whose α_T and T_c(L) biases stay below 0.005 and T_c(L)'s error
        // (docs/accuracy.md, 8 independent runs per dt).
        let md_defaults = IntegratorSettings::new(Ensemble::Npt, 0.001, 0.2);
        let s = settings.or(Settings {
            sheet: SheetSettings {
                n_side: Some(24),
                layout: Some(layout),
                eps: Some(default_eps),
                k: Some(100.0),
                kappa: Some(1.0),
                seed: Some(1),
                init: Some("afm".into()),
                coupling: Some("coupled".into()),
                out: Some(PathBuf::from(if relax { "out/relaxed.mcap" } else { "out/run.mcap" })),
                precision: Some(if relax { "f64" } else { "f32" }.into()),
                compression: Some("zstd".into()),
            },
            md: MdSettings {
                temperature: Some(md_defaults.temperature),
                steps: Some(100_000),
                dt: Some(md_defaults.dt),
                from: None,
                frame_every: Some(1000),
                thermo_every: Some(100),
                checkpoint_every: Some(10_000),
                ensemble: Some("npt".into()),
                tau: Some(md_defaults.tau),
                tau_p: Some(md_defaults.tau_p),
                chain_length: Some(md_defaults.chain_length),
                compute: Some("f64".into()),
            },
            relax: RelaxSettings {
                minimizer: Some("fire".into()),
                fire_dt: Some(0.005),
                force_tolerance: Some(1e-6),
                energy_tolerance: Some(1e-10),
                max_iterations: Some(1_000_000),
            },
        });
        // Every key is Some after `or` with a full default, except `from`.
        let get = |v: Option<f64>, key: &str| v.ok_or_else(|| SimError::Config(format!("missing {key}")));
        let model = ModelParams {
            n_side: s.sheet.n_side.unwrap_or(24),
            layout,
            eps: get(s.sheet.eps, "eps")?,
            k: get(s.sheet.k, "k")?,
            kappa: get(s.sheet.kappa, "kappa")?,
        };
        model.validate()?;
        let init_name = s.sheet.init.clone().unwrap_or_default();
        let init = InitialState::from_name(&init_name).ok_or_else(|| bad("init", &init_name, "afm, fm or random"))?;
        let f64_positions = match s.sheet.precision.as_deref() {
            Some("f32") => false,
            Some("f64") => true,
            other => return Err(bad("precision", other.unwrap_or(""), "f32 or f64")),
        };
        let ensemble = match s.md.ensemble.as_deref() {
            Some("npt") => Ensemble::Npt,
            Some("nve") => Ensemble::Nve,
            other => return Err(bad("ensemble", other.unwrap_or(""), "npt or nve")),
        };
        let coupling = match s.sheet.coupling.as_deref() {
            Some("coupled") => Coupling::Coupled,
            Some("independent") => Coupling::Independent,
            other => return Err(bad("coupling", other.unwrap_or(""), "coupled or independent")),
        };
        let compute_name = s.md.compute.clone().unwrap_or_default();
        let compute = Compute::from_name(&compute_name).ok_or_else(|| bad("compute", &compute_name, "f64 or f32"))?;
        let zstd = match s.sheet.compression.as_deref() {
            Some("zstd") => true,
            Some("none") => false,
            other => return Err(bad("compression", other.unwrap_or(""), "zstd or none")),
        };
        let positive = |key: &str, v: Option<f64>| -> Result<f64, SimError> {
            match v {
                Some(x) if x.is_finite() && x > 0.0 => Ok(x),
                Some(x) => Err(bad(key, x, "a positive number")),
                None => Err(SimError::Config(format!("missing {key}"))),
            }
        };
        let stride = |key: &str, v: Option<u64>| -> Result<u64, SimError> {
            match v {
                Some(0) => Err(bad(key, 0, "a positive number of steps")),
                Some(x) => Ok(x),
                None => Err(SimError::Config(format!("missing {key}"))),
            }
        };
        let temperature = positive("temperature", s.md.temperature)?;
        let integrator = IntegratorSettings {
            ensemble,
            dt: positive("dt", s.md.dt)?,
            temperature,
            tau: positive("tau", s.md.tau)?,
            tau_p: positive("tau_p", s.md.tau_p)?,
            pressure: 0.0,
            coupling,
            chain_length: match s.md.chain_length {
                Some(m) if (1..=10).contains(&m) => m,
                other => return Err(bad("chain_length", other.unwrap_or(0), "1 to 10")),
            },
        };
        let relax = MinimizerSettings {
            minimizer: match s.relax.minimizer.as_deref() {
                Some("fire") => Minimizer::Fire,
                Some("lbfgs") => Minimizer::Lbfgs,
                other => return Err(bad("minimizer", other.unwrap_or(""), "fire or lbfgs")),
            },
            dt: positive("fire_dt", s.relax.fire_dt)?,
            dt_max: 10.0 * positive("fire_dt", s.relax.fire_dt)?,
            force_tolerance: positive("force_tolerance", s.relax.force_tolerance)?,
            energy_tolerance: positive("energy_tolerance", s.relax.energy_tolerance)?,
            max_iterations: stride("max_iterations", s.relax.max_iterations)?,
            box_relaxation: Some(coupling),
        };
        Ok(RunConfig {
            model,
            temperature,
            steps: s.md.steps.unwrap_or(0),
            seed: s.sheet.seed.unwrap_or(1),
            init,
            from: s.md.from.clone(),
            out: s.sheet.out.clone().unwrap_or_default(),
            f64_positions,
            frame_every: stride("frame_every", s.md.frame_every)?,
            thermo_every: stride("thermo_every", s.md.thermo_every)?,
            checkpoint_every: stride("checkpoint_every", s.md.checkpoint_every)?,
            integrator,
            relax,
            zstd,
            compute,
            resolved: s,
        })
    }

    /// The resolved configuration as TOML text, without `out`: where a file is written is not part
    /// of what it contains, so the same configuration gives the same bytes under any name.
    pub fn to_toml(&self) -> String {
        let mut stored = self.resolved.clone();
        stored.sheet.out = None;
        toml::to_string(&stored).unwrap_or_default()
    }
}

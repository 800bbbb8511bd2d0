//! Run configuration: defaults ← study/config file (TOML) ← command-line flags.
//!
//! Every key of the TOML file has a flag of the same name (with `-` for `_`); unknown keys are an
//! error naming the file and the key. The resolved configuration is written, as TOML, into every
//! output (`RunInfo.config_toml`), so a run can be repeated from its file alone.

use pucker::init::InitialState;
use pucker::lattice::{Layout, ModelParams};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::error::SimError;
use crate::md::{Coupling, Ensemble, IntegratorSettings};
use crate::relax::{Minimizer, RelaxSettings};

/// Every setting of a run; each `None` falls back to the next source (file, then default).
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq, clap::Args)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// Nodes per side L_N (even, ≥ 4) [default: 24].
    #[arg(long)]
    pub size: Option<usize>,
    /// Dilation layout: pristine, positive or negative [default: positive].
    #[arg(long)]
    pub layout: Option<String>,
    /// Dilation strain ε [default: +0.1 for positive, −0.1 for negative, 0 for pristine].
    #[arg(long, allow_hyphen_values = true)]
    pub eps: Option<f64>,
    /// Spring constant k [default: 100].
    #[arg(long)]
    pub k: Option<f64>,
    /// Bending rigidity κ̂ [default: 1].
    #[arg(long)]
    pub kappa: Option<f64>,
    /// Temperature T (k_B = 1) [default: 0.2].
    #[arg(long)]
    pub temperature: Option<f64>,
    /// MD steps after the start [default: 100000].
    #[arg(long)]
    pub steps: Option<u64>,
    /// MD time step [default: 0.002, the largest within 3σ of dt = 0.001 in docs/accuracy.md].
    #[arg(long)]
    pub dt: Option<f64>,
    /// Random seed for the jitter and the velocities [default: 1].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Initial state: afm, fm or random [default: afm].
    #[arg(long)]
    pub init: Option<String>,
    /// Start from the relaxed state in this MCAP file instead of relaxing first.
    #[arg(long)]
    pub from: Option<PathBuf>,
    /// Output trajectory (MCAP) [default: out/run.mcap, or out/relaxed.mcap for relax].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Stored position precision: f32 or f64 [default: f32; relax writes f64].
    #[arg(long)]
    pub precision: Option<String>,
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
    /// Box coupling: coupled (Lx = Ly) or independent [default: coupled].
    #[arg(long)]
    pub coupling: Option<String>,
    /// Length of each Nosé–Hoover chain [default: 3].
    #[arg(long)]
    pub chain_length: Option<usize>,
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
    /// Chunk compression: zstd or none [default: zstd].
    #[arg(long)]
    pub compression: Option<String>,
}

impl Settings {
    /// Read a TOML configuration file.
    pub fn from_file(path: &Path) -> Result<Settings, SimError> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::Config(format!("{}: {e}", path.display())))?;
        toml::from_str(&text).map_err(|e| SimError::Config(format!("{}: {}", path.display(), e.message().trim())))
    }

    /// With `from` set, the sheet's keys (size, layout, eps, k, kappa) that are unset taken from the
    /// relaxed-state file's run info, so `run --from relaxed.mcap` needs no other flag; a key that
    /// is set and contradicts the file is an error naming both values.
    pub fn with_relaxed_state(mut self) -> Result<Settings, SimError> {
        let Some(path) = self.from.clone() else { return Ok(self) };
        let reader = pucker_schema::TrajectoryReader::open(&path)?;
        let info = reader.run_info();
        let layout = match info.layout() {
            pucker_schema::Layout::Pristine => "pristine",
            pucker_schema::Layout::Positive => "positive",
            pucker_schema::Layout::Negative => "negative",
            pucker_schema::Layout::Unspecified => {
                return Err(SimError::Config(format!("{}: the file records no layout", path.display())));
            }
        };
        let clash = |key: &str, given: &dyn std::fmt::Display, recorded: &dyn std::fmt::Display| {
            SimError::Config(format!("{key} = {given} contradicts --from {}, which is a relaxed state with {key} = {recorded}", path.display()))
        };
        let size = info.n_side as usize;
        match self.size {
            Some(n) if n != size => return Err(clash("size", &n, &size)),
            _ => self.size = Some(size),
        }
        match &self.layout {
            Some(l) if l != layout => return Err(clash("layout", l, &layout)),
            _ => self.layout = Some(layout.into()),
        }
        for (key, slot, recorded) in [("eps", &mut self.eps, info.eps), ("k", &mut self.k, info.k), ("kappa", &mut self.kappa, info.kappa)] {
            match *slot {
                Some(v) if v != recorded => return Err(clash(key, &v, &recorded)),
                _ => *slot = Some(recorded),
            }
        }
        Ok(self)
    }

    /// `self` with every unset key taken from `base`.
    pub fn or(self, base: Settings) -> Settings {
        macro_rules! pick {
            ($($f:ident),*) => { Settings { $($f: self.$f.or(base.$f)),* } };
        }
        pick!(size, layout, eps, k, kappa, temperature, steps, dt, seed, init, from, out, precision, frame_every,
            thermo_every, checkpoint_every, ensemble, tau, tau_p, coupling, chain_length, minimizer, fire_dt, force_tolerance,
            energy_tolerance, max_iterations, compression)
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
    pub relax: RelaxSettings,
    /// zstd chunks.
    pub zstd: bool,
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
        let layout_name = settings.layout.clone().unwrap_or_else(|| "positive".into());
        let layout = Layout::from_name(&layout_name).ok_or_else(|| bad("layout", &layout_name, "pristine, positive or negative"))?;
        let default_eps = ModelParams::paper(4, layout).eps;
        let md_defaults = IntegratorSettings::new(Ensemble::Npt, 0.002, 0.2);
        let s = settings.or(Settings {
            size: Some(24),
            layout: Some(layout_name),
            eps: Some(default_eps),
            k: Some(100.0),
            kappa: Some(1.0),
            temperature: Some(md_defaults.temperature),
            steps: Some(100_000),
            dt: Some(md_defaults.dt),
            seed: Some(1),
            init: Some("afm".into()),
            from: None,
            out: Some(PathBuf::from(if relax { "out/relaxed.mcap" } else { "out/run.mcap" })),
            precision: Some(if relax { "f64" } else { "f32" }.into()),
            frame_every: Some(1000),
            thermo_every: Some(100),
            checkpoint_every: Some(10_000),
            ensemble: Some("npt".into()),
            tau: Some(md_defaults.tau),
            tau_p: Some(md_defaults.tau_p),
            coupling: Some("coupled".into()),
            chain_length: Some(md_defaults.chain_length),
            minimizer: Some("fire".into()),
            fire_dt: Some(0.005),
            force_tolerance: Some(1e-6),
            energy_tolerance: Some(1e-10),
            max_iterations: Some(1_000_000),
            compression: Some("zstd".into()),
        });
        // Every key is Some after `or` with a full default, except `from`.
        let get = |v: Option<f64>, key: &str| v.ok_or_else(|| SimError::Config(format!("missing {key}")));
        let model = ModelParams {
            n_side: s.size.unwrap_or(24),
            layout,
            eps: get(s.eps, "eps")?,
            k: get(s.k, "k")?,
            kappa: get(s.kappa, "kappa")?,
        };
        model.validate().map_err(|e| SimError::Config(e.to_string()))?;
        let init_name = s.init.clone().unwrap_or_default();
        let init = InitialState::from_name(&init_name).ok_or_else(|| bad("init", &init_name, "afm, fm or random"))?;
        let f64_positions = match s.precision.as_deref() {
            Some("f32") => false,
            Some("f64") => true,
            other => return Err(bad("precision", other.unwrap_or(""), "f32 or f64")),
        };
        let ensemble = match s.ensemble.as_deref() {
            Some("npt") => Ensemble::Npt,
            Some("nve") => Ensemble::Nve,
            other => return Err(bad("ensemble", other.unwrap_or(""), "npt or nve")),
        };
        let coupling = match s.coupling.as_deref() {
            Some("coupled") => Coupling::Coupled,
            Some("independent") => Coupling::Independent,
            other => return Err(bad("coupling", other.unwrap_or(""), "coupled or independent")),
        };
        let zstd = match s.compression.as_deref() {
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
        let temperature = positive("temperature", s.temperature)?;
        let integrator = IntegratorSettings {
            ensemble,
            dt: positive("dt", s.dt)?,
            temperature,
            tau: positive("tau", s.tau)?,
            tau_p: positive("tau_p", s.tau_p)?,
            pressure: 0.0,
            coupling,
            chain_length: match s.chain_length {
                Some(m) if (1..=10).contains(&m) => m,
                other => return Err(bad("chain_length", other.unwrap_or(0), "1 to 10")),
            },
        };
        let relax = RelaxSettings {
            minimizer: match s.minimizer.as_deref() {
                Some("fire") => Minimizer::Fire,
                Some("lbfgs") => Minimizer::Lbfgs,
                other => return Err(bad("minimizer", other.unwrap_or(""), "fire or lbfgs")),
            },
            dt: positive("fire_dt", s.fire_dt)?,
            dt_max: 10.0 * positive("fire_dt", s.fire_dt)?,
            force_tolerance: positive("force_tolerance", s.force_tolerance)?,
            energy_tolerance: positive("energy_tolerance", s.energy_tolerance)?,
            max_iterations: stride("max_iterations", s.max_iterations)?,
            box_relaxation: Some(coupling),
        };
        Ok(RunConfig {
            model,
            temperature,
            steps: s.steps.unwrap_or(0),
            seed: s.seed.unwrap_or(1),
            init,
            from: s.from.clone(),
            out: s.out.clone().unwrap_or_default(),
            f64_positions,
            frame_every: stride("frame_every", s.frame_every)?,
            thermo_every: stride("thermo_every", s.thermo_every)?,
            checkpoint_every: stride("checkpoint_every", s.checkpoint_every)?,
            integrator,
            relax,
            zstd,
            resolved: s,
        })
    }

    /// The resolved configuration as TOML text, without `out`: where a file is written is not part
    /// of what it contains, so the same configuration gives the same bytes under any name.
    pub fn to_toml(&self) -> String {
        let stored = Settings { out: None, ..self.resolved.clone() };
        toml::to_string(&stored).unwrap_or_default()
    }
}

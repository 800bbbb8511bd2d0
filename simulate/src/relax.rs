//! Zero-temperature relaxation: FIRE (Bitzek et al. 2006) on positions and box together, to zero
//! force and zero in-plane stress (docs/model.md §3).
//!
//! The box enters as extra coordinates `u_a = N ln(L_a/L_a⁰)` (one when `Lx = Ly` are coupled) whose
//! generalized forces are `−∂E/∂u_a = W_aa/N`, with `W` the virial; scaling N makes them intensive,
//! like the forces on nodes (ASE's cell filter uses the same idea). Changing `u_a` rescales the box
//! and the in-plane node coordinates affinely.
//!
//! Converged when the rms force per node coordinate is below `force_tolerance`, the in-plane stress
//! `max |W_aa|/A` is below `force_tolerance`, and the energy change per node in one iteration is below
//! `energy_tolerance`.

use crate::md::Coupling;
use pucker::energy::{Evaluation, ForceField};
use pucker::geometry::{PeriodicBox, Vec3};

/// FIRE settings; defaults are those of the original study.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FireSettings {
    /// Initial time step.
    pub dt: f64,
    /// Largest time step (10 dt by default).
    pub dt_max: f64,
    /// Force and stress tolerance.
    pub force_tolerance: f64,
    /// Energy-change tolerance per node.
    pub energy_tolerance: f64,
    /// Iteration limit.
    pub max_iterations: u64,
    /// Whether the box relaxes too, and how.
    pub box_relaxation: Option<Coupling>,
}

impl Default for FireSettings {
    fn default() -> FireSettings {
        FireSettings {
            dt: 0.005,
            dt_max: 0.05,
            force_tolerance: 1e-6,
            energy_tolerance: 1e-10,
            max_iterations: 1_000_000,
            box_relaxation: Some(Coupling::Coupled),
        }
    }
}

/// Outcome of a relaxation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Relaxation {
    /// Whether every tolerance was met.
    pub converged: bool,
    /// FIRE iterations taken.
    pub iterations: u64,
    /// Final evaluation.
    pub evaluation: Evaluation,
    /// Final rms force per coordinate.
    pub rms_force: f64,
    /// Final largest in-plane stress `|W_aa|/A`.
    pub stress: f64,
}

const N_MIN: u32 = 5;
const F_INC: f64 = 1.1;
const F_DEC: f64 = 0.5;
const ALPHA_START: f64 = 0.1;
const F_ALPHA: f64 = 0.99;

/// Relax `positions` and `cell` in place.
pub fn relax(field: &mut ForceField, positions: &mut [Vec3], cell: &mut PeriodicBox, settings: &FireSettings) -> Relaxation {
    let n = positions.len();
    let nf = n as f64;
    let mut forces = vec![[0.0; 3]; n];
    let mut velocities = vec![[0.0; 3]; n];
    let mut box_velocity = [0.0f64; 2];
    let mut dt = settings.dt;
    let mut alpha = ALPHA_START;
    let mut positive_steps = 0u32;
    let mut eval = field.evaluate(positions, cell, &mut forces);
    let box_force = |ev: &Evaluation| -> [f64; 2] {
        match settings.box_relaxation {
            None => [0.0, 0.0],
            Some(Coupling::Coupled) => [(ev.virial[0] + ev.virial[1]) / nf, 0.0],
            Some(Coupling::Independent) => [ev.virial[0] / nf, ev.virial[1] / nf],
        }
    };
    let mut bf = box_force(&eval);
    let measure = |forces: &[Vec3], ev: &Evaluation, cell: &PeriodicBox| {
        let f2: f64 = forces.iter().map(|f| f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sum();
        let stress = match settings.box_relaxation {
            None => 0.0,
            Some(Coupling::Coupled) => 0.5 * (ev.virial[0] + ev.virial[1]).abs() / cell.area(),
            Some(Coupling::Independent) => ev.virial[0].abs().max(ev.virial[1].abs()) / cell.area(),
        };
        ((f2 / (3.0 * nf)).sqrt(), stress)
    };
    let mut iterations = 0;
    let mut converged = false;
    while iterations < settings.max_iterations {
        iterations += 1;
        // Semi-implicit Euler with the FIRE velocity mixing.
        for (v, f) in velocities.iter_mut().zip(&forces) {
            for c in 0..3 {
                v[c] += dt * f[c];
            }
        }
        for a in 0..2 {
            box_velocity[a] += dt * bf[a];
        }
        let power: f64 = velocities.iter().zip(&forces).map(|(v, f)| v[0] * f[0] + v[1] * f[1] + v[2] * f[2]).sum::<f64>()
            + box_velocity[0] * bf[0] + box_velocity[1] * bf[1];
        if power > 0.0 {
            let v2: f64 = velocities.iter().map(|v| v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sum::<f64>()
                + box_velocity[0] * box_velocity[0] + box_velocity[1] * box_velocity[1];
            let f2: f64 = forces.iter().map(|f| f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sum::<f64>()
                + bf[0] * bf[0] + bf[1] * bf[1];
            let mix = if f2 > 0.0 { alpha * (v2 / f2).sqrt() } else { 0.0 };
            for (v, f) in velocities.iter_mut().zip(&forces) {
                for c in 0..3 {
                    v[c] = (1.0 - alpha) * v[c] + mix * f[c];
                }
            }
            for a in 0..2 {
                box_velocity[a] = (1.0 - alpha) * box_velocity[a] + mix * bf[a];
            }
            positive_steps += 1;
            if positive_steps > N_MIN {
                dt = (dt * F_INC).min(settings.dt_max);
                alpha *= F_ALPHA;
            }
        } else {
            positive_steps = 0;
            dt *= F_DEC;
            alpha = ALPHA_START;
            velocities.iter_mut().for_each(|v| *v = [0.0; 3]);
            box_velocity = [0.0; 2];
        }
        for (r, v) in positions.iter_mut().zip(&velocities) {
            for c in 0..3 {
                r[c] += dt * v[c];
            }
        }
        if settings.box_relaxation.is_some() {
            let sx = (dt * box_velocity[0] / nf).exp();
            let sy = match settings.box_relaxation {
                Some(Coupling::Independent) => (dt * box_velocity[1] / nf).exp(),
                _ => sx,
            };
            for r in positions.iter_mut() {
                r[0] *= sx;
                r[1] *= sy;
            }
            cell.lx *= sx;
            cell.ly *= sy;
        }
        let previous = eval.energy;
        eval = field.evaluate(positions, cell, &mut forces);
        bf = box_force(&eval);
        if !eval.energy.is_finite() {
            break;
        }
        let (rms, stress) = measure(&forces, &eval, cell);
        if rms < settings.force_tolerance
            && stress < settings.force_tolerance
            && (eval.energy - previous).abs() / nf < settings.energy_tolerance
        {
            converged = true;
            break;
        }
    }
    let (rms_force, stress) = measure(&forces, &eval, cell);
    Relaxation { converged, iterations, evaluation: eval, rms_force, stress }
}

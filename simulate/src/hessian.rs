//! The Hessian of the energy at a state (docs/model.md §3.1) and its lowest eigenvalue, to show
//! that a relaxed state is a minimum.
//!
//! Built by central finite differences of the analytic forces, column by column:
//! `H_:j = (F(x − h e_j) − F(x + h e_j))/(2h)`, `h` = [`STEP`] (truncation `~h²·∂³E`, rounding
//! `~ε·|F|/h`, both far below the eigenvalues of interest), then symmetrised, `(H + Hᵀ)/2`. The
//! coordinates are the 3N node coordinates at fixed box, then, with box relaxation, the box
//! coordinates `u_a = N ln(L_a/L_a⁰)` of the relaxation (`∂E/∂u_a = −W_aa/N` at scaled node
//! coordinates; one for `Lx = Ly` coupled, two for independent). Its eigenvalues in the node block
//! are the squared phonon frequencies ω² (m = 1).
//!
//! Zero modes: the three rigid translations, which are exact symmetries of the periodic sheet
//! (rotations are not: they do not map the periodic box onto itself). They are removed by
//! deflation, `H' = P H P + σ Σ_c t_c t_cᵀ` with `t_c` the unit translation along c and σ above the
//! spectrum (twice the Gershgorin bound), so the lowest eigenvalue of `H'` is the lowest of `H` on
//! the complement of the translations. No other mode is exactly zero: at L_N = 8 the next
//! eigenvalues are of order `κ̂ q⁴` with the smallest wave number `q = 2π/L` of the box.

use crate::md::Coupling;
use faer::{Mat, Side};
use pucker::energy::{Evaluation, ForceField};
use pucker::geometry::{PeriodicBox, Vec3};

/// Finite-difference step of the Hessian, in lattice spacings (or box coordinates).
pub const STEP: f64 = 1e-5;

/// Largest `L_N` for which `relax` reports the lowest eigenvalue: the dense matrix has
/// `(3N + 1)²` entries, 382 MB at L_N = 48 (600 MB resident in all), and its eigenvalues cost
/// `~(3N)³` operations (6 min at L_N = 48 on the loaded 2-core development machine, debug build).
pub const HESSIAN_MAX_SIDE: usize = 48;

/// The gradient of `E` in the Hessian's coordinates (see the module documentation) at the node
/// positions `positions` and the box `cell` displaced by the box coordinates `u` from it.
fn gradient(field: &mut ForceField, positions: &[Vec3], cell: &PeriodicBox, u: [f64; 2], coupling: Option<Coupling>, g: &mut Vec<f64>) {
    let n = positions.len();
    let nf = n as f64;
    let (ux, uy) = match coupling {
        Some(Coupling::Coupled) => (u[0], u[0]),
        _ => (u[0], u[1]),
    };
    let scale = [(ux / nf).exp(), (uy / nf).exp()];
    let moved: Vec<Vec3> = positions.iter().map(|r| [r[0] * scale[0], r[1] * scale[1], r[2]]).collect();
    let moved_cell = PeriodicBox::new(cell.lx * scale[0], cell.ly * scale[1]);
    let mut forces = vec![[0.0; 3]; n];
    let ev: Evaluation = field.evaluate(&moved, &moved_cell, &mut forces);
    g.clear();
    g.extend(forces.iter().flat_map(|f| [-f[0] * scale[0], -f[1] * scale[1], -f[2]]));
    match coupling {
        None => {}
        Some(Coupling::Coupled) => g.push(-(ev.virial[0] + ev.virial[1]) / nf),
        Some(Coupling::Independent) => g.extend([-ev.virial[0] / nf, -ev.virial[1] / nf]),
    }
}

/// Number of box coordinates for a coupling.
pub fn box_coordinates(coupling: Option<Coupling>) -> usize {
    match coupling {
        None => 0,
        Some(Coupling::Coupled) => 1,
        Some(Coupling::Independent) => 2,
    }
}

/// The Hessian at `(positions, cell)` as it stands, symmetrised, with its largest asymmetry
/// `max |H_ij − H_ji|` before symmetrisation (a check of the finite differences).
/// Dimension `3N` + [`box_coordinates`]; node `n`, component `c` is row `3n + c`.
pub fn hessian(field: &mut ForceField, positions: &[Vec3], cell: &PeriodicBox, coupling: Option<Coupling>) -> (Mat<f64>, f64) {
    let n = positions.len();
    let dim = 3 * n + box_coordinates(coupling);
    let mut h = Mat::<f64>::zeros(dim, dim);
    let (mut plus, mut minus) = (Vec::with_capacity(dim), Vec::with_capacity(dim));
    let mut moved = positions.to_vec();
    for j in 0..dim {
        let mut u = [0.0; 2];
        if j < 3 * n {
            moved[j / 3][j % 3] = positions[j / 3][j % 3] + STEP;
            gradient(field, &moved, cell, u, coupling, &mut plus);
            moved[j / 3][j % 3] = positions[j / 3][j % 3] - STEP;
            gradient(field, &moved, cell, u, coupling, &mut minus);
            moved[j / 3][j % 3] = positions[j / 3][j % 3];
        } else {
            u[j - 3 * n] = STEP;
            gradient(field, positions, cell, u, coupling, &mut plus);
            u[j - 3 * n] = -STEP;
            gradient(field, positions, cell, u, coupling, &mut minus);
        }
        for i in 0..dim {
            h[(i, j)] = (plus[i] - minus[i]) / (2.0 * STEP);
        }
    }
    let mut asymmetry = 0.0f64;
    for j in 0..dim {
        for i in 0..j {
            let (a, b) = (h[(i, j)], h[(j, i)]);
            asymmetry = asymmetry.max((a - b).abs());
            h[(i, j)] = 0.5 * (a + b);
            h[(j, i)] = 0.5 * (a + b);
        }
    }
    (h, asymmetry)
}

/// The eigenvalues of `h` (ascending) on the complement of the three node translations (see the
/// module documentation): `dim − 3` values. `nodes` is N; rows beyond `3N` are box coordinates.
pub fn eigenvalues_without_translations(mut d: Mat<f64>, nodes: usize) -> Result<Vec<f64>, String> {
    let dim = d.nrows();
    let gershgorin = (0..dim).map(|j| (0..dim).map(|i| d[(i, j)].abs()).sum::<f64>()).fold(0.0, f64::max);
    let sigma = 2.0 * gershgorin;
    // P H P with P = 1 − Σ t tᵀ: subtract the node-block mean of every row and column per component.
    let inv_n = 1.0 / nodes as f64;
    for pass in 0..2 {
        for fixed in 0..dim {
            let mut mean = [0.0; 3];
            for k in 0..3 * nodes {
                mean[k % 3] += if pass == 0 { d[(fixed, k)] } else { d[(k, fixed)] } * inv_n;
            }
            for k in 0..3 * nodes {
                if pass == 0 {
                    d[(fixed, k)] -= mean[k % 3];
                } else {
                    d[(k, fixed)] -= mean[k % 3];
                }
            }
        }
    }
    // + σ t tᵀ: t_c has 1/√N on component c of every node.
    for a in 0..3 * nodes {
        for b in (a % 3..3 * nodes).step_by(3) {
            d[(a, b)] += sigma * inv_n;
        }
    }
    let mut values = d.self_adjoint_eigenvalues(Side::Lower).map_err(|e| format!("Hessian eigenvalues: {e:?}"))?;
    values.sort_by(f64::total_cmp);
    values.truncate(dim - 3);
    Ok(values)
}

/// The lowest eigenvalue of the Hessian at a relaxed state, translations removed.
pub fn min_eigenvalue(field: &mut ForceField, positions: &[Vec3], cell: &PeriodicBox, coupling: Option<Coupling>) -> Result<f64, String> {
    let (h, _) = hessian(field, positions, cell, coupling);
    eigenvalues_without_translations(h, positions.len())?.first().copied().ok_or_else(|| "empty Hessian".into())
}

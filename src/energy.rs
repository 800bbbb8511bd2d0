//! Energy, forces and in-plane virial of the sheet (docs/model.md §2).
//!
//! `E = (k/2) Σ_bonds (|r_i − r_j| − a_ij)² + κ̂ Σ_hinges (1 − n_α·n_β)`
//!
//! Two implementations of the same sums: [`ForceField::evaluate_reference`], a clear loop over the
//! index lists of [`Lattice`] (the reference, used by the tests), and [`ForceField::evaluate`], the
//! lattice-structured, vectorized kernel of the private `kernel` module (see its documentation),
//! which agrees with it to rounding. Both use the evaluators below.
//!
//! The bending term is evaluated triangle by triangle. With `N_t = (r_b − r_a) × (r_c − r_a)` and
//! `n_t = N_t/|N_t|`, the sum over hinges is `Σ_h n_α·n_β = ½ Σ_t n_t·M_t` with `M_t` the sum of the
//! unit normals of the three edge neighbours of t. Its gradient is `Σ_t G_t·∂N_t/∂r` with
//! `G_t = (M_t − (M_t·n_t) n_t)/|N_t|`, and `∂(G·N)/∂r_a = (r_b − r_c)×G`, `∂/∂r_b = (r_c − r_a)×G`,
//! `∂/∂r_c = (r_a − r_b)×G`. Forces are then gathered node by node, so the result does not depend on
//! the number of threads, and nothing is allocated per evaluation.
//!
//! The in-plane virial is `W_ab = Σ_n F_n,a r_n,b = −∂E/∂ε_ab` under an affine strain ε of positions
//! and box, computed from the minimum-image relative vectors of each term. The in-plane pressure
//! tensor is `P_ab = (Σ m v_a v_b + W_ab)/A`.

use std::sync::Arc;
use crate::geometry::{PeriodicBox, Real, Vec3, add, cross, dot, norm, scale, sub};
use crate::lattice::Lattice;
use rayon::prelude::*;

mod kernel;

/// Stretching energy `(k/2)(l − a)²` of one bond with separation `d = r_j − r_i`, and the force on
/// node i, `+k (l − a) d/l` (the force on j is its negative).
#[inline(always)]
pub fn bond_term(d: Vec3, rest: f64, k: f64) -> (f64, Vec3) {
    let l = norm(d);
    let stretch = l - rest;
    (0.5 * k * stretch * stretch, scale(k * stretch / l, d))
}

/// Unit normal and inverse of `|N|` for the triangle with edges `e1 = r_b − r_a`, `e2 = r_c − r_a`,
/// where `N = e1 × e2` (twice the area vector).
#[inline(always)]
pub fn triangle_normal(e1: Vec3, e2: Vec3) -> (Vec3, f64) {
    let n = cross(e1, e2);
    let inv = 1.0 / norm(n);
    (scale(inv, n), inv)
}

/// Bending energy `κ̂ (1 − n_α·n_β) = (κ̂/2)|n_α − n_β|²` of one hinge, written in the second form
/// so that it stays accurate for nearly flat hinges.
#[inline(always)]
pub fn hinge_energy<T: Real>(n_alpha: [T; 3], n_beta: [T; 3], kappa: T) -> T {
    let d = sub(n_alpha, n_beta);
    T::from_f64(0.5) * kappa * dot(d, d)
}

/// Bending forces `[f_a, f_b, f_c]` on the vertices of triangle `(a, b, c)` with unit normal `n`,
/// `inv_len = 1/|N|`, edges `e1 = r_b − r_a`, `e2 = r_c − r_a`, and `m` the sum of the unit normals of
/// its three edge neighbours: with `G = κ̂ (m − (m·n) n)/|N|`, `f_b = e2 × G`, `f_c = −(e1 × G)`,
/// `f_a = −(f_b + f_c)`. (These are `−∂/∂r` of `−κ̂ Σ_β n·n_β` with the neighbours held fixed; summed
/// over all triangles they give the forces of the bending energy.)
#[inline(always)]
pub fn triangle_bending_forces<T: Real>(n: [T; 3], inv_len: T, m: [T; 3], e1: [T; 3], e2: [T; 3], kappa: T) -> [[T; 3]; 3] {
    let g = scale(kappa * inv_len, sub(m, scale(dot(m, n), n)));
    let fb = cross(e2, g);
    let minus = T::from_f64(-1.0);
    let fc = scale(minus, cross(e1, g));
    let fa = scale(minus, add(fb, fc));
    [fa, fb, fc]
}

/// In-plane virial `[W_xx, W_yy, W_xy]` of the forces `f_b`, `f_c` at relative positions `e1`, `e2`
/// from vertex a (`f_a + f_b + f_c = 0`); `W_xy` is symmetrised.
#[inline(always)]
pub fn triangle_virial<T: Real>(fb: [T; 3], fc: [T; 3], e1: [T; 3], e2: [T; 3]) -> [T; 3] {
    [
        fb[0] * e1[0] + fc[0] * e2[0],
        fb[1] * e1[1] + fc[1] * e2[1],
        T::from_f64(0.5) * (fb[0] * e1[1] + fc[0] * e2[1] + fb[1] * e1[0] + fc[1] * e2[0]),
    ]
}

/// In-plane virial of a bond with force `f` on its first node and separation `d = r_j − r_i`: the
/// force on j is `−f` at relative position d, so `W = [−f_x d_x, −f_y d_y, −f_x d_y]`.
#[inline(always)]
pub fn bond_virial<T: Real>(f: [T; 3], d: [T; 3]) -> [T; 3] {
    [-f[0] * d[0], -f[1] * d[1], -f[0] * d[1]]
}

/// What one evaluation returns besides the forces.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Evaluation {
    /// Total potential energy E.
    pub energy: f64,
    /// Stretching part `(k/2) Σ (l − a)²`.
    pub stretching_energy: f64,
    /// Bending part `κ̂ Σ (1 − n_α·n_β)`.
    pub bending_energy: f64,
    /// In-plane virial `[W_xx, W_yy, W_xy]` with `W_ab = Σ F_a r_b = −∂E/∂ε_ab` (energy).
    pub virial: [f64; 3],
}

impl Evaluation {
    fn accumulate(self, other: Evaluation) -> Evaluation {
        Evaluation {
            energy: self.energy + other.energy,
            stretching_energy: self.stretching_energy + other.stretching_energy,
            bending_energy: self.bending_energy + other.bending_energy,
            virial: [
                self.virial[0] + other.virial[0],
                self.virial[1] + other.virial[1],
                self.virial[2] + other.virial[2],
            ],
        }
    }
}

/// Per-triangle scratch: unit normal, 1/|N|, and the two edge vectors from vertex a.
#[derive(Clone, Copy, Default)]
struct TriangleFrame {
    normal: Vec3,
    inv_len: f64,
    e1: Vec3,
    e2: Vec3,
}

/// Work items per parallel block; fixed so that partial sums do not depend on the thread count.
const BLOCK: usize = 2048;
/// Below this many nodes one thread is faster than rayon's scheduling.
const PARALLEL_NODES: usize = 4096;

/// The floating-point type the force kernel computes in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Compute {
    /// Double precision (the default): 8 lanes with AVX-512, 4 with AVX2.
    #[default]
    F64,
    /// Single precision, 16 lanes with AVX-512 and 8 with AVX2: positions are taken relative to their lattice sites
    /// (so that a separation is the difference of two O(1) displacements plus the bond's nominal
    /// vector, never of two coordinates of size L_N), forces are returned and energies and virial
    /// summed in f64; the rounding of each term is that of f32 (relative 6e-8). See docs/accuracy.md.
    F32,
}

impl Compute {
    /// `f64` or `f32`.
    pub fn name(self) -> &'static str {
        match self {
            Compute::F64 => "f64",
            Compute::F32 => "f32",
        }
    }

    /// The kernel named `f64` or `f32`.
    pub fn from_name(name: &str) -> Option<Compute> {
        match name {
            "f64" => Some(Compute::F64),
            "f32" => Some(Compute::F32),
            _ => None,
        }
    }
}

/// Energy and force evaluator for one lattice, owning its scratch buffers.
pub struct ForceField {
    /// Shared with the other evaluators of the same sheet (a lattice of L_N = 192 is ~13 MB).
    lattice: Arc<Lattice>,
    frames: Vec<TriangleFrame>,
    /// Reference scratch: per-triangle frames, force contribution of each triangle's bending on its vertex slots 0, 1, 2.
    slot_forces: Vec<[Vec3; 3]>,
    bond_forces: Vec<Vec3>,
    partials: Vec<Evaluation>,
    /// Forces of [`ForceField::energy`] when it falls back to the reference loop.
    reference_forces: Vec<Vec3>,
    compute: Compute,
    /// The structured kernel in `compute`'s type, with this CPU's lane count.
    kernel: Box<dyn kernel::Evaluate>,
}

impl ForceField {
    /// An evaluator for this lattice (owned, or shared with other evaluators; f64 kernel).
    pub fn new(lattice: impl Into<Arc<Lattice>>) -> ForceField {
        ForceField::with_compute(lattice, Compute::F64)
    }

    /// An evaluator for this lattice whose kernel computes in `compute`.
    pub fn with_compute(lattice: impl Into<Arc<Lattice>>, compute: Compute) -> ForceField {
        let lattice = lattice.into();
        ForceField {
            kernel: kernel::for_cpu(&lattice, compute),
            compute,
            lattice,
            // The reference's scratch is allocated on its first use.
            frames: Vec::new(),
            slot_forces: Vec::new(),
            bond_forces: Vec::new(),
            partials: Vec::new(),
            reference_forces: Vec::new(),
        }
    }

    /// The type its kernel computes in.
    pub fn compute(&self) -> Compute {
        self.compute
    }

    /// The lattice this evaluator was built for.
    pub fn lattice(&self) -> &Lattice {
        &self.lattice
    }

    /// Energy, forces `F = −∇E` (written into `forces`, length N) and virial of `positions` in `cell`,
    /// by the lattice-structured kernel. Positions may be wrapped or not, inside the box or not.
    /// The result is the same, bit for bit, for any number of threads. A sheet with a node further
    /// than `L (1/4 − 1/(2 L_N))` (per axis) from its lattice site, relative to node 0, is beyond
    /// the kernel's reach and evaluated by [`ForceField::evaluate_reference`].
    ///
    /// Panics only if `positions` or `forces` do not have one entry per node (a programming error).
    pub fn evaluate(&mut self, positions: &[Vec3], cell: &PeriodicBox, forces: &mut [Vec3]) -> Evaluation {
        let n = self.lattice.n_nodes();
        assert!(positions.len() == n && forces.len() == n, "positions and forces need one entry per node");
        match self.kernel.evaluate(positions, cell, forces) {
            Some(mut total) => {
                total.energy = total.stretching_energy + total.bending_energy;
                total
            }
            None => self.evaluate_reference(positions, cell, forces),
        }
    }

    /// Forces `F = −∇E` (into `forces`) and the virial of `positions` in `cell`, without the energy:
    /// what an MD step needs. Bit for bit the forces and virial of [`ForceField::evaluate`] (the
    /// kernel skips the energy terms, 45 of its ~385 operations per node; the reference loop, for a
    /// sheet beyond the kernel's reach, evaluates everything).
    ///
    /// Panics only if `positions` or `forces` do not have one entry per node (a programming error).
    pub fn forces(&mut self, positions: &[Vec3], cell: &PeriodicBox, forces: &mut [Vec3]) -> [f64; 3] {
        let n = self.lattice.n_nodes();
        assert!(positions.len() == n && forces.len() == n, "positions and forces need one entry per node");
        match self.kernel.forces(positions, cell, forces) {
            Some(virial) => virial,
            None => self.evaluate_reference(positions, cell, forces).virial,
        }
    }

    /// The same as [`ForceField::evaluate`] by the reference loop over the lattice's index lists:
    /// triangle normals, then per-triangle bending forces and per-bond forces, then a gather node by
    /// node. Slower; it is the definition the fast kernel is tested against.
    pub fn evaluate_reference(&mut self, positions: &[Vec3], cell: &PeriodicBox, forces: &mut [Vec3]) -> Evaluation {
        let n = self.lattice.n_nodes();
        assert!(positions.len() == n && forces.len() == n, "positions and forces need one entry per node");
        let (nt, nb) = (self.lattice.triangles.len(), self.lattice.bonds.len());
        if self.frames.len() != nt {
            self.frames = vec![TriangleFrame::default(); nt];
            self.slot_forces = vec![[[0.0; 3]; 3]; nt];
            self.bond_forces = vec![[0.0; 3]; nb];
            self.partials = vec![Evaluation::default(); nt.div_ceil(BLOCK) + nb.div_ceil(BLOCK)];
        }
        let parallel = n >= PARALLEL_NODES;
        let lat = &self.lattice;
        let (k, kappa) = (lat.params.k, lat.params.kappa);

        // Pass 1: triangle normals.
        let frame_of = |t: usize, f: &mut TriangleFrame| {
            let [a, b, c] = lat.triangles[t];
            let ra = positions[a as usize];
            let e1 = cell.separation(ra, positions[b as usize]);
            let e2 = cell.separation(ra, positions[c as usize]);
            let (normal, inv_len) = triangle_normal(e1, e2);
            *f = TriangleFrame { normal, inv_len, e1, e2 };
        };
        if parallel {
            self.frames.par_chunks_mut(BLOCK).enumerate().for_each(|(blk, chunk)| {
                for (o, f) in chunk.iter_mut().enumerate() {
                    frame_of(blk * BLOCK + o, f);
                }
            });
        } else {
            self.frames.iter_mut().enumerate().for_each(|(t, f)| frame_of(t, f));
        }

        // Pass 2: per-triangle bending forces on its three vertices, energy and virial.
        let frames = &self.frames;
        let bend_block = |blk: usize, chunk: &mut [[Vec3; 3]]| {
            let mut acc = Evaluation::default();
            for (o, out) in chunk.iter_mut().enumerate() {
                let t = blk * BLOCK + o;
                let f = &frames[t];
                let mut m = [0.0; 3];
                let mut e = 0.0;
                for &nb in &lat.triangle_neighbours[t] {
                    let nn = frames[nb as usize].normal;
                    m = add(m, nn);
                    e += hinge_energy(f.normal, nn, kappa);
                }
                let [fa, fb, fc] = triangle_bending_forces(f.normal, f.inv_len, m, f.e1, f.e2, kappa);
                *out = [fa, fb, fc];
                // Each hinge is visited from both of its triangles.
                acc.bending_energy += 0.5 * e;
                let w = triangle_virial(fb, fc, f.e1, f.e2);
                acc.virial = add(acc.virial, w);
            }
            acc
        };
        // Pass 3: bond forces, energy and virial.
        let bond_block = |blk: usize, chunk: &mut [Vec3]| {
            let mut acc = Evaluation::default();
            for (o, out) in chunk.iter_mut().enumerate() {
                let bond = lat.bonds[blk * BLOCK + o];
                let d = cell.separation(positions[bond.i as usize], positions[bond.j as usize]);
                let (e, f) = bond_term(d, bond.rest, k);
                *out = f;
                acc.stretching_energy += e;
                acc.virial = add(acc.virial, bond_virial(f, d));
            }
            acc
        };
        let n_bend_blocks = self.slot_forces.len().div_ceil(BLOCK);
        let (bend_partials, bond_partials) = self.partials.split_at_mut(n_bend_blocks);
        if parallel {
            self.slot_forces.par_chunks_mut(BLOCK).zip(bend_partials.par_iter_mut()).enumerate()
                .for_each(|(blk, (chunk, p))| *p = bend_block(blk, chunk));
            self.bond_forces.par_chunks_mut(BLOCK).zip(bond_partials.par_iter_mut()).enumerate()
                .for_each(|(blk, (chunk, p))| *p = bond_block(blk, chunk));
        } else {
            for (blk, (chunk, p)) in self.slot_forces.chunks_mut(BLOCK).zip(bend_partials.iter_mut()).enumerate() {
                *p = bend_block(blk, chunk);
            }
            for (blk, (chunk, p)) in self.bond_forces.chunks_mut(BLOCK).zip(bond_partials.iter_mut()).enumerate() {
                *p = bond_block(blk, chunk);
            }
        }

        // Pass 4: gather forces node by node.
        let (slot_forces, bond_forces) = (&self.slot_forces, &self.bond_forces);
        let gather = |node: usize, out: &mut Vec3| {
            let mut f = [0.0; 3];
            let (s, e) = (lat.incidence_start[node] as usize, lat.incidence_start[node + 1] as usize);
            for inc in &lat.incidences[s..e] {
                f = add(f, slot_forces[inc.triangle as usize][inc.slot as usize]);
            }
            let (s, e) = (lat.bond_start[node] as usize, lat.bond_start[node + 1] as usize);
            for &(b, sign) in &lat.node_bonds[s..e] {
                f = add(f, scale(sign, bond_forces[b as usize]));
            }
            *out = f;
        };
        if parallel {
            forces.par_chunks_mut(BLOCK).enumerate().for_each(|(blk, chunk)| {
                for (o, out) in chunk.iter_mut().enumerate() {
                    gather(blk * BLOCK + o, out);
                }
            });
        } else {
            forces.iter_mut().enumerate().for_each(|(node, out)| gather(node, out));
        }

        let mut total = self.partials.iter().fold(Evaluation::default(), |a, &b| a.accumulate(b));
        total.energy = total.stretching_energy + total.bending_energy;
        total
    }

    /// Nodes per parallel block of the kernel: whole node rows, about eight blocks per sheet, a
    /// function of L_N alone. A parallel pass over the nodes in these blocks, in order, finds each
    /// block's forces in the cache of the core that is likely to have evaluated them (rayon hands
    /// the halves of both ranges to the same threads unless one is stolen from).
    pub fn block_nodes(&self) -> usize {
        let n_side = self.lattice.n_side();
        kernel::block_rows(n_side) * n_side
    }

    /// Floating-point operations per node of one [`ForceField::forces`] (what an MD step evaluates),
    /// counted from the kernel's code (each add, subtract, multiply, divide, square root, rounding
    /// and negation of one lane is one; about 340 at L_N = 96, of which 7 are divisions or square
    /// roots; [`ForceField::evaluate`] adds 45 for the energy). For the fraction of the CPU's peak
    /// the kernel reaches (`pucker-simulate bench`).
    pub fn flops_per_node(&self) -> f64 {
        self.kernel.flops_per_node()
    }

    /// Total potential energy alone, by the kernel's energy-only path: no forces and no virial, less
    /// than half the work of [`ForceField::evaluate`], and the same energy bit for bit (same blocks,
    /// same expressions, same summation order; a sheet beyond the kernel's reach by the reference
    /// loop in both). Nothing is allocated, but for the reference loop's scratch on its first use.
    ///
    /// Panics only if `positions` does not have one entry per node (a programming error).
    pub fn energy(&mut self, positions: &[Vec3], cell: &PeriodicBox) -> f64 {
        let n = self.lattice.n_nodes();
        assert!(positions.len() == n, "positions need one entry per node");
        if let Some(parts) = self.kernel.energy(positions, cell) {
            return parts.stretching_energy + parts.bending_energy;
        }
        let mut forces = std::mem::take(&mut self.reference_forces);
        forces.resize(n, [0.0; 3]);
        let energy = self.evaluate_reference(positions, cell, &mut forces).energy;
        self.reference_forces = forces;
        energy
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::init::Rng;
    use crate::lattice::{Layout, ModelParams};

    const LAYOUTS: [Layout; 3] = [Layout::Pristine, Layout::Positive, Layout::Negative];

    /// The `(L_N, seed)` cases valid for `layout`: sizes with odd `L_N/2` (partial lane groups in the
    /// kernel) exist only for pristine sheets.
    fn valid_cases<const K: usize>(layout: Layout, cases: [(usize, u64); K]) -> impl Iterator<Item = (usize, u64)> {
        cases.into_iter().filter(move |&(n, _)| layout == Layout::Pristine || n.is_multiple_of(4))
    }

    fn field(n: usize, layout: Layout) -> ForceField {
        ForceField::new(Lattice::new(ModelParams::paper(n, layout)).expect("valid parameters"))
    }

    /// Reference lattice with random displacements of size `amp`, shifted so that many bonds and
    /// triangles straddle the periodic boundary, and wrapped into the box.
    fn perturbed(ff: &ForceField, amp: f64, seed: u64) -> (Vec<Vec3>, PeriodicBox) {
        let mut rng = Rng::new(seed);
        let l = ff.lattice().n_side() as f64;
        let cell = PeriodicBox::new(l * 1.01, l * 0.99);
        let pos = ff.lattice().reference_positions().into_iter().map(|r| {
            let mut p = [r[0] * 1.01 + 0.5, r[1] * 0.99 - 0.3, r[2]];
            for c in &mut p {
                *c += amp * (2.0 * rng.uniform() - 1.0);
            }
            [p[0].rem_euclid(cell.lx), p[1].rem_euclid(cell.ly), p[2]]
        }).collect();
        (pos, cell)
    }

    #[test]
    fn hand_computed_bond_and_hinge() {
        // d = (3, 4, 0), |d| = 5, rest 4, k = 2: E = (2/2)(1)² = 1; force on i = k·1·d/5 = (1.2, 1.6, 0).
        let (e, f) = bond_term([3.0, 4.0, 0.0], 4.0, 2.0);
        assert!((e - 1.0).abs() < 1e-15);
        assert!((f[0] - 1.2).abs() < 1e-15 && (f[1] - 1.6).abs() < 1e-15 && f[2] == 0.0);
        // Two triangles sharing the edge (0,0,0)–(1,0,0), folded by θ = 0.3 about it:
        // E = κ̂(1 − cos θ).
        let theta: f64 = 0.3;
        let (na, _) = triangle_normal([1.0, 0.0, 0.0], [0.5, 1.0, 0.0]);
        let (nb, _) = triangle_normal([0.5, -theta.cos(), theta.sin()], [1.0, 0.0, 0.0]);
        let e = hinge_energy(na, nb, 2.0);
        assert!((e - 2.0 * (1.0 - theta.cos())).abs() < 1e-14, "{e}");
    }

    #[test]
    fn flat_pristine_sheet_has_zero_energy_and_force() {
        let mut ff = field(8, Layout::Pristine);
        let pos = ff.lattice().reference_positions();
        let mut forces = vec![[1.0; 3]; pos.len()];
        let ev = ff.evaluate(&pos, &PeriodicBox::new(8.0, 8.0), &mut forces);
        assert!(ev.energy.abs() < 1e-24, "{ev:?}");
        assert!(forces.iter().flatten().all(|f| f.abs() < 1e-12));
        assert!(ev.virial.iter().all(|w| w.abs() < 1e-12));
    }

    #[test]
    fn force_is_minus_gradient_of_energy() {
        for layout in LAYOUTS {
            for (n, seed) in valid_cases(layout, [(4, 1), (6, 2), (8, 3)]) {
                let mut ff = field(n, layout);
                let (pos, cell) = perturbed(&ff, 0.15, seed);
                let mut forces = vec![[0.0; 3]; pos.len()];
                ff.evaluate(&pos, &cell, &mut forces);
                let h = 1e-5;
                let scale_f = forces.iter().flatten().fold(0.0f64, |m, f| m.max(f.abs()));
                for node in 0..pos.len() {
                    for c in 0..3 {
                        let mut p = pos.clone();
                        p[node][c] += h;
                        let ep = ff.energy(&p, &cell);
                        p[node][c] -= 2.0 * h;
                        let em = ff.energy(&p, &cell);
                        let fd = -(ep - em) / (2.0 * h);
                        // Central differences: error O(h²·E''') ≈ 1e-8 of the largest force.
                        assert!(
                            (fd - forces[node][c]).abs() <= 1e-6 * scale_f,
                            "{layout} L={n} node {node} comp {c}: fd {fd} analytic {}",
                            forces[node][c]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn energy_is_invariant_under_translation_rotation_and_reflection() {
        for layout in LAYOUTS {
            let mut ff = field(8, layout);
            let mut rng = Rng::new(7);
            let cell = PeriodicBox::new(8.0, 8.0);
            let pos: Vec<Vec3> = ff.lattice().reference_positions().into_iter()
                .map(|r| r.map(|c| c + 0.2 * (2.0 * rng.uniform() - 1.0))).collect();
            let e0 = ff.energy(&pos, &cell);
            let translated: Vec<Vec3> = pos.iter().map(|r| [r[0] + 2.37, r[1] - 4.1, r[2] + 9.0]).collect();
            let rotated: Vec<Vec3> = pos.iter().map(|r| [-r[1], r[0], r[2]]).collect();
            let reflected: Vec<Vec3> = pos.iter().map(|r| [r[0], r[1], -r[2]]).collect();
            for (what, p) in [("translation", translated), ("rotation by 90° about z", rotated), ("z → −z", reflected)] {
                let e = ff.energy(&p, &cell);
                // Rounding only: ~1e-13 relative.
                assert!((e - e0).abs() <= 1e-12 * e0.abs(), "{layout} {what}: {e} vs {e0}");
            }
        }
    }

    #[test]
    fn virial_is_minus_strain_derivative() {
        for layout in LAYOUTS {
            let mut ff = field(8, layout);
            let (pos, cell) = perturbed(&ff, 0.15, 11);
            let mut forces = vec![[0.0; 3]; pos.len()];
            let ev = ff.evaluate(&pos, &cell, &mut forces);
            let strained = |axis: usize, s: f64| {
                let p: Vec<Vec3> = pos.iter().map(|r| {
                    let mut q = *r;
                    q[axis] *= 1.0 + s;
                    q
                }).collect();
                let mut c = cell;
                if axis == 0 { c.lx *= 1.0 + s } else { c.ly *= 1.0 + s }
                (p, c)
            };
            for axis in 0..2 {
                let h = 1e-6;
                let (pp, cp) = strained(axis, h);
                let (pm, cm) = strained(axis, -h);
                let fd = -(ff.energy(&pp, &cp) - ff.energy(&pm, &cm)) / (2.0 * h);
                let w = ev.virial[axis];
                assert!((fd - w).abs() <= 1e-6 * ev.energy.abs(), "{layout} axis {axis}: fd {fd} virial {w}");
            }
        }
    }

    #[test]
    fn pristine_young_modulus_is_four_thirds_k() {
        // Affine strain is an equilibrium of this lattice (every node is an inversion centre), so the
        // elastic constants follow from second strain derivatives: C_ab = (1/A) ∂²E/∂ε_a∂ε_b and
        // Y = C_xx − C_xy²/C_yy (uniaxial stress, free lateral contraction).
        let n = 8;
        let mut ff = field(n, Layout::Pristine);
        let pos0 = ff.lattice().reference_positions();
        let area = (n * n) as f64;
        let mut energy = |ex: f64, ey: f64| {
            let p: Vec<Vec3> = pos0.iter().map(|r| [r[0] * (1.0 + ex), r[1] * (1.0 + ey), 0.0]).collect();
            ff.energy(&p, &PeriodicBox::new(n as f64 * (1.0 + ex), n as f64 * (1.0 + ey)))
        };
        let h = 1e-4;
        let e00 = energy(0.0, 0.0);
        let cxx = (energy(h, 0.0) - 2.0 * e00 + energy(-h, 0.0)) / (h * h) / area;
        let cyy = (energy(0.0, h) - 2.0 * e00 + energy(0.0, -h)) / (h * h) / area;
        let cxy = (energy(h, h) - energy(h, -h) - energy(-h, h) + energy(-h, -h)) / (4.0 * h * h) / area;
        let young = cxx - cxy * cxy / cyy;
        let k = 100.0;
        // Within 1 %: anharmonic terms enter at O(h) = 1e-4 relative.
        assert!((young / (4.0 * k / 3.0) - 1.0).abs() < 0.01, "Y = {young}, C = {cxx} {cyy} {cxy}");
        assert!((cxx / (1.5 * k) - 1.0).abs() < 0.01 && (cxy / (0.5 * k) - 1.0).abs() < 0.01);
    }

    #[test]
    fn bending_rigidity_from_a_long_wavelength_mode() {
        // h = A cos(q x) with q = 2π/L_N: continuum E = (κ/2)∫(∇²h)² = κ A² q⁴ L²/4.
        // Measured at L_N = 48 (q a0 = 0.131); lattice corrections are O((q a0)²) ≈ 1 %.
        let n = 48;
        let mut ff = field(n, Layout::Pristine);
        let l = n as f64;
        let q = std::f64::consts::TAU / l;
        let amp = 1e-3;
        let cell = PeriodicBox::new(l, l);
        for axis in 0..2 {
            let pos: Vec<Vec3> = ff.lattice().reference_positions().into_iter()
                .map(|r| [r[0], r[1], amp * (q * r[axis]).cos()]).collect();
            let mut forces = vec![[0.0; 3]; pos.len()];
            let ev = ff.evaluate(&pos, &cell, &mut forces);
            let kappa = ev.bending_energy / (amp * amp * q.powi(4) * l * l / 4.0);
            assert!((kappa - 1.0).abs() < 0.01, "axis {axis}: κ = {kappa}");
        }
    }

    /// Like [`perturbed`] in a box with `Lx ≠ Ly`, with each node then moved by a random whole
    /// number (−2..=2) of box lengths in x and y, so that positions lie far outside the box.
    fn perturbed_unwrapped(ff: &ForceField, amp: f64, seed: u64) -> (Vec<Vec3>, PeriodicBox) {
        let (pos, _) = perturbed(ff, amp, seed);
        let l = ff.lattice().n_side() as f64;
        let cell = PeriodicBox::new(l * 1.07, l * 0.96);
        let mut rng = Rng::new(seed ^ 0x5eed);
        let mut jump = || (5.0 * rng.uniform()).floor() - 2.0;
        let pos = pos.iter().map(|r| {
            // Rescale the (wrapped) reference-box positions into this box, then jump.
            let (x, y) = (r[0] / (l * 1.01) * cell.lx, r[1] / (l * 0.99) * cell.ly);
            [x + jump() * cell.lx, y + jump() * cell.ly, r[2]]
        }).collect();
        (pos, cell)
    }

    fn max_abs(forces: &[Vec3]) -> f64 {
        forces.iter().flatten().fold(0.0f64, |m, f| m.max(f.abs()))
    }

    #[test]
    fn fast_kernel_agrees_with_reference() {
        for layout in LAYOUTS {
            for (n, seed) in valid_cases(layout, [(4, 21), (6, 22), (8, 23), (10, 24), (12, 25), (96, 26)]) {
                let mut ff = field(n, layout);
                let (wrapped, cell_a) = perturbed(&ff, 0.15, seed);
                let (unwrapped, cell_b) = perturbed_unwrapped(&ff, 0.15, seed);
                for (what, pos, cell) in [("wrapped", wrapped, cell_a), ("outside the box", unwrapped, cell_b)] {
                    let mut fast = vec![[0.0; 3]; pos.len()];
                    let mut reference = fast.clone();
                    let ev = ff.evaluate(&pos, &cell, &mut fast);
                    let er = ff.evaluate_reference(&pos, &cell, &mut reference);
                    // Same terms summed in another order: rounding, ~1e-15 relative per term.
                    let close = |a: f64, b: f64, scale: f64| (a - b).abs() <= 1e-12 * scale;
                    let tag = format!("{layout} L={n} {what}");
                    assert!(close(ev.stretching_energy, er.stretching_energy, er.energy), "{tag}: {ev:?} vs {er:?}");
                    assert!(close(ev.bending_energy, er.bending_energy, er.energy), "{tag}: {ev:?} vs {er:?}");
                    assert!(close(ev.energy, er.energy, er.energy), "{tag}");
                    for a in 0..3 {
                        assert!(close(ev.virial[a], er.virial[a], er.energy), "{tag}: {ev:?} vs {er:?}");
                    }
                    let scale_f = max_abs(&reference);
                    for (node, (f, g)) in fast.iter().zip(&reference).enumerate() {
                        for c in 0..3 {
                            assert!(close(f[c], g[c], scale_f), "{tag} node {node} comp {c}: {} vs {}", f[c], g[c]);
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn energy_only_path_gives_the_energy_of_the_full_kernel_bit_for_bit() {
        // The energy-only path sums the same expressions in the same order: equal bits, on one
        // thread (L_N = 4, 12) and block-parallel (L_N = 40, 96), wrapped and unwrapped, and the
        // reference loop agrees to rounding.
        for layout in LAYOUTS {
            for (n, seed) in [(4, 31), (12, 32), (40, 33), (96, 34)] {
                let mut ff = field(n, layout);
                let (wrapped, cell_a) = perturbed(&ff, 0.2, seed);
                let (unwrapped, cell_b) = perturbed_unwrapped(&ff, 0.2, seed);
                for (pos, cell) in [(wrapped, cell_a), (unwrapped, cell_b)] {
                    let mut forces = vec![[0.0; 3]; pos.len()];
                    let full = ff.evaluate(&pos, &cell, &mut forces).energy;
                    let alone = ff.energy(&pos, &cell);
                    assert_eq!(alone.to_bits(), full.to_bits(), "{layout} L={n}: {alone} vs {full}");
                    let reference = ff.evaluate_reference(&pos, &cell, &mut forces).energy;
                    assert!((alone - reference).abs() <= 1e-12 * reference, "{layout} L={n}: {alone} vs {reference}");
                }
            }
        }
    }

    #[test]
    fn forces_alone_are_those_of_the_full_evaluation_bit_for_bit() {
        // ForceField::forces skips the energy terms of pass 3 and nothing else: the same forces and
        // virial bits as evaluate, in both precisions, on one thread (L_N = 4, 12) and
        // block-parallel (L_N = 40, 96), wrapped and unwrapped.
        for layout in LAYOUTS {
            for (n, seed) in [(4, 41), (12, 42), (40, 43), (96, 44)] {
                for compute in [Compute::F64, Compute::F32] {
                    let mut ff = ForceField::with_compute(field(n, layout).lattice.clone(), compute);
                    let (wrapped, cell_a) = perturbed(&ff, 0.2, seed);
                    let (unwrapped, cell_b) = perturbed_unwrapped(&ff, 0.2, seed);
                    for (pos, cell) in [(wrapped, cell_a), (unwrapped, cell_b)] {
                        let (mut full, mut alone) = (vec![[0.0; 3]; pos.len()], vec![[1.0; 3]; pos.len()]);
                        let ev = ff.evaluate(&pos, &cell, &mut full);
                        let virial = ff.forces(&pos, &cell, &mut alone);
                        assert!(ev.energy > 0.0, "{layout} L={n} {compute:?}: a strained sheet");
                        assert_eq!(virial.map(f64::to_bits), ev.virial.map(f64::to_bits), "{layout} L={n} {compute:?}");
                        let bits = |f: &[Vec3]| f.iter().map(|v| v.map(f64::to_bits)).collect::<Vec<_>>();
                        assert!(bits(&full) == bits(&alone), "{layout} L={n} {compute:?}: forces differ");
                    }
                }
            }
        }
    }

    #[test]
    fn fast_kernel_keeps_a_flat_pristine_sheet_force_free() {
        // The flat lattice in a stretched, non-square box and shifted by whole box lengths: forces
        // are exactly what the reference gives for the same uniform stretch.
        for n in [4, 6, 10] {
            let mut ff = field(n, Layout::Pristine);
            let cell = PeriodicBox::new(n as f64 * 1.02, n as f64 * 0.97);
            let pos: Vec<Vec3> = ff.lattice().reference_positions().into_iter()
                .map(|r| [r[0] * 1.02 + 3.0 * cell.lx, r[1] * 0.97 - 2.0 * cell.ly, 0.0]).collect();
            let mut fast = vec![[0.0; 3]; pos.len()];
            let mut reference = fast.clone();
            let ev = ff.evaluate(&pos, &cell, &mut fast);
            let er = ff.evaluate_reference(&pos, &cell, &mut reference);
            // Every node is an inversion centre, so forces cancel up to the rounding of the
            // coordinates (|r| ≤ 4 L_N here): a few k·ulp(|r|) per term.
            let coordinate = pos.iter().flatten().fold(0.0f64, |m, r| m.max(r.abs()));
            let bound = 10.0 * 100.0 * f64::EPSILON * coordinate;
            assert!(max_abs(&fast) < bound && max_abs(&reference) < bound, "L={n}: {} {}", max_abs(&fast), max_abs(&reference));
            assert!((ev.energy - er.energy).abs() <= 1e-12 * er.energy, "L={n}: {ev:?} vs {er:?}");
            assert!(ev.bending_energy.abs() < 1e-24);
        }
    }

    /// Counts heap allocations made by the current thread (the whole test binary uses it).
    struct CountingAllocator;

    thread_local! {
        static ALLOCATIONS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
    }

    // SAFETY: forwards every call unchanged to the system allocator; the counter is a const
    // thread-local `Cell`, which neither allocates nor unwinds.
    unsafe impl std::alloc::GlobalAlloc for CountingAllocator {
        unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
            let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
            // SAFETY: same contract as the caller's.
            unsafe { std::alloc::System.alloc(layout) }
        }
        unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
            // SAFETY: same contract as the caller's.
            unsafe { std::alloc::System.dealloc(ptr, layout) }
        }
    }

    #[global_allocator]
    static ALLOCATOR: CountingAllocator = CountingAllocator;

    #[test]
    fn evaluation_does_not_allocate() {
        // Sizes below the parallel threshold run on this thread, where the counter sees them.
        for n in [4, 12, 28] {
            let mut ff = field(n, Layout::Positive);
            let (pos, cell) = perturbed(&ff, 0.1, 41);
            let mut forces = vec![[0.0; 3]; pos.len()];
            ff.evaluate(&pos, &cell, &mut forces);
            let before = ALLOCATIONS.with(|c| c.get());
            for _ in 0..3 {
                ff.evaluate(&pos, &cell, &mut forces);
            }
            assert_eq!(ALLOCATIONS.with(|c| c.get()), before, "L={n}: evaluate allocated");
        }
    }

    /// Energy parts, energy-only parts and forces of `Kernel<T, L>` at a perturbed unwrapped state
    /// (seed 31), on this CPU's widest instruction set or (`portable`) the baseline.
    fn kernel_bits<T: Real, const L: usize>(lattice: &Lattice, portable: bool) -> (Evaluation, Evaluation, Vec<Vec3>) {
        use kernel::Evaluate;
        let mut k = kernel::Kernel::<T, L>::new(lattice);
        if portable {
            k = k.portable();
        }
        let (pos, cell) = perturbed_unwrapped(&ForceField::new(lattice.clone()), 0.15, 31);
        let mut forces = vec![[0.0; 3]; pos.len()];
        let full = k.evaluate(&pos, &cell, &mut forces).expect("within the kernel's reach");
        (full, k.energy(&pos, &cell).expect("within the kernel's reach"), forces)
    }

    /// Positions of `lattice` in a box centred on the origin (as HOOMD-blue writes them), wrapped,
    /// with an in-plane displacement field `u = a (sin(2π j/L_N), sin(2π i/L_N))` that reaches
    /// `a` (a smooth shear that keeps bonds O(1)) and is zero at node 0, and random noise of 0.05.
    fn sheared(lattice: &Lattice, a: f64, seed: u64) -> (Vec<Vec3>, PeriodicBox) {
        let mut rng = Rng::new(seed);
        let n = lattice.n_side();
        let cell = PeriodicBox::new(n as f64 * 1.02, n as f64 * 0.98);
        let turn = |k: usize| 2.0 * std::f64::consts::PI * k as f64 / n as f64;
        let pos = (0..n * n).map(|node| {
            let (i, j) = (node % n, node / n);
            let mut noise = || 0.05 * (2.0 * rng.uniform() - 1.0);
            let x = i as f64 * cell.lx / n as f64 - cell.lx / 2.0 + a * turn(j).sin() + noise();
            let y = j as f64 * cell.ly / n as f64 - cell.ly / 2.0 + a * turn(i).sin() + noise();
            let wrap = |v: f64, len: f64| v - len * (v / len).round_ties_even();
            [wrap(x, cell.lx), wrap(y, cell.ly), noise()]
        }).collect();
        (pos, cell)
    }

    #[test]
    fn kernel_reaches_to_its_limit_and_hands_torn_sheets_to_the_reference() {
        // The kernel takes no minimum image of its own: it needs every node within
        // L (1/4 − 1/(2 L_N)) of its lattice site, relative to node 0's (f64 and f32, AVX and
        // baseline). Just inside, with the sheet centred on the origin and wrapped, the kernel
        // evaluates and agrees with the reference; just outside, ForceField hands the sheet to the
        // reference, bit for bit.
        use kernel::Evaluate;
        for n in [8, 24, 40] {
            let lattice = Lattice::new(ModelParams::paper(n, Layout::Positive)).expect("valid parameters");
            let limit = 0.98 * n as f64 * (0.25 - 0.5 / n as f64);
            // The noise moves a node by up to 0.1 from the field (0.05 on it and on node 0).
            for (fraction, inside) in [(0.9, true), (1.3, false)] {
                let (pos, cell) = sheared(&lattice, fraction * limit - 0.1, 40 + n as u64);
                let mut reference = vec![[0.0; 3]; pos.len()];
                let er = ForceField::new(lattice.clone()).evaluate_reference(&pos, &cell, &mut reference);
                let kernels: [Box<dyn Evaluate>; 4] = [
                    Box::new(kernel::Kernel::<f64, 4>::new(&lattice)),
                    Box::new(kernel::Kernel::<f64, 4>::new(&lattice).portable()),
                    Box::new(kernel::Kernel::<f32, 8>::new(&lattice)),
                    Box::new(kernel::Kernel::<f32, 8>::new(&lattice).portable()),
                ];
                for (which, mut k) in kernels.into_iter().enumerate() {
                    let tag = format!("L={n} at {fraction} of the limit, kernel {which}");
                    let mut fast = vec![[0.0; 3]; pos.len()];
                    let ev = k.evaluate(&pos, &cell, &mut fast);
                    assert_eq!(ev.is_some(), inside, "{tag}");
                    assert_eq!(k.energy(&pos, &cell).is_some(), inside, "{tag}");
                    assert_eq!(k.forces(&pos, &cell, &mut vec![[0.0; 3]; pos.len()]).is_some(), inside, "{tag}");
                    let Some(ev) = ev else { continue };
                    // f64 to rounding; f32 to its 6e-8 per term (k = 100, O(1) separations).
                    let tol = if which < 2 { 1e-12 } else { 1e-4 };
                    let scale = max_abs(&reference);
                    assert!((ev.stretching_energy + ev.bending_energy - er.energy).abs() <= tol * er.energy, "{tag}");
                    for (f, g) in fast.iter().zip(&reference) {
                        for c in 0..3 {
                            assert!((f[c] - g[c]).abs() <= tol * scale, "{tag}: {} vs {}", f[c], g[c]);
                        }
                    }
                }
                if !inside {
                    for compute in [Compute::F64, Compute::F32] {
                        let mut ff = ForceField::with_compute(lattice.clone(), compute);
                        let mut forces = vec![[0.0; 3]; pos.len()];
                        assert_eq!(ff.evaluate(&pos, &cell, &mut forces), er, "L={n} {compute:?}");
                        assert_eq!(forces, reference, "L={n} {compute:?}");
                        assert_eq!(ff.energy(&pos, &cell), er.energy, "L={n} {compute:?}");
                        assert_eq!(ff.forces(&pos, &cell, &mut forces), er.virial, "L={n} {compute:?}");
                        assert_eq!(forces, reference, "L={n} {compute:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn vector_and_portable_kernels_agree_bit_for_bit() {
        // No fused multiply–add anywhere, so every instruction set computes the same roundings,
        // for both lane counts of each type.
        for layout in LAYOUTS {
            let lattice = Lattice::new(ModelParams::paper(12, layout)).expect("valid parameters");
            assert_eq!(kernel_bits::<f64, 4>(&lattice, false), kernel_bits::<f64, 4>(&lattice, true), "{layout} f64×4");
            assert_eq!(kernel_bits::<f64, 8>(&lattice, false), kernel_bits::<f64, 8>(&lattice, true), "{layout} f64×8");
            assert_eq!(kernel_bits::<f32, 8>(&lattice, false), kernel_bits::<f32, 8>(&lattice, true), "{layout} f32×8");
            assert_eq!(kernel_bits::<f32, 16>(&lattice, false), kernel_bits::<f32, 16>(&lattice, true), "{layout} f32×16");
        }
    }

    #[test]
    fn lane_counts_agree_bit_for_bit() {
        // AVX-512 machines run 8 f64 (16 f32) lanes, AVX2 machines 4 (8): the same bits either
        // way, with rows that fill the lanes differently (L_N = 12: 6 column pairs per row, 24: 12,
        // and 40: 20, in parallel blocks).
        for layout in LAYOUTS {
            for n in [12, 24, 40] {
                let lattice = Lattice::new(ModelParams::paper(n, layout)).expect("valid parameters");
                assert_eq!(kernel_bits::<f64, 4>(&lattice, false), kernel_bits::<f64, 8>(&lattice, false), "{layout} L={n} f64");
                assert_eq!(kernel_bits::<f32, 8>(&lattice, false), kernel_bits::<f32, 16>(&lattice, false), "{layout} L={n} f32");
            }
        }
    }

    #[test]
    fn parallel_and_serial_evaluations_agree_bit_for_bit() {
        let mut ff = field(96, Layout::Positive);
        let (pos, cell) = perturbed(&ff, 0.1, 5);
        let mut f1 = vec![[0.0; 3]; pos.len()];
        let mut f2 = f1.clone();
        let e1 = ff.evaluate(&pos, &cell, &mut f1);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("thread pool");
        let e2 = pool.install(|| ff.evaluate(&pos, &cell, &mut f2));
        assert_eq!(e1, e2);
        assert_eq!(f1, f2);
    }
}

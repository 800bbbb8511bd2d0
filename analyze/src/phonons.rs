//! The harmonic (phonon) reference of the height spectrum (docs/model.md §5.5): the dynamical
//! matrix of the relaxed T = 0 state, block-diagonalised over its 2 × 2-node cell, its phonon
//! bands `ω_s(q)` and the harmonic `⟨|h(q)|²⟩` at temperature T. Units of docs/model.md: a0 = 1,
//! m = 1, k_B = 1.
//!
//! ## The state and its symmetry
//!
//! The state is the relaxed sheet of [`SUPERCELL`] × [`SUPERCELL`] nodes ([`relaxed_state`]: FIRE
//! with the box, the settings of `pucker-simulate relax`, from the AFM state without jitter for a
//! puckered sheet, so that it keeps its symmetry exactly; the flat lattice for a pristine one), at
//! its relaxed box: lattice spacing `a = Lx/L_N`. The topology (dilation
//! sites at even `(i, j)`, the diagonal by the parity of `i + j`) repeats with the 2 × 2 cell,
//! origins `R = (2m, 2n)` in node units, basis nodes `κ = (i mod 2) + 2 (j mod 2)` at `τ_κ`.
//! The flat pristine sheet is invariant under the cell translations `T`. The buckled AFM state is
//! not: one step of the cell flips the puckers, `z → −z`. It is invariant under the screw
//! `S = M∘T`, `M: z − z̄ → −(z − z̄)` (the energy is even in z, §2.1); `S²` is a translation by two
//! cells. [`Phonons::relaxed`] finds which of the two holds (to [`SYMMETRY_TOLERANCE`]) and
//! refuses a state with neither.
//!
//! ## Twisted Bloch blocks
//!
//! With `σ(R) = 1` (translation) or `σ(R) = (−1)^(m+n)` (screw), the coordinates
//! `ũ_{Rκα} = σ(R)^{[α = z]} u_{Rκα}` (z flipped on every other cell) make the Hessian invariant
//! under all cell translations, so it is block-diagonal in the twisted Bloch waves
//! `u_{Rκα} = σ(R)^{[α = z]} e^{iq·R} w_{κα}/√N_c`, i.e. `u(R + a) = e^{iq·a} M u(R)` for a cell
//! step `a` under the screw. Per q the 12 × 12 Hermitian block is
//!
//! `D(q)_{κα,κ'β} = Σ_R Φ_{0κα, Rκ'β} σ(R)^{[β = z]} e^{iq·R}`,  `D(q) w_s = ω_s² w_s`, `Σ |w_s|² = 1`,
//!
//! with `Φ` the Hessian (m = 1: the dynamical matrix), from `pucker_simulate::hessian::hessian`
//! (central differences of the analytic forces) on the relaxed [`SUPERCELL`] sheet at fixed box.
//! Its couplings reach two nodes (a hinge spans two cells), so cell offsets `|m|, |n| ≤ 1`
//! and the 4 cells per side of the supercell hold every one once (checked: the offsets ±2 must
//! vanish). On a sheet of `L_N` nodes per side, periodicity asks `e^{iq L_N} σ(L_N/2 cells) = 1`,
//! so `q = 2π p/L_N`, `p ∈ 0..L_N/2` per axis (`L_N/2` even under the screw, as §1.1 makes it):
//! `(L_N/2)²` blocks, `3N` modes. Under the screw the heights of a mode at q carry the wave vector
//! `q + Q`, `Q = (π/2, π/2)`: an extended zone. The three translations are zero modes: x and y at
//! `q = 0`, z at `q = Q` (at `q = 0` without twist); they are removed (the block is projected on
//! their complement and their two or one eigenvectors dropped).
//!
//! ## Harmonic height spectrum
//!
//! With the normalisation of `observables::spectrum` (`h(k) = (1/N) Σ_j h_j e^{−ik·x_j}`, `x_j` on
//! the reference grid, `k = 2π n/L_N` per node, the mean height subtracted) and equipartition
//! `⟨|a_s|²⟩ = k_B T/ω_s²` per mode, a mode of block `q = k − Q` gives
//! `h(k) = (a_s/(2√N)) Σ_κ w_{sκz} e^{−ik·τ_κ}`, so
//!
//! `⟨|h(k)|²⟩ = (k_B T/(4N)) Σ_s |Σ_κ w_{sκz} e^{−ik·τ_κ}|² / ω_s²`  (k ≠ 0; 0 at k = 0),
//!
//! the fluctuation about the static state (its own pattern, at the Bragg wave vectors
//! `(±π/2, ±π/2)` only, is not included), at the fixed relaxed box `A0 = (L_N a)²` (no box
//! fluctuations). Pristine continuum limit: `ω² = κ_eff q⁴` for the flexural branch and
//! `⟨|h(q)|²⟩ = k_B T/(A κ_eff q⁴)` at small q (`q` physical, `k/a`), with `κ_eff = 3κ̂/4`: the two
//! sublattices relax against each other in a curved sheet, below the affine `κ = κ̂` of
//! docs/model.md §2.3 (the tests check both).

use nalgebra::{Complex, SMatrix, SymmetricEigen};
use pucker::energy::ForceField;
use pucker::geometry::{PeriodicBox, Vec3};
use pucker::init::{InitialState, Rng, initial_positions};
use pucker::lattice::{Lattice, Layout, ModelError, ModelParams};
use pucker_simulate::relax::{MinimizerSettings, relax};
use std::f64::consts::{PI, TAU};

use crate::observables::spectrum::radial_bin;
use crate::observables::{RadialBin, fft_wavenumber};

/// Nodes per side of the cell.
pub const CELL: usize = 2;
/// Coordinates per cell: 3 components of 4 basis nodes.
pub const BLOCK: usize = 12;
/// Nodes per side of the relaxed sheet the force constants are taken from: 4 cells, so that cell
/// offsets −1, 0, 1 (the reach of the couplings) are distinct images.
pub const SUPERCELL: usize = 8;
/// Largest deviation (a0) of the relaxed state from its cell symmetry; the state is relaxed from an
/// exactly symmetric start, so only rounding breaks it.
pub const SYMMETRY_TOLERANCE: f64 = 1e-8;
/// Largest force constant (relative to the largest) allowed at a cell offset of ±2, which the
/// couplings must not reach.
const RANGE_TOLERANCE: f64 = 1e-9;

/// A 12 × 12 Bloch block.
pub type Block = SMatrix<Complex<f64>, BLOCK, BLOCK>;
type RealBlock = SMatrix<f64, BLOCK, BLOCK>;

/// Why the harmonic reference could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PhononError {
    /// The parameters make no sheet.
    #[error("phonons: {0}")]
    Model(#[from] ModelError),
    /// The relaxation did not converge.
    #[error("phonons: the {layout} sheet of L_N = {n_side} did not relax (rms force {rms_force:.3e}, stress {stress:.3e})")]
    NotConverged {
        /// Layout.
        layout: Layout,
        /// Size.
        n_side: usize,
        /// Final rms force.
        rms_force: f64,
        /// Final stress.
        stress: f64,
    },
    /// The relaxed state is neither translation- nor screw-invariant on the 2 × 2 cell.
    #[error("phonons: the relaxed {layout} state has neither the cell translation nor the screw symmetry (deviations {translation:.3e}, {screw:.3e} a0)")]
    NoSymmetry {
        /// Layout.
        layout: Layout,
        /// Largest deviation from translation invariance.
        translation: f64,
        /// Largest deviation from screw invariance.
        screw: f64,
    },
    /// A force constant reaches two cells: the supercell is too small for it.
    #[error("phonons: a force constant {value:.3e} at a cell offset of 2 (largest {largest:.3e}); the couplings reach farther than assumed")]
    Range {
        /// The constant.
        value: f64,
        /// The largest constant.
        largest: f64,
    },
    /// A sheet size the blocks do not fit.
    #[error("phonons: L_N = {n_side} does not fit the cell (even, and a multiple of 4 for the screw symmetry)")]
    Size {
        /// The size asked for.
        n_side: usize,
    },
    /// A mode with `ω² ≤ 0` besides the translations: the state is not a minimum.
    #[error("phonons: mode with omega^2 = {omega2:.3e} at q = ({qx:.4}, {qy:.4}): the relaxed state is not a minimum")]
    Unstable {
        /// The eigenvalue.
        omega2: f64,
        /// Wave vector (per node spacing).
        qx: f64,
        /// Wave vector (per node spacing).
        qy: f64,
    },
}

/// The symmetry that carries the state from a cell to the next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CellSymmetry {
    /// `u(R + a) = u(R)`: the flat sheet.
    Translation,
    /// `u(R + a) = M u(R)`, `M` the z-mirror: the buckled AFM state.
    Screw,
}

/// The force constants of a relaxed sheet on its 2 × 2 cell (see the module documentation).
#[derive(Clone, Debug)]
pub struct Phonons {
    layout: Layout,
    symmetry: CellSymmetry,
    /// Relaxed lattice spacing `a = Lx/L_N` (a0).
    spacing: f64,
    /// `Φ_{0κα, Rκ'β} σ(R)^{[β = z]}` per cell offset `R = (m, n)`, `m, n ∈ −1..=1`.
    constants: Vec<([i32; 2], RealBlock)>,
}

/// Basis index of node `(i, j)` within its cell.
fn basis(i: usize, j: usize) -> usize {
    i % CELL + CELL * (j % CELL)
}

/// The largest deviations of `positions` from the cell translation and from the screw (a0).
fn deviations(positions: &[Vec3], cell: &PeriodicBox, l: usize) -> (f64, f64) {
    let mean_z = positions.iter().map(|r| r[2]).sum::<f64>() / positions.len() as f64;
    let a = [cell.lx / l as f64, cell.ly / l as f64];
    let (mut translation, mut screw) = (0.0f64, 0.0f64);
    for n in 0..l * l {
        let (i, j) = (n % l, n / l);
        for (axis, next) in [(0, (i + CELL) % l + l * j), (1, i + l * ((j + CELL) % l))] {
            let d = cell.separation(positions[n], positions[next]);
            let mut step = [0.0; 2];
            step[axis] = CELL as f64 * a[axis];
            let in_plane = (d[0] - step[0]).abs().max((d[1] - step[1]).abs());
            translation = translation.max(in_plane).max(d[2].abs());
            screw = screw.max(in_plane).max((positions[next][2] + positions[n][2] - 2.0 * mean_z).abs());
        }
    }
    (translation, screw)
}

/// The relaxed T = 0 state of `params` (FIRE with the box, the settings of `pucker-simulate
/// relax`): from the AFM state without jitter for a puckered sheet, which keeps its screw symmetry
/// exactly; the flat lattice, already relaxed, for a pristine one (ε = 0).
pub fn relaxed_state(params: ModelParams) -> Result<(ForceField, Vec<Vec3>, PeriodicBox), PhononError> {
    let mut field = ForceField::new(Lattice::new(params)?);
    let l = params.n_side as f64;
    let mut cell = PeriodicBox::new(l, l);
    let mut positions = if params.layout == Layout::Pristine || params.eps == 0.0 {
        field.lattice().reference_positions()
    } else {
        initial_positions(field.lattice(), InitialState::Afm, 0.0, &mut Rng::new(0))
    };
    let r = relax(&mut field, &mut positions, &mut cell, &MinimizerSettings::default());
    if !r.converged {
        return Err(PhononError::NotConverged { layout: params.layout, n_side: params.n_side, rms_force: r.rms_force, stress: r.stress });
    }
    Ok((field, positions, cell))
}

impl Phonons {
    /// Relax the [`SUPERCELL`] sheet of `params` (its `n_side` is ignored) and take its force
    /// constants. `params.eps` etc. as in the runs; cheap (192 coordinates).
    pub fn relaxed(params: ModelParams) -> Result<Phonons, PhononError> {
        let (mut field, positions, cell) = relaxed_state(ModelParams { n_side: SUPERCELL, ..params })?;
        Phonons::from_state(&mut field, &positions, &cell)
    }

    /// The force constants of the state `(positions, cell)` of `field`'s sheet of [`SUPERCELL`]
    /// nodes per side, at fixed box.
    pub fn from_state(field: &mut ForceField, positions: &[Vec3], cell: &PeriodicBox) -> Result<Phonons, PhononError> {
        let l = field.lattice().n_side();
        if l != SUPERCELL {
            return Err(PhononError::Size { n_side: l });
        }
        let layout = field.lattice().params.layout;
        let (translation, screw) = deviations(positions, cell, l);
        let symmetry = if translation < SYMMETRY_TOLERANCE {
            CellSymmetry::Translation
        } else if screw < SYMMETRY_TOLERANCE {
            CellSymmetry::Screw
        } else {
            return Err(PhononError::NoSymmetry { layout, translation, screw });
        };
        let (h, _) = pucker_simulate::hessian::hessian(field, positions, cell, None);
        let cells = (l / CELL) as i32;
        let offset = |c: usize| (c as i32 + cells / 2).rem_euclid(cells) - cells / 2;
        let mut constants: Vec<([i32; 2], RealBlock)> = Vec::new();
        let (mut largest, mut beyond) = (0.0f64, 0.0f64);
        // Rows: the basis nodes of the cell at the origin; columns: every node.
        for row_node in (0..l * l).filter(|n| n % l < CELL && n / l < CELL) {
            let kappa = basis(row_node % l, row_node / l);
            for col_node in 0..l * l {
                let (i, j) = (col_node % l, col_node / l);
                let r = [offset(i / CELL), offset(j / CELL)];
                let sign_z = if symmetry == CellSymmetry::Screw && (r[0] + r[1]) % 2 != 0 { -1.0 } else { 1.0 };
                let kappa2 = basis(i, j);
                for alpha in 0..3 {
                    for beta in 0..3 {
                        let v = h[(3 * row_node + alpha, 3 * col_node + beta)];
                        largest = largest.max(v.abs());
                        if r[0] == -cells / 2 || r[1] == -cells / 2 {
                            beyond = beyond.max(v.abs());
                            continue;
                        }
                        let block = match constants.iter().position(|(at, _)| *at == r) {
                            Some(p) => &mut constants[p].1,
                            None => {
                                constants.push((r, RealBlock::zeros()));
                                &mut constants.last_mut().expect("just pushed").1
                            }
                        };
                        block[(3 * kappa + alpha, 3 * kappa2 + beta)] = v * if beta == 2 { sign_z } else { 1.0 };
                    }
                }
            }
        }
        if beyond > RANGE_TOLERANCE * largest {
            return Err(PhononError::Range { value: beyond, largest });
        }
        constants.sort_by_key(|(r, _)| *r);
        Ok(Phonons { layout, symmetry, spacing: cell.lx / l as f64, constants })
    }

    /// The symmetry of the state.
    pub fn symmetry(&self) -> CellSymmetry {
        self.symmetry
    }

    /// The sheet's layout.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// Relaxed lattice spacing `a` (a0): the box of `L_N` nodes is `L_N a` per side.
    pub fn spacing(&self) -> f64 {
        self.spacing
    }

    /// The twist `Q` (per node spacing): the heights of a mode of block q carry the wave vector
    /// `q + Q`; `(π/2, π/2)` under the screw, 0 otherwise.
    pub fn twist(&self) -> [f64; 2] {
        match self.symmetry {
            CellSymmetry::Translation => [0.0, 0.0],
            CellSymmetry::Screw => [PI / 2.0, PI / 2.0],
        }
    }

    /// The Bloch block `D(q)` at the wave vector `q` per node spacing (any real q; the blocks of a
    /// sheet of L_N are at `2π p/L_N`), Hermitian to rounding.
    pub fn block(&self, q: [f64; 2]) -> Block {
        let d = self.unsymmetrised_block(q);
        (d + d.adjoint()) * Complex::new(0.5, 0.0)
    }

    /// `Σ_R Φ̃(R) e^{iq·R}` as summed: Hermitian when `Φ̃(−R) = Φ̃(R)ᵀ`.
    fn unsymmetrised_block(&self, q: [f64; 2]) -> Block {
        let mut d = Block::zeros();
        for (r, phi) in &self.constants {
            let phase = Complex::from_polar(1.0, q[0] * (CELL as i32 * r[0]) as f64 + q[1] * (CELL as i32 * r[1]) as f64);
            d += phi.map(|v| Complex::new(v, 0.0)) * phase;
        }
        d
    }

    /// `ω_s²` (energy/(m a0²)) of the block at q, ascending, translations included.
    pub fn squared_frequencies(&self, q: [f64; 2]) -> [f64; BLOCK] {
        let mut w: [f64; BLOCK] = SymmetricEigen::new(self.block(q)).eigenvalues.into();
        w.sort_by(f64::total_cmp);
        w
    }

    /// Unit translations (12 components) with a zero mode in the block at `q` (within `1e-12` of
    /// the translations' wave vectors modulo the cell's reciprocal lattice): x and y at q = 0,
    /// z at the twist Q.
    fn translations(&self, q: [f64; 2]) -> Vec<[Complex<f64>; BLOCK]> {
        let at = |target: [f64; 2]| {
            (0..2).all(|c| {
                let d = (q[c] - target[c]) / PI;
                (d - d.round()).abs() < 1e-12
            })
        };
        let mut out = Vec::new();
        for (component, target) in [(0, [0.0, 0.0]), (1, [0.0, 0.0]), (2, self.twist())] {
            if at(target) {
                let mut t = [Complex::new(0.0, 0.0); BLOCK];
                for kappa in 0..4 {
                    t[3 * kappa + component] = Complex::new(0.5, 0.0);
                }
                out.push(t);
            }
        }
        out
    }

    /// The eigenpairs of the block at q without its translations: `(ω², w)`, the block projected on
    /// the complement of the translations there and their eigenvectors dropped.
    fn modes(&self, q: [f64; 2]) -> Vec<(f64, [Complex<f64>; BLOCK])> {
        let mut d = self.block(q);
        let ts = self.translations(q);
        if !ts.is_empty() {
            let mut p = Block::identity();
            for t in &ts {
                let v = SMatrix::<Complex<f64>, BLOCK, 1>::from_column_slice(t);
                p -= v * v.adjoint();
            }
            d = p * d * p;
        }
        let eig = SymmetricEigen::new(d);
        (0..BLOCK)
            .filter_map(|s| {
                let w: [Complex<f64>; BLOCK] = std::array::from_fn(|c| eig.eigenvectors[(c, s)]);
                let overlap: f64 = ts.iter().map(|t| t.iter().zip(&w).map(|(a, b)| a.conj() * b).sum::<Complex<f64>>().norm_sqr()).sum();
                (overlap < 0.5).then_some((eig.eigenvalues[s], w))
            })
            .collect()
    }

    /// The harmonic height spectrum of a sheet of `n_side` nodes per side at its relaxed box
    /// (module documentation).
    pub fn height_spectrum(&self, n_side: usize) -> Result<HarmonicSpectrum, PhononError> {
        let l = n_side;
        let half = l / CELL;
        if l < 2 * CELL || !l.is_multiple_of(CELL) || (self.symmetry == CellSymmetry::Screw && !half.is_multiple_of(2)) {
            return Err(PhononError::Size { n_side });
        }
        let shift = if self.symmetry == CellSymmetry::Screw { l / 4 } else { 0 };
        let n = (l * l) as f64;
        let mut power = vec![0.0; l * l];
        for px in 0..half {
            for py in 0..half {
                let q = [TAU * px as f64 / l as f64, TAU * py as f64 / l as f64];
                let modes = self.modes(q);
                for &(omega2, _) in &modes {
                    if omega2 <= 0.0 {
                        return Err(PhononError::Unstable { omega2, qx: q[0], qy: q[1] });
                    }
                }
                // The four wave vectors k = q + Q + G of the block (G on the cell's reciprocal lattice).
                for gx in 0..2 {
                    for gy in 0..2 {
                        let (kx, ky) = ((px + shift + gx * half) % l, (py + shift + gy * half) % l);
                        if kx == 0 && ky == 0 {
                            continue;
                        }
                        let k = [TAU * kx as f64 / l as f64, TAU * ky as f64 / l as f64];
                        let phases: [Complex<f64>; 4] = std::array::from_fn(|kappa| {
                            Complex::from_polar(1.0, -(k[0] * (kappa % CELL) as f64 + k[1] * (kappa / CELL) as f64))
                        });
                        let sum: f64 = modes
                            .iter()
                            .map(|(omega2, w)| (0..4).map(|kappa| w[3 * kappa + 2] * phases[kappa]).sum::<Complex<f64>>().norm_sqr() / omega2)
                            .sum();
                        power[kx + l * ky] = sum / (4.0 * n);
                    }
                }
            }
        }
        let side = l as f64 * self.spacing;
        Ok(HarmonicSpectrum { n_side: l, area: side * side, power_per_t: power })
    }
}

/// One wave vector of [`Phonons::bands`].
#[derive(Clone, Debug, PartialEq)]
pub struct BandPoint {
    /// Distance along the path from Γ (per node spacing).
    pub path: f64,
    /// The (twisted) Bloch wave vector (per node spacing).
    pub q: [f64; 2],
    /// `G` (Γ), `X` or `M` at a corner of the path.
    pub corner: Option<&'static str>,
    /// `ω_s` ascending, `sign(ω²)·√|ω²|` (a negative value is an unstable mode; the
    /// translations are zero to the rounding of the finite differences).
    pub omega: [f64; BLOCK],
}

/// The corners of the band path Γ–X–M–Γ through the zone of the 2 × 2 cell (per node spacing); Γ is
/// written `G`.
pub const BAND_PATH: [(&str, [f64; 2]); 4] = [("G", [0.0, 0.0]), ("X", [PI / 2.0, 0.0]), ("M", [PI / 2.0, PI / 2.0]), ("G", [0.0, 0.0])];

impl Phonons {
    /// The bands `ω_s(q)` along [`BAND_PATH`], `per_segment` steps per leg.
    pub fn bands(&self, per_segment: usize) -> Vec<BandPoint> {
        let mut out = Vec::new();
        let mut path = 0.0;
        for (leg, pair) in BAND_PATH.windows(2).enumerate() {
            let ((from_name, a), (to_name, b)) = (pair[0], pair[1]);
            let length = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            // Every leg but the first starts where the last ended.
            for step in usize::from(leg > 0)..=per_segment {
                let f = step as f64 / per_segment as f64;
                let q = [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
                let corner = match step {
                    0 => Some(from_name),
                    s if s == per_segment => Some(to_name),
                    _ => None,
                };
                let omega = self.squared_frequencies(q).map(|w2| w2.signum() * w2.abs().sqrt());
                out.push(BandPoint { path: path + f * length, q, corner, omega });
            }
            path += length;
        }
        out
    }
}

/// The harmonic height spectrum of a sheet of `n_side` nodes at its relaxed box, per unit
/// temperature.
#[derive(Clone, Debug, PartialEq)]
pub struct HarmonicSpectrum {
    /// Nodes per side `L_N`.
    pub n_side: usize,
    /// Relaxed projected area `A0 = (L_N a)²` (a0²).
    pub area: f64,
    /// `⟨|h(k)|²⟩/(k_B T)` (a0²/energy) on the full grid, index `k_x + L_N·k_y` in fftfreq order
    /// (as `HeightSpectrumResult::power`), 0 at k = 0.
    pub power_per_t: Vec<f64>,
}

impl HarmonicSpectrum {
    /// Physical `|q|` (1/a0) of grid index `m`.
    pub fn q(&self, m: usize) -> f64 {
        let l = self.n_side;
        let (nx, ny) = (fft_wavenumber(m % l, l) as f64, fft_wavenumber(m / l, l) as f64);
        TAU * (nx * nx + ny * ny).sqrt() / self.area.sqrt()
    }

    /// Radial bins at temperature `t`, by the rule of `observables::spectrum` (bin
    /// `round(|q|√A/2π)`, q = 0 left out, every mode of the grid once), with `samples` the modes
    /// of the bin.
    pub fn radial(&self, t: f64) -> Vec<RadialBin> {
        let mut bins: Vec<RadialBin> = Vec::new();
        for m in 1..self.power_per_t.len() {
            let q = self.q(m);
            let b = radial_bin(q * self.area.sqrt() / TAU) as usize;
            if b >= bins.len() {
                bins.resize(b + 1, RadialBin::default());
            }
            let p = self.power_per_t[m] * t;
            let s = &mut bins[b];
            s.samples += 1;
            s.q += q;
            s.power += p;
            s.area_q4_power += p * self.area * q.powi(4);
        }
        bins.into_iter()
            .enumerate()
            .filter(|(_, b)| b.samples > 0)
            .map(|(i, b)| {
                let w = 1.0 / b.samples as f64;
                RadialBin { bin: i as u64, q: b.q * w, power: b.power * w, area_q4_power: b.area_q4_power * w, samples: b.samples }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;
    use std::f64::consts::FRAC_1_SQRT_2;

    fn paper(layout: Layout) -> ModelParams {
        ModelParams::paper(SUPERCELL, layout)
    }

    /// The eigenvalues and eigenvectors of the full Hessian of the relaxed sheet of `n_side`, by a
    /// dense real eigen-decomposition, sorted by eigenvalue; and the relaxed spacing.
    fn full_modes(layout: Layout, n_side: usize) -> (Vec<(f64, Vec<f64>)>, f64) {
        let (mut field, positions, cell) = relaxed_state(ModelParams::paper(n_side, layout)).expect("relaxes");
        let (h, _) = pucker_simulate::hessian::hessian(&mut field, &positions, &cell, None);
        let dim = 3 * n_side * n_side;
        let dense = DMatrix::from_fn(dim, dim, |i, j| h[(i, j)]);
        let eig = SymmetricEigen::new(dense);
        let mut modes: Vec<(f64, Vec<f64>)> = (0..dim).map(|s| (eig.eigenvalues[s], eig.eigenvectors.column(s).iter().copied().collect())).collect();
        modes.sort_by(|a, b| a.0.total_cmp(&b.0));
        (modes, cell.lx / n_side as f64)
    }

    #[test]
    fn bloch_blocks_match_the_dense_hessian_of_a_larger_sheet() {
        for layout in [Layout::Positive, Layout::Pristine] {
            dense_check(layout);
        }
    }

    /// Force constants from the relaxed 8 × 8 sheet, blocks on the grid of L_N = 12, against the
    /// dense Hessian of a 12 × 12 sheet relaxed on its own (432 modes).
    fn dense_check(layout: Layout) {
        let l = 12;
        let ph = Phonons::relaxed(paper(layout)).expect("phonons");
        let (full, spacing) = full_modes(layout, l);
        assert!((spacing - ph.spacing()).abs() < 1e-7, "{spacing} vs {}", ph.spacing());
        let mut blocks: Vec<f64> = Vec::new();
        for px in 0..l / CELL {
            for py in 0..l / CELL {
                blocks.extend(ph.squared_frequencies([TAU * px as f64 / l as f64, TAU * py as f64 / l as f64]));
            }
        }
        blocks.sort_by(f64::total_cmp);
        assert_eq!(blocks.len(), full.len());
        let top = full.last().expect("modes").0;
        for (b, (f, _)) in blocks.iter().zip(&full) {
            // Two relaxations to force 1e-6 and two finite-difference Hessians: 1e-6 of the top.
            assert!((b - f).abs() < 1e-6 * top, "{layout}: block {b} vs full {f}");
        }
        // The three translations are the only zero modes, the rest is stable.
        assert!(full[..3].iter().all(|m| m.0.abs() < 1e-6 * top) && full[3].0 > 1e-4, "{:?}", &full[..4].iter().map(|m| m.0).collect::<Vec<_>>());

        // ⟨|h(k)|²⟩/T from the full eigenvectors: Σ_s |(1/N) Σ_j e_{s,zj} e^{−ik·x_j}|²/λ_s.
        let n = l * l;
        let harmonic = ph.height_spectrum(l).expect("spectrum");
        let largest = harmonic.power_per_t.iter().copied().fold(0.0, f64::max);
        for m in 0..n {
            let (nx, ny) = (fft_wavenumber(m % l, l) as f64, fft_wavenumber(m / l, l) as f64);
            let direct: f64 = if m == 0 {
                0.0
            } else {
                full[3..]
                    .iter()
                    .map(|(lambda, e)| {
                        let c: Complex<f64> = (0..n)
                            .map(|j| Complex::from_polar(e[3 * j + 2], -TAU * (nx * (j % l) as f64 + ny * (j / l) as f64) / l as f64))
                            .sum();
                        c.norm_sqr() / (n * n) as f64 / lambda
                    })
                    .sum()
            };
            let got = harmonic.power_per_t[m];
            assert!((got - direct).abs() < 1e-5 * largest, "{layout} mode ({nx}, {ny}): blocks {got} vs dense {direct}");
        }
    }

    #[test]
    fn pristine_sheet_has_the_continuum_dispersion_and_spectrum() {
        let (k, kappa_hat) = (100.0, 1.0);
        let ph = Phonons::relaxed(paper(Layout::Pristine)).expect("phonons");
        assert_eq!(ph.symmetry(), CellSymmetry::Translation);
        assert_eq!(ph.spacing(), 1.0);
        // Affine bending: the wave h = A cos(qx) with every node on it. Its energy by the force field on
        // a 64 × 64 sheet against the Rayleigh quotient of the block (finite differences of the
        // forces), and both against κ̂ q⁴ (docs/model.md §2.3, within 0.2 % at this q).
        let l = 64;
        let q = TAU / l as f64;
        let affine = SMatrix::<Complex<f64>, BLOCK, 1>::from_fn(|c, _| {
            let kappa = c / 3;
            if c % 3 == 2 { Complex::from_polar(0.5, q * (kappa % CELL) as f64) } else { Complex::new(0.0, 0.0) }
        });
        let rayleigh = (affine.adjoint() * ph.block([q, 0.0]) * affine)[(0, 0)].re;
        let mut field = ForceField::new(Lattice::new(ModelParams::paper(l, Layout::Pristine)).expect("valid"));
        let amplitude = 1e-3;
        let wave: Vec<Vec3> = field.lattice().reference_positions().into_iter().map(|r| [r[0], r[1], amplitude * (q * r[0]).cos()]).collect();
        let mut forces = vec![[0.0; 3]; l * l];
        let energy = field.evaluate(&wave, &PeriodicBox::new(l as f64, l as f64), &mut forces).energy;
        // E = ½ ω² Σ_j u_j² with Σ_j u_j² = N A²/2 for the Rayleigh quotient ω².
        let from_energy = 4.0 * energy / ((l * l) as f64 * amplitude * amplitude);
        // Finite differences of the forces resolve ω² ~ 1e-4 to ~1e-5 of it (rounding of bond lengths).
        assert!((rayleigh / from_energy - 1.0).abs() < 1e-4, "{rayleigh} vs {from_energy}");
        assert!((rayleigh / (kappa_hat * q.powi(4)) - 1.0).abs() < 2e-3, "{}", rayleigh / q.powi(4));
        // The phonon relaxes the two sublattices (i + j even, odd) against each other: the long-wave
        // flexural rigidity is 3κ̂/4, along x and along the diagonal; transverse μ q² = (k/2) q²,
        // longitudinal (λ + 2μ) q² = (3k/2) q² (lattice corrections O(q²) ≈ 0.2 % here).
        let w = ph.squared_frequencies([q, 0.0]);
        assert!(w[0] < rayleigh, "variational bound");
        for (got, want) in w[1..3].iter().zip([0.5 * k * q * q, 1.5 * k * q * q]) {
            assert!((got / want - 1.0).abs() < 0.005, "{got} vs {want}");
        }
        assert!(w[3] > 10.0, "optical");
        let small = TAU / 256.0;
        for dir in [[1.0, 0.0], [FRAC_1_SQRT_2, FRAC_1_SQRT_2]] {
            let flexural = ph.squared_frequencies([small * dir[0], small * dir[1]])[0] / small.powi(4);
            assert!((flexural - 0.75 * kappa_hat).abs() < 1e-3, "{dir:?}: {flexural}");
        }
        // The collapse ⟨|h(q)|²⟩ A κ q⁴/T of the smallest bin with κ = 3κ̂/4 is 1 (continuum limit),
        // and moves away from 1 with q.
        let t = 0.05;
        let bins = ph.height_spectrum(l).expect("spectrum").radial(t);
        let collapse = |b: &RadialBin| 0.75 * kappa_hat * b.area_q4_power / t;
        let (c1, c2) = (collapse(&bins[0]), collapse(&bins[1]));
        assert_eq!((bins[0].bin, bins[1].bin), (1, 2));
        assert!((c1 - 1.0).abs() < 0.005, "bin 1: {c1}");
        assert!((c2 - 1.0).abs() > (c1 - 1.0).abs(), "deviation grows with q: {c1}, {c2}");
        // Every mode of the grid once, q = 0 left out.
        assert_eq!(bins.iter().map(|b| b.samples).sum::<u64>(), (l * l - 1) as u64);
    }

    #[test]
    fn translations_are_zero_modes_and_blocks_are_hermitian() {
        for layout in [Layout::Pristine, Layout::Positive, Layout::Negative] {
            let ph = Phonons::relaxed(paper(layout)).expect("phonons");
            let top = ph.squared_frequencies([PI / 3.0, PI / 5.0])[BLOCK - 1];
            for q in [[0.0, 0.0], ph.twist(), [0.3, -1.1], [PI / 2.0, 0.0]] {
                let d = ph.unsymmetrised_block(q);
                assert!((d - d.adjoint()).norm() < 1e-6 * top, "{layout}: block at {q:?} not Hermitian");
                for t in ph.translations(q) {
                    let v = SMatrix::<Complex<f64>, BLOCK, 1>::from_column_slice(&t);
                    assert!((d * v).norm() < 1e-6 * top, "{layout}: translation not a zero mode at {q:?}");
                }
            }
            // Two zero modes at q = 0 (three without twist), one at Q, and ω → 0 at q → 0.
            let zeros = |q: [f64; 2]| ph.squared_frequencies(q).iter().filter(|w| w.abs() < 1e-6 * top).count();
            match ph.symmetry() {
                CellSymmetry::Translation => assert_eq!(zeros([0.0, 0.0]), 3),
                CellSymmetry::Screw => assert_eq!((zeros([0.0, 0.0]), zeros(ph.twist())), (2, 1)),
            }
            assert_eq!(ph.symmetry() == CellSymmetry::Screw, layout != Layout::Pristine, "{layout}");
            // The acoustic branches (2 under the screw, 3 without) below the longitudinal (3k/2) q²
            // (twice, for the lattice), the optical ones above.
            let q = 0.05;
            let acoustic = if ph.symmetry() == CellSymmetry::Screw { 2 } else { 3 };
            let w = ph.squared_frequencies([q, 0.0]);
            let bound = 2.0 * 1.5 * 100.0 * q * q;
            assert!(w[..acoustic].iter().all(|w| *w > 0.0 && *w < bound) && w[acoustic] > bound, "{layout}: {w:?}");
            // Stable everywhere on the grid of L_N = 16.
            ph.height_spectrum(16).expect("stable");
        }
    }

    #[test]
    fn bands_follow_the_path_and_the_blocks() {
        let ph = Phonons::relaxed(paper(Layout::Positive)).expect("phonons");
        let bands = ph.bands(4);
        // Three legs of 4 steps, the shared corners once: 13 points, Γ X M Γ at 0, 4, 8, 12.
        assert_eq!(bands.len(), 13);
        let corners: Vec<(usize, &str)> = bands.iter().enumerate().filter_map(|(i, b)| b.corner.map(|c| (i, c))).collect();
        assert_eq!(corners, [(0, "G"), (4, "X"), (8, "M"), (12, "G")]);
        assert!((bands[12].path - PI * (1.0 + FRAC_1_SQRT_2)).abs() < 1e-12);
        // ω² back from ω equals the block's eigenvalues; the z translation sits at M = Q.
        let w = ph.squared_frequencies(bands[6].q);
        for (o, w2) in bands[6].omega.iter().zip(w) {
            assert!((o * o.abs() - w2).abs() < 1e-9 * w2.abs().max(1.0));
        }
        assert!(bands[8].omega[0].abs() < 1e-2 && bands[8].omega[1] > 1.0, "{:?}", bands[8].omega);
    }

    #[test]
    fn sizes_that_do_not_fit_the_cell_are_refused() {
        let ph = Phonons::relaxed(paper(Layout::Positive)).expect("phonons");
        assert!(matches!(ph.height_spectrum(6), Err(PhononError::Size { n_side: 6 })));
        assert!(matches!(ph.height_spectrum(2), Err(PhononError::Size { n_side: 2 })));
    }
}

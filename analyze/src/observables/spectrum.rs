//! Height spectrum `⟨|h(q)|²⟩` of the sheet (docs/model.md §5).
//!
//! ## Definition and normalisation
//!
//! Per frame, `h_j = z_j − (1/N) Σ_k z_k` on the node grid, node `j = i + L_N·m` at the grid
//! position `x_j = (i·Lx/L_N, m·Ly/L_N)` (the reference lattice stretched to the frame's box, not the
//! instantaneous in-plane position), and
//!
//! `h(q) = (1/N) Σ_j h_j e^{−i q·x_j}`,  `q = 2π (n_x/Lx, n_y/Ly)`,  so `q·x_j = 2π(n_x i + n_y m)/L_N`.
//!
//! With this normalisation `Σ_q |h(q)|² = (1/N) Σ_j h_j²` (Parseval), a single mode
//! `h = A cos(q·x)` gives `|h(±q)|² = A²/4`, and in the harmonic continuum limit
//! `⟨|h(q)|²⟩ = k_B T / (A κ q⁴)`, so the collapse `⟨|h(q)|²⟩ A κ q⁴ / (k_B T)` is 1.
//! It is computed as a 2D real-to-complex FFT (realfft along x, rustfft along y, unnormalised
//! forward transforms divided by N), with the plans made once per accumulator.
//!
//! ## Grid order
//!
//! Modes are stored on the full `L_N × L_N` grid at index `k_x + L_N·k_y` (x fastest, like the
//! nodes), each index in FFT ("fftfreq") order: `n = k` for `k < L_N/2`, `n = k − L_N` for
//! `k ≥ L_N/2` ([`fft_wavenumber`]), so index `L_N/2` is the Nyquist wavenumber `−L_N/2`.
//!
//! ## Averages over frames
//!
//! The box fluctuates (NPT), so a mode is labelled by its integer wavenumbers `(n_x, n_y)`, not by
//! a fixed `q`. For every mode the result holds the mean over frames of `|h(q)|²` and of the
//! frame's `|q|`; `q = 0` is kept in the grid (its power is 0 up to rounding) and left out of the
//! radial bins.
//!
//! ## Radial bins
//!
//! A mode of a frame falls in bin `b = round(|q|·√A / (2π))` with that frame's `|q|` and
//! `A = Lx·Ly`: bins of width `2π/√A` centred on multiples of it. For a square box this is
//! `b = round(√(n_x² + n_y²))`, the same modes in every frame. Every mode of the full grid counts
//! once (`q` and `−q` both), `b ≥ 1`; bins above `L_N/2` are only partly filled (the corners of the
//! Brillouin zone). Per bin: the mean `|q|`, the mean `|h(q)|²`, and the mean of
//! `|h(q)|² · A · q⁴` with the frame's A and the mode's q, which gives the collapse without the bias
//! of putting a bin-mean q into `q⁴` ([`HeightSpectrumResult::collapse`]).

use super::{CheckedFrame, FrameView, ObservableError};
use pucker::lattice::Lattice;
use realfft::{RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use std::f64::consts::{PI, TAU};
use std::sync::Arc;

/// Signed wavenumber of FFT index `k` on a grid of `n` points, in fftfreq order: `k` for
/// `k < n/2`, `k − n` otherwise.
pub fn fft_wavenumber(k: usize, n: usize) -> i64 {
    if 2 * k < n { k as i64 } else { k as i64 - n as i64 }
}

/// Means over the frames of one radial bin.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RadialBin {
    /// Bin index b: modes with `|q|·√A/(2π)` in `[b − ½, b + ½)`.
    pub bin: u64,
    /// Mean `|q|` of the bin's mode samples (1/a0).
    pub q: f64,
    /// Mean `|h(q)|²` (a0²).
    pub power: f64,
    /// Mean `|h(q)|²·A·q⁴` (a0²), the collapse times `k_B T/κ`.
    pub area_q4_power: f64,
    /// Mode samples averaged: modes of the bin summed over frames.
    pub samples: u64,
}

/// Radial bin `round(x)` of a mode with `x = |q|·√A/(2π) ≥ 0`, ties to even: adding 2⁵² leaves
/// the rounded integer in the low mantissa bits (exact for `x < 2³¹`; a branch-free form that
/// vectorises, where a float-to-integer cast does not).
#[inline(always)]
pub(crate) fn radial_bin(x: f64) -> u32 {
    (x + 4_503_599_627_370_496.0).to_bits() as u32
}

/// The height spectrum of one frame on the half plane `k_x ∈ 0..=L/2` (the other half is the
/// mirror `−q`), transposed: index `k_x·L + k_y`. Made by [`HeightTransform::transform`], added
/// into the averages by [`HeightSpectrum::add`].
#[derive(Clone, Debug)]
pub struct FramePower {
    /// Projected area `Lx·Ly` of the frame (a0²).
    area: f64,
    /// Per mode: `|q|` (1/a0), radial bin of `|q|·√A/2π`, `|h(q)|²` (a0², normalised by `1/N²`)
    /// and `|h(q)|²·A·q⁴`.
    q: Vec<f64>,
    bin: Vec<u32>,
    power: Vec<f64>,
    area_q4_power: Vec<f64>,
}

impl FramePower {
    /// An empty frame spectrum for sheets of `L_N = n_side`.
    pub fn new(n_side: usize) -> FramePower {
        let half_len = (n_side / 2 + 1) * n_side;
        FramePower { area: 0.0, q: vec![0.0; half_len], bin: vec![0; half_len], power: vec![0.0; half_len], area_q4_power: vec![0.0; half_len] }
    }
}

/// The FFT of one frame's height field, with its plans and buffers (made once per size).
pub struct HeightTransform {
    n_side: usize,
    rows: Arc<dyn RealToComplex<f64>>,
    columns: Arc<dyn Fft<f64>>,
    row_in: Vec<f64>,
    row_out: Vec<Complex<f64>>,
    row_scratch: Vec<Complex<f64>>,
    /// This frame's transform on the half plane.
    half: Vec<Complex<f64>>,
    column_scratch: Vec<Complex<f64>>,
    /// This frame's `q_y²` per `k_y`.
    qy2: Vec<f64>,
}

impl HeightTransform {
    /// A transform for frames of `lattice` (only its size `L_N` matters).
    pub fn new(lattice: &Lattice) -> HeightTransform {
        HeightTransform::with_side(lattice.n_side())
    }

    fn with_side(l: usize) -> HeightTransform {
        let rows = RealFftPlanner::<f64>::new().plan_fft_forward(l);
        let columns = FftPlanner::<f64>::new().plan_fft_forward(l);
        HeightTransform {
            n_side: l,
            row_in: rows.make_input_vec(),
            row_out: rows.make_output_vec(),
            row_scratch: rows.make_scratch_vec(),
            column_scratch: vec![Complex::default(); columns.get_inplace_scratch_len()],
            rows,
            columns,
            half: vec![Complex::default(); (l / 2 + 1) * l],
            qy2: vec![0.0; l],
        }
    }

    /// One checked frame's spectrum into `out` (made by [`FramePower::new`] for this size).
    pub fn transform(&mut self, checked: &CheckedFrame<'_>, out: &mut FramePower) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F (checked just above).
            return unsafe { self.transform_avx512(checked, out) };
        }
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { self.transform_avx2(checked, out) };
        }
        self.transform_portable(checked, out)
    }

    /// [`HeightTransform::transform`] compiled for AVX2 (no fused multiply–add: the same bits).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn transform_avx2(&mut self, checked: &CheckedFrame<'_>, out: &mut FramePower) {
        self.transform_portable(checked, out)
    }

    /// [`HeightTransform::transform`] compiled for AVX-512F: the same operations in wider
    /// registers (no fused multiply–add is enabled), so the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn transform_avx512(&mut self, checked: &CheckedFrame<'_>, out: &mut FramePower) {
        self.transform_portable(checked, out)
    }

    #[inline(always)]
    fn transform_portable(&mut self, checked: &CheckedFrame<'_>, out: &mut FramePower) {
        let frame = checked.view();
        let l = self.n_side;
        let n = l * l;
        let mean_z = super::mean_height(frame.positions);
        for j in 0..l {
            for (h, r) in self.row_in.iter_mut().zip(&frame.positions[j * l..(j + 1) * l]) {
                *h = r[2] - mean_z;
            }
            self.rows
                .process_with_scratch(&mut self.row_in, &mut self.row_out, &mut self.row_scratch)
                .expect("buffers were made by the plan");
            for (kx, c) in self.row_out.iter().enumerate() {
                self.half[kx * l + j] = *c;
            }
        }
        self.columns.process_with_scratch(&mut self.half, &mut self.column_scratch);

        let (lx, ly) = (frame.cell.lx, frame.cell.ly);
        let area = lx * ly;
        out.area = area;
        let (dqx, dqy) = (TAU / lx, TAU / ly);
        for (ky, qy2) in self.qy2.iter_mut().enumerate() {
            *qy2 = (dqy * fft_wavenumber(ky, l) as f64).powi(2);
        }
        let bin_scale = area.sqrt() / TAU;
        let norm = 1.0 / (n as f64 * n as f64);
        for kx in 0..=l / 2 {
            let qx2 = (dqx * kx as f64).powi(2);
            let column = kx * l..(kx + 1) * l;
            let modes = out.q[column.clone()]
                .iter_mut()
                .zip(&mut out.bin[column.clone()])
                .zip(out.power[column.clone()].iter_mut().zip(&mut out.area_q4_power[column.clone()]));
            for (((q, bin), (power, apq4)), (h, qy2)) in modes.zip(self.half[column].iter().zip(&self.qy2)) {
                let q2 = qx2 + qy2;
                *q = q2.sqrt();
                *bin = radial_bin(*q * bin_scale);
                *power = h.norm_sqr() * norm;
                *apq4 = *power * area * q2 * q2;
            }
        }
    }
}

/// Accumulator of `⟨|h(q)|²⟩` (see the module documentation for the definitions).
///
/// Modes are kept on the half plane of [`FramePower`]. Per mode, sums over frames of `|q|`,
/// `|h(q)|²` and `|h(q)|²·A·q⁴` are *pending* while every frame puts every mode in the same
/// radial bin (always, for a square box); when a frame's box moves some mode to another bin, the
/// pending sums are first added into the bins (a flush). So the per-frame work is vectorisable
/// arithmetic on a few arrays, and the scatter into bins runs once per change of binning.
pub struct HeightSpectrum {
    n_side: usize,
    /// The transform and frame buffer of [`HeightSpectrum::feed`], made on its first call.
    own: Option<(HeightTransform, FramePower)>,
    frames: u64,
    mean_area: f64,
    /// Radial bin of every mode in the pending frames.
    mode_bin: Vec<u32>,
    pending_frames: u64,
    pending_q: Vec<f64>,
    pending_power: Vec<f64>,
    pending_area_q4_power: Vec<f64>,
    /// Per-mode sums of `|q|` and `|h(q)|²` over the flushed frames.
    total_q: Vec<f64>,
    total_power: Vec<f64>,
    /// Per-bin sums over the flushed frames (`q`, `power`, `area_q4_power` are sums, not means).
    bin_sums: Vec<RadialBin>,
}

impl HeightSpectrum {
    /// A spectrum accumulator for frames of `lattice` (only its size `L_N` matters).
    pub fn new(lattice: &Lattice) -> HeightSpectrum {
        let l = lattice.n_side();
        let half_len = (l / 2 + 1) * l;
        HeightSpectrum {
            n_side: l,
            own: None,
            frames: 0,
            mean_area: 0.0,
            mode_bin: vec![0; half_len],
            pending_frames: 0,
            pending_q: vec![0.0; half_len],
            pending_power: vec![0.0; half_len],
            pending_area_q4_power: vec![0.0; half_len],
            total_q: vec![0.0; half_len],
            total_power: vec![0.0; half_len],
            bin_sums: Vec::new(),
        }
    }

    /// Add one frame's `|h(q)|²` to the averages.
    pub fn feed(&mut self, frame: &FrameView<'_>) -> Result<(), ObservableError> {
        let checked = frame.checked(self.n_side * self.n_side, self.frames)?;
        let l = self.n_side;
        let mut own = self.own.take().unwrap_or_else(|| (HeightTransform::with_side(l), FramePower::new(l)));
        own.0.transform(&checked, &mut own.1);
        self.add(&own.1);
        self.own = Some(own);
        Ok(())
    }

    /// Add one frame's spectrum (of this size) to the averages; frames are averaged in the order
    /// they are added.
    pub fn add(&mut self, frame: &FramePower) {
        self.frames += 1;
        self.mean_area += (frame.area - self.mean_area) / self.frames as f64;
        if frame.bin != self.mode_bin {
            self.flush();
            self.mode_bin.copy_from_slice(&frame.bin);
        }
        self.pending_frames += 1;
        for (sum, q) in self.pending_q.iter_mut().zip(&frame.q) {
            *sum += q;
        }
        for (sum, p) in self.pending_power.iter_mut().zip(&frame.power) {
            *sum += p;
        }
        for (sum, apq4) in self.pending_area_q4_power.iter_mut().zip(&frame.area_q4_power) {
            *sum += apq4;
        }
    }

    /// Add the pending per-mode sums into the bins of `mode_bin` and into the per-mode totals.
    fn flush(&mut self) {
        if self.pending_frames == 0 {
            return;
        }
        let l = self.n_side;
        // m = 0 is q = 0, left out of the bins.
        for m in 1..self.mode_bin.len() {
            let kx = m / l;
            // A column strictly inside the half plane stands for itself and its mirror −q.
            let weight = if kx == 0 || 2 * kx == l { 1 } else { 2 };
            let bin = self.mode_bin[m] as usize;
            if bin >= self.bin_sums.len() {
                self.bin_sums.resize(bin + 1, RadialBin::default());
            }
            let (s, w) = (&mut self.bin_sums[bin], weight as f64);
            s.samples += weight * self.pending_frames;
            s.q += w * self.pending_q[m];
            s.power += w * self.pending_power[m];
            s.area_q4_power += w * self.pending_area_q4_power[m];
        }
        for (total, pending) in self.total_q.iter_mut().zip(&mut self.pending_q) {
            *total += std::mem::take(pending);
        }
        for (total, pending) in self.total_power.iter_mut().zip(&mut self.pending_power) {
            *total += std::mem::take(pending);
        }
        self.pending_area_q4_power.iter_mut().for_each(|s| *s = 0.0);
        self.pending_frames = 0;
    }

    /// Frames fed so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// The averaged spectrum, expanded to the full grid.
    pub fn finish(mut self) -> HeightSpectrumResult {
        self.flush();
        let l = self.n_side;
        let per_frame = 1.0 / self.frames.max(1) as f64;
        let mut power = vec![0.0; l * l];
        let mut q = vec![0.0; l * l];
        for ky in 0..l {
            for kx in 0..l {
                // h(−q) = h(q)* for real h: the mirror of (k_x, k_y) is (L − k_x, L − k_y) mod L.
                let m = if 2 * kx <= l { kx * l + ky } else { (l - kx) * l + (l - ky) % l };
                power[kx + l * ky] = self.total_power[m] * per_frame;
                q[kx + l * ky] = self.total_q[m] * per_frame;
            }
        }
        let radial = self
            .bin_sums
            .into_iter()
            .enumerate()
            .filter(|(_, b)| b.samples > 0)
            .map(|(i, b)| {
                let per_sample = 1.0 / b.samples as f64;
                RadialBin {
                    bin: i as u64,
                    q: b.q * per_sample,
                    power: b.power * per_sample,
                    area_q4_power: b.area_q4_power * per_sample,
                    samples: b.samples,
                }
            })
            .collect();
        HeightSpectrumResult { n_side: l, frames: self.frames, mean_area: self.mean_area, power, q, radial }
    }
}

/// The averaged height spectrum.
#[derive(Clone, Debug, PartialEq)]
pub struct HeightSpectrumResult {
    /// Nodes per side `L_N`.
    pub n_side: usize,
    /// Frames averaged.
    pub frames: u64,
    /// Mean projected area `⟨A⟩` over the frames (a0²).
    pub mean_area: f64,
    /// `⟨|h(q)|²⟩` (a0²) on the full grid, index `k_x + L_N·k_y` in fftfreq order.
    pub power: Vec<f64>,
    /// Mean over frames of `|q|` (1/a0) of every mode, same index as `power`.
    pub q: Vec<f64>,
    /// Radial bins with at least one mode, in increasing `b`.
    pub radial: Vec<RadialBin>,
}

impl HeightSpectrumResult {
    /// Grid index of FFT indices `(k_x, k_y)`.
    pub fn index(&self, kx: usize, ky: usize) -> usize {
        kx + self.n_side * ky
    }

    /// Signed wavenumbers `(n_x, n_y)` of grid index `m`.
    pub fn wavenumbers(&self, m: usize) -> (i64, i64) {
        let l = self.n_side;
        (fft_wavenumber(m % l, l), fft_wavenumber(m / l, l))
    }

    /// The collapse `⟨|h(q)|² A q⁴⟩ κ / (k_B T)` against `q/q_th` for every radial bin.
    pub fn collapse(&self, scale: &ThermalScale) -> Vec<CollapsePoint> {
        self.radial
            .iter()
            .map(|b| CollapsePoint {
                bin: b.bin,
                q_over_qth: b.q / scale.q_th(),
                collapse: scale.kappa * b.area_q4_power / scale.temperature,
            })
            .collect()
    }
}

/// One point of the spectrum collapse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CollapsePoint {
    /// Radial bin index.
    pub bin: u64,
    /// Mean `|q|` of the bin over `q_th`.
    pub q_over_qth: f64,
    /// `⟨|h(q)|² A q⁴⟩ κ / (k_B T)`: 1 in the harmonic regime.
    pub collapse: f64,
}

/// The thermal length scale of a sheet at temperature T (docs/model.md §5), with `k_B = 1`.
///
/// `l_th = √(16π³κ²/(3 Y k_B T)) = π/q_th`, with the pristine lattice's `Y = 4k/3` and `κ = κ̂`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThermalScale {
    /// Bending rigidity κ (energy).
    pub kappa: f64,
    /// 2D Young's modulus Y (energy/a0²).
    pub young: f64,
    /// Temperature `k_B T` (energy).
    pub temperature: f64,
}

impl ThermalScale {
    /// The scale for spring constant `k` and hinge rigidity `κ̂`: `Y = 4k/3`, `κ = κ̂`.
    pub fn from_lattice_constants(k: f64, kappa_hat: f64, temperature: f64) -> ThermalScale {
        ThermalScale { kappa: kappa_hat, young: 4.0 * k / 3.0, temperature }
    }

    /// Thermal length `l_th = √(16π³κ²/(3 Y k_B T))` (a0).
    pub fn l_th(&self) -> f64 {
        (16.0 * PI.powi(3) * self.kappa * self.kappa / (3.0 * self.young * self.temperature)).sqrt()
    }

    /// Thermal wavenumber `q_th = π/l_th` (1/a0).
    pub fn q_th(&self) -> f64 {
        PI / self.l_th()
    }

    /// The collapse of one mode, `|h(q)|²·A·κ·q⁴/(k_B T)`.
    pub fn collapse(&self, power: f64, q: f64, area: f64) -> f64 {
        power * area * self.kappa * q.powi(4) / self.temperature
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pucker::geometry::{PeriodicBox, Vec3};
    use pucker::init::Rng;
    use pucker::lattice::{Layout, ModelParams};

    /// The spectrum needs only `L_N`; a pristine lattice allows `L_N/2` odd too.
    fn lattice(l: usize) -> Lattice {
        Lattice::new(ModelParams::paper(l, Layout::Pristine)).expect("valid")
    }

    /// Positions on the grid of `cell` with heights `z[n]`.
    fn sheet(l: usize, cell: &PeriodicBox, z: &[f64]) -> Vec<Vec3> {
        (0..l * l)
            .map(|n| [(n % l) as f64 * cell.lx / l as f64, (n / l) as f64 * cell.ly / l as f64, z[n]])
            .collect()
    }

    fn feed(spec: &mut HeightSpectrum, cell: &PeriodicBox, pos: &[Vec3]) {
        let view = FrameView { step: spec.frames(), time: None, cell, positions: pos, logged_energy: None };
        spec.feed(&view).expect("valid frame");
    }

    /// `|h(q)|²` by the O(N²) sum over nodes, with q and x from the definition (not from FFT indices).
    fn naive_power(l: usize, cell: &PeriodicBox, pos: &[Vec3], nx: i64, ny: i64) -> f64 {
        let n = (l * l) as f64;
        let mean = pos.iter().map(|r| r[2]).sum::<f64>() / n;
        let q = [TAU * nx as f64 / cell.lx, TAU * ny as f64 / cell.ly];
        let (mut re, mut im) = (0.0, 0.0);
        for (j, r) in pos.iter().enumerate() {
            let x = [(j % l) as f64 * cell.lx / l as f64, (j / l) as f64 * cell.ly / l as f64];
            let phase = -(q[0] * x[0] + q[1] * x[1]);
            re += (r[2] - mean) * phase.cos();
            im += (r[2] - mean) * phase.sin();
        }
        (re * re + im * im) / (n * n)
    }

    #[test]
    fn fft_spectrum_equals_naive_dft_on_random_heights() {
        for l in [6, 8, 10] {
            let mut rng = Rng::new(42 + l as u64);
            let mut spec = HeightSpectrum::new(&lattice(l));
            let cells = [PeriodicBox::new(l as f64 * 1.02, l as f64 * 0.97), PeriodicBox::new(l as f64, l as f64)];
            let frames: Vec<Vec<Vec3>> = cells
                .iter()
                .map(|c| sheet(l, c, &(0..l * l).map(|_| 0.7 + rng.normal()).collect::<Vec<_>>()))
                .collect();
            for (c, p) in cells.iter().zip(&frames) {
                feed(&mut spec, c, p);
            }
            let res = spec.finish();
            assert_eq!(res.frames, 2);
            let scale = res.power.iter().cloned().fold(0.0, f64::max);
            for m in 0..l * l {
                let (nx, ny) = res.wavenumbers(m);
                let naive: f64 = cells.iter().zip(&frames).map(|(c, p)| naive_power(l, c, p, nx, ny)).sum::<f64>() / 2.0;
                // Rounding of two O(N) sums: far below 1e-10 of the largest mode.
                assert!((res.power[m] - naive).abs() <= 1e-10 * scale, "L={l} mode ({nx},{ny}): {} vs {naive}", res.power[m]);
                let q_naive: f64 = cells
                    .iter()
                    .map(|c| TAU * ((nx as f64 / c.lx).powi(2) + (ny as f64 / c.ly).powi(2)).sqrt())
                    .sum::<f64>()
                    / 2.0;
                assert!((res.q[m] - q_naive).abs() <= 1e-14 * q_naive.max(1.0));
            }
        }
    }

    #[test]
    fn single_fourier_mode_gives_one_peak_pair() {
        let l = 12;
        let cell = PeriodicBox::new(12.6, 12.6);
        let amplitude = 0.37;
        for (nx, ny) in [(2i64, 3i64), (-5, 1), (6, 0), (0, -4)] {
            let z: Vec<f64> = (0..l * l)
                .map(|n| {
                    let (i, j) = ((n % l) as f64, (n / l) as f64);
                    amplitude * (TAU * (nx as f64 * i + ny as f64 * j) / l as f64).cos()
                })
                .collect();
            let mut spec = HeightSpectrum::new(&lattice(l));
            feed(&mut spec, &cell, &sheet(l, &cell, &z));
            let res = spec.finish();
            let wrap = |n: i64| n.rem_euclid(l as i64) as usize;
            let peaks = [res.index(wrap(nx), wrap(ny)), res.index(wrap(-nx), wrap(-ny))];
            // At the Nyquist wavenumber, q and −q are the same mode: cos carries all of A² there.
            let expected = if peaks[0] == peaks[1] { amplitude * amplitude } else { amplitude * amplitude / 4.0 };
            for m in 0..l * l {
                if peaks.contains(&m) {
                    // Closed form; rounding of the 144-term sums only.
                    assert!((res.power[m] - expected).abs() < 1e-14, "({nx},{ny}) peak {}", res.power[m]);
                } else {
                    assert!(res.power[m] < 1e-28, "({nx},{ny}) mode {:?}: {}", res.wavenumbers(m), res.power[m]);
                }
            }
            // All of it in the one radial bin round(|n|).
            let b = ((nx * nx + ny * ny) as f64).sqrt().round() as u64;
            for bin in &res.radial {
                let total = bin.power * bin.samples as f64;
                if bin.bin == b {
                    let peaks_total = if peaks[0] == peaks[1] { expected } else { 2.0 * expected };
                    assert!((total - peaks_total).abs() < 1e-14, "bin {b}: {total}");
                } else {
                    assert!(total < 1e-27, "bin {}: {total}", bin.bin);
                }
            }
        }
    }

    #[test]
    fn parseval_holds_per_frame() {
        let l = 16;
        let cell = PeriodicBox::new(16.5, 15.8);
        let mut rng = Rng::new(7);
        let z: Vec<f64> = (0..l * l).map(|_| rng.normal()).collect();
        let mut spec = HeightSpectrum::new(&lattice(l));
        let pos = sheet(l, &cell, &z);
        feed(&mut spec, &cell, &pos);
        let res = spec.finish();
        let mean = z.iter().sum::<f64>() / (l * l) as f64;
        let real_space = z.iter().map(|h| (h - mean).powi(2)).sum::<f64>() / (l * l) as f64;
        let fourier: f64 = res.power.iter().sum();
        // Rounding only.
        assert!((fourier - real_space).abs() < 1e-13 * real_space, "{fourier} vs {real_space}");
        // The radial bins hold every mode but q = 0, each counted once.
        let radial: f64 = res.radial.iter().map(|b| b.power * b.samples as f64).sum();
        assert!((radial + res.power[0] - real_space).abs() < 1e-13 * real_space);
        assert_eq!(res.radial.iter().map(|b| b.samples).sum::<u64>(), (l * l - 1) as u64);
        assert!(res.power[0] < 1e-28, "the mean is subtracted");
    }

    #[test]
    fn radial_bins_match_an_independent_binning() {
        // Anisotropic boxes, frames in runs of the same box and with changes of box (which move
        // modes between bins): bins from the frame's |q|·√A/2π.
        let l = 10;
        let mut rng = Rng::new(99);
        let mut spec = HeightSpectrum::new(&lattice(l));
        let mut expected: Vec<(u64, f64, f64, f64)> = Vec::new(); // (samples, Σq, Σpower, ΣAq⁴p)
        for f in [0, 0, 1, 1, 1, 2, 0] {
            let cell = PeriodicBox::new(10.0 + 0.3 * f as f64, 9.5 - 0.2 * f as f64);
            let z: Vec<f64> = (0..l * l).map(|_| rng.normal()).collect();
            let pos = sheet(l, &cell, &z);
            feed(&mut spec, &cell, &pos);
            for m in 1..l * l {
                let (nx, ny) = (fft_wavenumber(m % l, l), fft_wavenumber(m / l, l));
                let q = TAU * ((nx as f64 / cell.lx).powi(2) + (ny as f64 / cell.ly).powi(2)).sqrt();
                let b = (q * cell.area().sqrt() / TAU).round() as usize;
                if b >= expected.len() {
                    expected.resize(b + 1, (0, 0.0, 0.0, 0.0));
                }
                let p = naive_power(l, &cell, &pos, nx, ny);
                let e = &mut expected[b];
                *e = (e.0 + 1, e.1 + q, e.2 + p, e.3 + p * cell.area() * q.powi(4));
            }
        }
        let res = spec.finish();
        let filled: Vec<_> = expected.iter().enumerate().filter(|(_, e)| e.0 > 0).collect();
        assert_eq!(res.radial.len(), filled.len());
        for (bin, (b, e)) in res.radial.iter().zip(filled) {
            let n = e.0 as f64;
            assert_eq!((bin.bin, bin.samples), (b as u64, e.0));
            // Running means against plain sums: rounding only.
            assert!((bin.q - e.1 / n).abs() < 1e-12 * bin.q);
            assert!((bin.power - e.2 / n).abs() < 1e-10 * bin.power);
            assert!((bin.area_q4_power - e.3 / n).abs() < 1e-10 * bin.area_q4_power);
        }
    }

    #[test]
    fn thermal_scale_and_collapse_of_a_harmonic_spectrum() {
        // k = 100, κ̂ = 1, T = 0.2: Y = 400/3, l_th = √(16π³/(3·(400/3)·0.2)) = √(π³/5).
        let s = ThermalScale::from_lattice_constants(100.0, 1.0, 0.2);
        assert!((s.l_th() - (PI.powi(3) / 5.0).sqrt()).abs() < 1e-14);
        assert!((s.q_th() * s.l_th() - PI).abs() < 1e-15);
        // A spectrum exactly k_B T/(A κ q⁴) collapses to 1.
        let (q, area): (f64, f64) = (0.7, 1300.0);
        let power = s.temperature / (area * s.kappa * q.powi(4));
        assert!((s.collapse(power, q, area) - 1.0).abs() < 1e-15);
        let res = HeightSpectrumResult {
            n_side: 4,
            frames: 1,
            mean_area: area,
            power: vec![0.0; 16],
            q: vec![0.0; 16],
            radial: vec![RadialBin { bin: 1, q, power, area_q4_power: power * area * q.powi(4), samples: 4 }],
        };
        let c = res.collapse(&s);
        assert_eq!(c.len(), 1);
        assert!((c[0].collapse - 1.0).abs() < 1e-15 && (c[0].q_over_qth - q / s.q_th()).abs() < 1e-15);
    }
}

//! Frame moments and the ensemble observables of docs/model.md §5 built from them.
//!
//! With `N_I` spins, `N` nodes and temperature `t` (k_B = 1):
//! - `χ  = (N_I/t)(⟨m²⟩ − ⟨m⟩²)`, `χ' = (N_I/t)(⟨m²⟩ − ⟨|m|⟩²)`;
//! - `C  = (⟨E²⟩ − ⟨E⟩²)/(N t²)` (per node, from the total potential energy `E`);
//! - `U_L = 1 − ⟨m⁴⟩/(3⟨m²⟩²)`.
//!
//! The energy variance is accumulated about the mean (two passes), so a large constant offset in `E`
//! costs no precision.

use super::StatsError;

/// One equilibrated frame: its total potential energy and its order parameter per spin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Total (extensive) potential energy `E` of the frame.
    pub energy: f64,
    /// Order parameter per spin (the staggered magnetization `m_st` for the sheet), signed.
    pub m: f64,
}

/// Ensemble averages of one state point (plain or reweighted).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Averages {
    /// `⟨E⟩`.
    pub energy: f64,
    /// `⟨E²⟩ − ⟨E⟩²` (computed about the mean).
    pub energy_var: f64,
    /// `⟨m⟩`.
    pub m: f64,
    /// `⟨m²⟩`.
    pub m2: f64,
    /// `⟨|m|⟩`.
    pub abs_m: f64,
    /// `⟨m⁴⟩`.
    pub m4: f64,
}

impl Averages {
    /// Plain averages of `samples` (each with weight 1). Errors: no samples, or an infinite value or a
    /// NaN order parameter (a NaN energy, "not measured", makes the energy averages NaN).
    pub fn of(samples: &[Sample]) -> Result<Self, StatsError> {
        Self::weighted_iter(samples.iter().map(|s| (*s, 1.0)))
    }

    /// Plain averages of the frames of several groups together (e.g. the blocks or runs a jackknife
    /// estimator receives); every frame has weight 1, so long groups count more.
    pub fn of_groups(groups: &[&[Sample]]) -> Result<Self, StatsError> {
        Self::weighted_iter(groups.iter().flat_map(|g| g.iter().map(|s| (*s, 1.0))))
    }

    /// Weighted averages `Σ w_i O_i / Σ w_i` (weights ≥ 0, not all zero, one per sample).
    pub fn weighted(samples: &[Sample], weights: &[f64]) -> Result<Self, StatsError> {
        if samples.len() != weights.len() {
            return Err(StatsError::LengthMismatch {
                what: "samples and weights",
                lengths: (samples.len(), weights.len()),
            });
        }
        Self::weighted_iter(samples.iter().copied().zip(weights.iter().copied()))
    }

    fn weighted_iter(
        items: impl Iterator<Item = (Sample, f64)> + Clone,
    ) -> Result<Self, StatsError> {
        let (mut w_sum, mut e, mut m, mut m2, mut abs_m, mut m4) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let mut count = 0;
        for (s, w) in items.clone() {
            // NaN is a run reduced without energies (`reduce --energy none`): its energy averages
            // are NaN; an infinite energy is corrupt data.
            if !s.energy.is_nan() {
                super::finite("frame energy", s.energy)?;
            }
            super::finite("frame order parameter", s.m)?;
            if !(w.is_finite() && w >= 0.0) {
                return Err(StatsError::InvalidValue {
                    what: "sample weight",
                    value: w,
                });
            }
            count += 1;
            w_sum += w;
            e += w * s.energy;
            let q = s.m * s.m;
            m += w * s.m;
            m2 += w * q;
            abs_m += w * s.m.abs();
            m4 += w * q * q;
        }
        if count == 0 {
            return Err(StatsError::TooFew {
                what: "samples",
                needed: 1,
                got: 0,
            });
        }
        if w_sum <= 0.0 {
            return Err(StatsError::InvalidValue {
                what: "sum of sample weights",
                value: w_sum,
            });
        }
        let energy = e / w_sum;
        let energy_var = items
            .map(|(s, w)| w * (s.energy - energy).powi(2))
            .sum::<f64>()
            / w_sum;
        Ok(Self {
            energy,
            energy_var,
            m: m / w_sum,
            m2: m2 / w_sum,
            abs_m: abs_m / w_sum,
            m4: m4 / w_sum,
        })
    }

    /// Susceptibility `χ = (N_I/t)(⟨m²⟩ − ⟨m⟩²)` with `n_spins = N_I`.
    pub fn chi(&self, n_spins: f64, t: f64) -> f64 {
        n_spins / t * (self.m2 - self.m * self.m)
    }

    /// Susceptibility `χ' = (N_I/t)(⟨m²⟩ − ⟨|m|⟩²)` with `n_spins = N_I`.
    pub fn chi_prime(&self, n_spins: f64, t: f64) -> f64 {
        n_spins / t * (self.m2 - self.abs_m * self.abs_m)
    }

    /// Specific heat per node `C = Var(E)/(N t²)` with `n_nodes = N`.
    pub fn specific_heat(&self, n_nodes: f64, t: f64) -> f64 {
        self.energy_var / (n_nodes * t * t)
    }

    /// Binder cumulant `U_L = 1 − ⟨m⁴⟩/(3⟨m²⟩²)` (NaN when `⟨m²⟩ = 0`).
    pub fn binder(&self) -> f64 {
        1.0 - self.m4 / (3.0 * self.m2 * self.m2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(energy: f64, m: f64) -> Sample {
        Sample { energy, m }
    }

    #[test]
    fn hand_computed_moments() {
        // E = 1, 3 (mean 2, var 1); m = 1, −0.5: ⟨m⟩ = 0.25, ⟨m²⟩ = 0.625, ⟨|m|⟩ = 0.75,
        // ⟨m⁴⟩ = (1 + 0.0625)/2 = 0.53125 — all exact in binary floating point.
        let a = Averages::of(&[s(1.0, 1.0), s(3.0, -0.5)]).unwrap();
        assert_eq!(
            (a.energy, a.energy_var, a.m, a.m2, a.abs_m, a.m4),
            (2.0, 1.0, 0.25, 0.625, 0.75, 0.53125)
        );
        assert_eq!(a.chi(4.0, 2.0), 2.0 * (0.625 - 0.0625));
        assert_eq!(a.chi_prime(4.0, 2.0), 2.0 * (0.625 - 0.5625));
        assert_eq!(a.specific_heat(2.0, 0.5), 2.0);
        assert!((a.binder() - (1.0 - 0.53125 / (3.0 * 0.390625))).abs() < 1e-15);
    }

    #[test]
    fn weights_and_groups_agree_with_repetition() {
        // Weight 2 on a frame equals listing it twice; groups equal their concatenation.
        let frames = [s(-10.0, 0.5), s(-12.0, -1.0), s(-9.0, 0.25)];
        let w = Averages::weighted(&frames, &[2.0, 1.0, 1.0]).unwrap();
        let rep = Averages::of(&[frames[0], frames[0], frames[1], frames[2]]).unwrap();
        let g = Averages::of_groups(&[&frames[..1], &frames[..1], &frames[1..]]).unwrap();
        for (x, y) in [
            (w.energy, rep.energy),
            (w.energy_var, rep.energy_var),
            (w.m4, rep.m4),
            (g.m2, rep.m2),
        ] {
            assert!((x - y).abs() < 1e-12);
        }
    }

    #[test]
    fn large_energy_offset_keeps_the_variance() {
        // Two-pass variance: an offset of 1e12 on E = ±1 leaves Var(E) = 1 to ~1e-4 (a one-pass
        // ⟨E²⟩ − ⟨E⟩² would lose all digits at 1e24 vs 1).
        let a = Averages::of(&[s(1e12 + 1.0, 0.0), s(1e12 - 1.0, 0.0)]).unwrap();
        assert!((a.energy_var - 1.0).abs() < 1e-4);
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(Averages::of(&[]).is_err());
        assert!(Averages::of(&[s(f64::INFINITY, 0.0)]).is_err());
        assert!(Averages::of(&[s(0.0, f64::NAN)]).is_err());
        // A NaN energy is "not measured" (reduce --energy none): energy averages NaN, the rest stands.
        let a = Averages::of(&[s(f64::NAN, 0.5), s(f64::NAN, -0.5)]).expect("no energies");
        assert!(a.energy.is_nan() && a.energy_var.is_nan() && a.m2 == 0.25);
        assert!(Averages::weighted(&[s(0.0, 0.0)], &[1.0, 2.0]).is_err());
        assert!(Averages::weighted(&[s(0.0, 0.0)], &[-1.0]).is_err());
        assert!(Averages::weighted(&[s(0.0, 0.0)], &[0.0]).is_err());
    }
}

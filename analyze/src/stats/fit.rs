//! Weighted least squares for finite-size scaling.
//!
//! - [`fit_line`]: `y = a + b x` with weights `1/σ_i²`. Parameter errors come from the covariance
//!   `(Jᵀ W J)⁻¹`, i.e. they take the given `σ_i` at face value (right when the σ are honest jackknife
//!   errors). `*_err_scaled` multiply them by the Birge ratio `√(χ²/dof)` (scipy's
//!   `absolute_sigma=False`), for when the scatter says the σ are off; report which one you use.
//! - [`fit_power_law`]: `y = A L^p` as a line in `ln y` vs `ln L`, `σ_{ln y} = σ_y / y` (first order).
//! - [`fit_tc_scaling`]: `T_c(L) = T_c(∞) + s L^{−1/ν}`, which is `L = c0 |T_c(L) − T_c(∞)|^{−ν}` with
//!   `c0 = |s|^ν`. This form is fitted because it is well conditioned: the data are the `T_c(L)` with
//!   their errors, and for fixed `θ = 1/ν` the model is linear in `(T_c(∞), s)`. The fit minimises
//!   `χ²(θ)` over θ (variable projection: grid scan on `[`[`THETA_RANGE`]`]`, then golden section) and
//!   takes the covariance of `(T_c(∞), s, θ)` from the full Jacobian at the optimum; `σ_ν = σ_θ/θ²`.
//! - [`fit_offset_power_law`]: `y = c0 + c1 L^p` with `p` free, by the same variable projection (the
//!   specific-heat peak over a regular background; `c0 + c1 ln L` is its `p → 0` limit, fitted as a
//!   line in `ln L` with [`fit_line`]); [`fit_corrected_power_law`]: `y = L^p (c0 + c1/L)`, a power law
//!   with its leading analytic correction, by the same method.
//! - [`nu_from_hyperscaling`]: `ν = 1/(1 + (α/ν)/2)` in d = 2, `σ_ν = (ν²/2) σ_{α/ν}`.

use super::linalg::invert;
use super::{Estimate, StatsError};

/// A straight-line fit `y = intercept + slope · x`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearFit {
    /// Intercept `a`.
    pub intercept: f64,
    /// Slope `b`.
    pub slope: f64,
    /// `σ_a` from the covariance with the given σ (not rescaled).
    pub intercept_err: f64,
    /// `σ_b` from the covariance with the given σ (not rescaled).
    pub slope_err: f64,
    /// `cov(a, b)`.
    pub covariance: f64,
    /// `χ² = Σ ((y_i − a − b x_i)/σ_i)²`.
    pub chi2: f64,
    /// Degrees of freedom `n − 2`.
    pub dof: usize,
}

impl LinearFit {
    /// The Birge ratio `√(χ²/dof)` (1 when dof = 0).
    pub fn birge_ratio(&self) -> f64 {
        if self.dof == 0 {
            1.0
        } else {
            (self.chi2 / self.dof as f64).sqrt()
        }
    }

    /// `σ_b · √(χ²/dof)`.
    pub fn slope_err_scaled(&self) -> f64 {
        self.slope_err * self.birge_ratio()
    }

    /// `σ_a · √(χ²/dof)`.
    pub fn intercept_err_scaled(&self) -> f64 {
        self.intercept_err * self.birge_ratio()
    }
}

fn check_data(x: &[f64], y: &[f64], sigma: &[f64], needed: usize) -> Result<(), StatsError> {
    if x.len() != y.len() || x.len() != sigma.len() {
        return Err(StatsError::LengthMismatch {
            what: "fit x, y and σ",
            lengths: (x.len(), y.len().min(sigma.len())),
        });
    }
    if x.len() < needed {
        return Err(StatsError::TooFew {
            what: "fit points",
            needed,
            got: x.len(),
        });
    }
    for i in 0..x.len() {
        super::finite("fit x", x[i])?;
        super::finite("fit y", y[i])?;
        if !(sigma[i].is_finite() && sigma[i] > 0.0) {
            return Err(StatsError::InvalidValue {
                what: "fit σ (must be positive)",
                value: sigma[i],
            });
        }
    }
    Ok(())
}

/// Weighted least-squares line through `(x_i, y_i ± σ_i)` (at least 2 points, σ > 0, x not all equal).
pub fn fit_line(x: &[f64], y: &[f64], sigma: &[f64]) -> Result<LinearFit, StatsError> {
    check_data(x, y, sigma, 2)?;
    let w: Vec<f64> = sigma.iter().map(|s| 1.0 / (s * s)).collect();
    let sw: f64 = w.iter().sum();
    // Centre x on its weighted mean: then the slope and the centred intercept are uncorrelated.
    let xm = x.iter().zip(&w).map(|(x, w)| x * w).sum::<f64>() / sw;
    let suu: f64 = x.iter().zip(&w).map(|(x, w)| w * (x - xm).powi(2)).sum();
    let max_x = x.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    if suu <= 1e-14 * sw * max_x * max_x {
        return Err(StatsError::Singular("line fit (all x equal)"));
    }
    let ym = y.iter().zip(&w).map(|(y, w)| y * w).sum::<f64>() / sw;
    let slope = x
        .iter()
        .zip(y)
        .zip(&w)
        .map(|((x, y), w)| w * (x - xm) * (y - ym))
        .sum::<f64>()
        / suu;
    let intercept = ym - slope * xm;
    let var_b = 1.0 / suu;
    let var_a = 1.0 / sw + xm * xm / suu;
    let chi2 = (0..x.len())
        .map(|i| w[i] * (y[i] - intercept - slope * x[i]).powi(2))
        .sum();
    Ok(LinearFit {
        intercept,
        slope,
        intercept_err: var_a.sqrt(),
        slope_err: var_b.sqrt(),
        covariance: -xm / suu,
        chi2,
        dof: x.len() - 2,
    })
}

/// A power-law fit `y = amplitude · L^exponent`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerLawFit {
    /// The exponent `p` (the slope in log-log).
    pub exponent: f64,
    /// `σ_p` (not rescaled; see [`LinearFit::slope_err_scaled`] on `line`).
    pub exponent_err: f64,
    /// The amplitude `A = e^a`.
    pub amplitude: f64,
    /// `σ_A = A σ_a`.
    pub amplitude_err: f64,
    /// The underlying line fit of `ln y` against `ln L` (χ², dof, scaled errors).
    pub line: LinearFit,
}

/// Fits `y = A L^p` to `(L_i, y_i ± σ_i)` (L > 0, y > 0, σ > 0, ≥ 2 sizes) in log-log.
/// For `⟨|m|⟩(T_c(L)) ∝ L^{−β/ν}` the exponent is `−β/ν`.
pub fn fit_power_law(l: &[f64], y: &[f64], sigma: &[f64]) -> Result<PowerLawFit, StatsError> {
    check_data(l, y, sigma, 2)?;
    for (&l, &y) in l.iter().zip(y) {
        if l <= 0.0 {
            return Err(StatsError::InvalidValue {
                what: "power-law size (must be positive)",
                value: l,
            });
        }
        if y <= 0.0 {
            return Err(StatsError::InvalidValue {
                what: "power-law value (must be positive)",
                value: y,
            });
        }
    }
    let ln_l: Vec<f64> = l.iter().map(|v| v.ln()).collect();
    let ln_y: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let ln_sigma: Vec<f64> = sigma.iter().zip(y).map(|(s, y)| s / y).collect();
    let line = fit_line(&ln_l, &ln_y, &ln_sigma)?;
    let amplitude = line.intercept.exp();
    Ok(PowerLawFit {
        exponent: line.slope,
        exponent_err: line.slope_err,
        amplitude,
        amplitude_err: amplitude * line.intercept_err,
        line,
    })
}

/// The range of `θ = 1/ν` searched by [`fit_tc_scaling`].
pub const THETA_RANGE: (f64, f64) = (0.05, 10.0);

/// The fit `T_c(L) = T_c(∞) + s L^{−1/ν}`, i.e. `L = c0 |T_c(L) − T_c(∞)|^{−ν}`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TcFit {
    /// `T_c(∞)`.
    pub tc_infinity: Estimate,
    /// `ν`.
    pub nu: Estimate,
    /// The shift amplitude `s` (its sign says whether `T_c(L)` approaches from above, s > 0).
    pub s: Estimate,
    /// `c0 = |s|^ν` of the form `L = c0 |T_c(L) − T_c(∞)|^{−ν}`.
    pub c0: Estimate,
    /// Covariance of `(T_c(∞), s, θ = 1/ν)`, row-major.
    pub covariance: [f64; 9],
    /// `χ²` at the optimum.
    pub chi2: f64,
    /// Degrees of freedom `n − 3`.
    pub dof: usize,
}

/// A fit `y = c0 + c1 L^p` with the exponent `p` free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OffsetPowerFit {
    /// The constant `c0` (a background, or `T_c(∞)`).
    pub c0: Estimate,
    /// The amplitude `c1`.
    pub c1: Estimate,
    /// The exponent `p`.
    pub p: Estimate,
    /// Covariance of `(c0, c1, p)`, row-major.
    pub covariance: [f64; 9],
    /// `χ²` at the optimum.
    pub chi2: f64,
    /// Degrees of freedom `n − 3`.
    pub dof: usize,
}

/// The range of `α/ν` searched by [`fit_offset_power_law`] for `C_max = c0 + c1 L^{α/ν}`.
pub const ALPHA_NU_RANGE: (f64, f64) = (-3.0, 3.0);

/// Least squares of `y = c0 + c1 L^p` by variable projection: for fixed `p` the model is a line in
/// `L^p` ([`fit_line`]); `χ²(p)` is scanned over `p = p_of(u)` for the grid `us`, then minimised by
/// golden section in `u` between the best grid point's neighbours; the covariance of `(c0, c1, p)` is
/// `(JᵀJ)⁻¹` with `J_i = (1, L^p, c1 ln L · L^p)/σ_i` at the optimum.
/// Errors: bad data, or a best `u` at an end of the grid (`what` names the exponent in the message).
fn offset_power(
    l: &[f64],
    y: &[f64],
    sigma: &[f64],
    us: &[f64],
    p_of: impl Fn(f64) -> f64,
    what: &'static str,
) -> Result<OffsetPowerFit, StatsError> {
    power_fit(Model::Offset, l, y, sigma, us, p_of, what)
}

/// The two three-parameter models of this module, linear in `(c0, c1)` for fixed `p`.
#[derive(Clone, Copy)]
enum Model {
    /// `y = c0 + c1 L^p`: a line in `L^p`.
    Offset,
    /// `y = L^p (c0 + c1/L)`: `y L^{−p}` is a line in `1/L` with errors `σ L^{−p}`.
    Corrected,
}

/// Variable projection for either [`Model`] (see [`offset_power`]).
fn power_fit(
    model: Model,
    l: &[f64],
    y: &[f64],
    sigma: &[f64],
    us: &[f64],
    p_of: impl Fn(f64) -> f64,
    what: &'static str,
) -> Result<OffsetPowerFit, StatsError> {
    check_data(l, y, sigma, 3)?;
    if let Some(&bad) = l.iter().find(|&&l| l <= 0.0) {
        return Err(StatsError::InvalidValue {
            what: "size L (must be positive)",
            value: bad,
        });
    }
    let line = |p: f64| match model {
        Model::Offset => {
            let x: Vec<f64> = l.iter().map(|l| l.powf(p)).collect();
            fit_line(&x, y, sigma)
        }
        Model::Corrected => {
            let x: Vec<f64> = l.iter().map(|l| 1.0 / l).collect();
            let scaled: Vec<f64> = l.iter().zip(y).map(|(l, y)| y * l.powf(-p)).collect();
            let s: Vec<f64> = l.iter().zip(sigma).map(|(l, s)| s * l.powf(-p)).collect();
            fit_line(&x, &scaled, &s)
        }
    };
    let mut best = (0, f64::INFINITY);
    for (i, &u) in us.iter().enumerate() {
        // A p where the columns 1 and L^p are collinear (p → 0) is skipped, not fatal.
        if let Ok(f) = line(p_of(u))
            && f.chi2 < best.1
        {
            best = (i, f.chi2);
        }
    }
    if best.0 == 0 || best.0 + 1 == us.len() || !best.1.is_finite() {
        return Err(StatsError::InvalidValue {
            what,
            value: p_of(us[best.0]),
        });
    }
    // A degenerate p inside the bracket (p → 0) counts as the worst χ², so the search moves off it.
    let peak = super::curves::find_peak(
        |u: f64| Ok::<_, StatsError>(line(p_of(u)).map_or(f64::NEG_INFINITY, |f| -f.chi2)),
        us[best.0 - 1],
        us[best.0 + 1],
        5,
    )?;
    let p = p_of(peak.x);
    let fit = line(p)?;
    let (c0, c1) = (fit.intercept, fit.slope);
    let mut jtj = [0.0; 9];
    for i in 0..l.len() {
        let x = l[i].powf(p);
        let row = match model {
            Model::Offset => [1.0 / sigma[i], x / sigma[i], c1 * l[i].ln() * x / sigma[i]],
            Model::Corrected => [x / sigma[i], x / l[i] / sigma[i], l[i].ln() * x * (c0 + c1 / l[i]) / sigma[i]],
        };
        for a in 0..3 {
            for b in 0..3 {
                jtj[a * 3 + b] += row[a] * row[b];
            }
        }
    }
    let cov_vec = invert(&jtj, 3, "offset power-law fit covariance")?;
    let mut covariance = [0.0; 9];
    covariance.copy_from_slice(&cov_vec);
    Ok(OffsetPowerFit {
        c0: Estimate { value: c0, error: covariance[0].sqrt() },
        c1: Estimate { value: c1, error: covariance[4].sqrt() },
        p: Estimate { value: p, error: covariance[8].sqrt() },
        covariance,
        chi2: fit.chi2,
        dof: l.len() - 3,
    })
}

/// Fits `y = c0 + c1 L^p` (≥ 3 sizes > 0) with `p` in [`ALPHA_NU_RANGE`] (a uniform grid of 601 points;
/// `p = 0`, where the model degenerates into `c0 + c1 ln L` in the limit, is skipped): the specific-heat
/// peak `C_max = c0 + c1 L^{α/ν}` with a regular background `c0`. Errors: bad data, or the best `p` at
/// an end of the range.
pub fn fit_offset_power_law(l: &[f64], y: &[f64], sigma: &[f64]) -> Result<OffsetPowerFit, StatsError> {
    let (lo, hi) = ALPHA_NU_RANGE;
    let us: Vec<f64> = (0..601).map(|i| lo + (hi - lo) * i as f64 / 600.0).collect();
    offset_power(l, y, sigma, &us, |u| u, "best exponent (at an end of the search range −3–3)")
}

/// Fits `y = L^p (c0 + c1/L)` (≥ 3 sizes > 0; `c0`, `c1` and `p` in the fields of the same names of
/// the result, `p` in [`ALPHA_NU_RANGE`] on the grid of [`fit_offset_power_law`]): a power law with its
/// leading analytic correction, for `⟨|m|⟩(T_c(L)) = L^{−β/ν}(c0 + c1/L)`, where the shift of T_c(L)
/// by ~1/L brings such a term. Errors: bad data, or the best `p` at an end of the range.
pub fn fit_corrected_power_law(l: &[f64], y: &[f64], sigma: &[f64]) -> Result<OffsetPowerFit, StatsError> {
    let (lo, hi) = ALPHA_NU_RANGE;
    let us: Vec<f64> = (0..601).map(|i| lo + (hi - lo) * i as f64 / 600.0).collect();
    power_fit(Model::Corrected, l, y, sigma, &us, |u| u, "best exponent (at an end of the search range −3–3)")
}

/// Fits `T_c(L) = T_c(∞) + s L^{−1/ν}` to pseudo-critical temperatures `tc ± sigma` at sizes `l`
/// (≥ 3 distinct sizes > 0): [`offset_power`] with `p = −θ`, `θ = 1/ν` on a log grid of 400 points over
/// [`THETA_RANGE`]. Errors: bad data, or a best `1/ν` at an end of [`THETA_RANGE`] (no finite-size
/// shift visible in the data).
pub fn fit_tc_scaling(l: &[f64], tc: &[f64], sigma: &[f64]) -> Result<TcFit, StatsError> {
    let points = 400;
    let (lo, hi) = (THETA_RANGE.0.ln(), THETA_RANGE.1.ln());
    let us: Vec<f64> = (0..points).map(|i| lo + (hi - lo) * i as f64 / (points - 1) as f64).collect();
    let f = offset_power(l, tc, sigma, &us, |u| -u.exp(), "best 1/ν (at an end of the search range 0.05–10)")?;
    let (s, theta) = (f.c1.value, -f.p.value);
    // (T_c(∞), s, θ) = (c0, c1, −p): flip the sign of the p row and column.
    let mut covariance = f.covariance;
    for a in 0..3 {
        for b in 0..3 {
            if (a == 2) != (b == 2) {
                covariance[a * 3 + b] = -covariance[a * 3 + b];
            }
        }
    }
    let nu = 1.0 / theta;
    let c0 = s.abs().powf(nu);
    // c0 = |s|^{1/θ}: ∂c0/∂s = c0/(θ s), ∂c0/∂θ = −c0 ln|s|/θ².
    let grad = [0.0, c0 / (theta * s), -c0 * s.abs().ln() / (theta * theta)];
    let var_c0: f64 = (0..3)
        .flat_map(|a| (0..3).map(move |b| (a, b)))
        .map(|(a, b)| grad[a] * covariance[a * 3 + b] * grad[b])
        .sum();
    Ok(TcFit {
        tc_infinity: f.c0,
        nu: Estimate {
            value: nu,
            error: covariance[8].sqrt() / (theta * theta),
        },
        s: f.c1,
        c0: Estimate {
            value: c0,
            error: var_c0.sqrt(),
        },
        covariance,
        chi2: f.chi2,
        dof: f.dof,
    })
}

impl TcFit {
    /// The Birge ratio `√(χ²/dof)` (1 when dof = 0).
    pub fn birge_ratio(&self) -> f64 {
        if self.dof == 0 { 1.0 } else { (self.chi2 / self.dof as f64).sqrt() }
    }
}

/// Hyperscaling in d = 2: `ν = 1/(1 + (α/ν)/2)`, `σ_ν = (ν²/2) σ_{α/ν}` (first-order propagation).
/// For the 2D Ising class α = 0 (a logarithm), so a power-law fit of `C_max` gives a small effective
/// `α/ν` that falls with the sizes fitted.
pub fn nu_from_hyperscaling(alpha_over_nu: Estimate) -> Result<Estimate, StatsError> {
    let a = super::finite("α/ν", alpha_over_nu.value)?;
    if a <= -2.0 {
        return Err(StatsError::InvalidValue {
            what: "α/ν (hyperscaling needs α/ν > −2)",
            value: a,
        });
    }
    let nu = 1.0 / (1.0 + a / 2.0);
    Ok(Estimate {
        value: nu,
        error: nu * nu / 2.0 * alpha_over_nu.error,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::testutil::gaussians;

    #[test]
    fn exact_line() {
        // Points exactly on y = 1 + 2x: the fit is exact, χ² = 0, and the errors are the textbook
        // σ_b² = 1/Σ w(x − x̄)², here w = 1, x̄ = 1.5, Σ(x − x̄)² = 5.
        let f = fit_line(&[0.0, 1.0, 2.0, 3.0], &[1.0, 3.0, 5.0, 7.0], &[1.0; 4]).unwrap();
        assert!((f.slope - 2.0).abs() < 1e-14 && (f.intercept - 1.0).abs() < 1e-14);
        assert!(f.chi2 < 1e-25 && f.dof == 2);
        assert!((f.slope_err - 0.2f64.sqrt()).abs() < 1e-14);
        assert!((f.intercept_err - (0.25 + 2.25 / 5.0f64).sqrt()).abs() < 1e-14);
        assert!(fit_line(&[1.0, 1.0], &[0.0, 1.0], &[1.0, 1.0]).is_err());
        assert!(fit_line(&[1.0, 2.0], &[0.0, 1.0], &[1.0, 0.0]).is_err());
    }

    #[test]
    fn power_law_pulls_are_standard_normal() {
        // y = 3 L^1.75 with Gaussian noise of 2% at L = 8..64: over 2000 seeded replicas the pull
        // (p̂ − p)/σ_p has mean 0 ± 3/√2000 = ±0.067 and std 1 ± 3/√4000 = ±0.05; the log-log
        // linearisation (σ_y/y with y the noisy value) adds ~2% to the std, so allow ±0.08.
        let sizes = [8.0, 12.0, 16.0, 24.0, 32.0, 48.0, 64.0];
        let replicas = 2000;
        let noise = gaussians(77, replicas * sizes.len());
        let mut pulls = Vec::with_capacity(replicas);
        for r in 0..replicas {
            let truth: Vec<f64> = sizes.iter().map(|l: &f64| 3.0 * l.powf(1.75)).collect();
            let sigma: Vec<f64> = truth.iter().map(|t| 0.02 * t).collect();
            let y: Vec<f64> = (0..sizes.len())
                .map(|i| truth[i] + sigma[i] * noise[r * sizes.len() + i])
                .collect();
            let fit = fit_power_law(&sizes, &y, &sigma).unwrap();
            pulls.push((fit.exponent - 1.75) / fit.exponent_err);
        }
        let mean = pulls.iter().sum::<f64>() / replicas as f64;
        let std =
            (pulls.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / (replicas - 1) as f64).sqrt();
        assert!(mean.abs() < 0.067, "pull mean {mean}");
        assert!((std - 1.0).abs() < 0.08, "pull std {std}");
        assert!(fit_power_law(&[1.0, 2.0], &[1.0, -1.0], &[0.1, 0.1]).is_err());
    }

    #[test]
    fn tc_fit_recovers_known_parameters() {
        // T_c(L) = 2.269 + 0.5 L^{−1} (ν = 1), σ = 1e-3 at 8 sizes. Exact data give the parameters to
        // the optimiser's precision; over 500 noisy replicas the pulls of T_c(∞) and ν have mean
        // 0 ± 3/√500 = ±0.13 and std 1 ± 3/√1000 ≈ ±0.1 (plus nonlinearity: allow ±0.15).
        let sizes = [8.0, 12.0, 16.0, 24.0, 32.0, 48.0, 64.0, 96.0];
        let truth: Vec<f64> = sizes.iter().map(|l: &f64| 2.269 + 0.5 / l).collect();
        let sigma = [1e-3; 8];
        let exact = fit_tc_scaling(&sizes, &truth, &sigma).unwrap();
        assert!((exact.tc_infinity.value - 2.269).abs() < 1e-9, "{exact:?}");
        assert!((exact.nu.value - 1.0).abs() < 1e-6 && (exact.s.value - 0.5).abs() < 1e-6);
        assert!((exact.c0.value - 0.5).abs() < 1e-6 && exact.dof == 5);
        let replicas = 500;
        let noise = gaussians(99, replicas * sizes.len());
        let (mut p_tc, mut p_nu) = (Vec::new(), Vec::new());
        for r in 0..replicas {
            let y: Vec<f64> = (0..8)
                .map(|i| truth[i] + sigma[i] * noise[r * 8 + i])
                .collect();
            let fit = fit_tc_scaling(&sizes, &y, &sigma).unwrap();
            p_tc.push((fit.tc_infinity.value - 2.269) / fit.tc_infinity.error);
            p_nu.push((fit.nu.value - 1.0) / fit.nu.error);
        }
        for pulls in [p_tc, p_nu] {
            let mean = pulls.iter().sum::<f64>() / replicas as f64;
            let std = (pulls.iter().map(|p| (p - mean).powi(2)).sum::<f64>()
                / (replicas - 1) as f64)
                .sqrt();
            assert!(
                mean.abs() < 0.15 && (std - 1.0).abs() < 0.15,
                "pull mean {mean}, std {std}"
            );
        }
        // No shift at all: the best 1/ν runs off the range.
        assert!(fit_tc_scaling(&[8.0, 16.0, 32.0], &[1.0, 1.0, 1.0], &[0.1; 3]).is_err());
    }

    #[test]
    fn offset_power_law_recovers_a_background_and_sees_a_logarithm() {
        // Exact C = 1.6 + 0.5 L^0.4 at 6 sizes: the parameters come back to the optimiser's precision.
        let sizes = [4.0, 6.0, 8.0, 12.0, 16.0, 24.0];
        let c: Vec<f64> = sizes.iter().map(|l: &f64| 1.6 + 0.5 * l.powf(0.4)).collect();
        let f = fit_offset_power_law(&sizes, &c, &[1e-3; 6]).unwrap();
        assert!((f.p.value - 0.4).abs() < 1e-6 && (f.c0.value - 1.6).abs() < 1e-5, "{f:?}");
        assert!((f.c1.value - 0.5).abs() < 1e-5 && f.dof == 3);
        // C = 1.6 + 0.5 ln L with 0.5% noise over 200 replicas: the fitted p scatters about 0 with
        // pulls of mean 0 ± 0.3 (3/√200 plus the nonlinearity of p near the degenerate point) and
        // std within 0.6–1.5, while a pure power law sees a spurious positive exponent (≈ 0.18, > 10σ).
        let replicas = 200;
        let noise = gaussians(5, replicas * 6);
        let mut pulls = Vec::new();
        for r in 0..replicas {
            let truth: Vec<f64> = sizes.iter().map(|l: &f64| 1.6 + 0.5 * l.ln()).collect();
            let sigma: Vec<f64> = truth.iter().map(|t| 0.005 * t).collect();
            let y: Vec<f64> = (0..6).map(|i| truth[i] + sigma[i] * noise[r * 6 + i]).collect();
            if let Ok(f) = fit_offset_power_law(&sizes, &y, &sigma) {
                pulls.push(f.p.value / f.p.error);
            }
            if r == 0 {
                let pure = fit_power_law(&sizes, &y, &sigma).unwrap();
                assert!(pure.exponent > 10.0 * pure.exponent_err, "{pure:?}");
            }
        }
        assert!(pulls.len() > 190, "{} of {replicas} fits converged", pulls.len());
        let n = pulls.len() as f64;
        let mean = pulls.iter().sum::<f64>() / n;
        let std = (pulls.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        assert!(mean.abs() < 0.3 && (0.6..1.5).contains(&std), "pull mean {mean}, std {std}");
    }

    #[test]
    fn corrected_power_law_recovers_its_parameters() {
        // Exact y = L^{−0.125} (0.9 + 0.4/L): parameters to the optimiser's precision; a pure power law
        // through the same points has a local exponent biased by the correction.
        let sizes = [8.0, 12.0, 16.0, 24.0, 32.0];
        let y: Vec<f64> = sizes.iter().map(|l: &f64| l.powf(-0.125) * (0.9 + 0.4 / l)).collect();
        let sigma: Vec<f64> = y.iter().map(|v| 1e-3 * v).collect();
        let f = fit_corrected_power_law(&sizes, &y, &sigma).unwrap();
        assert!((f.p.value + 0.125).abs() < 1e-6 && (f.c0.value - 0.9).abs() < 1e-5 && (f.c1.value - 0.4).abs() < 1e-4, "{f:?}");
        assert!(f.chi2 < 1e-8 && f.dof == 2);
        let pure = fit_power_law(&sizes, &y, &sigma).unwrap();
        assert!((pure.exponent + 0.125).abs() > 10.0 * pure.exponent_err, "{pure:?}");
    }

    #[test]
    fn hyperscaling() {
        // α/ν = 0 (2D Ising) → ν = 1; α/ν = 1 → ν = 2/3 with σ_ν = (4/9)/2 · σ.
        let nu = nu_from_hyperscaling(Estimate {
            value: 0.0,
            error: 0.1,
        })
        .unwrap();
        assert_eq!((nu.value, nu.error), (1.0, 0.05));
        let nu = nu_from_hyperscaling(Estimate {
            value: 1.0,
            error: 0.3,
        })
        .unwrap();
        assert!((nu.value - 2.0 / 3.0).abs() < 1e-15 && (nu.error - 2.0 / 9.0 * 0.3).abs() < 1e-15);
        assert!(
            nu_from_hyperscaling(Estimate {
                value: -3.0,
                error: 0.1
            })
            .is_err()
        );
    }
}

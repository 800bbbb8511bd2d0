//! Delete-one jackknife over groups.
//!
//! For `n` groups (independent runs, or blocks of one run longer than its autocorrelation time) and an
//! estimator `θ = f(groups)`, let `θ̂ = f(all)` and `θ_(i) = f(all but group i)`, `θ̄ = (1/n) Σ θ_(i)`.
//! Then
//!
//! - error: `σ_θ = √((n−1)/n · Σ_i (θ_(i) − θ̄)²)`,
//! - bias:  `b = (n−1)(θ̄ − θ̂)`, and the bias-corrected estimate is `θ̂ − b = n θ̂ − (n−1) θ̄`.
//!
//! Because `f` sees whole groups, a nonlinear estimator (χ' = N/T(⟨m²⟩ − ⟨|m|⟩²), U_L, C, a reweighted
//! peak position) gets its correct error, including the correlations between the averages it combines.

use super::StatsError;

/// A jackknife estimate of one quantity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JackknifeEstimate {
    /// The estimator on all groups, `θ̂ = f(all)`.
    pub value: f64,
    /// The jackknife standard error `√((n−1)/n · Σ (θ_(i) − θ̄)²)`.
    pub error: f64,
    /// The jackknife bias estimate `(n−1)(θ̄ − θ̂)`.
    pub bias: f64,
}

impl JackknifeEstimate {
    /// The bias-corrected estimate `θ̂ − bias`.
    pub fn corrected(&self) -> f64 {
        self.value - self.bias
    }
}

/// Jackknife of a scalar estimator over `groups` (at least 2).
///
/// `estimator` receives a slice of groups — all of them, then each leave-one-out subset in order — and
/// may fail; its error type must absorb [`StatsError`]. Each subset is a fresh `Vec` of clones, so make
/// `G` cheap to clone (a slice reference, an index, a small summary).
pub fn jackknife<G, E, F>(groups: &[G], mut estimator: F) -> Result<JackknifeEstimate, E>
where
    G: Clone,
    E: From<StatsError>,
    F: FnMut(&[G]) -> Result<f64, E>,
{
    let estimates = jackknife_vec(groups, |g| estimator(g).map(|v| vec![v]))?;
    Ok(estimates[0])
}

/// Jackknife of a vector-valued estimator (e.g. a peak's position and height, or a curve on a grid)
/// over `groups` (at least 2); every call of `estimator` must return the same number of components.
/// The components share the leave-one-out subsets, so each one's error is that of [`jackknife`].
pub fn jackknife_vec<G, E, F>(groups: &[G], estimator: F) -> Result<Vec<JackknifeEstimate>, E>
where
    G: Clone,
    E: From<StatsError>,
    F: FnMut(&[G]) -> Result<Vec<f64>, E>,
{
    jackknife_covariance(groups, estimator).map(|(estimates, _)| estimates)
}

/// [`jackknife_vec`] with the jackknife covariance of the components, row-major `k × k`:
/// `cov_ab = ((n−1)/n) Σ_i (θ_(i)a − θ̄_a)(θ_(i)b − θ̄_b)` over the leave-one-out estimates `θ_(i)`
/// (its diagonal is the squared errors). A component that is NaN in some subset has NaN entries.
pub fn jackknife_covariance<G, E, F>(
    groups: &[G],
    mut estimator: F,
) -> Result<(Vec<JackknifeEstimate>, Vec<f64>), E>
where
    G: Clone,
    E: From<StatsError>,
    F: FnMut(&[G]) -> Result<Vec<f64>, E>,
{
    let n = groups.len();
    if n < 2 {
        return Err(StatsError::TooFew {
            what: "jackknife groups",
            needed: 2,
            got: n,
        }
        .into());
    }
    let full = estimator(groups)?;
    let mut leave_out: Vec<Vec<f64>> = Vec::with_capacity(n);
    let mut subset: Vec<G> = Vec::with_capacity(n - 1);
    for i in 0..n {
        subset.clear();
        subset.extend(
            groups
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, g)| g.clone()),
        );
        let values = estimator(&subset)?;
        if values.len() != full.len() {
            return Err(StatsError::LengthMismatch {
                what: "jackknife estimator components",
                lengths: (full.len(), values.len()),
            }
            .into());
        }
        leave_out.push(values);
    }
    let nf = n as f64;
    let k = full.len();
    let means: Vec<f64> = (0..k)
        .map(|c| leave_out.iter().map(|v| v[c]).sum::<f64>() / nf)
        .collect();
    let mut covariance = vec![0.0; k * k];
    for a in 0..k {
        for b in 0..k {
            covariance[a * k + b] = (nf - 1.0) / nf
                * leave_out
                    .iter()
                    .map(|v| (v[a] - means[a]) * (v[b] - means[b]))
                    .sum::<f64>();
        }
    }
    let estimates = (0..k)
        .map(|c| JackknifeEstimate {
            value: full[c],
            error: covariance[c * k + c].sqrt(),
            bias: (nf - 1.0) * (means[c] - full[c]),
        })
        .collect();
    Ok((estimates, covariance))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::testutil::gaussians;

    fn mean(x: &[f64]) -> f64 {
        x.iter().sum::<f64>() / x.len() as f64
    }

    #[test]
    fn mean_error_is_standard_error() {
        // For the mean, the jackknife error equals s/√n exactly (s the sample standard deviation).
        let x = gaussians(1, 400);
        let est = jackknife(&x, |g: &[f64]| Ok::<_, StatsError>(mean(g))).unwrap();
        let m = mean(&x);
        let s = (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / 399.0).sqrt();
        assert!(
            (est.value - m).abs() < 1e-14,
            "value is the full-sample mean"
        );
        assert!(
            (est.error - s / 20.0).abs() < 1e-12 * s,
            "identity up to rounding"
        );
        assert!(
            est.bias.abs() < 1e-12,
            "the mean is unbiased: jackknife bias vanishes"
        );
    }

    #[test]
    fn iid_gaussian_error_matches_sigma_over_sqrt_n() {
        // σ = 2, n = 1000: the jackknife error estimates σ/√n with relative spread 1/√(2(n−1)) ≈ 2.2%;
        // 5 such spreads (11%) would be exceeded by chance with probability < 1e-6.
        let n = 1000;
        let x: Vec<f64> = gaussians(7, n).iter().map(|g| 3.0 + 2.0 * g).collect();
        let est = jackknife(&x, |g: &[f64]| Ok::<_, StatsError>(mean(g))).unwrap();
        let expected = 2.0 / (n as f64).sqrt();
        assert!(
            (est.error / expected - 1.0).abs() < 0.11,
            "{} vs {expected}",
            est.error
        );
        // The mean itself lies within 4σ of the truth.
        assert!((est.value - 3.0).abs() < 4.0 * expected);
    }

    #[test]
    fn bias_correction_removes_the_one_over_n_bias_of_the_variance() {
        // The plug-in variance (1/n)Σ(x−x̄)² has bias −σ²/n; the jackknife-corrected estimate is exactly
        // the unbiased (1/(n−1)) estimate (a classical identity), so compare to rounding.
        let x = gaussians(3, 50);
        let plug_in = |g: &[f64]| {
            let m = mean(g);
            Ok::<_, StatsError>(g.iter().map(|v| (v - m).powi(2)).sum::<f64>() / g.len() as f64)
        };
        let est = jackknife(&x, plug_in).unwrap();
        let m = mean(&x);
        let unbiased = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / 49.0;
        assert!(
            (est.corrected() - unbiased).abs() < 1e-12,
            "{} vs {unbiased}",
            est.corrected()
        );
    }

    #[test]
    fn nonlinear_estimator_error_matches_delta_method() {
        // f = x̄² with x ~ N(μ=5, 1): the delta method gives σ_f = 2μ σ/√n = 10/√n; its relative
        // spread is ≈ 1/√(2n) ≈ 2.2% for n = 1000, so 11% is a 5-spread tolerance.
        let n = 1000;
        let x: Vec<f64> = gaussians(11, n).iter().map(|g| 5.0 + g).collect();
        let est = jackknife(&x, |g: &[f64]| Ok::<_, StatsError>(mean(g).powi(2))).unwrap();
        let expected = 10.0 / (n as f64).sqrt();
        assert!(
            (est.error / expected - 1.0).abs() < 0.11,
            "{} vs {expected}",
            est.error
        );
    }

    #[test]
    fn errors() {
        let one = [1.0];
        let r = jackknife(&one, |g: &[f64]| Ok::<_, StatsError>(mean(g)));
        assert_eq!(
            r,
            Err(StatsError::TooFew {
                what: "jackknife groups",
                needed: 2,
                got: 1
            })
        );
        let mut calls = 0;
        let r = jackknife_vec(&[1.0, 2.0, 3.0], |g: &[f64]| {
            calls += 1;
            Ok::<_, StatsError>(vec![g.len() as f64; if calls == 1 { 1 } else { 2 }])
        });
        assert!(matches!(r, Err(StatsError::LengthMismatch { .. })));
    }

    #[test]
    fn covariance_of_shared_data() {
        // Components x̄ and x̄ + ȳ: the jackknife is exact for linear estimators, so
        // cov = (s_xx + s_xy)/n and var(x̄ + ȳ) = s_(x+y)(x+y)/n with s the sample covariances.
        let (x, y) = (gaussians(5, 200), gaussians(6, 200));
        let idx: Vec<usize> = (0..200).collect();
        let (est, cov) = jackknife_covariance(&idx, |g: &[usize]| {
            let n = g.len() as f64;
            let mx = g.iter().map(|&i| x[i]).sum::<f64>() / n;
            let my = g.iter().map(|&i| y[i]).sum::<f64>() / n;
            Ok::<_, StatsError>(vec![mx, mx + my])
        })
        .unwrap();
        let s = |u: &[f64], v: &[f64]| {
            let (mu, mv) = (mean(u), mean(v));
            u.iter().zip(v).map(|(a, b)| (a - mu) * (b - mv)).sum::<f64>() / 199.0 / 200.0
        };
        let sum: Vec<f64> = x.iter().zip(&y).map(|(a, b)| a + b).collect();
        assert!((cov[0] - s(&x, &x)).abs() < 1e-12 * s(&x, &x));
        assert!((cov[1] - s(&x, &x) - s(&x, &y)).abs() < 1e-12 * s(&x, &x));
        assert!((est[1].error.powi(2) - s(&sum, &sum)).abs() < 1e-12 * s(&sum, &sum));
        assert_eq!(cov[1], cov[2]);
    }
}

//! The maximum of a continuous curve, the crossings of two curves on an interval, and the derivative
//! of a curve known on a grid.
//!
//! Both scan a uniform grid first (so a curve with several local features is not misread), then refine
//! one bracket: golden-section search for a maximum, the Illinois variant of regula falsi for a root;
//! both stop when the bracket is narrower than [`X_TOLERANCE`] `×` the interval width.
//! Errors over groups come from running these inside a [`jackknife`](fn@super::jackknife) estimator.

use super::{Estimate, StatsError};

/// Relative (to the searched interval) width at which refinement stops.
pub const X_TOLERANCE: f64 = 1e-9;

/// The maximum of a curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// Where the maximum lies.
    pub x: f64,
    /// The curve's value there.
    pub value: f64,
    /// `false` when the grid maximum sat on an end of the interval: then the curve has no interior
    /// peak there and `x` is only the end point (widen the interval, or distrust the peak).
    pub interior: bool,
}

/// A point where two curves cross.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// Where `f(x) = g(x)`.
    pub x: f64,
    /// `f(x)` there (= `g(x)` to the tolerance).
    pub value: f64,
    /// `d(f − g)/dx` estimated over the grid bracket; a real crossing of two distinct curves has a
    /// clearly non-zero slope, noise crossings of nearly equal curves a small one.
    pub slope_difference: f64,
}

fn grid(lo: f64, hi: f64, points: usize) -> Result<Vec<f64>, StatsError> {
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(StatsError::InvalidValue {
            what: "search interval (lo must be below hi)",
            value: hi - lo,
        });
    }
    if points < 3 {
        return Err(StatsError::TooFew {
            what: "grid points",
            needed: 3,
            got: points,
        });
    }
    let h = (hi - lo) / (points - 1) as f64;
    Ok((0..points)
        .map(|i| {
            if i + 1 == points {
                hi
            } else {
                lo + h * i as f64
            }
        })
        .collect())
}

/// The maximum of `f` on `[lo, hi]`: the best of `points` (≥ 3) grid values, refined by golden-section
/// search between its grid neighbours. Errors: a bad interval, or an error of `f`.
pub fn find_peak<E, F>(mut f: F, lo: f64, hi: f64, points: usize) -> Result<Peak, E>
where
    E: From<StatsError>,
    F: FnMut(f64) -> Result<f64, E>,
{
    let xs = grid(lo, hi, points)?;
    let mut best = (0, f64::NEG_INFINITY);
    for (i, &x) in xs.iter().enumerate() {
        let v = f(x)?;
        if v > best.1 {
            best = (i, v);
        }
    }
    let i = best.0;
    if !best.1.is_finite() {
        return Err(StatsError::InvalidValue {
            what: "curve value at its grid maximum",
            value: best.1,
        }
        .into());
    }
    if i == 0 || i + 1 == xs.len() {
        return Ok(Peak {
            x: xs[i],
            value: best.1,
            interior: false,
        });
    }
    let (mut a, mut b) = (xs[i - 1], xs[i + 1]);
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
    let (mut fc, mut fd) = (f(c)?, f(d)?);
    while b - a > X_TOLERANCE * (hi - lo) {
        if fc >= fd {
            (b, d, fd) = (d, c, fc);
            c = b - r * (b - a);
            fc = f(c)?;
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + r * (b - a);
            fd = f(d)?;
        }
    }
    let (x, value) = if fc >= fd { (c, fc) } else { (d, fd) };
    // The refined point can only improve on the grid maximum it started from.
    Ok(if value >= best.1 {
        Peak {
            x,
            value,
            interior: true,
        }
    } else {
        Peak {
            x: xs[i],
            value: best.1,
            interior: true,
        }
    })
}

/// All crossings of `f` and `g` on `[lo, hi]` found as sign changes of `f − g` between neighbouring
/// points of a `points`-point grid (≥ 3), each refined to [`X_TOLERANCE`]; in ascending `x`.
pub fn crossings<E, F, G>(
    mut f: F,
    mut g: G,
    lo: f64,
    hi: f64,
    points: usize,
) -> Result<Vec<Crossing>, E>
where
    E: From<StatsError>,
    F: FnMut(f64) -> Result<f64, E>,
    G: FnMut(f64) -> Result<f64, E>,
{
    let xs = grid(lo, hi, points)?;
    let mut diff = |x: f64| -> Result<(f64, f64), E> {
        let fx = f(x)?;
        Ok((fx - g(x)?, fx))
    };
    let mut values = Vec::with_capacity(xs.len());
    for &x in &xs {
        values.push(diff(x)?);
    }
    let mut out = Vec::new();
    for i in 0..xs.len() - 1 {
        let (da, fa) = values[i];
        let (db, fb) = values[i + 1];
        let slope_difference = (db - da) / (xs[i + 1] - xs[i]);
        if da == 0.0 {
            out.push(Crossing {
                x: xs[i],
                value: fa,
                slope_difference,
            });
            continue;
        }
        if i + 2 == xs.len() && db == 0.0 {
            out.push(Crossing {
                x: xs[i + 1],
                value: fb,
                slope_difference,
            });
            continue;
        }
        if db == 0.0 || da * db > 0.0 || !(da.is_finite() && db.is_finite()) {
            // (a zero at the right end is the next interval's left-end zero)
            continue;
        }
        // Illinois: regula falsi that halves the stale end's value, so both ends keep moving.
        let (mut a, mut b, mut ya, mut yb) = (xs[i], xs[i + 1], da, db);
        let mut side = 0;
        let (mut x, mut fx) = (a, fa);
        for _ in 0..200 {
            x = (a * yb - b * ya) / (yb - ya);
            let (y, fv) = diff(x)?;
            fx = fv;
            if y == 0.0 || b - a <= X_TOLERANCE * (hi - lo) {
                break;
            }
            if y * yb > 0.0 {
                (b, yb) = (x, y);
                if side == -1 {
                    ya *= 0.5;
                }
                side = -1;
            } else {
                (a, ya) = (x, y);
                if side == 1 {
                    yb *= 0.5;
                }
                side = 1;
            }
            if (b - a).abs() <= X_TOLERANCE * (hi - lo) {
                break;
            }
        }
        out.push(Crossing {
            x,
            value: fx,
            slope_difference,
        });
    }
    Ok(out)
}

/// The crossing with the largest `|slope_difference|` — the crossing of two curves that really differ
/// in slope (two sizes' Binder cumulants at T_c), not a noise crossing where they run together.
/// Errors: no crossing in `[lo, hi]` (the interval is carried for the message).
pub fn steepest_crossing(found: &[Crossing], lo: f64, hi: f64) -> Result<Crossing, StatsError> {
    found
        .iter()
        .copied()
        .max_by(|a, b| {
            a.slope_difference
                .abs()
                .total_cmp(&b.slope_difference.abs())
        })
        .ok_or(StatsError::NoCrossing { lo, hi })
}

/// `dy/dx` at every grid point of `(x_i, y_i ± σ_i)` (x strictly ascending, ≥ 2 points) by finite
/// differences: central `(y_{i+1} − y_{i−1})/(x_{i+1} − x_{i−1})` inside the grid, one-sided at its
/// ends. Errors propagate assuming independent `y_i` (separate runs per temperature):
/// `σ = √(σ_{i+1}² + σ_{i−1}²)/(x_{i+1} − x_{i−1})`. For `α_T = (1/A0) d⟨A⟩/dT`, divide by `A0`.
pub fn finite_difference(x: &[f64], y: &[f64], sigma: &[f64]) -> Result<Vec<Estimate>, StatsError> {
    if x.len() != y.len() || x.len() != sigma.len() {
        return Err(StatsError::LengthMismatch {
            what: "finite-difference x, y and σ",
            lengths: (x.len(), y.len().min(sigma.len())),
        });
    }
    if x.len() < 2 {
        return Err(StatsError::TooFew {
            what: "grid points for a derivative",
            needed: 2,
            got: x.len(),
        });
    }
    for w in x.windows(2) {
        if w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater) {
            return Err(StatsError::InvalidValue {
                what: "grid step (x must ascend strictly)",
                value: w[1] - w[0],
            });
        }
    }
    let n = x.len();
    Ok((0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            let h = x[b] - x[a];
            Estimate {
                value: (y[b] - y[a]) / h,
                error: (sigma[a].powi(2) + sigma[b].powi(2)).sqrt() / h,
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok(v: f64) -> Result<f64, StatsError> {
        Ok(v)
    }

    #[test]
    fn peak_of_a_known_curve() {
        // f = 3 − (x − 0.3)² + 0.1 sin(x): f' = 0 where 2(x − 0.3) = 0.1 cos x; solved by fixed point.
        let mut x = 0.3;
        for _ in 0..100 {
            x = 0.3 + 0.05 * f64::cos(x);
        }
        let p = find_peak(
            |t| ok(3.0 - (t - 0.3).powi(2) + 0.1 * t.sin()),
            -2.0,
            2.0,
            41,
        )
        .unwrap();
        assert!(p.interior);
        // Golden section locates x to ~√ε relative to the curvature (flat top): 1e-7 is that limit.
        assert!((p.x - x).abs() < 1e-7, "{} vs {x}", p.x);
        let edge = find_peak(ok, 0.0, 1.0, 11).unwrap();
        assert_eq!((edge.x, edge.interior), (1.0, false));
        assert!(find_peak(ok, 1.0, 0.0, 11).is_err());
        assert!(find_peak(ok, 0.0, 1.0, 2).is_err());
    }

    #[test]
    fn crossings_of_known_curves() {
        // tanh(5(x − 1)) and 0.2 (x − 1) cross at x = 1 only (the tanh is steeper there).
        let c = crossings(
            |x| ok((5.0 * (x - 1.0)).tanh()),
            |x| ok(0.2 * (x - 1.0)),
            0.0,
            3.0,
            30,
        )
        .unwrap();
        assert_eq!(c.len(), 1);
        assert!((c[0].x - 1.0).abs() < 1e-8, "{c:?}");
        // sin x and 0 on [0.5, 10]: π, 2π, 3π; the steepest is any (|cos| = 1), by grid slope.
        let s = crossings(|x| ok(x.sin()), |_| ok(0.0), 0.5, 10.0, 200).unwrap();
        let roots: Vec<f64> = s.iter().map(|c| c.x).collect();
        for (r, k) in roots.iter().zip(1..) {
            assert!(
                (r - k as f64 * std::f64::consts::PI).abs() < 1e-8,
                "{roots:?}"
            );
        }
        assert_eq!(roots.len(), 3);
        // d = (x − 1)(x − 3)(x − 3.2) has slopes 4.4, −0.4, 0.44 at its roots: the steepest is x = 1.
        let d = |x: f64| ok((x - 1.0) * (x - 3.0) * (x - 3.2));
        let three = crossings(d, |_| ok(0.0), 0.0, 4.0, 41).unwrap();
        assert_eq!(three.len(), 3, "{three:?}");
        let best = steepest_crossing(&three, 0.0, 4.0).unwrap();
        assert!((best.x - 1.0).abs() < 1e-8, "{three:?}");
        assert_eq!(
            steepest_crossing(&[], 0.0, 1.0),
            Err(StatsError::NoCrossing { lo: 0.0, hi: 1.0 })
        );
    }

    #[test]
    fn finite_differences_of_a_quadratic() {
        // y = x² on a non-uniform grid: a chord of a parabola has slope x_a + x_b, so the central
        // differences are x_{i−1} + x_{i+1} and the one-sided ends x_0 + x_1, x_{n−2} + x_{n−1};
        // errors √(2) σ / (x_b − x_a) for σ = 0.1 everywhere.
        let x = [0.0, 1.0, 3.0, 4.0];
        let y: Vec<f64> = x.iter().map(|v| v * v).collect();
        let d = finite_difference(&x, &y, &[0.1; 4]).unwrap();
        let expected = [1.0, 3.0, 5.0, 7.0];
        let h = [1.0, 3.0, 3.0, 1.0];
        for i in 0..4 {
            assert!((d[i].value - expected[i]).abs() < 1e-14, "{d:?}");
            assert!((d[i].error - 0.02f64.sqrt() / h[i]).abs() < 1e-15);
        }
        assert!(finite_difference(&[0.0, 0.0], &[1.0, 2.0], &[0.1, 0.1]).is_err());
        assert!(finite_difference(&[0.0], &[1.0], &[0.1]).is_err());
    }
}

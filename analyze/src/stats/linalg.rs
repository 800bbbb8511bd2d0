//! Dense inverse of a small square matrix (Newton steps, least-squares covariances).

use super::StatsError;

/// The inverse of the `n × n` row-major matrix `a`, by Gauss–Jordan elimination with partial pivoting.
/// A pivot below `1e-13 ×` the largest entry of `a` counts as singular.
pub(crate) fn invert(a: &[f64], n: usize, what: &'static str) -> Result<Vec<f64>, StatsError> {
    debug_assert_eq!(
        a.len(),
        n * n,
        "invert: matrix has {} entries, not {n}²",
        a.len()
    );
    let scale = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    if !(scale.is_finite() && scale > 0.0) {
        return Err(StatsError::Singular(what));
    }
    let mut m = a.to_vec();
    let mut inv: Vec<f64> = (0..n * n)
        .map(|i| if i / n == i % n { 1.0 } else { 0.0 })
        .collect();
    for col in 0..n {
        let pivot = (col..n)
            .max_by(|&i, &j| m[i * n + col].abs().total_cmp(&m[j * n + col].abs()))
            .unwrap_or(col);
        if m[pivot * n + col].abs() <= 1e-13 * scale {
            return Err(StatsError::Singular(what));
        }
        for k in 0..n {
            m.swap(col * n + k, pivot * n + k);
            inv.swap(col * n + k, pivot * n + k);
        }
        let p = m[col * n + col];
        for k in 0..n {
            m[col * n + k] /= p;
            inv[col * n + k] /= p;
        }
        for row in (0..n).filter(|&r| r != col) {
            let factor = m[row * n + col];
            if factor != 0.0 {
                for k in 0..n {
                    m[row * n + k] -= factor * m[col * n + k];
                    inv[row * n + k] -= factor * inv[col * n + k];
                }
            }
        }
    }
    Ok(inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_times_matrix_is_identity() {
        // A matrix that needs pivoting (zero leading entry); A·A⁻¹ = 1 to rounding.
        let a = [0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 4.0];
        let inv = invert(&a, 3, "test").unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let p: f64 = (0..3).map(|k| a[i * 3 + k] * inv[k * 3 + j]).sum();
                assert!((p - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
        assert_eq!(
            invert(&[1.0, 2.0, 2.0, 4.0], 2, "test"),
            Err(StatsError::Singular("test"))
        );
    }
}

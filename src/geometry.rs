//! Periodic box and small vector helpers.
//!
//! The sheet is periodic in x and y with box `Lx × Ly` and open in z. Separations are always taken
//! through [`PeriodicBox::minimum_image`], so positions may be stored wrapped or unwrapped.

/// A 3-vector in units of a0.
pub type Vec3 = [f64; 3];

/// The periodic box: lengths `lx`, `ly` (a0) in the plane; z is not periodic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeriodicBox {
    /// Box length along x.
    pub lx: f64,
    /// Box length along y.
    pub ly: f64,
}

impl PeriodicBox {
    /// A box of the given lengths.
    pub fn new(lx: f64, ly: f64) -> PeriodicBox {
        PeriodicBox { lx, ly }
    }

    /// Projected area `A = Lx·Ly` (a0²).
    pub fn area(&self) -> f64 {
        self.lx * self.ly
    }

    /// Minimum-image separation: [`minimum_image`] in x and y, z unchanged.
    #[inline(always)]
    pub fn minimum_image(&self, d: Vec3) -> Vec3 {
        [minimum_image(d[0], self.lx, 1.0 / self.lx), minimum_image(d[1], self.ly, 1.0 / self.ly), d[2]]
    }

    /// Minimum-image separation `r_b − r_a`.
    #[inline(always)]
    pub fn separation(&self, a: Vec3, b: Vec3) -> Vec3 {
        self.minimum_image(sub(b, a))
    }
}

/// Index of the first position with a NaN or infinite coordinate, if any.
///
/// The scan is branch-free: `c·0` is 0 for a finite coordinate and NaN otherwise, and NaN
/// survives addition, so eight lane sums of `c·0` are all finite exactly when every coordinate
/// is (independent lanes vectorise on the baseline x86-64 target; a per-coordinate test and
/// branch was 17 % of a `reduce` profile). The index is searched for only on failure.
pub fn first_non_finite(positions: &[Vec3]) -> Option<usize> {
    let coordinates = positions.as_flattened();
    let chunks = coordinates.chunks_exact(8);
    let rest = chunks.remainder().iter().fold(0.0, |s, &c| s + c * 0.0);
    let lanes = chunks.fold([0.0; 8], |s, c| std::array::from_fn(|k| s[k] + c[k] * 0.0));
    if lanes.iter().sum::<f64>() + rest == 0.0 {
        None
    } else {
        positions.iter().position(|r| !r.iter().all(|c| c.is_finite()))
    }
}

/// The workspace's one minimum-image rule, along one periodic axis of length `l` (`inv_l = 1/l`,
/// passed so that hot loops divide once per box): `d − l·round(d/l)` with ties to even, in
/// `[−l/2, l/2]`. Every separation of the core (energy, forces, spins, through
/// [`PeriodicBox::minimum_image`] and the vector kernels) and of the readers goes through it.
#[inline(always)]
pub fn minimum_image<T: Real>(d: T, l: T, inv_l: T) -> T {
    d - l * (d * inv_l).round_ties_even()
}

/// `x` rounded to the nearest integer (ties to even) for `|x| < 2⁵¹`, by adding and subtracting
/// 1.5·2⁵²: two additions instead of a call to libm's `round`, which the baseline x86-64 target
/// cannot inline (measured: `round` was 11 % of a `reduce` profile). Larger `|x|` (a particle
/// 2⁵¹ boxes away) is returned unrounded; NaN stays NaN.
#[inline(always)]
pub fn round_nearest(x: f64) -> f64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 · 2⁵²
    if x.abs() < 2_251_799_813_685_248.0 { (x + MAGIC) - MAGIC } else { x }
}

/// The floating-point types the vector helpers and the force kernel are written for: `f64` (the
/// default everywhere) and `f32` (the `--compute f32` force kernel).
pub trait Real:
    Copy
    + Default
    + PartialOrd
    + std::fmt::Debug
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::Neg<Output = Self>
    + std::ops::AddAssign
    + Send
    + Sync
    + 'static
{
    /// Whether the force kernel in this type packs positions relative to their lattice sites (f32,
    /// whose 24 bits would lose a separation's digits to coordinates of size L_N) or as positions
    /// moved by whole box lengths to within half a box of their sites (f64).
    const RELATIVE: bool;
    /// `x` rounded to this type (exact for f64).
    fn from_f64(x: f64) -> Self;
    /// `self` as f64 (exact).
    fn to_f64(self) -> f64;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Nearest integer, ties to even.
    fn round_ties_even(self) -> Self;
}

impl Real for f64 {
    const RELATIVE: bool = false;
    #[inline(always)]
    fn from_f64(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    /// By [`round_nearest`] (two additions; exact below 2⁵¹, the range of any separation).
    #[inline(always)]
    fn round_ties_even(self) -> f64 {
        round_nearest(self)
    }
}

impl Real for f32 {
    const RELATIVE: bool = true;
    #[inline(always)]
    fn from_f64(x: f64) -> f32 {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline(always)]
    fn sqrt(self) -> f32 {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn round_ties_even(self) -> f32 {
        f32::round_ties_even(self)
    }
}

/// `a − b`.
#[inline(always)]
pub fn sub<T: Real>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a + b`.
#[inline(always)]
pub fn add<T: Real>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `s·a`.
#[inline(always)]
pub fn scale<T: Real>(s: T, a: [T; 3]) -> [T; 3] {
    [s * a[0], s * a[1], s * a[2]]
}

/// Dot product.
#[inline(always)]
pub fn dot<T: Real>(a: [T; 3], b: [T; 3]) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Cross product `a × b`.
#[inline(always)]
pub fn cross<T: Real>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// Euclidean norm.
#[inline(always)]
pub fn norm<T: Real>(a: [T; 3]) -> T {
    dot(a, a).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_non_finite_finds_the_first_bad_coordinate() {
        let mut pos = vec![[0.5, -1.0, 2.0]; 37];
        assert_eq!(first_non_finite(&pos), None);
        assert_eq!(first_non_finite(&[]), None);
        pos[30][0] = f64::INFINITY;
        pos[12][2] = f64::NAN;
        assert_eq!(first_non_finite(&pos), Some(12));
        pos[12][2] = 0.0;
        assert_eq!(first_non_finite(&pos), Some(30));
        pos[30][0] = 0.0;
        pos[36][1] = f64::NEG_INFINITY;
        assert_eq!(first_non_finite(&pos), Some(36));
    }

    #[test]
    fn round_nearest_matches_round_away_from_ties() {
        // Seeded values over many scales; exact half-integers (where ties-to-even and round() differ
        // by design) are excluded.
        let mut x = 0.123_456_789_f64;
        for _ in 0..100_000 {
            x = (x * 7919.0 + 0.618_033_988_7).fract() * 2.0 - 1.0;
            for scale in [1e-3, 0.7, 3.0, 1e3, 1e9, 1e15] {
                let v = x * scale;
                if v.fract().abs() != 0.5 {
                    assert_eq!(round_nearest(v), v.round(), "{v}");
                }
            }
        }
        assert_eq!(round_nearest(2.5), 2.0);
        assert_eq!(round_nearest(-3.5), -4.0);
        assert!(round_nearest(f64::NAN).is_nan());
        assert_eq!(round_nearest(1e300), 1e300);
    }
}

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

    /// Minimum-image separation: `d − L·round(d/L)` in x and y, z unchanged.
    #[inline(always)]
    pub fn minimum_image(&self, d: Vec3) -> Vec3 {
        [d[0] - self.lx * (d[0] / self.lx).round(), d[1] - self.ly * (d[1] / self.ly).round(), d[2]]
    }

    /// Minimum-image separation `r_b − r_a`.
    #[inline(always)]
    pub fn separation(&self, a: Vec3, b: Vec3) -> Vec3 {
        self.minimum_image(sub(b, a))
    }
}

/// `a − b`.
#[inline(always)]
pub fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a + b`.
#[inline(always)]
pub fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `s·a`.
#[inline(always)]
pub fn scale(s: f64, a: Vec3) -> Vec3 {
    [s * a[0], s * a[1], s * a[2]]
}

/// Dot product.
#[inline(always)]
pub fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Cross product `a × b`.
#[inline(always)]
pub fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// Euclidean norm.
#[inline(always)]
pub fn norm(a: Vec3) -> f64 {
    dot(a, a).sqrt()
}

//! Deterministic random numbers for the unit tests of `stats`.

/// `n` standard normals from the core's seeded generator.
pub(crate) fn gaussians(seed: u64, n: usize) -> Vec<f64> {
    let mut rng = pucker::init::Rng::new(seed);
    (0..n).map(|_| rng.normal()).collect()
}

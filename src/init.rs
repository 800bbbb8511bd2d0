//! Seeded initial states (docs/model.md §3) and the random-number generator used everywhere.
//!
//! AFM: spin sites at `z = ±0.45` alternating as `(−1)^(a+b)`; FM: all at `+0.45`; random: each spin
//! site at `±0.45` with a random sign. All coordinates are then jittered by uniform noise in
//! `[−0.02, 0.02)`. Positions start from the flat reference lattice in an `L_N × L_N` box.

use crate::geometry::Vec3;
use crate::lattice::Lattice;

/// Height of a spin site in the initial states (a0).
pub const INITIAL_HEIGHT: f64 = 0.45;
/// Half-width of the uniform jitter added to every coordinate (a0).
pub const INITIAL_JITTER: f64 = 0.02;

/// The initial spin arrangement.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InitialState {
    /// Antiferromagnetic checkerboard, the T = 0 ground state.
    Afm,
    /// Ferromagnetic: every spin site up.
    Fm,
    /// Random signs.
    Random,
}

impl InitialState {
    /// Name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            InitialState::Afm => "afm",
            InitialState::Fm => "fm",
            InitialState::Random => "random",
        }
    }

    /// Parse `afm`, `fm` or `random`.
    pub fn from_name(name: &str) -> Option<InitialState> {
        match name {
            "afm" => Some(InitialState::Afm),
            "fm" => Some(InitialState::Fm),
            "random" => Some(InitialState::Random),
            _ => None,
        }
    }
}

/// Positions of an initial state, from the seed, jittered by uniform noise in `[−jitter, jitter)`
/// (use [`INITIAL_JITTER`] for the original protocol; 0 keeps the state's exact symmetry).
pub fn initial_positions(lattice: &Lattice, state: InitialState, jitter: f64, rng: &mut Rng) -> Vec<Vec3> {
    let mut pos = lattice.reference_positions();
    for site in &lattice.spin_sites {
        let sign = match state {
            InitialState::Afm => f64::from(site.stagger),
            InitialState::Fm => 1.0,
            InitialState::Random => if rng.next_u64() & 1 == 0 { 1.0 } else { -1.0 },
        };
        pos[site.node as usize][2] = sign * INITIAL_HEIGHT;
    }
    for r in &mut pos {
        for c in r.iter_mut() {
            *c += jitter * (2.0 * rng.uniform() - 1.0);
        }
    }
    pos
}

/// xoshiro256** seeded through SplitMix64: small, fast, and its state fits in a checkpoint.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rng {
    state: [u64; 4],
}

impl Rng {
    /// A generator from a 64-bit seed.
    pub fn new(seed: u64) -> Rng {
        let mut z = seed;
        let mut split = || {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^ (x >> 31)
        };
        Rng { state: [split(), split(), split(), split()] }
    }

    /// Restore a generator from its state (as saved by [`Rng::state`]).
    pub fn from_state(state: [u64; 4]) -> Rng {
        Rng { state }
    }

    /// The generator's state.
    pub fn state(&self) -> [u64; 4] {
        self.state
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.state;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in `[0, 1)` with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal deviate (Box–Muller, one value per call so the state alone defines the stream).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

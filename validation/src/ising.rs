//! A 2D Ising model Monte Carlo sampler for validating the statistics chain.
//!
//! Square lattice `L × L`, periodic, `H = −J Σ_⟨ij⟩ s_i s_j` with `J = 1`, `k_B = 1`; spin `(a, b)`
//! (`a, b ∈ 0..L`) has index `a + L·b`. Updates: Wolff single-cluster flips (bond probability
//! `p = 1 − e^{−2β}`), optionally interleaved with Metropolis sweeps (which decorrelate the energy
//! far below T_c, where a Wolff cluster is nearly the whole lattice). Randomness comes from the
//! core's seeded generator (`pucker::init::Rng`), so every run is reproducible from its seed.
//!
//! The toolkit measures the *staggered* magnetization of antiferromagnetic order; since the square
//! lattice is bipartite, `s_ab → s_ab (−1)^(a+b)` maps a ferromagnetic configuration onto an
//! antiferromagnetic one of the same energy with `J → −J` ([`staggered`]).

use pucker::init::Rng;

/// Uniform integer in `0..n` (n > 0; Lemire's multiply-shift, bias < n/2⁶⁴).
fn below(rng: &mut Rng, n: usize) -> usize {
    ((rng.next_u64() as u128 * n as u128) >> 64) as usize
}

/// The state of one Ising lattice and its generator.
#[derive(Debug, Clone)]
pub struct Ising {
    l: usize,
    spins: Vec<i8>,
    rng: Rng,
    stack: Vec<usize>,
}

/// One measured frame: totals (not per spin) of the energy and the uniform magnetization.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Total energy `E = −Σ_⟨ij⟩ s_i s_j` (each of the 2N bonds once).
    pub energy: i64,
    /// Total magnetization `M = Σ_i s_i`.
    pub magnetization: i64,
}

/// One frame with its configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Energy and magnetization totals.
    pub measurement: Measurement,
    /// Spins ±1, index `a + L·b`.
    pub spins: Vec<i8>,
}

/// How a run is sampled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Schedule {
    /// Wolff clusters discarded before the first frame; their mean size calibrates the number of
    /// clusters per frame.
    pub equilibration: usize,
    /// Frames recorded.
    pub frames: usize,
    /// Wolff sweeps between frames: `⌈sweeps · N / ⟨C⟩⌉` clusters, with `⟨C⟩` the mean cluster size
    /// of the equilibration. The count is fixed before the first frame: flipping clusters *until* N
    /// spins have flipped would be a stopping rule that depends on the cluster sizes, and it biases
    /// the chain (visibly so at L = 4).
    pub sweeps_per_frame: f64,
    /// Metropolis sweeps between frames, after the Wolff sweeps.
    pub metropolis_per_frame: usize,
}

impl Ising {
    /// An `l × l` lattice (l ≥ 2) with all spins up, generator seeded with `seed`.
    pub fn new(l: usize, seed: u64) -> Self {
        assert!(l >= 2, "Ising lattice needs L >= 2, got {l}");
        Self {
            l,
            spins: vec![1; l * l],
            rng: Rng::new(seed),
            stack: Vec::new(),
        }
    }

    /// Side length L.
    pub fn len(&self) -> usize {
        self.l
    }

    /// The spins, index `a + L·b`.
    pub fn spins(&self) -> &[i8] {
        &self.spins
    }

    /// The four periodic neighbours of site `i`: right, left, up, down.
    fn neighbours(&self, i: usize) -> [usize; 4] {
        let l = self.l;
        let (a, b) = (i % l, i / l);
        [
            (a + 1) % l + l * b,
            (a + l - 1) % l + l * b,
            a + l * ((b + 1) % l),
            a + l * ((b + l - 1) % l),
        ]
    }

    /// Energy and magnetization totals of the current configuration.
    pub fn measure(&self) -> Measurement {
        let l = self.l;
        let mut energy = 0i64;
        for i in 0..l * l {
            let [right, _, up, _] = self.neighbours(i);
            energy -= i64::from(self.spins[i]) * i64::from(self.spins[right] + self.spins[up]);
        }
        Measurement {
            energy,
            magnetization: self.spins.iter().map(|&s| i64::from(s)).sum(),
        }
    }

    /// One Wolff cluster flip at inverse temperature `beta`; returns the cluster size.
    pub fn wolff(&mut self, beta: f64) -> usize {
        let p_add = 1.0 - (-2.0 * beta).exp();
        let seed = below(&mut self.rng, self.spins.len());
        let old = self.spins[seed];
        self.spins[seed] = -old;
        self.stack.clear();
        self.stack.push(seed);
        let mut size = 1;
        while let Some(i) = self.stack.pop() {
            for j in self.neighbours(i) {
                if self.spins[j] == old && self.rng.uniform() < p_add {
                    self.spins[j] = -old;
                    self.stack.push(j);
                    size += 1;
                }
            }
        }
        size
    }

    /// One Metropolis sweep in site order: flip with probability `min(1, e^{−β ΔE})`.
    pub fn metropolis_sweep(&mut self, beta: f64) {
        // ΔE = 2 s_i h_i with h_i ∈ {−4, −2, 0, 2, 4}: acceptance for ΔE = 4 and 8.
        let accept = [(-4.0 * beta).exp(), (-8.0 * beta).exp()];
        for i in 0..self.spins.len() {
            let h: i8 = self.neighbours(i).iter().map(|&j| self.spins[j]).sum();
            let delta = 2 * self.spins[i] * h;
            if delta <= 0 || self.rng.uniform() < accept[usize::from(delta == 8)] {
                self.spins[i] = -self.spins[i];
            }
        }
    }

    /// Runs `schedule` at temperature `t`, calling `visit` on the lattice at every frame.
    pub fn run(&mut self, t: f64, schedule: Schedule, mut visit: impl FnMut(&Ising)) {
        let beta = 1.0 / t;
        let mut flipped = 0;
        for _ in 0..schedule.equilibration {
            flipped += self.wolff(beta);
        }
        let mean_cluster = flipped as f64 / schedule.equilibration.max(1) as f64;
        let n = self.spins.len() as f64;
        let clusters = (schedule.sweeps_per_frame * n / mean_cluster.max(1.0)).ceil() as usize;
        for _ in 0..schedule.frames {
            for _ in 0..clusters {
                self.wolff(beta);
            }
            for _ in 0..schedule.metropolis_per_frame {
                self.metropolis_sweep(beta);
            }
            visit(self);
        }
    }

    /// The energy and magnetization of every frame of `schedule` at temperature `t`.
    pub fn measurements(&mut self, t: f64, schedule: Schedule) -> Vec<Measurement> {
        let mut out = Vec::with_capacity(schedule.frames);
        self.run(t, schedule, |s| out.push(s.measure()));
        out
    }

    /// Every frame of `schedule` at temperature `t` with its configuration.
    pub fn frames(&mut self, t: f64, schedule: Schedule) -> Vec<Frame> {
        let mut out = Vec::with_capacity(schedule.frames);
        self.run(t, schedule, |s| {
            out.push(Frame {
                measurement: s.measure(),
                spins: s.spins.clone(),
            })
        });
        out
    }
}

/// The antiferromagnetic image `s_ab (−1)^(a+b)` of an `l × l` configuration (index `a + l·b`).
pub fn staggered(spins: &[i8], l: usize) -> Vec<i8> {
    spins
        .iter()
        .enumerate()
        .map(|(i, &s)| {
            if (i % l + i / l).is_multiple_of(2) {
                s
            } else {
                -s
            }
        })
        .collect()
}

/// Staggered magnetization per spin `(1/N) Σ_ab s_ab (−1)^(a+b)`.
pub fn staggered_magnetization(spins: &[i8], l: usize) -> f64 {
    staggered(spins, l)
        .iter()
        .map(|&s| f64::from(s))
        .sum::<f64>()
        / spins.len() as f64
}

/// Onsager's exact energy per spin of the infinite square-lattice Ising model at temperature `t`:
/// `u = −coth(2β) [1 + (2/π)(2 tanh²(2β) − 1) K(k)]`, `k = 2 sinh(2β)/cosh²(2β)`, with the complete
/// elliptic integral `K(k) = π / (2 AGM(1, √(1 − k²)))`.
pub fn onsager_energy_per_spin(t: f64) -> f64 {
    let b2 = 2.0 / t;
    let k = 2.0 * b2.sinh() / b2.cosh().powi(2);
    let (mut a, mut g) = (1.0_f64, (1.0 - k * k).sqrt());
    for _ in 0..60 {
        (a, g) = (0.5 * (a + g), (a * g).sqrt());
    }
    let big_k = std::f64::consts::PI / (2.0 * a);
    -(1.0 / b2.tanh())
        * (1.0 + 2.0 / std::f64::consts::PI * (2.0 * b2.tanh().powi(2) - 1.0) * big_k)
}

/// The exact critical temperature `T_c = 2/ln(1 + √2)`.
pub fn critical_temperature() -> f64 {
    2.0 / (1.0 + 2f64.sqrt()).ln()
}

//! Physics core of pucker: the coarse-grained puckered-sheet model of `docs/model.md`.
//!
//! - [`lattice`]: topology (bonds with rest lengths, triangles, bending hinges, spin sites);
//! - [`geometry`]: the periodic box and minimum-image separations;
//! - [`energy`]: energy, forces and in-plane virial;
//! - [`spins`]: the local-frame spin rule and the staggered magnetization;
//! - [`init`]: seeded initial states (AFM, FM, random) and the random-number generator;
//! - [`simd`]: the run-time choice of vector instructions for hot loops ([`simd::vectorized`]).
//!
//! Units: a0 = 1, node mass m = 1, k_B = 1. No I/O, no command line, no plotting here.
#![deny(missing_docs)]

pub mod energy;
pub mod geometry;
pub mod init;
pub mod lattice;
pub mod simd;
pub mod spins;

pub use energy::{Evaluation, ForceField};
pub use geometry::{PeriodicBox, Vec3};
pub use lattice::{Lattice, Layout, ModelError, ModelParams};

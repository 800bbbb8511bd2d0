//! pucker-simulate: zero-temperature relaxation and zero-pressure NPT molecular dynamics of
//! puckered sheets (MODEL.md §3), writing MCAP trajectories.
#![deny(missing_docs)]

pub mod md;
pub mod relax;

//! pucker-analyze (work in progress).
#![deny(missing_docs)]

pub mod stats;

//! pucker-analyze (work in progress).
#![deny(missing_docs)]

pub mod figure_set;
pub mod figures;
pub mod formats;
pub mod stats;

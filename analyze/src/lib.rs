//! pucker-analyze: streaming analysis of puckered-sheet trajectories.
//!
//! - [`observables`]: per-frame reducers (frames series, height spectrum, snapshots);
//! - [`table`]: the tables `reduce` writes (Parquet, CSV, JSON run metadata) and their readers.
#![deny(missing_docs)]

pub mod observables;
pub mod table;

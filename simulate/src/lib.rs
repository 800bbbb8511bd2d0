//! pucker-simulate (work in progress).
#![deny(missing_docs)]

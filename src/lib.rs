//! Physics core of pucker (work in progress).
#![deny(missing_docs)]

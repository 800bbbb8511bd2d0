//! The pucker trajectory schema (work in progress).
#![deny(missing_docs)]

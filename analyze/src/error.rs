//! The analysis commands' error type, mapped to an exit code in `main`.

use std::fmt;

/// Everything that stops an analysis command.
#[derive(Debug)]
pub enum AnalyzeError {
    /// Bad flags, manifest or study file (the message names it).
    Usage(String),
    /// A trajectory could not be read (names the file and position).
    Format(crate::formats::FormatError),
    /// A table could not be written or read.
    Table(crate::table::TableError),
    /// A reducer refused a frame.
    Observable(String),
    /// A figure could not be made.
    Figure(crate::figures::FigureError),
    /// Not enough data for what was asked (names what is missing).
    Data(String),
    /// `diff` found figures that moved beyond tolerance.
    FiguresMoved(String),
    /// Several inputs failed (the others were written): every message, the first one's exit code.
    Several {
        /// Exit code of the first failure.
        exit_code: i32,
        /// The failures, one per line.
        message: String,
    },
}

impl AnalyzeError {
    /// Process exit code: 2 usage, 3 files, 4 data, 1 figures moved.
    pub fn exit_code(&self) -> i32 {
        match self {
            AnalyzeError::Usage(_) => 2,
            AnalyzeError::Format(_) | AnalyzeError::Table(_) | AnalyzeError::Figure(_) => 3,
            AnalyzeError::Observable(_) | AnalyzeError::Data(_) => 4,
            AnalyzeError::FiguresMoved(_) => 1,
            AnalyzeError::Several { exit_code, .. } => *exit_code,
        }
    }
}

impl fmt::Display for AnalyzeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AnalyzeError::Usage(m) | AnalyzeError::Observable(m) | AnalyzeError::Data(m) => f.write_str(m),
            AnalyzeError::FiguresMoved(m) | AnalyzeError::Several { message: m, .. } => f.write_str(m),
            AnalyzeError::Format(e) => write!(f, "{e}"),
            AnalyzeError::Table(e) => write!(f, "{e}"),
            AnalyzeError::Figure(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for AnalyzeError {}

impl From<crate::formats::FormatError> for AnalyzeError {
    fn from(e: crate::formats::FormatError) -> Self {
        AnalyzeError::Format(e)
    }
}

impl From<crate::table::TableError> for AnalyzeError {
    fn from(e: crate::table::TableError) -> Self {
        AnalyzeError::Table(e)
    }
}

impl From<crate::figures::FigureError> for AnalyzeError {
    fn from(e: crate::figures::FigureError) -> Self {
        AnalyzeError::Figure(e)
    }
}

impl From<crate::stats::StatsError> for AnalyzeError {
    fn from(e: crate::stats::StatsError) -> Self {
        AnalyzeError::Data(e.to_string())
    }
}

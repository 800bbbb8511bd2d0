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
    /// A reducer refused a frame's values (non-finite energy, bad box, …): a corrupt file.
    Observable(String),
    /// A file other than a trajectory or table could not be read or written (names it).
    File(String),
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
    /// Process exit code (README): 1 figures moved, 2 bad flags or manifest, 3 unreadable file
    /// (corrupt values included) or unwritable output, 4 not enough data.
    pub fn exit_code(&self) -> i32 {
        match self {
            AnalyzeError::Usage(_) => 2,
            AnalyzeError::Format(_)
            | AnalyzeError::Table(_)
            | AnalyzeError::Figure(_)
            | AnalyzeError::Observable(_)
            | AnalyzeError::File(_) => 3,
            AnalyzeError::Data(_) => 4,
            AnalyzeError::FiguresMoved(_) => 1,
            AnalyzeError::Several { exit_code, .. } => *exit_code,
        }
    }
}

impl fmt::Display for AnalyzeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AnalyzeError::Usage(m) | AnalyzeError::Observable(m) | AnalyzeError::File(m) | AnalyzeError::Data(m) => {
                f.write_str(m)
            }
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

impl From<crate::figure_set::FigureSetError> for AnalyzeError {
    /// Files that cannot be read or written, and malformed tables, are file errors (exit 3); the
    /// rest is missing or inconsistent data (exit 4).
    fn from(e: crate::figure_set::FigureSetError) -> Self {
        use crate::figure_set::FigureSetError;
        match e {
            FigureSetError::Io { .. } | FigureSetError::Parse { .. } | FigureSetError::Figure(crate::figures::FigureError::Io { .. }) => {
                AnalyzeError::File(e.to_string())
            }
            other => AnalyzeError::Data(other.to_string()),
        }
    }
}

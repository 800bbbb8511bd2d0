//! The analysis commands' error type, mapped to an exit code in `main`.

/// Everything that stops an analysis command.
#[derive(Debug, thiserror::Error)]
pub enum AnalyzeError {
    /// Bad flags, manifest or study file (the message names it).
    #[error("{0}")]
    Usage(String),
    /// A trajectory could not be read (names the file and position).
    #[error("{0}")]
    Format(#[from] crate::formats::FormatError),
    /// A table could not be written or read.
    #[error("{0}")]
    Table(#[from] crate::table::TableError),
    /// A reducer refused a frame's values (non-finite energy, bad box, …): a corrupt file.
    #[error("{0}")]
    Observable(String),
    /// A file other than a trajectory or table could not be read or written (names it).
    #[error("{0}")]
    File(String),
    /// A figure could not be made.
    #[error("{0}")]
    Figure(#[from] crate::figures::FigureError),
    /// Not enough data for what was asked (names what is missing).
    #[error("{0}")]
    Data(String),
    /// A statistical estimate could not be made from the data (too few points, no crossing, …).
    #[error("{0}")]
    Stats(#[from] crate::stats::StatsError),
    /// `diff` found figures that moved beyond tolerance.
    #[error("{0}")]
    FiguresMoved(String),
    /// Several inputs failed (the others were written): every message, the first one's exit code.
    #[error("{message}")]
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
            AnalyzeError::Data(_) | AnalyzeError::Stats(_) => 4,
            AnalyzeError::FiguresMoved(_) => 1,
            AnalyzeError::Several { exit_code, .. } => *exit_code,
        }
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

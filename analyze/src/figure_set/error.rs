//! The error of building and drawing the figure set.

use std::io;
use std::path::{Path, PathBuf};

use crate::figures::FigureError;

/// Errors of building and drawing the figure set.
#[derive(Debug, thiserror::Error)]
pub enum FigureSetError {
    /// Reading a table or directory, or writing a file, failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        source: io::Error,
    },
    /// A table holds a malformed or inconsistent value.
    #[error("{}:{line}{}: {message}", path.display(), column.map(|c| format!(":{c}")).unwrap_or_default())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// 1-based column (field) number, where the problem is in one field.
        column: Option<usize>,
        /// What is wrong (names the column).
        message: String,
    },
    /// Drawing or writing a figure failed.
    #[error("{0}")]
    Figure(#[from] FigureError),
}

impl FigureSetError {
    pub(super) fn io(path: &Path, source: io::Error) -> Self {
        Self::Io { path: path.to_path_buf(), source }
    }

    /// A parse error at `line` (and `column`) of `path`.
    pub(super) fn parse(path: &Path, line: usize, column: Option<usize>, message: impl Into<String>) -> Self {
        Self::Parse { path: path.to_path_buf(), line, column, message: message.into() }
    }
}

/// The result type of the figure set.
pub(super) type Result<T, E = FigureSetError> = std::result::Result<T, E>;

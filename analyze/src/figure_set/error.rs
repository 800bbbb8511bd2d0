//! The error of building and drawing the figure set.

use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

use crate::figures::FigureError;

/// Errors of building and drawing the figure set.
#[derive(Debug)]
pub enum FigureSetError {
    /// Reading a table or directory, or writing a file, failed.
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        source: io::Error,
    },
    /// A table holds a malformed or inconsistent value.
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
    Figure(FigureError),
}

impl fmt::Display for FigureSetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io { path, source } => write!(f, "{}: {source}", path.display()),
            Self::Parse { path, line, column: Some(column), message } => {
                write!(f, "{}:{line}:{column}: {message}", path.display())
            }
            Self::Parse { path, line, column: None, message } => write!(f, "{}:{line}: {message}", path.display()),
            Self::Figure(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for FigureSetError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { source, .. } => Some(source),
            Self::Figure(e) => Some(e),
            Self::Parse { .. } => None,
        }
    }
}

impl From<FigureError> for FigureSetError {
    fn from(e: FigureError) -> Self {
        Self::Figure(e)
    }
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

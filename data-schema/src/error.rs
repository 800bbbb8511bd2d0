//! The one error type of the crate.

use std::{fmt, io, path::PathBuf};

/// Everything that can go wrong while writing, reading or resuming a trajectory.
///
/// Every variant names the file (or the output it was writing to) and, for reading errors, the
/// byte offset in the file at which the problem starts, so a message alone says where to look.
#[derive(Debug)]
pub enum SchemaError {
    /// An operating-system I/O error on `path` (open, read, write, rename, sync).
    Io {
        /// The file the operation was on.
        path: PathBuf,
        /// What was being done, e.g. "opening", "renaming to run.mcap".
        operation: String,
        /// The underlying error.
        source: io::Error,
    },
    /// The MCAP writer failed while writing to `target`.
    Write {
        /// The file written to, or a description of the output stream.
        target: String,
        /// The underlying MCAP error.
        source: mcap::McapError,
    },
    /// The writer refused a message or run-info record that would make an invalid file
    /// (wrong number of positions, non-finite value, missing layout …).
    Invalid {
        /// The file written to, or a description of the output stream.
        target: String,
        /// What is wrong, naming the message (by step) and the field.
        reason: String,
    },
    /// The file ends before it is complete: in the middle of a record, or without the MCAP
    /// footer (the writer was killed or has not finished). Every message of the chunks before
    /// `offset` has been read.
    Truncated {
        /// The file read.
        path: PathBuf,
        /// Byte offset of the first incomplete record (the file length when only the footer is
        /// missing).
        offset: u64,
        /// What was expected there.
        reason: String,
    },
    /// The file holds bytes that are not a valid pucker trajectory at `offset`: bad magic, a
    /// chunk whose CRC does not match, an undecodable message, a frame of the wrong size …
    Corrupt {
        /// The file read.
        path: PathBuf,
        /// Byte offset of the record (for a message inside a chunk: of the chunk) at fault.
        offset: u64,
        /// What is wrong.
        reason: String,
    },
    /// The file is a valid MCAP whose run info names another schema than `pucker.trajectory`.
    WrongSchema {
        /// The file read.
        path: PathBuf,
        /// The schema name found in its `/run_info` record.
        found: String,
    },
    /// [`resume`](crate::resume) found no complete checkpoint in the file, so there is nothing
    /// to continue from.
    NoCheckpoint {
        /// The file read.
        path: PathBuf,
    },
}

impl SchemaError {
    /// True for [`SchemaError::Truncated`]: the file is a prefix of a valid trajectory (for
    /// instance one still being written, or left by a killed run), so the records read before
    /// the error are trustworthy.
    pub fn is_truncation(&self) -> bool {
        matches!(self, SchemaError::Truncated { .. })
    }
}

impl fmt::Display for SchemaError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SchemaError::Io {
                path,
                operation,
                source,
            } => {
                write!(f, "{}: {operation}: {source}", path.display())
            }
            // The operating system's reason (for instance "No space left on device") is the message.
            SchemaError::Write { target, source: mcap::McapError::Io(e) } => write!(f, "{target}: writing: {e}"),
            SchemaError::Write { target, source } => write!(f, "{target}: writing MCAP: {source}"),
            SchemaError::Invalid { target, reason } => {
                write!(
                    f,
                    "{target}: refusing to write an invalid trajectory: {reason}"
                )
            }
            SchemaError::Truncated {
                path,
                offset,
                reason,
            } => write!(
                f,
                "{}: truncated at byte {offset}: {reason} (the messages of every complete chunk \
                 before it were read)",
                path.display()
            ),
            SchemaError::Corrupt {
                path,
                offset,
                reason,
            } => {
                write!(f, "{}: corrupt at byte {offset}: {reason}", path.display())
            }
            SchemaError::WrongSchema { path, found } => write!(
                f,
                "{}: not a pucker trajectory: its run info names schema {found:?}, expected {:?}",
                path.display(),
                crate::SCHEMA_NAME
            ),
            SchemaError::NoCheckpoint { path } => write!(
                f,
                "{}: cannot resume: the file holds no complete checkpoint",
                path.display()
            ),
        }
    }
}

impl std::error::Error for SchemaError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SchemaError::Io { source, .. } => Some(source),
            SchemaError::Write { source, .. } => Some(source),
            _ => None,
        }
    }
}

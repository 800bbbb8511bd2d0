//! The one error type of the crate.

use std::{io, path::PathBuf};

/// Everything that can go wrong while writing, reading or resuming a trajectory.
///
/// Every variant names the file (or the output it was writing to) and, for reading errors, the
/// byte offset in the file at which the problem starts, so a message alone says where to look.
#[derive(Debug, thiserror::Error)]
pub enum SchemaError {
    /// An operating-system I/O error on `path` (open, read, write, rename, sync).
    #[error("{}: {operation}: {source}", path.display())]
    Io {
        /// The file the operation was on.
        path: PathBuf,
        /// What was being done, e.g. "opening", "renaming to run.mcap".
        operation: String,
        /// The underlying error.
        source: io::Error,
    },
    /// The MCAP writer failed while writing to `target`.
    #[error("{target}: {}", write_failure(source))]
    Write {
        /// The file written to, or a description of the output stream.
        target: String,
        /// The underlying MCAP error.
        source: mcap::McapError,
    },
    /// The writer refused a message or run-info record that would make an invalid file
    /// (wrong number of positions, non-finite value, missing layout …).
    #[error("{target}: refusing to write an invalid trajectory: {reason}")]
    Invalid {
        /// The file written to, or a description of the output stream.
        target: String,
        /// What is wrong, naming the message (by step) and the field.
        reason: String,
    },
    /// The file ends before it is complete: in the middle of a record, or without the MCAP
    /// footer (the writer was killed or has not finished). Every message of the chunks before
    /// `offset` has been read.
    #[error("{}: truncated at byte {offset}: {reason} (the messages of every complete chunk before it were read)", path.display())]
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
    #[error("{}: corrupt at byte {offset}: {reason}", path.display())]
    Corrupt {
        /// The file read.
        path: PathBuf,
        /// Byte offset of the record (for a message inside a chunk: of the chunk) at fault.
        offset: u64,
        /// What is wrong.
        reason: String,
    },
    /// The file is a valid MCAP whose run info names another schema than `pucker.trajectory`.
    #[error("{}: not a pucker trajectory: its run info names schema {found:?}, expected {:?}", path.display(), crate::SCHEMA_NAME)]
    WrongSchema {
        /// The file read.
        path: PathBuf,
        /// The schema name found in its `/run_info` record.
        found: String,
    },
    /// [`resume`](crate::resume) found no complete checkpoint in the file, so there is nothing
    /// to continue from.
    #[error("{}: cannot resume: the file holds no complete checkpoint", path.display())]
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

/// What [`SchemaError::Write`] says: the operating system's reason (for instance "No space left
/// on device") where there is one, else the MCAP library's.
fn write_failure(source: &mcap::McapError) -> String {
    match source {
        mcap::McapError::Io(e) => format!("writing: {e}"),
        other => format!("writing MCAP: {other}"),
    }
}

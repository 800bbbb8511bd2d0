//! Output folders: created, then locked for the whole command, so that two processes never
//! write tables into one folder at the same time (their files would mix under final names).
//!
//! The lock is an exclusive advisory lock ([`File::try_lock`]: `flock` on Unix) on
//! [`LOCK_FILE`] inside the folder, held by the open file until [`OutputLock`] is dropped. The
//! operating system releases it when the process ends, however it ends, so a killed command
//! leaves the (empty) lock file but never a stale lock.

use std::fs::{self, File, OpenOptions, TryLockError};
use std::path::Path;

use crate::error::AnalyzeError;
use crate::table::TableError;

/// Name of the lock file in a locked output folder.
pub const LOCK_FILE: &str = ".pucker-analyze.lock";

/// An output folder locked by this process; the lock is released when this is dropped.
#[derive(Debug)]
pub struct OutputLock {
    _file: File,
}

/// Create `dir` and its parents if needed. Failing to is an unwritable output (exit 3).
pub fn create_output_dir(dir: &Path) -> Result<(), AnalyzeError> {
    fs::create_dir_all(dir).map_err(|source| {
        AnalyzeError::Table(TableError::Io { path: dir.to_path_buf(), action: "create the folder".into(), source })
    })
}

/// Create `dir` if needed and lock it for this process until the returned guard is dropped.
///
/// Errors: the folder or its lock file cannot be created (exit 3); another process holds the
/// lock (exit 2, the message says to wait or to choose another folder).
pub fn lock_output(dir: &Path) -> Result<OutputLock, AnalyzeError> {
    create_output_dir(dir)?;
    let path = dir.join(LOCK_FILE);
    let io = |action: &str, source| AnalyzeError::Table(TableError::Io { path: path.clone(), action: action.into(), source });
    let file = OpenOptions::new().create(true).truncate(false).write(true).open(&path).map_err(|e| io("create", e))?;
    match file.try_lock() {
        Ok(()) => Ok(OutputLock { _file: file }),
        Err(TryLockError::WouldBlock) => Err(AnalyzeError::Usage(format!(
            "{}: another process is writing into this folder (it holds the lock {}); wait for it to finish or \
             choose another output folder",
            dir.display(),
            path.display()
        ))),
        Err(TryLockError::Error(e)) => Err(io("lock", e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_on_a_folder_is_refused_until_the_first_is_dropped() {
        let dir = std::env::temp_dir().join(format!("pucker-lock-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let first = lock_output(&dir).expect("the first lock is granted");
        let err = lock_output(&dir).expect_err("a second lock is refused");
        assert_eq!(err.exit_code(), 2);
        assert!(err.to_string().contains("another process is writing into this folder"), "{err}");
        drop(first);
        assert!(lock_output(&dir).is_ok(), "the lock is free again once dropped");
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn an_unwritable_output_folder_exits_3() {
        // a folder below a regular file cannot be created
        let file = std::env::temp_dir().join(format!("pucker-lock-file-{}", std::process::id()));
        fs::write(&file, b"").expect("temp file");
        let err = lock_output(&file.join("out")).expect_err("cannot create");
        assert_eq!(err.exit_code(), 3, "{err}");
        assert!(err.to_string().contains("out: cannot create the folder"), "{err}");
        let _ = fs::remove_file(&file);
    }
}

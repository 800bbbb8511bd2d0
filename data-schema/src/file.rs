//! Atomic files: write `PATH.partial`, rename to `PATH` when complete.
//!
//! [`PartialFile`] is the workspace's one atomic writer: trajectories (through
//! [`TrajectoryWriter::create_file`]), the simulator's exports and the analysis tables, figures and
//! metadata all go through it.

use std::{
    ffi::OsString,
    fs::File,
    io::{self, BufWriter, Seek, SeekFrom, Write},
    path::{Path, PathBuf},
};

use crate::{RunInfo, SchemaError, TrajectoryWriter, WriterOptions};

/// Buffer between the MCAP writer and the file: large enough that a frame goes out in a few
/// system calls.
const BUFFER_BYTES: usize = 1 << 20;

/// The name a trajectory has while it is being written: `PATH.partial` (the extension is
/// appended, so `run.mcap` → `run.mcap.partial`).
pub fn partial_path(path: &Path) -> PathBuf {
    let mut name = OsString::from(path.as_os_str());
    name.push(".partial");
    PathBuf::from(name)
}

/// A buffered file written under [`partial_path`]`(path)` and renamed to `path` by
/// [`commit`](Self::commit), so that `path` only ever names complete trajectories.
///
/// A run killed while writing leaves `PATH.partial`, whose complete chunks read back and which
/// [`crate::resume`] continues.
#[derive(Debug)]
pub struct PartialFile {
    file: BufWriter<File>,
    partial: PathBuf,
    path: PathBuf,
}

impl PartialFile {
    /// Creates (or truncates) `PATH.partial` for a trajectory that will become `path`.
    pub fn create(path: impl AsRef<Path>) -> Result<PartialFile, SchemaError> {
        let path = path.as_ref().to_path_buf();
        let partial = partial_path(&path);
        PartialFile::create_named(&partial, partial.clone(), path)
    }

    /// Creates (or truncates) the file at `open_at`, which will be known as `partial` (the caller
    /// renames it there) and committed to `path`. Used by [`crate::resume`], which builds the new
    /// partial file beside the old one before replacing it.
    pub(crate) fn create_named(
        open_at: &Path,
        partial: PathBuf,
        path: PathBuf,
    ) -> Result<PartialFile, SchemaError> {
        let file = File::create(open_at).map_err(|source| SchemaError::Io {
            path: open_at.to_path_buf(),
            operation: "creating".to_string(),
            source,
        })?;
        Ok(PartialFile {
            file: BufWriter::with_capacity(BUFFER_BYTES, file),
            partial,
            path,
        })
    }

    /// The name of the file while it is written (`PATH.partial`).
    pub fn partial(&self) -> &Path {
        &self.partial
    }

    /// The name the file gets on [`commit`](Self::commit).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Removes `PATH.partial` after a failed write, leaving `PATH` as it was. A failure to remove
    /// it is not reported: the write has failed already, and the name says it is incomplete.
    pub fn abandon(self) {
        drop(self.file);
        let _ = std::fs::remove_file(&self.partial);
    }

    /// Flushes the buffer, syncs the file to disk, renames `PATH.partial` to `PATH` (replacing
    /// any file there) and syncs the folder, so that the new name survives a crash; returns `PATH`.
    pub fn commit(self) -> Result<PathBuf, SchemaError> {
        let mut batch = CommitBatch::default();
        batch.push(self);
        Ok(batch.commit()?.swap_remove(0))
    }
}

/// Partial files committed together, with the guarantees of [`PartialFile::commit`] for each:
/// every file is flushed and synced, then each is renamed into place in the order pushed, then
/// each folder is synced once. The syncs run concurrently (one scoped thread per file, never a
/// rayon worker): syncs of files on one file system join the same journal commit, so a batch
/// costs about one sync of a file and one of its folder instead of two per file (about 10 ms
/// each on the development machine's disk).
///
/// A crash leaves each name either as it was or complete. Nothing orders the renames across a
/// crash, so a file whose presence vouches for the others (a metadata file listing the tables)
/// is committed after the batch, on its own.
#[derive(Debug, Default)]
pub struct CommitBatch {
    files: Vec<PartialFile>,
}

impl CommitBatch {
    /// Adds a fully written file.
    pub fn push(&mut self, file: PartialFile) {
        self.files.push(file);
    }

    /// Removes every file's `PATH.partial` (after a failure elsewhere), leaving the paths as they
    /// were.
    pub fn abandon(self) {
        for file in self.files {
            file.abandon();
        }
    }

    /// Commits every file; returns their paths in the order pushed. On an error, the files not
    /// yet renamed are removed (their paths are left as they were) and the first error is
    /// returned.
    pub fn commit(self) -> Result<Vec<PathBuf>, SchemaError> {
        let mut synced = Vec::with_capacity(self.files.len());
        let mut failure = None;
        for file in self.files {
            let (partial, path) = (file.partial.clone(), file.path.clone());
            match file.file.into_inner() {
                Ok(inner) => synced.push((inner, partial, path)),
                Err(err) => {
                    let error = SchemaError::Io { path: partial.clone(), operation: "flushing".into(), source: err.into_error() };
                    failure.get_or_insert(error);
                    let _ = std::fs::remove_file(&partial);
                }
            }
        }
        let results: Vec<io::Result<()>> = std::thread::scope(|scope| {
            let syncs: Vec<_> = synced.iter().map(|(file, _, _)| scope.spawn(move || file.sync_all())).collect();
            syncs.into_iter().map(|s| s.join().unwrap_or_else(|_| Err(io::Error::other("the sync thread panicked")))).collect()
        });
        let mut folders: Vec<PathBuf> = Vec::new();
        let mut paths = Vec::with_capacity(synced.len());
        for ((file, partial, path), result) in synced.into_iter().zip(results) {
            drop(file);
            let renamed = match (&failure, result) {
                (None, Ok(())) => std::fs::rename(&partial, &path)
                    .map_err(|source| SchemaError::Io { path: partial.clone(), operation: format!("renaming to {}", path.display()), source }),
                (None, Err(source)) => Err(SchemaError::Io { path: partial.clone(), operation: "syncing".into(), source }),
                (Some(_), _) => Err(SchemaError::Io { path: partial.clone(), operation: "writing".into(), source: io::Error::other("an earlier file failed") }),
            };
            match renamed {
                Ok(()) => {
                    let folder = match path.parent() {
                        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
                        _ => PathBuf::from("."),
                    };
                    if !folders.contains(&folder) {
                        folders.push(folder);
                    }
                    paths.push(path);
                }
                Err(error) => {
                    let _ = std::fs::remove_file(&partial);
                    failure.get_or_insert(error);
                }
            }
        }
        for folder in &folders {
            if let Err(source) = File::open(folder).and_then(|d| d.sync_all()) {
                failure.get_or_insert(SchemaError::Io { path: folder.clone(), operation: "syncing".into(), source });
            }
        }
        match failure {
            Some(error) => Err(error),
            None => Ok(paths),
        }
    }
}

impl Write for PartialFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.file.write(buf)
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.file.write_all(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file.flush()
    }
}

impl Seek for PartialFile {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.file.seek(pos)
    }
}

impl TrajectoryWriter<PartialFile> {
    /// Starts a trajectory that will become `path`, writing it to `PATH.partial` (see
    /// [`PartialFile`]); [`finish_file`](Self::finish_file) renames it into place.
    pub fn create_file(
        path: impl AsRef<Path>,
        run_info: &RunInfo,
        options: &WriterOptions,
    ) -> Result<Self, SchemaError> {
        let file = PartialFile::create(path)?;
        let target = file.partial().display().to_string();
        TrajectoryWriter::create_named(file, run_info, options, target)
    }

    /// [`finish`](TrajectoryWriter::finish), then [`PartialFile::commit`]: after this returns,
    /// `PATH` is a complete trajectory and `PATH.partial` is gone. Returns `PATH`.
    pub fn finish_file(self) -> Result<PathBuf, SchemaError> {
        self.finish()?.commit()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn written(path: &Path, text: &str) -> PartialFile {
        let mut file = PartialFile::create(path).expect("create");
        file.write_all(text.as_bytes()).expect("write");
        file
    }

    #[test]
    fn a_batch_renames_every_file_into_place_in_order() {
        let dir = tempfile::tempdir().expect("tempdir");
        let names = ["a.parquet", "b.parquet", "c.csv"];
        let mut batch = CommitBatch::default();
        for name in names {
            batch.push(written(&dir.path().join(name), name));
        }
        let paths = batch.commit().expect("commits");
        assert_eq!(paths, names.map(|n| dir.path().join(n)));
        for name in names {
            assert_eq!(std::fs::read_to_string(dir.path().join(name)).expect("read"), name);
            assert!(!partial_path(&dir.path().join(name)).exists());
        }
    }

    #[test]
    fn a_failed_rename_is_reported_and_leaves_no_partial_file() {
        // The second target is a non-empty folder, which a file cannot replace.
        let dir = tempfile::tempdir().expect("tempdir");
        let blocked = dir.path().join("b.parquet");
        std::fs::create_dir_all(blocked.join("inside")).expect("mkdir");
        let mut batch = CommitBatch::default();
        for name in ["a.parquet", "b.parquet", "c.csv"] {
            batch.push(written(&dir.path().join(name), name));
        }
        let error = batch.commit().expect_err("b cannot be renamed");
        assert!(error.to_string().contains("b.parquet.partial"), "{error}");
        assert!(dir.path().join("a.parquet").is_file() && blocked.is_dir() && !dir.path().join("c.csv").exists());
        for name in ["a.parquet", "b.parquet", "c.csv"] {
            assert!(!partial_path(&dir.path().join(name)).exists(), "{name}.partial left behind");
        }
    }
}

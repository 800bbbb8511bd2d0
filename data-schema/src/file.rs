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
        let io_error = |operation: &str, source| SchemaError::Io {
            path: self.partial.clone(),
            operation: operation.to_string(),
            source,
        };
        let file = self
            .file
            .into_inner()
            .map_err(|err| io_error("flushing", err.into_error()))?;
        file.sync_all().map_err(|err| io_error("syncing", err))?;
        drop(file);
        std::fs::rename(&self.partial, &self.path)
            .map_err(|err| io_error(&format!("renaming to {}", self.path.display()), err))?;
        let dir = match self.path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        File::open(dir)
            .and_then(|d| d.sync_all())
            .map_err(|source| SchemaError::Io {
                path: dir.to_path_buf(),
                operation: "syncing".to_string(),
                source,
            })?;
        Ok(self.path)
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

//! Our own trajectories: MCAP with the pucker protobuf schema (data-schema/README.md).
//!
//! Model parameters come from the run-info record ([`TrajectoryRead::run_info`]); the potential
//! energy of a frame comes from the thermo sample of the same step, which the simulator writes just
//! before the frame. A truncated file is an error after its complete chunks, except a file named
//! `NAME.partial` (a run still being written, or a killed one): its complete chunks are read, the
//! reader ends there and reports it in [`TrajectoryRead::partial`] (`reduce` says so on stderr and in
//! the run's metadata).

use std::path::{Path, PathBuf};

use pucker_schema::{Record, RunInfo, SchemaError, TrajectoryReader};

use super::{Capabilities, ErrorKind, FormatError, FormatMetadata, Frame, OpenOptions, Position, TrajectoryRead};

/// Static description of the format.
pub static METADATA: FormatMetadata = FormatMetadata {
    name: "mcap",
    description: "pucker trajectory: MCAP with protobuf messages (pucker-simulate)",
    extensions: &["mcap"],
    spec_url: "https://mcap.dev/spec (messages: data-schema/README.md)",
    capabilities: Capabilities { energy: true, time: true, box_per_frame: true },
    feature: None,
    available: true,
};

/// Streaming reader of a pucker MCAP trajectory.
pub struct McapReader {
    path: PathBuf,
    reader: TrajectoryReader,
    index: u64,
    last_energy: Option<(u64, f64)>,
    scratch: Vec<f64>,
    /// The file is `NAME.partial`: a truncation ends it instead of failing.
    is_partial: bool,
    /// Why a partial file ended, once it has.
    stopped: Option<String>,
}

fn error(path: &Path, e: SchemaError) -> FormatError {
    let (position, kind) = match e {
        SchemaError::Truncated { offset, reason, .. } => (Position::Byte(offset), ErrorKind::Truncated(reason)),
        SchemaError::Corrupt { offset, reason, .. } => (Position::Byte(offset), ErrorKind::Invalid(reason)),
        SchemaError::Io { source, .. } => (Position::None, ErrorKind::Io(source)),
        other => (Position::None, ErrorKind::Invalid(other.to_string())),
    };
    FormatError::new(path, position, kind)
}

impl McapReader {
    /// Open `path` and read its run info.
    pub fn open(path: &Path, _options: &OpenOptions) -> Result<McapReader, FormatError> {
        let file = std::fs::File::open(path).map_err(|e| FormatError::new(path, Position::None, ErrorKind::Io(e)))?;
        super::seekable_size(path, &file, "MCAP")?;
        let reader = TrajectoryReader::open(path).map_err(|e| error(path, e))?;
        let is_partial = path.extension().is_some_and(|e| e == "partial");
        Ok(McapReader { path: path.to_path_buf(), reader, index: 0, last_energy: None, scratch: Vec::new(), is_partial, stopped: None })
    }
}

impl TrajectoryRead for McapReader {
    fn read_next(&mut self, frame: &mut Frame) -> Result<bool, FormatError> {
        for record in &mut self.reader {
            let record = match record {
                Err(e) if self.is_partial && e.is_truncation() => {
                    self.stopped = Some(format!("a partial run: {} frames read from its complete chunks, then {e}", self.index));
                    return Ok(false);
                }
                other => other.map_err(|e| error(&self.path, e))?,
            };
            match record {
                Record::Thermo(t) => self.last_energy = Some((t.step, t.potential_energy)),
                Record::Frame(f) => {
                    f.positions().copy_to_f64(&mut self.scratch);
                    frame.index = self.index;
                    frame.step = f.step;
                    frame.time = Some(f.time);
                    frame.lx = f.lx;
                    frame.ly = f.ly;
                    frame.lz = None;
                    frame.positions.clear();
                    frame.positions.extend(self.scratch.chunks_exact(3).map(|c| [c[0], c[1], c[2]]));
                    frame.potential_energy = self.last_energy.filter(|(s, _)| *s == f.step).map(|(_, e)| e);
                    frame.single_precision = matches!(f.positions(), pucker_schema::Positions::F32(_));
                    self.index += 1;
                    return Ok(true);
                }
                Record::RunInfo(_) | Record::Checkpoint(_) => {}
            }
        }
        Ok(false)
    }

    fn metadata(&self) -> &'static FormatMetadata {
        &METADATA
    }

    fn path(&self) -> &Path {
        &self.path
    }

    fn frame_count(&self) -> Option<u64> {
        None
    }

    fn run_info(&self) -> Option<&RunInfo> {
        Some(self.reader.run_info())
    }

    fn partial(&self) -> Option<&str> {
        self.stopped.as_deref()
    }
}

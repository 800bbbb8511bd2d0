//! [`TrajectoryWriter`]: one run into one MCAP file.

use std::{
    collections::BTreeMap,
    io::{Seek, Write},
};

use prost::Message;

use crate::{
    Checkpoint, FILE_DESCRIPTOR_SET, Frame, Layout, PositionPrecision, RunInfo, SCHEMA_NAME,
    SCHEMA_VERSION, SchemaError, Thermo, Topic,
};

/// MCAP header `library` field of every file we write. It carries no crate version, so that
/// the bytes of a file depend only on the schema version and the messages.
pub(crate) const LIBRARY: &str = "pucker-schema (pucker.trajectory/1)";

/// MCAP message encoding and schema encoding of every channel.
pub(crate) const ENCODING: &str = "protobuf";

/// Compression of the MCAP chunks.
///
/// Measured once (`examples/compression.rs`, numbers in the crate README): on noisy thermal
/// frames of f32 positions zstd saves about 8 % of the size and costs about a fifth of the
/// write speed and half the read speed (still hundreds of MB/s); zstd is the default, `None`
/// is the fastest.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Compression {
    /// zstd at its default level (3), single-threaded so that the bytes do not depend on the
    /// machine's core count.
    #[default]
    Zstd,
    /// Uncompressed chunks.
    None,
}

impl Compression {
    /// The choice whose MCAP chunk `compression` string is `name`.
    pub(crate) fn from_mcap_name(name: &str) -> Option<Compression> {
        match name {
            "zstd" => Some(Compression::Zstd),
            "" => Some(Compression::None),
            _ => None,
        }
    }
}

/// Options of a [`TrajectoryWriter`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WriterOptions {
    /// Chunk compression (default zstd).
    pub compression: Compression,
}

/// The MCAP header fields (profile, library).
pub(crate) struct HeaderFields {
    pub(crate) profile: String,
    pub(crate) library: String,
}

impl Default for HeaderFields {
    fn default() -> Self {
        HeaderFields {
            profile: String::new(),
            library: LIBRARY.to_string(),
        }
    }
}

/// Writes one run as a pucker trajectory: MCAP with the four channels of [`Topic`].
///
/// Layout of the file it writes:
/// - the MCAP header, then a first chunk holding the four schema records (each the
///   FileDescriptorSet of the proto file), the four channel records and the [`RunInfo`]
///   message — so even a run killed a moment after [`create`](Self::create) leaves a file
///   whose run info reads back;
/// - then frames, thermo samples and checkpoints in call order; a chunk ends exactly after each
///   checkpoint, at each [`flush`](Self::flush) and at [`finish`](Self::finish), never at a
///   size threshold (MCAP `chunk_size` is `None`);
/// - every message's MCAP `log_time` = `publish_time` = its step, and `sequence` = its index
///   on its channel (0, 1, 2 …; wrapping at 2³²);
/// - [`finish`](Self::finish) writes the MCAP summary (schemas, channels, statistics, chunk
///   indexes) and footer.
///
/// No wall-clock time is written anywhere, compression is single-threaded, and every map is
/// ordered, so the same calls produce the same bytes on every machine.
///
/// Dropping a writer without calling [`finish`](Self::finish) still lets the MCAP library
/// write the summary (its `Drop` ignores errors); call `finish` to see them.
pub struct TrajectoryWriter<W: Write + Seek> {
    mcap: mcap::Writer<W>,
    /// Names the output in error messages.
    target: String,
    channel_ids: [u16; 4],
    sequences: [u32; 4],
    /// `3 N`, the number of values of a positions or velocities array.
    n_values: usize,
    precision: PositionPrecision,
    /// Reused encoding buffer.
    buffer: Vec<u8>,
}

impl<W: Write + Seek> TrajectoryWriter<W> {
    /// Starts a trajectory on `writer` with the default options (zstd): writes the MCAP header,
    /// the schemas, the channels and `run_info`, and closes that first chunk.
    ///
    /// The writer sets `schema_name` and `schema_version` of the stored run info to
    /// [`SCHEMA_NAME`] and [`SCHEMA_VERSION`] whatever the caller put there. It refuses a run
    /// info with `n_side` = 0, an unspecified or unknown `layout` or `position_precision`, or an
    /// empty `topology_rule` (use [`crate::TOPOLOGY_RULE`]).
    pub fn create(writer: W, run_info: &RunInfo) -> Result<Self, SchemaError> {
        Self::with_options(writer, run_info, &WriterOptions::default())
    }

    /// [`create`](Self::create) with explicit options.
    pub fn with_options(
        writer: W,
        run_info: &RunInfo,
        options: &WriterOptions,
    ) -> Result<Self, SchemaError> {
        Self::create_named(
            writer,
            run_info,
            options,
            "trajectory output stream".to_string(),
        )
    }

    /// [`with_options`](Self::with_options), naming the output `target` in error messages.
    pub(crate) fn create_named(
        writer: W,
        run_info: &RunInfo,
        options: &WriterOptions,
        target: String,
    ) -> Result<Self, SchemaError> {
        let mut info = run_info.clone();
        info.schema_name = SCHEMA_NAME.to_string();
        info.schema_version = SCHEMA_VERSION;
        let n_values = check_run_info(&info).map_err(|reason| SchemaError::Invalid {
            target: target.clone(),
            reason,
        })?;
        let encoded = info.encode_to_vec();
        Self::start(
            writer,
            &info,
            n_values,
            &encoded,
            options,
            &HeaderFields::default(),
            target,
        )
    }

    /// Writes header, schemas, channels and the already encoded run info `encoded` (of the
    /// validated `info`, `3 N` = `n_values`), then closes the first chunk. Shared by
    /// [`create`](Self::create) and [`crate::resume`], which replays the original bytes.
    pub(crate) fn start(
        writer: W,
        info: &RunInfo,
        n_values: usize,
        encoded: &[u8],
        options: &WriterOptions,
        header: &HeaderFields,
        target: String,
    ) -> Result<Self, SchemaError> {
        let mcap_error = |source| SchemaError::Write {
            target: target.clone(),
            source,
        };
        let compression = match options.compression {
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::None => None,
        };
        let mut mcap = mcap::WriteOptions::new()
            .compression(compression)
            // No automatic chunk boundaries: only checkpoints, flush() and finish() end a chunk.
            .chunk_size(None)
            // Single-threaded zstd: the compressed bytes must not depend on the core count.
            .compression_threads(0)
            .profile(header.profile.clone())
            .library(header.library.clone())
            .create(writer)
            .map_err(mcap_error)?;
        let mut channel_ids = [0u16; 4];
        for topic in Topic::ALL {
            let schema_id = mcap
                .add_schema(topic.message_name(), ENCODING, FILE_DESCRIPTOR_SET)
                .map_err(mcap_error)?;
            channel_ids[topic.index()] = mcap
                .add_channel(schema_id, topic.name(), ENCODING, &BTreeMap::new())
                .map_err(mcap_error)?;
        }
        let precision = PositionPrecision::try_from(info.position_precision).map_err(|_| {
            SchemaError::Invalid {
                target: target.clone(),
                reason: format!("unknown position_precision {}", info.position_precision),
            }
        })?;
        let mut writer = TrajectoryWriter {
            mcap,
            target,
            channel_ids,
            sequences: [0; 4],
            n_values,
            precision,
            buffer: Vec::new(),
        };
        writer.write_raw(Topic::RunInfo, 0, encoded)?;
        writer.flush()?;
        Ok(writer)
    }

    /// Appends a frame (log_time = `frame.step`).
    ///
    /// Refused: positions in the width that `RunInfo::position_precision` does not name, a
    /// count other than `3 N`, a non-finite position, time or box length, or a box length ≤ 0.
    pub fn write_frame(&mut self, frame: &Frame) -> Result<(), SchemaError> {
        check_frame(frame, self.n_values, self.precision).map_err(|reason| self.invalid(reason))?;
        self.write_message(Topic::Frame, frame.step, frame)
    }

    /// Appends a thermo sample (log_time = `thermo.step`). Refused if any value is not finite.
    pub fn write_thermo(&mut self, thermo: &Thermo) -> Result<(), SchemaError> {
        check_thermo(thermo).map_err(|reason| self.invalid(reason))?;
        self.write_message(Topic::Thermo, thermo.step, thermo)
    }

    /// Appends a checkpoint (log_time = `checkpoint.step`) and ends the current chunk, so that a
    /// process killed after this call loses nothing written before it.
    ///
    /// Refused: positions or velocities whose count is not `3 N`, or any non-finite value.
    pub fn write_checkpoint(&mut self, checkpoint: &Checkpoint) -> Result<(), SchemaError> {
        check_checkpoint(checkpoint, self.n_values).map_err(|reason| self.invalid(reason))?;
        self.write_message(Topic::Checkpoint, checkpoint.step, checkpoint)?;
        self.flush()
    }

    /// Ends the current chunk (if one is open) and flushes it to the underlying writer. A
    /// simulator that calls this must do so at steps that do not depend on anything but the run
    /// (for instance every `n` frames), or a resumed run will not reproduce the file's bytes.
    pub fn flush(&mut self) -> Result<(), SchemaError> {
        self.mcap.flush().map_err(|source| SchemaError::Write {
            target: self.target.clone(),
            source,
        })
    }

    /// Ends the last chunk, writes the MCAP summary and footer, and returns the underlying
    /// writer. See [`TrajectoryWriter::finish_file`] for files.
    pub fn finish(self) -> Result<W, SchemaError> {
        let mut mcap = self.mcap;
        mcap.finish().map_err(|source| SchemaError::Write {
            target: self.target,
            source,
        })?;
        Ok(mcap.into_inner())
    }

    /// Encodes `message` and writes it on `topic` at `step`.
    fn write_message(
        &mut self,
        topic: Topic,
        step: u64,
        message: &impl Message,
    ) -> Result<(), SchemaError> {
        let mut buffer = std::mem::take(&mut self.buffer);
        buffer.clear();
        message
            .encode(&mut buffer)
            .map_err(|err| self.invalid(err.to_string()))?;
        let result = self.write_raw(topic, step, &buffer);
        self.buffer = buffer;
        result.map(|_| ())
    }

    /// Writes already encoded `data` on `topic` with log_time = publish_time = `step`; returns the
    /// sequence number given to it.
    pub(crate) fn write_raw(
        &mut self,
        topic: Topic,
        step: u64,
        data: &[u8],
    ) -> Result<u32, SchemaError> {
        let sequence = self.sequences[topic.index()];
        let header = mcap::records::MessageHeader {
            channel_id: self.channel_ids[topic.index()],
            sequence,
            log_time: step,
            publish_time: step,
        };
        self.mcap
            .write_to_known_channel(&header, data)
            .map_err(|source| SchemaError::Write {
                target: self.target.clone(),
                source,
            })?;
        self.sequences[topic.index()] = sequence.wrapping_add(1);
        Ok(sequence)
    }

    fn invalid(&self, reason: String) -> SchemaError {
        SchemaError::Invalid {
            target: self.target.clone(),
            reason,
        }
    }
}

/// Checks the fields a reader and the writer rely on; returns `3 N`.
pub(crate) fn check_run_info(info: &RunInfo) -> Result<usize, String> {
    if info.n_side == 0 {
        return Err("run info: n_side is 0".to_string());
    }
    match Layout::try_from(info.layout) {
        Ok(Layout::Unspecified) => return Err("run info: layout is unspecified".to_string()),
        Ok(_) => {}
        Err(_) => return Err(format!("run info: unknown layout {}", info.layout)),
    }
    if PositionPrecision::try_from(info.position_precision).is_err() {
        return Err(format!(
            "run info: unknown position_precision {}",
            info.position_precision
        ));
    }
    if info.topology_rule.is_empty() {
        return Err("run info: topology_rule is empty".to_string());
    }
    let n_side = info.n_side as usize;
    n_side
        .checked_mul(n_side)
        .and_then(|n| n.checked_mul(3))
        .ok_or_else(|| format!("run info: n_side {} is too large", info.n_side))
}

/// Index and value of the first non-finite entry of `values`.
fn first_non_finite<T: Copy + Into<f64>>(values: &[T]) -> Option<(usize, f64)> {
    values
        .iter()
        .map(|&v| v.into())
        .enumerate()
        .find(|(_, v)| !v.is_finite())
}

/// Checks that named scalars are finite.
fn check_finite(what: &str, step: u64, fields: &[(&str, f64)]) -> Result<(), String> {
    match fields.iter().find(|(_, v)| !v.is_finite()) {
        Some((name, v)) => Err(format!("{what} at step {step}: {name} is {v}")),
        None => Ok(()),
    }
}

/// Checks a flat triple array of `n_values` finite values.
fn check_triples<T: Copy + Into<f64>>(
    what: &str,
    step: u64,
    name: &str,
    values: &[T],
    n_values: usize,
) -> Result<(), String> {
    if values.len() != n_values {
        return Err(format!(
            "{what} at step {step}: {name} has {} values, expected 3 N = {n_values}",
            values.len()
        ));
    }
    match first_non_finite(values) {
        Some((index, v)) => Err(format!(
            "{what} at step {step}: {name}[{index}] (node {}) is {v}",
            index / 3
        )),
        None => Ok(()),
    }
}

/// The frame rules of [`TrajectoryWriter::write_frame`], also applied by the reader.
pub(crate) fn check_frame(
    frame: &Frame,
    n_values: usize,
    precision: PositionPrecision,
) -> Result<(), String> {
    let step = frame.step;
    check_finite(
        "frame",
        step,
        &[("time", frame.time), ("lx", frame.lx), ("ly", frame.ly)],
    )?;
    if frame.lx <= 0.0 || frame.ly <= 0.0 {
        return Err(format!(
            "frame at step {step}: box {} x {} is not positive",
            frame.lx, frame.ly
        ));
    }
    match precision {
        PositionPrecision::F32 => {
            if !frame.positions_f64.is_empty() {
                return Err(format!(
                    "frame at step {step}: positions_f64 is filled but the run stores f32"
                ));
            }
            check_triples(
                "frame",
                step,
                "positions_f32",
                &frame.positions_f32,
                n_values,
            )
        }
        PositionPrecision::F64 => {
            if !frame.positions_f32.is_empty() {
                return Err(format!(
                    "frame at step {step}: positions_f32 is filled but the run stores f64"
                ));
            }
            check_triples(
                "frame",
                step,
                "positions_f64",
                &frame.positions_f64,
                n_values,
            )
        }
    }
}

/// The thermo rules of [`TrajectoryWriter::write_thermo`].
pub(crate) fn check_thermo(thermo: &Thermo) -> Result<(), String> {
    check_finite(
        "thermo",
        thermo.step,
        &[
            ("time", thermo.time),
            ("potential_energy", thermo.potential_energy),
            ("kinetic_energy", thermo.kinetic_energy),
            ("kinetic_temperature", thermo.kinetic_temperature),
            ("pressure_xx", thermo.pressure_xx),
            ("pressure_yy", thermo.pressure_yy),
            ("pressure_xy", thermo.pressure_xy),
            ("area", thermo.area),
            ("conserved", thermo.conserved),
        ],
    )
}

/// The checkpoint rules of [`TrajectoryWriter::write_checkpoint`], also applied by the reader.
pub(crate) fn check_checkpoint(checkpoint: &Checkpoint, n_values: usize) -> Result<(), String> {
    let step = checkpoint.step;
    check_finite(
        "checkpoint",
        step,
        &[
            ("time", checkpoint.time),
            ("lx", checkpoint.lx),
            ("ly", checkpoint.ly),
        ],
    )?;
    check_triples(
        "checkpoint",
        step,
        "positions",
        &checkpoint.positions,
        n_values,
    )?;
    check_triples(
        "checkpoint",
        step,
        "velocities",
        &checkpoint.velocities,
        n_values,
    )?;
    match first_non_finite(&checkpoint.integrator_state) {
        Some((index, v)) => Err(format!(
            "checkpoint at step {step}: integrator_state[{index}] is {v}"
        )),
        None => Ok(()),
    }
}

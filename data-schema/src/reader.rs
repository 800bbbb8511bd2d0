//! [`TrajectoryReader`]: streaming, linear reading of a trajectory, one chunk in memory.

use std::{
    collections::{BTreeMap, VecDeque},
    fs::File,
    io::{BufReader, Read},
    path::{Path, PathBuf},
};

use mcap::records::{self as mcap_records, op};
use prost::Message;

use crate::{
    Checkpoint, Frame, PositionPrecision, RunInfo, SCHEMA_NAME, SchemaError, Thermo, Topic,
    writer::{ENCODING, check_checkpoint, check_frame, check_run_info},
};

/// Decompressed bytes per compressed byte up to which a zstd chunk is decompressed in one call
/// into a buffer sized by its header (trajectories compress 1–3×); a chunk claiming more is
/// decoded as a stream, its buffer growing with the bytes actually produced.
const PLAUSIBLE_RATIO: usize = 16;

/// MCAP records start with an opcode (1 byte) and a little-endian u64 length.
const RECORD_PREFIX: u64 = 9;

/// One message of a trajectory, in file order.
#[derive(Clone, Debug, PartialEq)]
pub enum Record {
    /// The run info (always the first record).
    RunInfo(RunInfo),
    /// A frame.
    Frame(Frame),
    /// A thermo sample.
    Thermo(Thermo),
    /// A checkpoint.
    Checkpoint(Checkpoint),
}

/// A message as stored: its channel (`None` for a channel this version does not know), MCAP
/// header fields and encoded bytes.
#[derive(Clone, Debug)]
pub(crate) struct RawMessage {
    pub(crate) topic: Option<Topic>,
    pub(crate) sequence: u32,
    pub(crate) log_time: u64,
    pub(crate) publish_time: u64,
    pub(crate) data: Vec<u8>,
}

/// The messages of one top-level MCAP record: a whole chunk, or one message outside chunks.
#[derive(Debug)]
pub(crate) struct Unit {
    /// Byte offset of the record in the file.
    pub(crate) offset: u64,
    /// The chunk's compression string, `None` for a message outside chunks.
    pub(crate) compression: Option<String>,
    pub(crate) messages: Vec<RawMessage>,
}

/// Where [`Source`] is in the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    /// The magic has been read; the header record is next.
    Header,
    /// In the data or summary section.
    Records,
    /// Footer and end magic read.
    Done,
}

/// Linear reader of the top-level MCAP records of a file, yielding [`Unit`]s. It holds one
/// record (for a chunk: its compressed and its decompressed bytes) in memory, checks every
/// length against the file size before allocating, sizes a decompression buffer by the chunk
/// header's claim only up to [`PLAUSIBLE_RATIO`] times the compressed bytes, and checks chunk
/// CRCs before parsing any record inside.
pub(crate) struct Source {
    path: PathBuf,
    file: BufReader<File>,
    file_len: u64,
    /// Byte offset of the next top-level record.
    offset: u64,
    state: State,
    header: Option<mcap_records::Header>,
    /// Schema id → (name, encoding).
    schemas: BTreeMap<u16, (String, String)>,
    /// Channel id → known topic, or `None` for a channel to skip.
    channels: BTreeMap<u16, Option<Topic>>,
    /// Reused buffer of the current top-level record's body.
    body: Vec<u8>,
    /// Reused buffer of the current chunk's decompressed records.
    chunk: Vec<u8>,
    decompressor: Option<zstd::bulk::Decompressor<'static>>,
}

impl Source {
    /// Opens `path` and checks the MCAP magic.
    pub(crate) fn open(path: &Path) -> Result<Source, SchemaError> {
        let io_error = |operation: &str, source| SchemaError::Io {
            path: path.to_path_buf(),
            operation: operation.to_string(),
            source,
        };
        let file = File::open(path).map_err(|err| io_error("opening", err))?;
        let file_len = file
            .metadata()
            .map_err(|err| io_error("reading metadata", err))?
            .len();
        let mut source = Source {
            path: path.to_path_buf(),
            file: BufReader::with_capacity(1 << 20, file),
            file_len,
            offset: 0,
            state: State::Header,
            header: None,
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            body: Vec::new(),
            chunk: Vec::new(),
            decompressor: None,
        };
        if file_len == 0 {
            return Err(source.truncated(0, "the file is empty".to_string()));
        }
        let magic_len = mcap::MAGIC.len() as u64;
        if file_len < magic_len {
            return Err(source.truncated(0, "the file ends inside the MCAP magic".to_string()));
        }
        let mut magic = [0u8; 8];
        source.read_exact(&mut magic)?;
        if magic[..] != *mcap::MAGIC {
            return Err(source.corrupt(0, "not an MCAP file (bad magic)".to_string()));
        }
        source.offset = magic_len;
        Ok(source)
    }

    /// The file being read.
    pub(crate) fn path(&self) -> &Path {
        &self.path
    }

    /// Byte offset of the next top-level record.
    pub(crate) fn offset(&self) -> u64 {
        self.offset
    }

    /// The MCAP header record, once read.
    pub(crate) fn header(&self) -> Option<&mcap_records::Header> {
        self.header.as_ref()
    }

    /// The next chunk or loose message; `Ok(None)` once the footer and end magic have been read.
    pub(crate) fn next_unit(&mut self) -> Result<Option<Unit>, SchemaError> {
        loop {
            if self.state == State::Done {
                return Ok(None);
            }
            let start = self.offset;
            let remaining = self.file_len - start;
            if remaining == 0 {
                return Err(self.truncated(
                    start,
                    "the file ends without the MCAP footer (the writer did not finish)".to_string(),
                ));
            }
            if remaining < RECORD_PREFIX {
                return Err(
                    self.truncated(start, "the file ends inside a record header".to_string())
                );
            }
            let mut prefix = [0u8; RECORD_PREFIX as usize];
            self.read_exact(&mut prefix)?;
            let opcode = prefix[0];
            let mut len_bytes = [0u8; 8];
            len_bytes.copy_from_slice(&prefix[1..]);
            let len = u64::from_le_bytes(len_bytes);
            if opcode == op::CHUNK && len == u64::MAX {
                // mcap's writer puts this placeholder length until the chunk is complete.
                return Err(self.truncated(
                    start,
                    "an unfinished chunk (the writer stopped while writing it)".to_string(),
                ));
            }
            if len > remaining - RECORD_PREFIX {
                return Err(self.truncated(
                    start,
                    format!(
                        "record (opcode {opcode:#04x}) of {len} bytes, only {} left in the file",
                        remaining - RECORD_PREFIX
                    ),
                ));
            }
            let mut body = std::mem::take(&mut self.body);
            body.clear();
            let read = (&mut self.file).take(len).read_to_end(&mut body);
            self.offset = start + RECORD_PREFIX + len;
            let result = match read {
                Ok(_) if body.len() as u64 == len => self.handle_record(start, opcode, &body),
                Ok(_) => Err(self.truncated(start, "the file shrank while being read".to_string())),
                Err(source) => Err(SchemaError::Io {
                    path: self.path.clone(),
                    operation: format!("reading the record at byte {start}"),
                    source,
                }),
            };
            self.body = body;
            if let Some(unit) = result? {
                return Ok(Some(unit));
            }
        }
    }

    /// Handles one top-level record of `body`, returning a unit if it holds messages.
    fn handle_record(
        &mut self,
        start: u64,
        opcode: u8,
        body: &[u8],
    ) -> Result<Option<Unit>, SchemaError> {
        if self.state == State::Header {
            if opcode != op::HEADER {
                return Err(self.corrupt(
                    start,
                    format!("the first record has opcode {opcode:#04x}, expected the MCAP header"),
                ));
            }
            self.state = State::Records;
        }
        // The footer is the one record that is parsed only for its position: the end magic must
        // follow it.
        if opcode == op::FOOTER {
            let magic_len = mcap::MAGIC.len() as u64;
            let remaining = self.file_len - self.offset;
            if remaining < magic_len {
                return Err(self.truncated(
                    self.offset,
                    "the file ends inside the end magic".to_string(),
                ));
            }
            let mut magic = [0u8; 8];
            self.read_exact(&mut magic)?;
            if magic[..] != *mcap::MAGIC {
                return Err(self.corrupt(self.offset, "bad MCAP end magic".to_string()));
            }
            if remaining > magic_len {
                return Err(self.corrupt(
                    self.offset + magic_len,
                    format!("{} bytes after the MCAP end magic", remaining - magic_len),
                ));
            }
            self.offset += magic_len;
            self.state = State::Done;
            return Ok(None);
        }
        let record = parse_record(opcode, body)
            .map_err(|err| self.corrupt(start, format!("record with opcode {opcode:#04x}: {err}")))?;
        let Some(record) = record else {
            return Ok(None);
        };
        match record {
            mcap_records::Record::Header(header) => {
                if self.header.is_some() {
                    return Err(self.corrupt(start, "a second MCAP header".to_string()));
                }
                self.header = Some(header);
                Ok(None)
            }
            mcap_records::Record::Chunk { header, data } => {
                let messages = self.read_chunk(start, &header, &data)?;
                Ok(Some(Unit {
                    offset: start,
                    compression: Some(header.compression),
                    messages,
                }))
            }
            other => {
                let mut messages = Vec::new();
                register(&mut self.schemas, &mut self.channels, other, &mut messages)
                    .map_err(|reason| self.corrupt(start, reason))?;
                Ok((!messages.is_empty()).then_some(Unit {
                    offset: start,
                    compression: None,
                    messages,
                }))
            }
        }
    }

    /// Decompresses the chunk at `start`, checks its CRC, and returns its messages (registering
    /// the schemas and channels it holds).
    fn read_chunk(
        &mut self,
        start: u64,
        header: &mcap_records::ChunkHeader,
        data: &[u8],
    ) -> Result<Vec<RawMessage>, SchemaError> {
        let Ok(uncompressed_size) = usize::try_from(header.uncompressed_size) else {
            return Err(self.corrupt(start, "chunk larger than the address space".to_string()));
        };
        let mut chunk = std::mem::take(&mut self.chunk);
        let result = self.read_chunk_into(start, header, data, uncompressed_size, &mut chunk);
        self.chunk = chunk;
        result
    }

    /// [`read_chunk`](Self::read_chunk) with the decompression buffer `chunk` taken out.
    fn read_chunk_into(
        &mut self,
        start: u64,
        header: &mcap_records::ChunkHeader,
        data: &[u8],
        uncompressed_size: usize,
        chunk: &mut Vec<u8>,
    ) -> Result<Vec<RawMessage>, SchemaError> {
        self.decompress(start, header, data, uncompressed_size, chunk)?;
        let records: &[u8] = if header.compression.is_empty() {
            data
        } else {
            chunk
        };
        if records.len() != uncompressed_size {
            return Err(self.corrupt(
                start,
                format!(
                    "chunk holds {} bytes of records, its header says {uncompressed_size}",
                    records.len()
                ),
            ));
        }
        // A CRC of 0 means "not computed" (MCAP spec).
        let crc = crc32fast::hash(records);
        if header.uncompressed_crc != 0 && crc != header.uncompressed_crc {
            return Err(self.corrupt(
                start,
                format!(
                    "chunk CRC mismatch (stored {:08x}, computed {crc:08x})",
                    header.uncompressed_crc
                ),
            ));
        }
        let mut messages = Vec::new();
        parse_chunk_records(
            records,
            &mut self.schemas,
            &mut self.channels,
            &mut messages,
        )
        .map_err(|reason| self.corrupt(start, format!("inside the chunk: {reason}")))?;
        Ok(messages)
    }

    /// Decompresses `data` into `out` (zstd), or leaves `out` alone for an uncompressed chunk.
    fn decompress(
        &mut self,
        start: u64,
        header: &mcap_records::ChunkHeader,
        data: &[u8],
        uncompressed_size: usize,
        out: &mut Vec<u8>,
    ) -> Result<(), SchemaError> {
        match header.compression.as_str() {
            "" => Ok(()),
            "zstd" => {
                out.clear();
                // The header's claim sizes the buffer only as far as the compressed bytes make
                // it plausible; beyond that, a stream decodes into a buffer that grows with the
                // bytes it actually produces.
                let plausible = data
                    .len()
                    .saturating_mul(PLAUSIBLE_RATIO)
                    .saturating_add(1 << 16)
                    .min(uncompressed_size);
                out.try_reserve_exact(plausible).map_err(|err| {
                    self.corrupt(start, format!("chunk of {plausible} bytes: {err}"))
                })?;
                let mut decompressor = match self.decompressor.take() {
                    Some(decompressor) => decompressor,
                    None => zstd::bulk::Decompressor::new().map_err(|source| SchemaError::Io {
                        path: self.path.clone(),
                        operation: "creating a zstd decompressor".to_string(),
                        source,
                    })?,
                };
                let result = decompressor.decompress_to_buffer(data, out);
                self.decompressor = Some(decompressor);
                let corrupt = |err: std::io::Error| {
                    self.corrupt(start, format!("zstd chunk does not decompress: {err}"))
                };
                match result {
                    Ok(_) => Ok(()),
                    Err(_) if plausible < uncompressed_size => {
                        out.clear();
                        let decoder =
                            zstd::stream::read::Decoder::with_buffer(data).map_err(corrupt)?;
                        // One byte past the claim tells that the chunk holds more than it says.
                        decoder
                            .take(uncompressed_size as u64 + 1)
                            .read_to_end(out)
                            .map(|_| ())
                            .map_err(corrupt)
                    }
                    Err(err) => Err(corrupt(err)),
                }
            }
            other => Err(self.corrupt(
                start,
                format!("chunk compression {other:?} is not supported (zstd and none are)"),
            )),
        }
    }

    fn read_exact(&mut self, buf: &mut [u8]) -> Result<(), SchemaError> {
        self.file.read_exact(buf).map_err(|source| SchemaError::Io {
            path: self.path.clone(),
            operation: format!("reading at byte {}", self.offset),
            source,
        })
    }

    pub(crate) fn corrupt(&self, offset: u64, reason: String) -> SchemaError {
        SchemaError::Corrupt {
            path: self.path.clone(),
            offset,
            reason,
        }
    }

    fn truncated(&self, offset: u64, reason: String) -> SchemaError {
        SchemaError::Truncated {
            path: self.path.clone(),
            offset,
            reason,
        }
    }
}

/// A field of a record, for [`check_strings`].
enum Field {
    /// Fixed-size bytes.
    Bytes(usize),
    /// A string: u32 length, then the bytes.
    Str,
    /// A string map: u32 length in bytes, then key and value strings.
    Map,
}

/// Parses the record `opcode` with `body` if it is one that this reader uses (header, schema,
/// channel, message, chunk); `None` for the others (indexes, statistics, attachments, …),
/// which a linear reader does not need.
///
/// The string lengths of the record are checked against `body` first: the mcap crate reserves a
/// string's announced length before reading it, so an unchecked length (up to 4 GiB) would size
/// an allocation by a number in the file.
fn parse_record(opcode: u8, body: &[u8]) -> Result<Option<mcap_records::Record<'_>>, String> {
    use Field::{Bytes, Map, Str};
    let fields: &[Field] = match opcode {
        op::HEADER => &[Str, Str],
        op::SCHEMA => &[Bytes(2), Str, Str],
        op::CHANNEL => &[Bytes(4), Str, Str, Map],
        op::MESSAGE => &[],
        // start and end time, uncompressed size (u64 each), uncompressed CRC (u32)
        op::CHUNK => &[Bytes(28), Str],
        _ => return Ok(None),
    };
    check_strings(fields, body)?;
    mcap::parse_record(opcode, body).map(Some).map_err(|err| err.to_string())
}

/// Checks that every string of a record laid out as `fields` fits in `body`. A body too short
/// for a field passes: the parser then reports it without allocating.
fn check_strings(fields: &[Field], body: &[u8]) -> Result<(), String> {
    let mut at = 0usize;
    let length = |at: usize| {
        body.get(at..at + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    let string = |at: &mut usize| -> Result<bool, String> {
        let Some(len) = length(*at) else { return Ok(false) };
        *at += 4;
        if len > body.len() - *at {
            return Err(format!(
                "a string of {len} bytes at byte {at} of a {}-byte record",
                body.len()
            ));
        }
        *at += len;
        Ok(true)
    };
    for field in fields {
        match field {
            Field::Bytes(n) => at += n,
            Field::Str => {
                if !string(&mut at)? {
                    return Ok(());
                }
            }
            Field::Map => {
                let Some(len) = length(at) else { return Ok(()) };
                let end = (at + 4).saturating_add(len).min(body.len());
                at += 4;
                while at < end {
                    if !(string(&mut at)? && string(&mut at)?) {
                        return Ok(());
                    }
                }
            }
        }
    }
    Ok(())
}

/// Parses the records of a decompressed chunk.
fn parse_chunk_records(
    mut records: &[u8],
    schemas: &mut BTreeMap<u16, (String, String)>,
    channels: &mut BTreeMap<u16, Option<Topic>>,
    messages: &mut Vec<RawMessage>,
) -> Result<(), String> {
    let total = records.len();
    while !records.is_empty() {
        let at = total - records.len();
        let Some((prefix, rest)) = records.split_at_checked(RECORD_PREFIX as usize) else {
            return Err(format!("record header cut at uncompressed offset {at}"));
        };
        let opcode = prefix[0];
        let mut len_bytes = [0u8; 8];
        len_bytes.copy_from_slice(&prefix[1..]);
        let len = u64::from_le_bytes(len_bytes);
        let Some((body, rest)) = usize::try_from(len)
            .ok()
            .and_then(|len| rest.split_at_checked(len))
        else {
            return Err(format!(
                "record of {len} bytes at uncompressed offset {at} overruns the chunk"
            ));
        };
        let record = parse_record(opcode, body).map_err(|err| {
            format!("record with opcode {opcode:#04x} at uncompressed offset {at}: {err}")
        })?;
        if let Some(record) = record {
            register(schemas, channels, record, messages)
                .map_err(|reason| format!("at uncompressed offset {at}: {reason}"))?;
        }
        records = rest;
    }
    Ok(())
}

/// Registers a schema or channel record, or collects a message; other records are ignored.
fn register(
    schemas: &mut BTreeMap<u16, (String, String)>,
    channels: &mut BTreeMap<u16, Option<Topic>>,
    record: mcap_records::Record<'_>,
    messages: &mut Vec<RawMessage>,
) -> Result<(), String> {
    match record {
        mcap_records::Record::Schema { header, .. } => {
            schemas.insert(header.id, (header.name, header.encoding));
        }
        mcap_records::Record::Channel(channel) => {
            let topic = Topic::from_name(&channel.topic);
            if let Some(topic) = topic {
                let Some((schema_name, schema_encoding)) = schemas.get(&channel.schema_id) else {
                    return Err(format!(
                        "channel {} refers to schema {}, which is not defined before it",
                        channel.topic, channel.schema_id
                    ));
                };
                if channel.message_encoding != ENCODING
                    || schema_encoding != ENCODING
                    || schema_name != topic.message_name()
                {
                    return Err(format!(
                        "channel {} has message encoding {:?} and schema {:?} (encoding {:?}); \
                         expected {ENCODING:?} and {:?}",
                        channel.topic,
                        channel.message_encoding,
                        schema_name,
                        schema_encoding,
                        topic.message_name()
                    ));
                }
            }
            channels.insert(channel.id, topic);
        }
        mcap_records::Record::Message { header, data } => {
            let Some(&topic) = channels.get(&header.channel_id) else {
                return Err(format!(
                    "message on channel id {}, which is not defined before it",
                    header.channel_id
                ));
            };
            messages.push(RawMessage {
                topic,
                sequence: header.sequence,
                log_time: header.log_time,
                publish_time: header.publish_time,
                data: data.into_owned(),
            });
        }
        _ => {}
    }
    Ok(())
}

/// Decodes and checks a run info found at `offset` of `source`'s file; returns it with `3 N`.
pub(crate) fn decode_run_info(
    source: &Source,
    offset: u64,
    data: &[u8],
) -> Result<(RunInfo, usize), SchemaError> {
    let info = RunInfo::decode(data)
        .map_err(|err| source.corrupt(offset, format!("/run_info does not decode: {err}")))?;
    if info.schema_name != SCHEMA_NAME {
        return Err(SchemaError::WrongSchema {
            path: source.path().to_path_buf(),
            found: info.schema_name,
        });
    }
    if info.schema_version == 0 {
        return Err(source.corrupt(offset, "run info: schema_version is 0".to_string()));
    }
    let n_values = check_run_info(&info).map_err(|reason| source.corrupt(offset, reason))?;
    Ok((info, n_values))
}

/// Reads a trajectory from start to end, one chunk in memory at a time.
///
/// [`open`](Self::open) reads up to the run info; iterating then yields every [`Record`] in
/// file order, starting with [`Record::RunInfo`]. Messages on channels this version does not
/// know (added by later versions) are skipped, as are fields it does not know.
///
/// A truncated file (a killed run, or one still being written) yields every message of its
/// complete chunks, then one [`SchemaError::Truncated`]; a corrupt one yields what precedes the
/// damage, then [`SchemaError::Corrupt`]. Both name the file and the byte offset. After an
/// error the iterator ends. [`is_complete`](Self::is_complete) tells whether the whole file,
/// footer included, was read.
///
/// ```no_run
/// use pucker_schema::{Record, TrajectoryReader};
///
/// let mut reader = TrajectoryReader::open("run.mcap")?;
/// println!("L_N = {}", reader.run_info().n_side);
/// for record in reader.by_ref() {
///     if let Record::Frame(frame) = record? {
///         println!("step {}: box {} x {}", frame.step, frame.lx, frame.ly);
///     }
/// }
/// # Ok::<(), pucker_schema::SchemaError>(())
/// ```
pub struct TrajectoryReader {
    source: Source,
    run_info: RunInfo,
    n_values: usize,
    precision: PositionPrecision,
    /// Undecoded messages of the current unit, and that unit's offset.
    pending: VecDeque<RawMessage>,
    pending_offset: u64,
    run_info_yielded: bool,
    ended: bool,
    complete: bool,
}

impl TrajectoryReader {
    /// Opens `path` and reads up to its run info.
    ///
    /// Errors: I/O; [`SchemaError::Truncated`] or [`SchemaError::Corrupt`] before the run info
    /// (an empty file, bad magic, a first message that is not `/run_info`);
    /// [`SchemaError::WrongSchema`] when the run info names another schema. A newer
    /// `schema_version` is accepted.
    pub fn open(path: impl AsRef<Path>) -> Result<TrajectoryReader, SchemaError> {
        let mut source = Source::open(path.as_ref())?;
        loop {
            let Some(unit) = source.next_unit()? else {
                return Err(source.corrupt(
                    source.offset,
                    "the file holds no /run_info message".to_string(),
                ));
            };
            let mut messages: VecDeque<RawMessage> = unit.messages.into();
            while let Some(message) = messages.pop_front() {
                match message.topic {
                    None => continue,
                    Some(Topic::RunInfo) => {
                        let (run_info, n_values) =
                            decode_run_info(&source, unit.offset, &message.data)?;
                        let precision = PositionPrecision::try_from(run_info.position_precision)
                            .unwrap_or(PositionPrecision::F32);
                        return Ok(TrajectoryReader {
                            source,
                            run_info,
                            n_values,
                            precision,
                            pending: messages,
                            pending_offset: unit.offset,
                            run_info_yielded: false,
                            ended: false,
                            complete: false,
                        });
                    }
                    Some(topic) => {
                        return Err(source.corrupt(
                            unit.offset,
                            format!(
                                "the first message is on {}, expected /run_info",
                                topic.name()
                            ),
                        ));
                    }
                }
            }
        }
    }

    /// The run info of the file.
    pub fn run_info(&self) -> &RunInfo {
        &self.run_info
    }

    /// The file being read.
    pub fn path(&self) -> &Path {
        self.source.path()
    }

    /// True once iteration has read the whole file through the MCAP footer and end magic.
    pub fn is_complete(&self) -> bool {
        self.complete
    }

    /// Decodes and checks one message.
    fn decode(&self, topic: Topic, data: &[u8]) -> Result<Record, SchemaError> {
        let offset = self.pending_offset;
        let corrupt = |reason: String| self.source.corrupt(offset, reason);
        let undecodable =
            |err: prost::DecodeError| corrupt(format!("{} does not decode: {err}", topic.name()));
        match topic {
            Topic::RunInfo => Err(corrupt("a second /run_info message".to_string())),
            Topic::Frame => {
                let frame = Frame::decode(data).map_err(undecodable)?;
                check_frame(&frame, self.n_values, self.precision).map_err(corrupt)?;
                Ok(Record::Frame(frame))
            }
            Topic::Thermo => Thermo::decode(data)
                .map(Record::Thermo)
                .map_err(undecodable),
            Topic::Checkpoint => {
                let checkpoint = Checkpoint::decode(data).map_err(undecodable)?;
                check_checkpoint(&checkpoint, self.n_values).map_err(corrupt)?;
                Ok(Record::Checkpoint(checkpoint))
            }
        }
    }
}

impl Iterator for TrajectoryReader {
    type Item = Result<Record, SchemaError>;

    fn next(&mut self) -> Option<Self::Item> {
        if !self.run_info_yielded {
            self.run_info_yielded = true;
            return Some(Ok(Record::RunInfo(self.run_info.clone())));
        }
        loop {
            if let Some(message) = self.pending.pop_front() {
                let Some(topic) = message.topic else { continue };
                let record = self.decode(topic, &message.data);
                if record.is_err() {
                    self.pending.clear();
                    self.ended = true;
                }
                return Some(record);
            }
            if self.ended {
                return None;
            }
            match self.source.next_unit() {
                Ok(Some(unit)) => {
                    self.pending = unit.messages.into();
                    self.pending_offset = unit.offset;
                }
                Ok(None) => {
                    self.ended = true;
                    self.complete = true;
                    return None;
                }
                Err(err) => {
                    self.ended = true;
                    return Some(Err(err));
                }
            }
        }
    }
}

impl std::iter::FusedIterator for TrajectoryReader {}

//! A minimal writer of GSD files (file layer 2.1, glotzerlab/gsd `doc/file-layer.rst`), enough for
//! a HOOMD-blue initial state and for test trajectories written as HOOMD writes them.
//!
//! Layout written: the 256-byte header; the data chunks, frame by frame, in the order given; the index (32-byte
//! entries `u64 frame, u64 N, i64 location, u32 M, u16 id, u8 type, u8 flags`, sorted by frame
//! and name id as file layer 2 requires, zero-padded to a multiple of 128 entries); the name list
//! (NUL-terminated names in order of id, zero-padded to a multiple of 64 bytes with at least one
//! NUL at the end). All integers little-endian.

/// The data of one chunk: `N × M` values of one type.
#[derive(Clone, Debug, PartialEq)]
pub enum ChunkData {
    /// GSD type 1, `uint8`.
    U8(Vec<u8>),
    /// GSD type 3, `uint32`.
    U32(Vec<u32>),
    /// GSD type 4, `uint64`.
    U64(Vec<u64>),
    /// GSD type 5, `int8` (the hoomd schema stores type names as int8 rows).
    I8(Vec<i8>),
    /// GSD type 9, `float`.
    F32(Vec<f32>),
    /// GSD type 10, `double` (e.g. a logged energy).
    F64(Vec<f64>),
}

impl ChunkData {
    fn type_code(&self) -> u8 {
        match self {
            ChunkData::U8(_) => 1,
            ChunkData::U32(_) => 3,
            ChunkData::U64(_) => 4,
            ChunkData::I8(_) => 5,
            ChunkData::F32(_) => 9,
            ChunkData::F64(_) => 10,
        }
    }

    fn len(&self) -> usize {
        match self {
            ChunkData::U8(v) => v.len(),
            ChunkData::U32(v) => v.len(),
            ChunkData::U64(v) => v.len(),
            ChunkData::I8(v) => v.len(),
            ChunkData::F32(v) => v.len(),
            ChunkData::F64(v) => v.len(),
        }
    }

    fn append_to(&self, out: &mut Vec<u8>) {
        match self {
            ChunkData::U8(v) => out.extend_from_slice(v),
            ChunkData::U32(v) => v.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            ChunkData::U64(v) => v.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            ChunkData::I8(v) => v.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            ChunkData::F32(v) => v.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            ChunkData::F64(v) => v.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
        }
    }
}

/// One named chunk with `m` columns (`data.len()` must be a multiple of `m`).
#[derive(Clone, Debug, PartialEq)]
pub struct Chunk {
    /// Chunk name, e.g. `particles/position`.
    pub name: String,
    /// Columns M.
    pub m: u32,
    /// Values, row-major.
    pub data: ChunkData,
}

impl Chunk {
    /// A chunk of `m` columns.
    pub fn new(name: &str, m: u32, data: ChunkData) -> Chunk {
        Chunk { name: name.into(), m, data }
    }
}

/// The rows of a hoomd-schema type-name chunk (`particles/types`, `bonds/types`, …): each name
/// NUL-padded to the longest name plus one.
pub fn type_names(name: &str, types: &[String]) -> Chunk {
    let width = types.iter().map(String::len).max().unwrap_or(0) + 1;
    let mut data = Vec::with_capacity(width * types.len());
    for t in types {
        data.extend(t.bytes().map(|b| b as i8));
        data.extend(std::iter::repeat_n(0i8, width - t.len()));
    }
    Chunk::new(name, width as u32, ChunkData::I8(data))
}

const MAGIC: u64 = 0x65DF_65DF_65DF_65DF;
const HEADER_BYTES: usize = 256;
const INDEX_ENTRY_BYTES: usize = 32;
const NAME_SLOT: usize = 64;

/// `major.minor` as the header stores it.
fn version(major: u32, minor: u32) -> u32 {
    (major << 16) | minor
}

/// The bytes of a GSD file holding `frames` (each a list of chunks with distinct names), for
/// `application` and schema `schema` `schema_version` (major, minor). Name ids follow the order in
/// which names first appear; within a frame the index is sorted by id, as file layer 2 requires.
pub fn file(application: &str, schema: &str, schema_version: (u32, u32), frames: &[Vec<Chunk>]) -> Vec<u8> {
    let mut names: Vec<&str> = Vec::new();
    let mut data = Vec::new();
    let mut entries = Vec::new();
    for (frame, chunks) in frames.iter().enumerate() {
        let first = entries.len();
        for c in chunks {
            let id = names.iter().position(|n| *n == c.name).unwrap_or_else(|| {
                names.push(&c.name);
                names.len() - 1
            });
            let location = (HEADER_BYTES + data.len()) as u64;
            c.data.append_to(&mut data);
            let rows = (c.data.len() / c.m.max(1) as usize) as u64;
            entries.push((frame as u64, rows, location, c.m, id as u16, c.data.type_code()));
        }
        entries[first..].sort_by_key(|e| e.4);
    }
    let index_location = HEADER_BYTES + data.len();
    let index_entries = entries.len().div_ceil(128).max(1) * 128;
    let namelist_location = index_location + index_entries * INDEX_ENTRY_BYTES;
    let mut names: Vec<u8> = names.iter().flat_map(|n| n.bytes().chain([0])).collect();
    // At least one NUL after the last name: an empty name ends the list.
    let name_slots = (names.len() + 1).div_ceil(NAME_SLOT);
    names.resize(name_slots * NAME_SLOT, 0);

    let mut out = Vec::with_capacity(namelist_location + names.len());
    out.extend_from_slice(&MAGIC.to_le_bytes());
    out.extend_from_slice(&(index_location as u64).to_le_bytes());
    out.extend_from_slice(&(index_entries as u64).to_le_bytes());
    out.extend_from_slice(&(namelist_location as u64).to_le_bytes());
    out.extend_from_slice(&(name_slots as u64).to_le_bytes());
    out.extend_from_slice(&version(schema_version.0, schema_version.1).to_le_bytes());
    out.extend_from_slice(&version(2, 1).to_le_bytes());
    for (text, width) in [(application, 64), (schema, 64)] {
        let bytes = &text.as_bytes()[..text.len().min(width - 1)];
        out.extend_from_slice(bytes);
        out.resize(out.len() + width - bytes.len(), 0);
    }
    out.resize(HEADER_BYTES, 0);
    out.extend_from_slice(&data);
    for &(frame, rows, location, m, id, ty) in &entries {
        out.extend_from_slice(&frame.to_le_bytes());
        out.extend_from_slice(&rows.to_le_bytes());
        out.extend_from_slice(&(location as i64).to_le_bytes());
        out.extend_from_slice(&m.to_le_bytes());
        out.extend_from_slice(&id.to_le_bytes());
        out.push(ty);
        out.push(0);
    }
    out.resize(namelist_location, 0);
    out.extend_from_slice(&names);
    out
}

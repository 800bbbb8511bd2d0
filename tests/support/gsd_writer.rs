//! A minimal writer of HOOMD-blue GSD files (file layer 2.0, hoomd schema 1.4) for tests: per frame
//! `configuration/step` (u64), `configuration/box` (6 × f32), `particles/N` (u32),
//! `particles/position` (N × 3 f32) and the logged potential energy
//! `log/md/compute/ThermodynamicQuantities/potential_energy` (f64), the name HOOMD-blue 3–4 write.
//!
//! Layout (glotzerlab/gsd `doc/file-layer.rst`): a 256-byte header, the data chunks in order, then the
//! index (32-byte entries `frame, N, location, M, id, type, flags`, ascending frames) and the name list
//! (v2: NUL-separated names, an empty name ends it, in 64-byte slots). The whole file is kept in
//! memory and written once by [`GsdWriter::finish`].
//!
//! Included from test crates with `#[path = "support/gsd_writer.rs"] mod gsd_writer;`.
#![allow(dead_code)]

use std::path::Path;

const NAMES: [&str; 5] = [
    "configuration/step",
    "configuration/box",
    "particles/N",
    "particles/position",
    "log/md/compute/ThermodynamicQuantities/potential_energy",
];

/// GSD chunk type codes (u32 = 3, u64 = 4, f32 = 9, f64 = 10).
const U32: u8 = 3;
const U64: u8 = 4;
const F32: u8 = 9;
const F64: u8 = 10;

/// Frames collected in memory, written by [`GsdWriter::finish`].
#[derive(Default)]
pub struct GsdWriter {
    data: Vec<u8>,
    index: Vec<u8>,
    frames: u64,
}

impl GsdWriter {
    /// An empty trajectory.
    pub fn new() -> Self {
        GsdWriter { data: vec![0; 256], ..GsdWriter::default() }
    }

    fn chunk(&mut self, id: u16, ty: u8, n: u64, m: u32, bytes: &[u8]) {
        let location = self.data.len() as u64;
        self.data.extend_from_slice(bytes);
        for v in [self.frames, n, location] {
            self.index.extend_from_slice(&v.to_le_bytes());
        }
        self.index.extend_from_slice(&m.to_le_bytes());
        self.index.extend_from_slice(&id.to_le_bytes());
        self.index.extend_from_slice(&[ty, 0]);
    }

    /// One frame: step, an orthorhombic `lx × ly` box, positions (HOOMD wraps them into
    /// `[−L/2, L/2)`; the caller passes them so) and the logged potential energy.
    pub fn frame(&mut self, step: u64, lx: f64, ly: f64, positions: &[[f64; 3]], energy: f64) {
        self.chunk(0, U64, 1, 1, &step.to_le_bytes());
        let boxed: Vec<u8> = [lx, ly, 1.0, 0.0, 0.0, 0.0].iter().flat_map(|&v| (v as f32).to_le_bytes()).collect();
        self.chunk(1, F32, 1, 6, &boxed);
        self.chunk(2, U32, 1, 1, &(positions.len() as u32).to_le_bytes());
        let pos: Vec<u8> = positions.iter().flatten().flat_map(|&v| (v as f32).to_le_bytes()).collect();
        self.chunk(3, F32, positions.len() as u64, 3, &pos);
        self.chunk(4, F64, 1, 1, &energy.to_le_bytes());
        self.frames += 1;
    }

    /// Write the file: data, index and name list after the header that points at them.
    pub fn finish(mut self, path: &Path) -> std::io::Result<()> {
        let index_location = self.data.len() as u64;
        let entries = (self.index.len() / 32) as u64;
        let index = std::mem::take(&mut self.index);
        self.data.extend_from_slice(&index);
        let namelist_location = self.data.len() as u64;
        let mut names: Vec<u8> = NAMES.iter().flat_map(|n| n.bytes().chain([0])).collect();
        let slots = names.len().div_ceil(64) + 1; // room for the terminating empty name
        names.resize(64 * slots, 0);
        self.data.extend_from_slice(&names);
        let mut header = Vec::with_capacity(256);
        for v in [0x65DF_65DF_65DF_65DFu64, index_location, entries, namelist_location, slots as u64] {
            header.extend_from_slice(&v.to_le_bytes());
        }
        header.extend_from_slice(&((1u32 << 16) | 4).to_le_bytes()); // hoomd schema 1.4
        header.extend_from_slice(&(2u32 << 16).to_le_bytes()); // file layer 2.0
        let mut text = |s: &str| {
            let mut field = [0u8; 64];
            field[..s.len()].copy_from_slice(s.as_bytes());
            header.extend_from_slice(&field);
        };
        text("pucker tests gsd_writer");
        text("hoomd");
        header.resize(256, 0);
        self.data[..256].copy_from_slice(&header);
        std::fs::write(path, &self.data)
    }
}

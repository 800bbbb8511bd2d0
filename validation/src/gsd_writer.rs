//! HOOMD-blue GSD trajectories for tests (hoomd schema 1.4), written through the project's one GSD
//! file-layer writer, `pucker_simulate::export::gsd`: per frame `configuration/step` (u64),
//! `configuration/box` (6 × f32), `particles/N` (u32), `particles/position` (N × 3 f32) and the
//! logged potential energy `log/md/compute/ThermodynamicQuantities/potential_energy` (f64), the name
//! HOOMD-blue 3–4 write. The whole file is kept in memory and written once by [`GsdWriter::finish`].

use pucker_simulate::export::gsd::{Chunk, ChunkData, file};
use std::path::Path;

/// Frames collected in memory, written by [`GsdWriter::finish`].
#[derive(Default)]
pub struct GsdWriter {
    frames: Vec<Vec<Chunk>>,
}

impl GsdWriter {
    /// An empty trajectory.
    pub fn new() -> Self {
        GsdWriter::default()
    }

    /// One frame: step, an orthorhombic `lx × ly` box, positions (HOOMD wraps them into
    /// `[−L/2, L/2)`; the caller passes them so) and the logged potential energy.
    pub fn frame(&mut self, step: u64, lx: f64, ly: f64, positions: &[[f64; 3]], energy: f64) {
        let boxed = [lx, ly, 1.0, 0.0, 0.0, 0.0].map(|v| v as f32).to_vec();
        self.frames.push(vec![
            Chunk::new("configuration/step", 1, ChunkData::U64(vec![step])),
            Chunk::new("configuration/box", 6, ChunkData::F32(boxed)),
            Chunk::new("particles/N", 1, ChunkData::U32(vec![positions.len() as u32])),
            Chunk::new("particles/position", 3, ChunkData::F32(positions.iter().flatten().map(|&v| v as f32).collect())),
            Chunk::new("log/md/compute/ThermodynamicQuantities/potential_energy", 1, ChunkData::F64(vec![energy])),
        ]);
    }

    /// Write the file.
    pub fn finish(self, path: &Path) -> std::io::Result<()> {
        std::fs::write(path, file("pucker tests gsd_writer", "hoomd", (1, 4), &self.frames))
    }
}

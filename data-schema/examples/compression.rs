//! Measures file size and write/read speed of zstd against uncompressed chunks on frames like a
//! thermal run's: `L_N` = 96 (9216 nodes), f32 positions, a lattice plus a smooth height field
//! plus uniform noise of ±0.05 a0, a thermo sample per frame and a checkpoint every 50 frames.
//!
//! `cargo run -p pucker-schema --example compression [--release]`; numbers in the README.

use std::{error::Error, time::Instant};

use pucker_schema::{
    Checkpoint, Compression, Frame, Layout, PositionPrecision, Record, RunInfo, TOPOLOGY_RULE,
    Thermo, TrajectoryReader, TrajectoryWriter, WriterOptions,
};

const N_SIDE: u32 = 96;
const N_FRAMES: u64 = 200;

/// xorshift64: uniform in [-1, 1).
fn uniform(state: &mut u64) -> f64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    (*state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

fn main() -> Result<(), Box<dyn Error>> {
    let info = RunInfo {
        n_side: N_SIDE,
        layout: Layout::Positive as i32,
        topology_rule: TOPOLOGY_RULE.to_string(),
        ..RunInfo::default()
    };
    let dir = tempfile::tempdir()?;
    let n = (N_SIDE * N_SIDE) as usize;
    let mut state = 0x1234_5678_9abc_def1;
    let frames: Vec<Vec<f64>> = (0..N_FRAMES)
        .map(|f| {
            (0..n)
                .flat_map(|node| {
                    let (i, j) = ((node % 96) as f64, (node / 96) as f64);
                    let h = 0.8 * (0.13 * i + 0.05 * f as f64).sin() * (0.07 * j).cos();
                    [
                        i + 0.05 * uniform(&mut state),
                        j + 0.05 * uniform(&mut state),
                        h + 0.05 * uniform(&mut state),
                    ]
                })
                .collect()
        })
        .collect();
    let payload = N_FRAMES as f64 * (3 * n * 4) as f64;
    for compression in [Compression::Zstd, Compression::None] {
        let path = dir.path().join(format!("{compression:?}.mcap"));
        let start = Instant::now();
        let mut writer =
            TrajectoryWriter::create_file(&path, &info, &WriterOptions { compression })?;
        for (step, positions) in (0..).zip(&frames) {
            let side = f64::from(N_SIDE);
            writer.write_thermo(&Thermo {
                step,
                area: side * side,
                ..Thermo::default()
            })?;
            writer.write_frame(&Frame::from_positions(
                step,
                0.0,
                side,
                side,
                positions,
                PositionPrecision::F32,
            ))?;
            if step % 50 == 49 {
                writer.write_checkpoint(&Checkpoint {
                    step,
                    lx: side,
                    ly: side,
                    positions: positions.clone(),
                    velocities: positions.iter().map(|x| x.fract()).collect(),
                    ..Checkpoint::default()
                })?;
            }
        }
        writer.finish_file()?;
        let write_s = start.elapsed().as_secs_f64();
        let size = std::fs::metadata(&path)?.len();
        let start = Instant::now();
        let mut n_frames = 0;
        for record in TrajectoryReader::open(&path)? {
            if let Record::Frame(_) = record? {
                n_frames += 1;
            }
        }
        let read_s = start.elapsed().as_secs_f64();
        assert_eq!(n_frames, N_FRAMES);
        println!(
            "{compression:?}: {:.1} MB ({:.0} % of the f32 frame payload {:.1} MB); write {:.0} MB/s, read {:.0} MB/s (of frame payload)",
            size as f64 / 1e6,
            100.0 * size as f64 / payload,
            payload / 1e6,
            payload / write_s / 1e6,
            payload / read_s / 1e6
        );
    }
    Ok(())
}

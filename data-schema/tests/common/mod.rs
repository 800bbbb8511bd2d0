//! Shared helpers of the integration tests: a scripted run, a snapshot-able output buffer.
#![allow(dead_code)] // Each test binary uses a different subset.

pub mod fixture;

use std::{
    cell::RefCell,
    io::{self, Cursor, Seek, SeekFrom, Write},
    rc::Rc,
};

use pucker_schema::{
    Checkpoint, Frame, Layout, PositionPrecision, RunInfo, SchemaError, TOPOLOGY_RULE, Thermo,
    TrajectoryWriter,
};

/// One call a simulator makes on a [`TrajectoryWriter`].
#[derive(Clone, Debug, PartialEq)]
pub enum Call {
    Frame(Frame),
    Thermo(Thermo),
    Checkpoint(Checkpoint),
    Flush,
}

/// xorshift64*: a fixed, portable stream of numbers for test data.
pub struct Noise(u64);

impl Noise {
    pub fn new(seed: u64) -> Noise {
        Noise(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1)
    }

    /// Uniform in [-1, 1), exactly representable (53-bit grid).
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        bits as f64 / (1u64 << 52) as f64 - 1.0
    }
}

pub fn run_info(n_side: u32, precision: PositionPrecision) -> RunInfo {
    RunInfo {
        tool_name: "pucker-schema tests".to_string(),
        tool_version: "0".to_string(),
        n_side,
        layout: Layout::Positive as i32,
        eps: 0.1,
        k: 100.0,
        kappa: 1.0,
        temperature: 0.2,
        seed: 12345,
        ensemble: "npt".to_string(),
        dt: 0.001,
        tau_t: 0.2,
        tau_p: 1.0,
        coupling: "xy-coupled".to_string(),
        init_state: "afm".to_string(),
        position_precision: precision as i32,
        frame_every: 5,
        thermo_every: 2,
        relaxed_area: 16.32,
        relaxed_energy: -3.5,
        spin_rule: "pucker-local-plane/1".to_string(),
        topology_rule: TOPOLOGY_RULE.to_string(),
        config_toml: "size = 4\nlayout = \"positive\"\n".to_string(),
        ..RunInfo::default()
    }
}

/// Reference lattice plus noise of amplitude 0.05 a0, flat triples.
pub fn positions(n_side: u32, noise: &mut Noise) -> Vec<f64> {
    let mut out = Vec::new();
    for j in 0..n_side {
        for i in 0..n_side {
            out.push(f64::from(i) + 0.05 * noise.next());
            out.push(f64::from(j) + 0.05 * noise.next());
            out.push(0.3 * noise.next());
        }
    }
    out
}

/// A run of `last_step` steps: thermo every 2 steps, a frame every 5, a checkpoint every 20,
/// and an explicit flush at every step ≡ 10 (mod 40), so both kinds of chunk end occur.
pub fn script(n_side: u32, precision: PositionPrecision, last_step: u64, seed: u64) -> Vec<Call> {
    let mut noise = Noise::new(seed);
    let mut calls = Vec::new();
    let n = 3 * (n_side * n_side) as usize;
    for step in 0..=last_step {
        let time = step as f64 * 0.001;
        let lx = f64::from(n_side) * (1.0 + 0.01 * noise.next());
        let ly = lx;
        if step % 2 == 0 {
            calls.push(Call::Thermo(Thermo {
                step,
                time,
                potential_energy: 10.0 * noise.next(),
                kinetic_energy: 5.0 + noise.next(),
                kinetic_temperature: 0.2 + 0.01 * noise.next(),
                pressure_xx: noise.next(),
                pressure_yy: noise.next(),
                pressure_xy: 0.1 * noise.next(),
                area: lx * ly,
                conserved: -7.0 + 1e-6 * noise.next(),
            }));
        }
        if step % 5 == 0 {
            let frame = Frame::from_positions(
                step,
                time,
                lx,
                ly,
                &positions(n_side, &mut noise),
                precision,
            );
            calls.push(Call::Frame(frame));
        }
        if step % 20 == 0 && step > 0 {
            calls.push(Call::Checkpoint(Checkpoint {
                step,
                time,
                lx,
                ly,
                positions: positions(n_side, &mut noise),
                velocities: (0..n).map(|_| noise.next()).collect(),
                integrator_state: vec![noise.next(), noise.next(), 0.5],
                rng_state: vec![step * 31, u64::MAX - step, 7],
            }));
        }
        if step % 40 == 10 {
            calls.push(Call::Flush);
        }
    }
    calls
}

pub fn play<W: Write + Seek>(
    writer: &mut TrajectoryWriter<W>,
    calls: &[Call],
) -> Result<(), SchemaError> {
    for call in calls {
        match call {
            Call::Frame(frame) => writer.write_frame(frame)?,
            Call::Thermo(thermo) => writer.write_thermo(thermo)?,
            Call::Checkpoint(checkpoint) => writer.write_checkpoint(checkpoint)?,
            Call::Flush => writer.flush()?,
        }
    }
    Ok(())
}

/// An in-memory output whose bytes can be looked at while a writer still owns it: a snapshot
/// after any call is exactly what a process killed at that moment would leave on disk.
#[derive(Clone, Default)]
pub struct SharedBuf(Rc<RefCell<Cursor<Vec<u8>>>>);

impl SharedBuf {
    pub fn snapshot(&self) -> Vec<u8> {
        self.0.borrow().get_ref().clone()
    }
}

impl Write for SharedBuf {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.0.borrow_mut().write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Seek for SharedBuf {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.0.borrow_mut().seek(pos)
    }
}

//! The committed schema-v1 fixture `tests/fixtures/trajectory-v1.mcap`: its content, from closed
//! forms in exact arithmetic (small integers and divisions by powers of ten, correctly rounded
//! everywhere), so the test can assert every value without reading the JSON sidecar.
//!
//! Shared by `examples/write_fixture.rs` (which writes the fixture and the sidecar) and
//! `tests/fixture.rs` (which checks it).

use pucker_schema::{Checkpoint, Frame, Layout, PositionPrecision, RunInfo, TOPOLOGY_RULE, Thermo};

/// L_N of the fixture.
pub const N_SIDE: u32 = 4;
/// Frames at steps 0, 10, 20, 30.
pub const FRAME_STEPS: [u64; 4] = [0, 10, 20, 30];
/// Thermo samples at steps 0, 5, …, 30.
pub const THERMO_STEPS: [u64; 7] = [0, 5, 10, 15, 20, 25, 30];
/// Checkpoints at steps 20 and 30.
pub const CHECKPOINT_STEPS: [u64; 2] = [20, 30];
/// Time step.
pub const DT: f64 = 0.001;

pub fn run_info() -> RunInfo {
    RunInfo {
        tool_name: "pucker-schema write_fixture".to_string(),
        tool_version: "1".to_string(),
        n_side: N_SIDE,
        layout: Layout::Positive as i32,
        eps: 0.1,
        k: 100.0,
        kappa: 1.0,
        temperature: 0.2,
        seed: 7,
        ensemble: "npt".to_string(),
        dt: DT,
        tau_t: 0.2,
        tau_p: 1.0,
        coupling: "xy-coupled".to_string(),
        init_state: "afm".to_string(),
        position_precision: PositionPrecision::F32 as i32,
        frame_every: 10,
        thermo_every: 5,
        relaxed_area: 16.5,
        relaxed_energy: -1.25,
        spin_rule: "pucker-local-plane/1".to_string(),
        topology_rule: TOPOLOGY_RULE.to_string(),
        config_toml: "size = 4\nlayout = \"positive\"\neps = 0.1\ntemperature = 0.2\n".to_string(),
        ..RunInfo::default()
    }
}

/// Box side at `step`: 4 + step / 1000.
pub fn box_side(step: u64) -> f64 {
    4.0 + step as f64 / 1000.0
}

/// Exact position of node `n = i + 4 j` at `step`, before the f32 rounding of the frames:
/// `x = i + ((7n + s) mod 11) / 100 - 0.05`, `y = j + ((3n + 2s) mod 13) / 100 - 0.06`,
/// `z = ±0.45` (checkerboard of `i + j`) `+ ((n + s) mod 5) / 1000`.
pub fn position(n: u64, step: u64) -> [f64; 3] {
    let (i, j) = ((n % 4) as f64, (n / 4) as f64);
    let x = i + ((7 * n + step) % 11) as f64 / 100.0 - 0.05;
    let y = j + ((3 * n + 2 * step) % 13) as f64 / 100.0 - 0.06;
    let sign = if (n % 4 + n / 4).is_multiple_of(2) {
        1.0
    } else {
        -1.0
    };
    let z = sign * 0.45 + ((n + step) % 5) as f64 / 1000.0;
    [x, y, z]
}

pub fn positions(step: u64) -> Vec<f64> {
    let n_nodes = u64::from(N_SIDE * N_SIDE);
    (0..n_nodes).flat_map(|n| position(n, step)).collect()
}

pub fn frame(step: u64) -> Frame {
    let side = box_side(step);
    Frame::from_positions(
        step,
        step as f64 * DT,
        side,
        side,
        &positions(step),
        PositionPrecision::F32,
    )
}

pub fn thermo(step: u64) -> Thermo {
    let s = step as f64;
    Thermo {
        step,
        time: s * DT,
        potential_energy: -1.25 + s / 100.0,
        kinetic_energy: 4.5 + s / 1000.0,
        kinetic_temperature: 0.2 + s / 10000.0,
        pressure_xx: 0.01 * s,
        pressure_yy: -0.01 * s,
        pressure_xy: 0.001 * s,
        area: box_side(step) * box_side(step),
        conserved: -3.0 - s / 1e6,
    }
}

pub fn checkpoint(step: u64) -> Checkpoint {
    let side = box_side(step);
    let n_values = 3 * (N_SIDE * N_SIDE) as u64;
    Checkpoint {
        step,
        time: step as f64 * DT,
        lx: side,
        ly: side,
        positions: positions(step),
        velocities: (0..n_values)
            .map(|v| ((v + step) % 9) as f64 / 10.0 - 0.4)
            .collect(),
        integrator_state: vec![0.5, -0.25, step as f64],
        rng_state: vec![step, 0xdead_beef, u64::MAX],
    }
}

/// Every record after the run info, in the order the fixture holds them: at each step, thermo,
/// then frame, then checkpoint.
pub enum Item {
    Frame(Frame),
    Thermo(Thermo),
    Checkpoint(Checkpoint),
}

pub fn items() -> Vec<Item> {
    let mut items = Vec::new();
    for step in 0..=30 {
        if THERMO_STEPS.contains(&step) {
            items.push(Item::Thermo(thermo(step)));
        }
        if FRAME_STEPS.contains(&step) {
            items.push(Item::Frame(frame(step)));
        }
        if CHECKPOINT_STEPS.contains(&step) {
            items.push(Item::Checkpoint(checkpoint(step)));
        }
    }
    items
}

/// The fixture's bytes as this build writes them.
pub fn write() -> Result<Vec<u8>, pucker_schema::SchemaError> {
    let mut writer =
        pucker_schema::TrajectoryWriter::create(std::io::Cursor::new(Vec::new()), &run_info())?;
    for item in items() {
        match item {
            Item::Frame(frame) => writer.write_frame(&frame)?,
            Item::Thermo(thermo) => writer.write_thermo(&thermo)?,
            Item::Checkpoint(checkpoint) => writer.write_checkpoint(&checkpoint)?,
        }
    }
    Ok(writer.finish()?.into_inner())
}

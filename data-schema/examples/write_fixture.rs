//! Writes the schema-v1 fixture `tests/fixtures/trajectory-v1.mcap` and its JSON sidecar
//! `tests/fixtures/trajectory-v1.json` (steps, box and f32 positions widened to f64, which JSON
//! carries exactly), read by `tests/fixture.rs` and `tests/python/test_decode.py`.
//!
//! Run from the workspace root: `cargo run -p pucker-schema --example write_fixture`.
//! The fixture is committed and must stay readable by every later version: regenerate it only
//! when deliberately adding a fixture of a new schema version (under a new name).

#[path = "../tests/common/fixture.rs"]
mod fixture;

use std::{error::Error, fs, path::Path};

use serde_json::json;

fn main() -> Result<(), Box<dyn Error>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    fs::create_dir_all(&dir)?;
    fs::write(dir.join("trajectory-v1.mcap"), fixture::write()?)?;

    let frames: Vec<_> = fixture::FRAME_STEPS
        .iter()
        .map(|&step| {
            let frame = fixture::frame(step);
            let positions: Vec<f64> = frame.positions_f32.iter().map(|&v| f64::from(v)).collect();
            json!({ "step": step, "time": frame.time, "lx": frame.lx, "ly": frame.ly,
                    "positions": positions })
        })
        .collect();
    let thermo: Vec<_> = fixture::THERMO_STEPS
        .iter()
        .map(|&step| {
            let t = fixture::thermo(step);
            json!({ "step": step, "potential_energy": t.potential_energy,
                    "kinetic_energy": t.kinetic_energy, "area": t.area, "conserved": t.conserved })
        })
        .collect();
    let checkpoints: Vec<_> = fixture::CHECKPOINT_STEPS
        .iter()
        .map(|&step| {
            let c = fixture::checkpoint(step);
            json!({ "step": step, "lx": c.lx, "ly": c.ly, "positions": c.positions,
                    "velocities": c.velocities, "rng_state": c.rng_state })
        })
        .collect();
    let info = fixture::run_info();
    let sidecar = json!({
        "schema_name": pucker_schema::SCHEMA_NAME,
        "schema_version": pucker_schema::SCHEMA_VERSION,
        "n_side": info.n_side,
        "eps": info.eps,
        "seed": info.seed,
        "topology_rule": info.topology_rule,
        "frames": frames,
        "thermo": thermo,
        "checkpoints": checkpoints,
    });
    fs::write(
        dir.join("trajectory-v1.json"),
        serde_json::to_string_pretty(&sidecar)? + "\n",
    )?;
    println!("wrote {}", dir.display());
    Ok(())
}

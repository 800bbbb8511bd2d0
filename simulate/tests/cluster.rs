//! `pucker-simulate study FILE --emit slurm`: the job array's tasks run anywhere with
//! `bash task.sh I`, give the local runner's trajectories, and skip complete runs when resubmitted.

use pucker_schema::{Record, TrajectoryReader};
use std::path::Path;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_pucker-simulate");

const STUDY: &str = r#"
name = "tiny"
layouts = ["positive"]
sizes = [8]
temperatures = [0.2, 0.3]
runs = 1
seed = 5

[simulate]
steps = 200
frame_every = 50
thermo_every = 50
checkpoint_every = 100
"#;

fn run(dir: &Path, program: &str, args: &[&str]) -> Output {
    Command::new(program).current_dir(dir).env("PUCKER_SIMULATE", BIN).args(args).output().expect("program runs")
}

fn ok(dir: &Path, program: &str, args: &[&str]) -> String {
    let out = run(dir, program, args);
    assert!(out.status.success(), "{program} {args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// (step, positions) of every frame of a trajectory.
fn frames(path: &Path) -> Vec<(u64, Vec<f32>)> {
    TrajectoryReader::open(path).expect("opens").filter_map(|r| match r.expect("valid record") {
        Record::Frame(f) => Some((f.step, f.positions_f32)),
        _ => None,
    }).collect()
}

#[test]
fn emitted_tasks_reproduce_the_local_runner_and_skip_complete_runs() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    std::fs::write(dir.join("tiny.toml"), STUDY).expect("writes study");
    let text = ok(dir, BIN, &["study", "tiny.toml", "--emit", "slurm", "--out", "cluster", "--cpus-per-task", "2", "--time", "1:00:00", "--max-parallel", "3"]);
    assert!(text.contains("2 tasks"), "{text}");
    let array = std::fs::read_to_string(dir.join("cluster/array.slurm")).expect("array.slurm");
    for line in ["#SBATCH --array=0-1%3", "#SBATCH --cpus-per-task=2", "#SBATCH --time=1:00:00", "#SBATCH --mem=2G"] {
        assert!(array.contains(line), "{line} missing from\n{array}");
    }
    assert_eq!(std::fs::read_to_string(dir.join("cluster/manifest.csv")).expect("manifest"),
        "file,out\nruns/positive_L8/T0.2_r0.mcap,positive_L8_T0.2_r0\nruns/positive_L8/T0.3_r0.mcap,positive_L8_T0.3_r0\n");

    // Run the tasks from another folder, as a cluster node would.
    for i in ["0", "1"] {
        ok(tmp.path(), "bash", &["cluster/task.sh", i]);
    }
    let bad = run(dir, "bash", &["cluster/task.sh", "2"]);
    assert_eq!(bad.status.code(), Some(2), "task 2 does not exist");

    // The local runner on the same study gives the same frames.
    ok(dir, BIN, &["study", "tiny.toml", "--out", "local"]);
    for t in ["T0.2_r0", "T0.3_r0"] {
        let emitted = frames(&dir.join(format!("cluster/runs/positive_L8/{t}.mcap")));
        assert_eq!(emitted.len(), 5, "{t}");
        assert_eq!(emitted, frames(&dir.join(format!("local/runs/positive_L8/{t}.mcap"))), "{t}");
    }

    // Resubmission: a complete run is left as it is.
    let path = dir.join("cluster/runs/positive_L8/T0.2_r0.mcap");
    let before = (std::fs::read(&path).expect("reads"), std::fs::metadata(&path).and_then(|m| m.modified()).expect("mtime"));
    ok(dir, "bash", &["cluster/task.sh", "0"]);
    let after = (std::fs::read(&path).expect("reads"), std::fs::metadata(&path).and_then(|m| m.modified()).expect("mtime"));
    assert_eq!(before, after);
}

#[test]
fn other_engines_need_emit() {
    let tmp = tempfile::tempdir().expect("tempdir");
    std::fs::write(tmp.path().join("tiny.toml"), STUDY).expect("writes study");
    let out = run(tmp.path(), BIN, &["study", "tiny.toml", "--engine", "lammps"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("needs --emit slurm"));
}

//! LAMMPS export: a data file (`atom_style molecular`) and an input script.
//!
//! The data file is written here rather than by LAMMPS' `write_data`, which rounds coefficients
//! to 6 digits: every number is Rust's shortest representation that reads back to the same f64.
//! Atoms are wrapped into the box `[0, Lx) × [0, Ly)` with zero image flags (LAMMPS takes bonds
//! through the closest image; a periodic sheet has no consistent image flags, so LAMMPS warns
//! "Inconsistent image flags", and for boxes under about 10 a0 also that a "Bond/angle/dihedral
//! extent" exceeds half the box: both harmless here, the energies match ours); atom id = node + 1, molecule 1, type 1 ("A") or 2 (dilation sites
//! "B" of puckered layouts), mass 1. The box is periodic in x and y and shrink-wrapped with a
//! minimum (`m`) in z, whose data-file extent is `[−L_N/2, L_N/2]`.
//!
//! The script integrates with `fix npt` (Martyna–Tobias–Klein with `mtk yes`, Nosé–Hoover chains
//! of the configured length on particles and barostat), Tdamp = τ, Pdamp = τ_P, zero pressure on
//! x and y with `couple xy` (`couple none` for independent box lengths), z not barostatted; or
//! `fix nve`. It dumps `id x y z` sorted by id at full precision every `frame_every` steps and
//! prints thermo (`pe` is the total potential energy: `norm no`) every `thermo_every` steps,
//! including the virial part of the pressure (`c_pvirial`, per volume Lx·Ly·Lz: times lz it is
//! the in-plane stress `W/A` of the model). `lmp -in in.lammps -var steps 0` evaluates the
//! starting state only.
//!
//! The run goes in segments of `checkpoint_every` steps (`run N upto`), each ending in a
//! checkpoint `restart.<step>.lammps` (`write_restart` under another name, then renamed; the
//! previous checkpoint is then removed, so at most two exist). `-var resume 1 -var restart FILE`
//! continues from one (`read_restart` keeps the `fix npt` state; the dump is appended to):
//! `task.sh` of `study --emit slurm` does that for a killed run, after cutting the dump back to
//! the frames before the checkpoint's step. A resumed run continues the same trajectory
//! statistically, not bit for bit (LAMMPS re-wraps the atoms when it reads the checkpoint).

use pucker::lattice::Lattice;
use std::fmt::Write;

use super::{Topology, atom_type, atom_type_count, wrap};
use crate::config::RunConfig;
use crate::md::{Coupling, Ensemble};
use crate::run::{StartingState, TOOL_NAME, TOOL_VERSION};

/// Data file name in the export folder.
pub const DATA: &str = "data.lammps";
/// Input script name in the export folder.
pub const SCRIPT: &str = "in.lammps";
/// The dump the script writes.
pub const TRAJECTORY: &str = "traj.lammpstrj";

/// The state as the data file stores it: positions wrapped into `[0, Lx) × [0, Ly)`.
pub fn exported_state(start: &StartingState) -> StartingState {
    let (lx, ly) = (start.cell.lx, start.cell.ly);
    let positions = start.positions.iter().map(|r| [wrap(r[0], 0.0, lx), wrap(r[1], 0.0, ly), r[2]]).collect();
    StartingState { positions, ..start.clone() }
}

/// The data file of `start`, a state from [`exported_state`] (module docs).
pub fn data_file(cfg: &RunConfig, lattice: &Lattice, topology: &Topology, start: &StartingState) -> String {
    let m = &cfg.model;
    let n = lattice.n_nodes();
    let (lx, ly) = (start.cell.lx, start.cell.ly);
    let half_z = m.n_side as f64 / 2.0;
    let mut s = String::with_capacity(200 * n);
    // `write!` into a String cannot fail.
    let _ = writeln!(s, "LAMMPS data file: {} sheet, L_N = {}, eps = {}, k = {}, kappa = {} ({TOOL_NAME} export {TOOL_VERSION}); \
        bond harmonic K = k/2, r0 = rest length; dihedral harmonic K = kappa, d = +1, n = 1\n",
        m.layout, m.n_side, m.effective_eps(), m.k, m.kappa);
    let _ = writeln!(s, "{n} atoms\n{} atom types\n{} bonds\n{} bond types\n{} dihedrals\n1 dihedral types\n",
        atom_type_count(lattice), lattice.bonds.len(), topology.bond_rest.len(), topology.dihedrals.len());
    let _ = writeln!(s, "0 {lx} xlo xhi\n0 {ly} ylo yhi\n{} {half_z} zlo zhi\n", -half_z);
    s.push_str("Masses\n\n");
    for t in 0..atom_type_count(lattice) {
        let _ = writeln!(s, "{} 1", t + 1);
    }
    // The word after `#` names the style, which LAMMPS checks against the script's.
    s.push_str("\nBond Coeffs # harmonic\n\n");
    for (t, rest) in topology.bond_rest.iter().enumerate() {
        let _ = writeln!(s, "{} {} {rest}", t + 1, m.k / 2.0);
    }
    let _ = writeln!(s, "\nDihedral Coeffs # harmonic\n\n1 {} 1 1", m.kappa);
    s.push_str("\nAtoms # molecular\n\n");
    for (node, r) in start.positions.iter().enumerate() {
        let _ = writeln!(s, "{} 1 {} {} {} {} 0 0 0", node + 1, atom_type(lattice, node) + 1, r[0], r[1], r[2]);
    }
    s.push_str("\nVelocities\n\n");
    for (node, v) in start.velocities.iter().enumerate() {
        let _ = writeln!(s, "{} {} {} {}", node + 1, v[0], v[1], v[2]);
    }
    s.push_str("\nBonds\n\n");
    for (b, (bond, t)) in lattice.bonds.iter().zip(&topology.bond_type).enumerate() {
        let _ = writeln!(s, "{} {} {} {}", b + 1, t + 1, bond.i + 1, bond.j + 1);
    }
    s.push_str("\nDihedrals\n\n");
    for (d, q) in topology.dihedrals.iter().enumerate() {
        let _ = writeln!(s, "{} 1 {} {} {} {}", d + 1, q[0] + 1, q[1] + 1, q[2] + 1, q[3] + 1);
    }
    s
}

/// The input script (module docs).
pub fn input_script(cfg: &RunConfig) -> String {
    let m = &cfg.model;
    let s = &cfg.integrator;
    let integrate = match s.ensemble {
        Ensemble::Npt => {
            let couple = match s.coupling { Coupling::Coupled => "xy", Coupling::Independent => "none" };
            let (t, chain) = (cfg.temperature, s.chain_length);
            format!(
                "fix             integrate all npt temp {t} {t} {tau} x 0.0 0.0 {tp} y 0.0 0.0 {tp} couple {couple} tchain {chain} pchain {chain} mtk yes",
                tau = s.tau, tp = s.tau_p
            )
        }
        Ensemble::Nve => "fix             integrate all nve".to_string(),
    };
    format!(
        r#"# LAMMPS input: {layout} sheet, L_N = {l}, T = {t} ({TOOL_NAME} export {TOOL_VERSION}).
# Run inside this folder:  lmp -in {SCRIPT}      (starting state only: lmp -in {SCRIPT} -var steps 0)
# Model: E = (k/2) sum (r - a)^2 + kappa sum (1 - n_a . n_b), k = {k}, kappa = {kappa}, eps = {eps};
# bonds and hinges with their coefficients (full precision) are in {DATA}. The velocities there
# are {TOOL_NAME}'s Maxwell-Boltzmann draw at T with seed {seed}: the same start as
# `{TOOL_NAME} run --seed {seed}`. pucker-analyze reduce reads {TRAJECTORY} with the parameters
# of {TRAJECTORY}.params.toml.
variable        steps index {steps}
# Resume: task.sh passes the newest checkpoint, -var resume 1 -var restart restart.<step>.lammps.
variable        resume index 0
variable        restart index none
units           lj
dimension       3
boundary        p p m
atom_style      molecular
if              "${{resume}} == 0" then &
                "bond_style harmonic" "dihedral_style harmonic" "read_data {DATA}" &
                else "read_restart ${{restart}}"
# No pair style: no neighbour bins to sort atoms by.
atom_modify     sort 0 0.0
# No pair style: ghost atoms must still cover every bonded quadruplet.
comm_modify     cutoff 4.0
timestep        {dt}
{integrate}
compute         pvirial all pressure NULL virial
thermo_style    custom step temp pe ke etotal pxx pyy c_pvirial[1] c_pvirial[2] lx ly lz
thermo_modify   norm no format float %.17g
thermo          {thermo}
dump            traj all custom {frames} {TRAJECTORY} id x y z
dump_modify     traj sort id format float %.17g
if              "${{resume}} == 1" then "dump_modify traj append yes"
# Segments of {checkpoint} steps, each ending in a checkpoint restart.<step>.lammps (written
# under another name, then renamed; the previous one, or the one resumed from, is removed).
variable        next equal "step+{checkpoint}-(step+{checkpoint}-v_steps)*(step+{checkpoint}>v_steps)"
variable        previous string $(step)
# Nothing left to run (-var steps 0): evaluate the state once.
if              "$(step) >= ${{steps}}" then "run 0"
label           segment
if              "$(step) >= ${{steps}}" then "jump SELF finished"
run             ${{next}} upto
write_restart   restart.partial
shell           mv restart.partial restart.$(step).lammps
if              "${{previous}} > 0" then "shell rm restart.${{previous}}.lammps"
variable        previous delete
variable        previous string $(step)
jump            SELF segment
label           finished
"#,
        layout = m.layout, l = m.n_side, t = cfg.temperature, k = m.k, kappa = m.kappa, eps = m.effective_eps(),
        seed = cfg.seed, steps = cfg.steps, dt = s.dt, thermo = cfg.thermo_every, frames = cfg.frame_every,
        checkpoint = cfg.checkpoint_every,
    )
}

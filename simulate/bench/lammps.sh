#!/usr/bin/env bash
# Side by side with LAMMPS (Debian `lmp`, MPI): the same sheet — positive layout, L_N (default 96),
# T = 0.2, dt = 0.002, NPT from the same relaxed state and velocities (`pucker-simulate export`) —
# for the same steps (default 5000), ours at 1 and 2 threads, LAMMPS at 1 and 2 MPI ranks; frames
# and checkpoints only at the end, thermo every 1000 steps on both sides. Ours is timed as a whole
# process (wall clock), LAMMPS by the "Loop time" of its log (setup excluded, in its favour).
# Thread counts interleaved, best of ROUNDS (default 2). Prints node-steps/s and our/LAMMPS ratios.
#
#   bash simulate/bench/lammps.sh [L_N] [STEPS] [ROUNDS]
set -euo pipefail
L=${1:-96}
STEPS=${2:-5000}
ROUNDS=${3:-2}
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
command -v lmp >/dev/null || { echo "lammps.sh: lmp not found (apt-get install lammps)" >&2; exit 2; }
cargo build --quiet --release -p pucker-simulate --manifest-path "$ROOT/Cargo.toml"
SIM="$ROOT/target/release/pucker-simulate"
MPI=(mpirun --bind-to none --oversubscribe)
[ "$(id -u)" = 0 ] && MPI+=(--allow-run-as-root)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
strides=(--steps "$STEPS" --frame-every "$STEPS" --thermo-every 1000 --checkpoint-every "$STEPS")
"$SIM" relax --size "$L" --out "$tmp/relaxed.mcap" >/dev/null
"$SIM" export --engine lammps --size "$L" --from "$tmp/relaxed.mcap" "${strides[@]}" --out "$tmp/lmp" >/dev/null
nodes=$((L * L))
declare -A ours lammps
for _ in $(seq "$ROUNDS"); do
  for n in 1 2; do
    (cd "$tmp/lmp" && rm -f restart.* traj.lammpstrj && "${MPI[@]}" -np "$n" lmp -in in.lammps -log log.lammps -screen none)
    loop=$(awk '/^Loop time of/ {print $4}' "$tmp/lmp/log.lammps")
    r=$(python3 -c "print($nodes * $STEPS / $loop)")
    lammps[$n]=$(python3 -c "print(max($r, ${lammps[$n]:-0}))")
    start=$(date +%s.%N)
    "$SIM" run --from "$tmp/relaxed.mcap" "${strides[@]}" --threads "$n" --force --out "$tmp/ours.mcap" >/dev/null
    end=$(date +%s.%N)
    r=$(python3 -c "print($nodes * $STEPS / ($end - $start))")
    ours[$n]=$(python3 -c "print(max($r, ${ours[$n]:-0}))")
  done
done
echo "L_N = $L, $STEPS steps, best of $ROUNDS; $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"
printf '%-22s %16s %16s %10s\n' "threads / ranks" "pucker M/s" "LAMMPS M/s" "ratio"
for n in 1 2; do
  python3 -c "o, l = ${ours[$n]}, ${lammps[$n]}; print(f'{$n:<22} {o/1e6:16.2f} {l/1e6:16.2f} {o/l:10.2f}')"
done

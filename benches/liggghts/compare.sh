#!/usr/bin/env bash
# Side by side speed of pidlab's DEM and LIGGGHTS 3.8 on the same annulus scene.
#   benches/liggghts/compare.sh [SIZE] [STEPS] [THREADS] [HOST]
# SIZE is a particle count of the tall-cavity series (200, 1000, 4000: the cavity grows with N)
# or a radius with an `r` in front (r0.002: the size axis, the 20 mm cavity at 16 % filling,
# 200 (4 mm/R)^3 particles). THREADS (default 1) is pidlab's --threads and LIGGGHTS'
# `mpirun -np`, each pinned to the first THREADS cores. HOST (default arrays) is who holds and
# integrates pidlab's particles: arrays (pidlab's own) or rapier (one rapier body each).
# Needs LIGGGHTS (Debian: apt-get install liggghts; mpirun comes with it). pidlab writes the
# scene for LIGGGHTS (same initial positions, materials, contact model, time step, settling and
# riggle drive; LIGGGHTS walls are a 96-segment triangle mesh moved by fix move/mesh), then both
# are timed over the same number of steps after settling. Prints both rates and their ratio.
set -euo pipefail
size=${1:-200}
steps=${2:-20000}
threads=${3:-1}
host=${4:-arrays}
root=$(cd "$(dirname "$0")/../.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
command -v liggghts >/dev/null || { echo "liggghts not found (apt-get install liggghts)" >&2; exit 2; }
cores="0-$((threads - 1))"
case "$size" in
  r*) scene=(--radius-m "${size#r}") ;;
  *) scene=(--particles "$size") ;;
esac
# The same build as .ci/run (the live view in): one release binary serves every check.
cargo build --release -q --manifest-path "$root/Cargo.toml" --features live --bin pidlab
out=$(taskset -c "$cores" "$root/target/release/pidlab" bench dem "${scene[@]}" --steps "$steps" \
  --threads "$threads" --host "$host" --export-liggghts "$work" --json)
ours=$(echo "$out" | python3 -c 'import json,sys; print(json.load(sys.stdin)["particle_steps_per_s"])')
# The integration's part of pidlab's step (the arrays' pass, or handing the forces to rapier
# and PhysicsPipeline::step). µs.
rapier=$(echo "$out" | python3 -c 'import json,sys; s=json.load(sys.stdin)["stages"]; print(1e6*s["integrate_s"]/s["steps"])')
share=$(echo "$out" | python3 -c 'import json,sys; s=json.load(sys.stdin)["stages"]; print(100*s["integrate_s"]/sum(s[k] for k in s if k.endswith("_s")))')
n=$(echo "$out" | python3 -c 'import json,sys; print(json.load(sys.stdin)["particles"])')
if [ "$threads" -gt 1 ]; then
  command -v mpirun >/dev/null || { echo "mpirun not found" >&2; exit 2; }
  (cd "$work" && taskset -c "$cores" mpirun --allow-run-as-root --oversubscribe -np "$threads" \
    liggghts -in in.annulus > log.txt 2>&1)
else
  (cd "$work" && taskset -c 0 liggghts -in in.annulus > log.txt 2>&1)
fi
loop=$(grep "Loop time" "$work/log.txt" | tail -1 | awk '{print $4}')
theirs=$(python3 -c "print($n * $steps / $loop)")
python3 - "$n" "$steps" "$threads" "$ours" "$theirs" "$rapier" "$share" "$host" <<'PY'
import sys
n, steps, threads = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
ours, theirs = float(sys.argv[4]), float(sys.argv[5])
rapier, share = float(sys.argv[6]), float(sys.argv[7])
host = sys.argv[8]
how = "one core each" if threads == 1 else f"{threads} threads vs {threads} MPI ranks"
print(f"annulus scene, {n} particles, {steps} steps after settling, {how}, particles on {host}")
print(f"  pidlab   {ours / 1e6:7.3f} M particle-steps/s")
print(f"  LIGGGHTS {theirs / 1e6:7.3f} M particle-steps/s")
print(f"  ratio    {ours / theirs:7.2f}x")
# The floor: rapier's part of our step against LIGGGHTS' whole step (1e6 n / rate µs).
step_theirs = 1e6 * n / theirs
print(f"  integrate {rapier:7.1f} us/step ({share:.0f} % of pidlab's step; LIGGGHTS' whole step {step_theirs:.1f} us)")
PY

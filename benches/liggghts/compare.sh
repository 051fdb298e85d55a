#!/usr/bin/env bash
# Side-by-side speed of pidlab's DEM and LIGGGHTS 3.8 on the same annulus scene, one core each.
#   benches/liggghts/compare.sh [PARTICLES] [STEPS]
# Needs LIGGGHTS (Debian: apt-get install liggghts). pidlab writes the scene for LIGGGHTS
# (same initial positions, materials, contact model, time step, settling and riggle drive;
# LIGGGHTS walls are a 96-segment triangle mesh moved by fix move/mesh), then both are timed
# over the same number of steps after settling. Prints both rates and their ratio.
set -euo pipefail
n=${1:-200}
steps=${2:-20000}
root=$(cd "$(dirname "$0")/../.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
command -v liggghts >/dev/null || { echo "liggghts not found (apt-get install liggghts)" >&2; exit 2; }
cargo build --release -q --manifest-path "$root/Cargo.toml" -p pidlab-cli
ours=$(taskset -c 0 "$root/target/release/pidlab" bench dem --particles "$n" --steps "$steps" \
  --export-liggghts "$work" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["particle_steps_per_s"])')
(cd "$work" && taskset -c 0 liggghts -in in.annulus > log.txt 2>&1)
loop=$(grep "Loop time" "$work/log.txt" | tail -1 | awk '{print $4}')
theirs=$(python3 -c "print($n * $steps / $loop)")
python3 - "$n" "$steps" "$ours" "$theirs" <<'PY'
import sys
n, steps, ours, theirs = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
print(f"annulus scene, {n} particles, {steps} steps after settling, one core each")
print(f"  pidlab   {ours / 1e6:7.3f} M particle-steps/s")
print(f"  LIGGGHTS {theirs / 1e6:7.3f} M particle-steps/s")
print(f"  ratio    {ours / theirs:7.2f}x")
PY

#!/usr/bin/env bash
# Writes benches/RESULTS.md from one run of every size: pidlab against LIGGGHTS 3.8 on the
# annulus scene (compare.sh), one core each and two threads against two MPI ranks.
#   benches/liggghts/results.sh                     # every size, 10 000 steps after settling
#   SIZES="200 r0.002" STEPS=2000 THREADS="1" benches/liggghts/results.sh   # a subset, quicker
# Sizes: the tall-cavity series by count (200 1000 4000) and the size axis by radius
# (r0.002 r0.001: 1600 and 12 800 particles in the 20 mm cavity; its 4 mm point is the 200 case).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
sizes=${SIZES:-"200 1000 4000 r0.002 r0.001"}
steps=${STEPS:-10000}
threads=${THREADS:-"1 2"}
out=${OUT:-"$root/benches/RESULTS.md"}
rows=$(mktemp)
trap 'rm -f "$rows"' EXIT
for t in $threads; do
  for s in $sizes; do
    echo "== $s, $t thread(s)" >&2
    r=$("$root/benches/liggghts/compare.sh" "$s" "$steps" "$t")
    echo "$r" >&2
    n=$(echo "$r" | sed -n 's/^annulus scene, \([0-9]*\) particles.*/\1/p')
    ours=$(echo "$r" | awk '$1 == "pidlab" {print $2}')
    theirs=$(echo "$r" | awk '$1 == "LIGGGHTS" {print $2}')
    ratio=$(echo "$r" | awk '$1 == "ratio" {print $2}')
    rapier=$(echo "$r" | awk '$1 == "rapier" {print $2}')
    share=$(echo "$r" | sed -n 's/.*(\([0-9]*\) % of.*/\1/p')
    # rapier's part alone against LIGGGHTS' whole step: the best ratio pidlab could reach.
    bound=$(python3 -c "print(f'{1e6 * $n / $theirs / 1e6 / $rapier:.2f}x')" 2>/dev/null || echo '?')
    echo "| $s | $n | $t | $ours | $theirs | $ratio | $rapier ($share %) | $bound |" >> "$rows"
  done
done
{
  echo "# DEM speed: pidlab against LIGGGHTS"
  echo
  echo "Written by \`benches/liggghts/results.sh\` on $(date -u +%Y-%m-%d) — do not edit by hand."
  echo
  echo "- machine: $(uname -m), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
  echo "- pidlab $(cd "$root" && git describe --always --dirty 2>/dev/null || echo '?'), $(rustc --version)"
  echo "- LIGGGHTS: $(dpkg-query -W -f='${Version}' liggghts 2>/dev/null || echo '?'); $(mpirun --version 2>/dev/null | head -1 || echo 'no mpirun')"
  echo "- scene: annulus riggle (8 baffles, θ = 0.5 sin(2π·2t), E = 1e8 Pa, e = 0.5, μ_s = 0.3,"
  echo "  μ_r = 0.01), settled 0.2 s, then $steps timed steps; sizes \`N\` are the tall-cavity series,"
  echo "  \`rR\` the 20 mm cavity with spheres of radius R m at 16 % filling"
  echo "- threads: pidlab \`--threads T\` against LIGGGHTS \`mpirun -np T\`, pinned to the first T cores"
  echo
  echo "- rapier: its part of pidlab's step (forces handed to the bodies and \`PhysicsPipeline::step\`),"
  echo "  µs per step and share; bound: LIGGGHTS' whole step over rapier's part alone, the ratio pidlab"
  echo "  would reach if everything of its own took no time"
  echo
  echo "| size | particles | threads | pidlab (M particle-steps/s) | LIGGGHTS (M particle-steps/s) | ratio | rapier µs/step (share) | bound |"
  echo "|---|---|---|---|---|---|---|---|"
  cat "$rows"
} > "$out"
echo "wrote $out" >&2

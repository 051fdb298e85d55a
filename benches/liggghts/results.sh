#!/usr/bin/env bash
# Writes benches/RESULTS.md from one run of every size: pidlab against LIGGGHTS 3.8 on the
# annulus scene (compare.sh), one core each and two threads against two MPI ranks, for both
# hosts of pidlab's particles (arrays: pidlab's own, the default; rapier: one rapier body each),
# and the coupled Section 3.3 scene (no LIGGGHTS counterpart: its structure and ball screw are
# pidlab's).
#   benches/liggghts/results.sh                     # every size, 3000 steps after settling
#   SIZES="200 r0.002" STEPS=2000 THREADS="1" benches/liggghts/results.sh   # a subset, quicker
# Sizes: the tall-cavity series by count (200 1000 4000) and the size axis by radius
# (r0.002 r0.001: 1600 and 12 800 particles in the 20 mm cavity; its 4 mm point is the 200 case).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
sizes=${SIZES:-"200 1000 r0.002 4000 r0.001"}
steps=${STEPS:-3000}
threads=${THREADS:-"1 2"}
sec33_steps=${SEC33_STEPS:-150000}
out=${OUT:-"$root/benches/RESULTS.md"}
rows=$(mktemp)
beds=$(mktemp -d)
trap 'rm -rf "$rows" "$beds"' EXIT
cargo build --release -q --manifest-path "$root/Cargo.toml" --features live --bin pidlab
pidlab="$root/target/release/pidlab"
field() { python3 -c "import json,sys; d=json.load(sys.stdin); print($1)"; }
for t in $threads; do
  cores="0-$((t - 1))"
  for s in $sizes; do
    echo "== $s, $t thread(s)" >&2
    r=$("$root/benches/liggghts/compare.sh" "$s" "$steps" "$t" arrays)
    echo "$r" >&2
    n=$(echo "$r" | sed -n 's/^annulus scene, \([0-9]*\) particles.*/\1/p')
    theirs=$(echo "$r" | awk '$1 == "LIGGGHTS" {print $2}')
    case "$s" in
      r*) scene=(--radius-m "${s#r}") ;;
      *) scene=(--particles "$s") ;;
    esac
    for host in arrays rapier; do
      # A bed settled once per size, shared by both hosts and thread counts (its fingerprint
      # excludes them).
      j=$(taskset -c "$cores" "$pidlab" bench dem "${scene[@]}" --steps "$steps" --threads "$t" \
        --host "$host" --bed "$beds/$s.json" --json)
      ours=$(echo "$j" | field "d['particle_steps_per_s'] / 1e6")
      ratio=$(python3 -c "print(f'{$ours / $theirs:.2f}x')")
      integ=$(echo "$j" | field "f\"{1e6 * d['stages']['integrate_s'] / d['stages']['steps']:.1f} ({100 * d['stages']['integrate_s'] / sum(v for k, v in d['stages'].items() if k.endswith('_s')):.0f} %)\"")
      step=$(echo "$j" | field "f\"{1e6 * d['wall_time_s'] / d['steps']:.1f}\"")
      mem=$(echo "$j" | field "f\"{d['bytes_per_particle'] / 1024:.1f}\" if d['bytes_per_particle'] else '?'")
      printf '| %s | %s | %s | %s | %.3f | %s | %s | %s | %s | %s |\n' \
        "$s" "$n" "$host" "$t" "$ours" "$theirs" "$ratio" "$step" "$integ" "$mem" >> "$rows"
    done
  done
  for host in arrays rapier; do
    echo "== Section 3.3 white noise, $host, $t thread(s)" >&2
    j=$(taskset -c "$cores" "$pidlab" bench dem --scene "$root/scenes/paper-sec33-white-noise.toml" \
      --after-s 2 --steps "$sec33_steps" --threads "$t" --host "$host" --json)
    ours=$(echo "$j" | field "d['particle_steps_per_s'] / 1e6")
    integ=$(echo "$j" | field "f\"{1e6 * d['stages']['integrate_s'] / d['stages']['steps']:.1f} ({100 * d['stages']['integrate_s'] / sum(v for k, v in d['stages'].items() if k.endswith('_s')):.0f} %)\"")
    step=$(echo "$j" | field "f\"{1e6 * d['wall_time_s'] / d['steps']:.1f}\"")
    mem=$(echo "$j" | field "f\"{d['bytes_per_particle'] / 1024:.1f}\" if d['bytes_per_particle'] else '?'")
    printf '| sec33 | 200 | %s | %s | %.3f | - | - | %s | %s | %s |\n' \
      "$host" "$t" "$ours" "$step" "$integ" "$mem" >> "$rows"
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
  echo "- annulus scene: riggle (8 baffles, θ = 0.5 sin(2π·2t), E = 1e8 Pa, e = 0.5, μ_s = 0.3,"
  echo "  μ_r = 0.01), settled 0.2 s, then $steps timed steps; sizes \`N\` are the tall-cavity series,"
  echo "  \`rR\` the 20 mm cavity with spheres of radius R m at 16 % filling"
  echo "- sec33: the coupled Section 3.3 scene (white noise, 200 particles, E = 1e9 Pa, dt = 9.2 µs),"
  echo "  settled, 2 s of its record run untimed (the bed in motion), then $sec33_steps timed steps;"
  echo "  no LIGGGHTS counterpart (its structure and ball screw are pidlab's)"
  echo "- host: who holds and integrates pidlab's particles (\`solver.particles\`): \`arrays\`"
  echo "  (pidlab's, the default) or \`rapier\` (one rapier body each, the independent check)"
  echo "- threads: pidlab \`--threads T\` against LIGGGHTS \`mpirun -np T\`, pinned to the first T cores"
  echo "- integrate: the integration's part of pidlab's step (the arrays' pass, or handing the forces"
  echo "  to rapier and \`PhysicsPipeline::step\`), µs per step and share; memory: peak RSS over the"
  echo "  particles"
  echo
  echo "| size | particles | host | threads | pidlab (M particle-steps/s) | LIGGGHTS (M particle-steps/s) | ratio | pidlab µs/step | integrate µs/step (share) | memory (kB/particle) |"
  echo "|---|---|---|---|---|---|---|---|---|---|"
  cat "$rows"
} > "$out"
echo "wrote $out" >&2

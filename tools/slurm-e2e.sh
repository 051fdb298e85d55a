#!/usr/bin/env bash
# End to end through a real Slurm (tools/local-slurm.sh): the quickstart grid sweep
# (scenes/sweeps/quickstart-grid.toml, 2 axes x 3 seeds) as a job array of shards and a collect
# job after it; one array task is killed while it runs and resubmitted alone; the collected table
# must equal, byte for byte, the one `pidlab sweep run` gives on this machine.
#   tools/slurm-e2e.sh [PIDLAB]   # default target/release/pidlab
# Exits non-zero on any difference. Starts and stops the local cluster (only what it started).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
pidlab=$(realpath "${1:-$root/target/release/pidlab}")
sweep="$root/scenes/sweeps/quickstart-grid.toml"
work=$(mktemp -d)
cleanup() { "$root/tools/local-slurm.sh" stop || true; rm -rf "$work"; }
trap cleanup EXIT

echo "== the sweep on this machine"
"$pidlab" sweep run "$sweep" --out "$work/local" --quiet
"$pidlab" sweep collect "$work/local" > /dev/null

echo "== the same sweep through Slurm"
"$root/tools/local-slurm.sh" start
eval "$("$root/tools/local-slurm.sh" env)"
shards=4
"$pidlab" sweep slurm "$sweep" --out "$work/slurm" --shards "$shards" --cpus-per-task 1 --time 30
slurm_dir="$work/slurm/slurm"
state() { scontrol show job "$1" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | head -1; }

# Submit the array held, so that shard 2 can be caught running and killed.
array=$(sbatch --parsable --hold "$slurm_dir/array.sbatch"); array=${array%%;*}
collect=$(sbatch --parsable --dependency=afterok:"$array" --kill-on-invalid-dep=yes "$slurm_dir/collect.sbatch")
collect=${collect%%;*}
scontrol release "$array"
victim="${array}_2"
for _ in $(seq 1 600); do
  s=$(state "$victim")
  [ "$s" = RUNNING ] && break
  if [ "$s" = COMPLETED ]; then echo "shard 2 finished before it could be killed" >&2; exit 1; fi
  sleep 0.05
done
[ "$(state "$victim")" = RUNNING ] || { echo "shard 2 never ran (state $(state "$victim"))" >&2; exit 1; }
sleep 0.5
scancel --signal=KILL "$victim"
echo "killed array task $victim"
# Wait for the array to end; the collect job must be cancelled (its afterok can no longer hold).
for _ in $(seq 1 1200); do
  pending=$(squeue -h -j "$array" -o %i 2>/dev/null | wc -l)
  [ "$pending" -eq 0 ] && break
  sleep 0.1
done
for _ in $(seq 1 100); do
  s=$(state "$collect"); [ "$s" = CANCELLED ] && break; sleep 0.1
done
[ "$(state "$collect")" = CANCELLED ] || { echo "collect job is $(state "$collect"), expected CANCELLED" >&2; exit 1; }
for k in $(seq 0 $((shards - 1))); do
  s=$(state "${array}_$k")
  if [ "$k" -eq 2 ]; then
    case "$s" in CANCELLED|FAILED) ;; *) echo "shard 2 is $s after the kill" >&2; exit 1 ;; esac
  else
    [ "$s" = COMPLETED ] || { echo "shard $k is $s" >&2; exit 1; }
  fi
done
incomplete=$("$pidlab" sweep collect "$work/slurm" --json | python3 -c 'import json,sys; d=json.load(sys.stdin); print(len(d["missing"]) + len(d["failed"]))')
echo "after the kill: $incomplete tasks missing or failed"
[ "$incomplete" -gt 0 ] || { echo "the kill left nothing to redo" >&2; exit 1; }

echo "== resubmit the killed shard alone, then collect"
done_before=$(ls "$work/slurm/tasks"/*/summary.json | wc -l)
stamp="$work/stamp"; touch "$stamp"; sleep 1
again=$(sbatch --parsable --array=2 "$slurm_dir/array.sbatch"); again=${again%%;*}
collect2=$(sbatch --parsable --dependency=afterok:"$again" --kill-on-invalid-dep=yes "$slurm_dir/collect.sbatch")
collect2=${collect2%%;*}
for _ in $(seq 1 1200); do
  s=$(state "$collect2"); case "$s" in COMPLETED|FAILED|CANCELLED|TIMEOUT) break ;; esac; sleep 0.1
done
[ "$(state "${again}_2")" = COMPLETED ] || { echo "resubmitted shard is $(state "${again}_2")" >&2; exit 1; }
[ "$(state "$collect2")" = COMPLETED ] || { echo "collect job is $(state "$collect2")" >&2; exit 1; }
# No finished task was redone: the summaries written before the resubmission are untouched.
redone=$(find "$work/slurm/tasks" -name summary.json -newer "$stamp" | wc -l)
total=$(ls "$work/slurm/tasks"/*/summary.json | wc -l)
echo "summaries: $done_before before, $total after, $redone written by the resubmission"
[ "$redone" -le "$incomplete" ] || { echo "the resubmission rewrote $redone summaries, more than the $incomplete missing" >&2; exit 1; }

echo "== the tables"
cmp "$work/local/results.csv" "$work/slurm/results.csv"
echo "slurm-e2e: the Slurm table equals the local one byte for byte ($(($(wc -l < "$work/local/results.csv") - 1)) tasks)"

#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for the scheduler path of `pidlab sweep slurm`.
#   tools/local-slurm.sh start   # install slurm-wlm and munge if missing, configure, start, wait
#   tools/local-slurm.sh stop    # stop only the daemons this script started
#   tools/local-slurm.sh env     # print `export SLURM_CONF=...` for sbatch, squeue, scontrol
# The configuration lives in $PIDLAB_SLURM_DIR (default /tmp/pidlab-slurm), never in /etc/slurm:
# clients find it through SLURM_CONF. Needs root (apt-get, munged, slurmd). Tested with Debian's
# Slurm 22.05 (bookworm) without systemd. Notes that matter:
# - the controller is named `<host>(127.0.0.1)` and the node has NodeAddr=127.0.0.1, slurmd is
#   started with -N <host>: no name lookup is needed;
# - /run/munge must exist and belong to munge before munged starts;
# - DependencyParameters=kill_invalid_depend: a job whose afterok dependency can no longer be
#   met is cancelled instead of pending for ever.
set -euo pipefail
dir=${PIDLAB_SLURM_DIR:-/tmp/pidlab-slurm}
conf="$dir/slurm.conf"
host=$(hostname -s)

need_root() {
  if [ "$(id -u)" -ne 0 ]; then echo "local-slurm.sh: needs root (apt-get, munged, slurmd)" >&2; exit 2; fi
}

install() {
  if command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v munged >/dev/null; then
    return
  fi
  echo "local-slurm.sh: installing slurm-wlm and munge" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
}

configure() {
  mkdir -p "$dir/spool/ctld" "$dir/spool/d" "$dir/log"
  local cpus mem
  cpus=$(nproc)
  mem=$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)
  cat > "$conf" <<CONF
# Written by tools/local-slurm.sh: one node on this machine.
ClusterName=pidlab-local
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
StateSaveLocation=$dir/spool/ctld
SlurmdSpoolDir=$dir/spool/d
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldPort=6817
SlurmdPort=6818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
DependencyParameters=kill_invalid_depend
ReturnToService=2
MpiDefault=none
MinJobAge=3600
KillWait=5
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
}

start_munge() {
  if pgrep -x munged >/dev/null; then return; fi
  if [ ! -s /etc/munge/munge.key ]; then
    mkdir -p /etc/munge
    dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
    chown munge:munge /etc/munge/munge.key
    chmod 400 /etc/munge/munge.key
  fi
  mkdir -p /run/munge /var/log/munge /var/lib/munge
  chown munge:munge /run/munge /var/log/munge /var/lib/munge
  chmod 755 /run/munge
  runuser -u munge -- /usr/sbin/munged
  echo munged >> "$dir/started"
}

start() {
  need_root
  install
  mkdir -p "$dir"
  # What this script started and has not stopped yet (a second start adds to it).
  touch "$dir/started"
  configure
  start_munge
  if ! pgrep -x slurmctld >/dev/null; then
    slurmctld -f "$conf"
    echo slurmctld >> "$dir/started"
  fi
  if ! pgrep -x slurmd >/dev/null; then
    slurmd -f "$conf" -N "$host"
    echo slurmd >> "$dir/started"
  fi
  export SLURM_CONF="$conf"
  for _ in $(seq 1 120); do
    state=$(sinfo -h -n "$host" -o %T 2>/dev/null | head -1 || true)
    case "$state" in
      idle|mixed|allocated) echo "local-slurm.sh: node $host is $state (SLURM_CONF=$conf)" >&2; return ;;
      down*|drain*) scontrol update nodename="$host" state=resume >/dev/null 2>&1 || true ;;
    esac
    sleep 0.5
  done
  echo "local-slurm.sh: the node did not become idle; see $dir/log" >&2
  exit 1
}

stop() {
  [ -f "$dir/started" ] || { echo "local-slurm.sh: nothing started here" >&2; return; }
  # In reverse order of starting, only what this script started.
  tac "$dir/started" | while read -r d; do
    case "$d" in
      slurmd) [ -f "$dir/slurmd.pid" ] && kill "$(cat "$dir/slurmd.pid")" 2>/dev/null || true ;;
      slurmctld) [ -f "$dir/slurmctld.pid" ] && kill "$(cat "$dir/slurmctld.pid")" 2>/dev/null || true ;;
      munged) pkill -x munged 2>/dev/null || true ;;
    esac
  done
  rm -f "$dir/started"
  echo "local-slurm.sh: stopped" >&2
}

case "${1:-}" in
  start) start ;;
  stop) stop ;;
  env) echo "export SLURM_CONF=$conf" ;;
  *) echo "usage: tools/local-slurm.sh start|stop|env" >&2; exit 2 ;;
esac

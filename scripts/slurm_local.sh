#!/usr/bin/env bash
# A one-node Slurm on this machine (munge, slurmctld, slurmd as root), for the tests and for
# trying `studies.cluster.slurm` without a cluster. Debian packages: slurm-wlm, munge.
#
#   bash scripts/slurm_local.sh start   # idempotent; prints the SLURM_CONF to export
#   bash scripts/slurm_local.sh stop
#
# State, spool, logs and slurm.conf live in $DEM_SLURM_DIR (default /tmp/dem_slurm). Exit status
# 3 with one line on stderr when Slurm cannot start here (packages missing, no root).
set -euo pipefail
DIR="${DEM_SLURM_DIR:-/tmp/dem_slurm}"
CONF="$DIR/slurm.conf"
export SLURM_CONF="$CONF"

fail() { echo "slurm_local: $*" >&2; exit 3; }

start() {
  for exe in munged slurmctld slurmd sinfo sbatch; do
    command -v "$exe" >/dev/null || [ -x "/usr/sbin/$exe" ] || fail "$exe not found (apt-get install slurm-wlm munge)"
  done
  [ "$(id -u)" = 0 ] || fail "needs root (slurmd runs jobs as their users)"
  if sinfo -h >/dev/null 2>&1 && [ -f "$CONF" ]; then echo "SLURM_CONF=$CONF"; return 0; fi
  # A fresh controller starts from an empty state: jobs left by an earlier one would hold the node.
  if ! pgrep -x slurmctld >/dev/null; then rm -rf "$DIR/state" "$DIR/spool"; fi
  mkdir -p "$DIR"/{state,spool,log}
  local host cpus mem
  host="$(hostname -s)"
  cpus="$(nproc)"
  mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 1024 ))
  cat > "$CONF" <<EOF
ClusterName=dem-local
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$DIR/log/jobcomp.txt
MinJobAge=3600
KillWait=30
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
  # munge: a key once, then the daemon (it refuses to start twice, which is fine)
  [ -f /etc/munge/munge.key ] || /usr/sbin/mungekey --create >/dev/null 2>&1 || fail "cannot create /etc/munge/munge.key"
  mkdir -p /run/munge /var/log/munge /var/lib/munge
  chown -R munge:munge /etc/munge /run/munge /var/log/munge /var/lib/munge 2>/dev/null || true
  munge -n >/dev/null 2>&1 || /usr/sbin/munged --force >/dev/null 2>&1 || true
  munge -n >/dev/null 2>&1 || fail "munged does not answer"
  pgrep -x slurmctld >/dev/null || /usr/sbin/slurmctld -f "$CONF" || fail "slurmctld did not start ($DIR/log)"
  pgrep -x slurmd >/dev/null || /usr/sbin/slurmd -f "$CONF" || fail "slurmd did not start ($DIR/log)"
  for _ in $(seq 1 30); do
    if sinfo -h -o '%T' 2>/dev/null | grep -qE '^idle|^mixed|^allocated'; then echo "SLURM_CONF=$CONF"; return 0; fi
    sleep 1
  done
  fail "the node did not come up within 30 s (see $DIR/log)"
}

stop() {
  pkill -x slurmd 2>/dev/null || true
  pkill -x slurmctld 2>/dev/null || true
}

case "${1:-start}" in
  start) start ;;
  stop) stop ;;
  *) echo "usage: $0 start|stop" >&2; exit 2 ;;
esac

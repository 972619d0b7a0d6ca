#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for scripts/test-slurm.sh: munged, slurmctld
# and slurmd from the distribution's packages, no systemd.
#
#   scripts/slurm/local-cluster.sh start   # install what is missing, configure, start, wait for an idle node
#   scripts/slurm/local-cluster.sh stop    # stop only the daemons `start` started
#
# Root only (it installs packages and writes /etc/slurm/slurm.conf). The PIDs of the
# daemons it starts are kept in /run/hil-slurm; `stop` signals those and nothing else.
set -euo pipefail
state=/run/hil-slurm
run=/run/slurm
log() { echo "[local-cluster] $*" >&2; }
die() { log "error: $*"; exit 1; }
alive() { [ -n "${1:-}" ] && [ "$(cat "/proc/$1/comm" 2>/dev/null)" = "$2" ]; }
wait_for() { # SECONDS CMD...
  local n=$(($1 * 5)); shift
  for _ in $(seq 1 "$n"); do "$@" >/dev/null 2>&1 && return 0; sleep 0.2; done
  return 1
}
[ "$(id -u)" = 0 ] || die "run as root"

start() {
  mkdir -p "$state"
  if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null \
     || ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
    log "installing slurmctld slurmd slurm-client munge"
    # Package scripts must not start services: this script starts the daemons itself.
    local policy=""
    if [ ! -e /usr/sbin/policy-rc.d ]; then
      printf '#!/bin/sh\nexit 101\n' > /usr/sbin/policy-rc.d
      chmod 755 /usr/sbin/policy-rc.d
      policy=/usr/sbin/policy-rc.d
    fi
    DEBIAN_FRONTEND=noninteractive apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      slurmctld slurmd slurm-client munge >/dev/null
    [ -z "$policy" ] || rm -f "$policy"
  fi
  # munge: a key, a socket directory (no systemd makes /run/munge), the daemon.
  mkdir -p /etc/munge /run/munge /var/log/munge /var/lib/munge
  [ -s /etc/munge/munge.key ] || dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 status=none
  chown munge:munge /etc/munge /etc/munge/munge.key /run/munge /var/log/munge /var/lib/munge
  chmod 700 /etc/munge /var/log/munge /var/lib/munge
  chmod 755 /run/munge
  chmod 400 /etc/munge/munge.key
  if ! (munge -n | unmunge) >/dev/null 2>&1; then
    runuser -u munge -- /usr/sbin/munged
    wait_for 10 sh -c 'munge -n | unmunge' || die "munge does not work (/var/log/munge/munged.log)"
    cat /run/munge/munged.pid > "$state/munged.pid"
  fi
  local host node
  host=$(hostname -s)
  node=$(slurmd -C | head -1)
  case "$node" in NodeName=*) ;; *) die "unexpected slurmd -C output: $node" ;; esac
  node="NodeName=$host ${node#NodeName=* }"
  mkdir -p /etc/slurm "$run" /var/lib/slurm/slurmctld /var/lib/slurm/slurmd /var/log/slurm
  chown slurm:slurm "$run" /var/lib/slurm/slurmctld /var/log/slurm
  cat > /etc/slurm/slurm.conf <<CONF
# written by hil's scripts/slurm/local-cluster.sh: one node, this machine
ClusterName=hil-local
SlurmctldHost=$host(127.0.0.1)
SlurmUser=slurm
AuthType=auth/munge
StateSaveLocation=/var/lib/slurm/slurmctld
SlurmdSpoolDir=/var/lib/slurm/slurmd
SlurmctldPidFile=$run/slurmctld.pid
SlurmdPidFile=$run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
MaxArraySize=1001
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
  if ! alive "$(cat $run/slurmctld.pid 2>/dev/null)" slurmctld; then
    slurmctld
    wait_for 60 sh -c 'scontrol ping | grep -q "is UP"' || { tail -20 /var/log/slurm/slurmctld.log >&2; die "slurmctld did not come up"; }
    cat "$run/slurmctld.pid" > "$state/slurmctld.pid"
  fi
  if ! alive "$(cat $run/slurmd.pid 2>/dev/null)" slurmd; then
    slurmd -N "$host"
    wait_for 10 test -s "$run/slurmd.pid" || { tail -20 /var/log/slurm/slurmd.log >&2; die "slurmd did not start"; }
    cat "$run/slurmd.pid" > "$state/slurmd.pid"
  fi
  for _ in $(seq 1 120); do
    case "$(sinfo -h -N -n "$host" -o %T 2>/dev/null | head -1)" in
      idle|mixed|allocated|completing) log "node $host is up ($(slurmd -V))"; return 0 ;;
      down*|drain*) scontrol update NodeName="$host" State=RESUME >/dev/null 2>&1 || true ;;
    esac
    sleep 0.5
  done
  tail -20 /var/log/slurm/slurmd.log >&2
  die "node $host did not become idle"
}

stop_one() {
  local f="$state/$1.pid" pid
  [ -s "$f" ] || return 0
  pid=$(cat "$f")
  if alive "$pid" "$1"; then
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 1 50); do alive "$pid" "$1" || break; sleep 0.2; done
    alive "$pid" "$1" && kill -KILL "$pid" 2>/dev/null
  fi
  rm -f "$f"
}

stop() {
  stop_one slurmd
  stop_one slurmctld
  rm -f "$run/slurmd.pid" "$run/slurmctld.pid"
  stop_one munged
  log "stopped what start started"
}

case "${1:-}" in
  start) start ;;
  stop) stop ;;
  *) echo "usage: $0 start|stop" >&2; exit 2 ;;
esac

#!/usr/bin/env bash
# A single-node SLURM cluster on this machine, for the end-to-end test of
# `ribbon slurm` (tests/slurm.rs) and for trying the commands by hand.
#
#   scripts/slurm-local.sh start    install (apt) if needed, configure, start munged, slurmctld, slurmd
#   scripts/slurm-local.sh stop     SIGTERM the three daemons (by their pid files), wait for them
#   scripts/slurm-local.sh status   say whether each daemon runs; sinfo
#   scripts/slurm-local.sh env      print `export SLURM_CONF=...` (eval it in your shell)
#
# Everything lives under $RIBBON_SLURM_DIR (default /tmp/ribbon-slurm): slurm.conf,
# state and spool folders, logs, pid files. The client commands find the
# cluster through SLURM_CONF=$RIBBON_SLURM_DIR/slurm.conf (the test sets it to
# that path when it is unset). `start` is idempotent: daemons already running
# are left alone. Needs root (apt-get, munged, slurmd); uses sudo when not root.
# No systemd: the packages' services are kept from starting with a
# policy-rc.d that returns 101, and the daemons are started directly.
set -euo pipefail

dir="${RIBBON_SLURM_DIR:-/tmp/ribbon-slurm}"
conf="$dir/slurm.conf"

if [ "$(id -u)" -eq 0 ]; then
    as_root() { "$@"; }
elif command -v sudo > /dev/null; then
    as_root() { sudo "$@"; }
else
    echo "slurm-local.sh: needs root (or sudo) to install and run the daemons" >&2
    exit 1
fi

log() { echo "slurm-local: $*" >&2; }

pid_alive() { [ -s "$1" ] && kill -0 "$(cat "$1")" 2> /dev/null; }

install() {
    if command -v slurmctld > /dev/null && command -v slurmd > /dev/null \
        && command -v sbatch > /dev/null && command -v munged > /dev/null; then
        return
    fi
    log "installing slurmctld slurmd slurm-client munge (apt-get)"
    # Keep the packages' init scripts from starting (or failing to start) services.
    local prc=/usr/sbin/policy-rc.d created=0
    if [ ! -e "$prc" ]; then
        printf '#!/bin/sh\nexit 101\n' | as_root tee "$prc" > /dev/null
        as_root chmod +x "$prc"
        created=1
    fi
    local ok=0
    as_root env DEBIAN_FRONTEND=noninteractive apt-get update -qq \
        && as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
            --no-install-recommends slurmctld slurmd slurm-client munge > /dev/null \
        && ok=1
    if [ "$created" = 1 ]; then as_root rm -f "$prc"; fi
    if [ "$ok" != 1 ]; then
        log "apt-get install failed"
        exit 1
    fi
}

configure() {
    as_root mkdir -p "$dir/state" "$dir/spool" "$dir/log" "$dir/run"
    local cpus mem
    cpus="$(nproc)"
    # Memory is not a consumable here (CR_Core); declare a modest amount so
    # slurmd never marks the node invalid for having less than configured.
    mem=1024
    as_root tee "$conf" > /dev/null << EOF
# Written by scripts/slurm-local.sh: a single-node cluster for tests.
ClusterName=ribbon-local
SlurmctldHost=localhost
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
SchedulerType=sched/backfill
ReturnToService=2
MpiDefault=none
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/run/slurmctld.pid
SlurmdPidFile=$dir/run/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldPort=6817
SlurmdPort=6818
MaxArraySize=1001
MinJobAge=300
KillWait=5
SchedulerParameters=sched_interval=2
NodeName=localhost CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
}

start_munge() {
    if pid_alive /run/munge/munged.pid; then
        return
    fi
    as_root mkdir -p /run/munge /var/lib/munge /var/log/munge /etc/munge
    as_root chown munge:munge /run/munge /var/lib/munge /var/log/munge
    as_root chmod 0755 /run/munge
    if [ ! -s /etc/munge/munge.key ]; then
        as_root dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    fi
    as_root chown munge:munge /etc/munge/munge.key
    as_root chmod 0400 /etc/munge/munge.key
    as_root runuser -u munge -- /usr/sbin/munged --pid-file=/run/munge/munged.pid
}

wait_for() {
    # wait_for SECONDS DESCRIPTION COMMAND...
    local secs="$1" what="$2"
    shift 2
    local i
    for ((i = 0; i < secs * 10; i++)); do
        if "$@" > /dev/null 2>&1; then return 0; fi
        sleep 0.1
    done
    log "$what did not come up within ${secs}s; logs in $dir/log"
    tail -n 20 "$dir/log/"*.log >&2 || true
    return 1
}

node_idle() { sinfo -h -N -o '%T' | grep -Eq '^(idle|mixed|allocated)'; }

start() {
    install
    configure
    export SLURM_CONF="$conf"
    start_munge
    wait_for 10 munged munge -n
    if ! pid_alive "$dir/run/slurmctld.pid"; then
        as_root env SLURM_CONF="$conf" /usr/sbin/slurmctld -c
    fi
    wait_for 20 slurmctld scontrol ping
    if ! pid_alive "$dir/run/slurmd.pid"; then
        as_root env SLURM_CONF="$conf" /usr/sbin/slurmd -N localhost
    fi
    wait_for 30 slurmd node_idle
    log "cluster up: $(sinfo -h -o '%P %D nodes, %c CPUs, %T')"
    echo "export SLURM_CONF=$conf"
}

stop_one() {
    # stop_one NAME PIDFILE
    local name="$1" pidfile="$2" pid i
    if ! pid_alive "$pidfile"; then
        return
    fi
    pid="$(cat "$pidfile")"
    as_root kill -TERM "$pid" 2> /dev/null || true
    for ((i = 0; i < 100; i++)); do
        if ! kill -0 "$pid" 2> /dev/null; then
            return
        fi
        sleep 0.1
    done
    log "$name (pid $pid) did not stop on SIGTERM within 10 s; sending SIGKILL"
    as_root kill -KILL "$pid" 2> /dev/null || true
}

stop() {
    stop_one slurmd "$dir/run/slurmd.pid"
    stop_one slurmctld "$dir/run/slurmctld.pid"
    stop_one munged /run/munge/munged.pid
    log "stopped"
}

status() {
    local name pidfile
    for name in munged slurmctld slurmd; do
        case "$name" in
            munged) pidfile=/run/munge/munged.pid ;;
            *) pidfile="$dir/run/$name.pid" ;;
        esac
        if pid_alive "$pidfile"; then
            echo "$name: running (pid $(cat "$pidfile"))"
        else
            echo "$name: not running"
        fi
    done
    if [ -f "$conf" ] && pid_alive "$dir/run/slurmctld.pid"; then
        SLURM_CONF="$conf" sinfo || true
    fi
}

case "${1:-}" in
    start) start ;;
    stop) stop ;;
    status) status ;;
    env) echo "export SLURM_CONF=$conf" ;;
    *)
        echo "usage: $0 start|stop|status|env" >&2
        exit 2
        ;;
esac

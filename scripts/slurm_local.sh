#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for the tests of `tagrasp batch` (app/tests/batch.rs).
#
#   bash scripts/slurm_local.sh start    install slurm-wlm and munge if missing, start the cluster
#   bash scripts/slurm_local.sh status   exit 0 when it answers, 1 when not
#   bash scripts/slurm_local.sh stop     stop its daemons and remove its folder
#   bash scripts/slurm_local.sh conf     print the path of its slurm.conf
#
# Everything lives in one folder, $TAGRASP_SLURM_DIR (default: $TMPDIR or /tmp, then
# tagrasp-slurm): a munge key generated at start, munged (as the munge user) on its own socket,
# slurmctld and slurmd (SlurmUser=root) on ports 16817/16818, proctrack/linuxproc, task/none,
# select/cons_tres, one partition `debug` with this node's CPUs from nproc, state, spool and logs.
# A system Slurm or munge, if any, is left alone: the clients reach this cluster only through
# SLURM_CONF=<folder>/slurm.conf, which `start` prints and `scripts/test.sh` exports. Needs root
# (munged runs as the munge user, the Slurm daemons as root).
set -euo pipefail

dir=${TAGRASP_SLURM_DIR:-${TMPDIR:-/tmp}/tagrasp-slurm}
conf=$dir/slurm.conf
host=$(hostname -s)

say() { echo "slurm_local: $*" >&2; }

install_if_missing() {
    local missing=()
    for p in slurm-wlm munge; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
    done
    if [ ${#missing[@]} -gt 0 ]; then
        say "installing ${missing[*]}"
        local sudo=""
        [ "$(id -u)" -ne 0 ] && sudo="sudo"
        $sudo apt-get update -qq
        DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
    fi
}

# Whether the cluster answers and its node takes jobs.
is_up() {
    [ -f "$conf" ] || return 1
    SLURM_CONF=$conf timeout 10 scontrol ping 2>/dev/null | grep -q "is UP" || return 1
    SLURM_CONF=$conf timeout 10 sinfo --noheader --responding -o %t 2>/dev/null | grep -Eq '^(idle|mix|alloc)'
}

# Stops the daemon whose pid file is $1 and waits for it to end (at most 10 s, then SIGKILL).
stop_daemon() {
    local pid_file=$1 pid
    [ -f "$pid_file" ] || return 0
    pid=$(cat "$pid_file" 2>/dev/null || true)
    if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then
        kill "$pid" 2>/dev/null || true
        for _ in $(seq 100); do
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.1
        done
        kill -0 "$pid" 2>/dev/null && kill -9 "$pid" 2>/dev/null || true
    fi
    rm -f "$pid_file"
}

stop() {
    [ -d "$dir" ] || return 0
    stop_daemon "$dir/slurmd.pid"
    stop_daemon "$dir/slurmctld.pid"
    stop_daemon "$dir/munge/munged.pid"
    rm -rf "$dir"
    say "stopped"
}

write_conf() {
    cat >"$conf" <<EOF
# Written by scripts/slurm_local.sh: a one-node cluster for the tests.
ClusterName=tagrasp
SlurmctldHost=$host
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
KillWait=5
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
}

start() {
    if is_up; then
        say "already running (SLURM_CONF=$conf)"
        echo "export SLURM_CONF=$conf"
        return 0
    fi
    stop
    install_if_missing
    mkdir -p "$dir/state" "$dir/spool" "$dir/log" "$dir/munge"
    chmod 755 "$dir"
    # munged's socket folder: the munge user's, reachable (not readable) by the Slurm daemons
    # and clients.
    chown munge:munge "$dir/munge"
    chmod 711 "$dir/munge"
    # A fresh key for this cluster only.
    dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
    chown munge:munge "$dir/munge/munge.key"
    chmod 400 "$dir/munge/munge.key"
    runuser -u munge -- /usr/sbin/munged \
        --socket="$dir/munge/munge.socket" \
        --key-file="$dir/munge/munge.key" \
        --pid-file="$dir/munge/munged.pid" \
        --log-file="$dir/munge/munged.log" \
        --seed-file="$dir/munge/munged.seed"
    write_conf
    SLURM_CONF=$conf slurmctld -f "$conf"
    SLURM_CONF=$conf slurmd -f "$conf"
    for _ in $(seq 60); do
        if is_up; then
            say "up: node $host with $(nproc) CPUs (SLURM_CONF=$conf)"
            echo "export SLURM_CONF=$conf"
            return 0
        fi
        sleep 0.5
    done
    say "the cluster did not come up in 30 s; its logs:"
    tail -n 20 "$dir/log/slurmctld.log" "$dir/log/slurmd.log" "$dir/munge/munged.log" >&2 || true
    stop
    return 1
}

case ${1:-} in
    start) start ;;
    stop) stop ;;
    status) is_up ;;
    conf) echo "$conf" ;;
    *)
        echo "usage: bash scripts/slurm_local.sh start|status|stop|conf" >&2
        exit 2
        ;;
esac

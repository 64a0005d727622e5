#!/usr/bin/env bash
# A one-node Slurm cluster on this host, for trying `cosim campaign slurm --submit` for real
# (CI: scripts/slurm-campaign-check.sh).
#
#   scripts/slurm-cluster.sh start    install slurm-wlm and munge when missing (apt-get, root),
#                                     start munged (as user munge), slurmctld and slurmd
#   scripts/slurm-cluster.sh env      print `export SLURM_CONF=...` for sbatch, srun, sinfo
#   scripts/slurm-cluster.sh status   the daemons' pids and whether they are alive, sinfo
#   scripts/slurm-cluster.sh stop     cancel the cluster's jobs, stop exactly the daemons
#                                     `start` started (by pid), remove the temporary folder
#
# Everything of the cluster lives in one temporary folder (configuration, munge socket, state,
# spool, logs); the state file (SLURM_CLUSTER_STATE, default /tmp/pmpc-slurm-cluster.state)
# names it and the daemons' pids. Accounting is off (no slurmdbd, no sacct): jobs are followed
# with squeue. The daemons run as root (SlurmUser=root), munged as user munge with the
# system's key (/etc/munge/munge.key, created when missing). Ports: SLURM_CLUSTER_PORT
# (default 6817) for slurmctld and the next one for slurmd.
#
# Exit status: 0 done; 1 a failure (what failed is printed, with the daemon's log); 2 a bad
# subcommand or `start` while a cluster of this state file runs.
set -euo pipefail

STATE=${SLURM_CLUSTER_STATE:-/tmp/pmpc-slurm-cluster.state}
PORT=${SLURM_CLUSTER_PORT:-6817}
MUNGE_KEY=/etc/munge/munge.key

die() {
    echo "slurm-cluster: $*" >&2
    exit 1
}

# Installs the Debian packages when one of the programs is missing.
install_if_missing() {
    local missing=0 p
    for p in slurmctld slurmd sbatch srun squeue sinfo scancel munged mungekey; do
        command -v "$p" >/dev/null 2>&1 || missing=1
    done
    [ "$missing" = 0 ] && return 0
    [ "$(id -u)" = 0 ] || die "slurm-wlm or munge is not installed and installing needs root"
    echo "slurm-cluster: installing slurm-wlm and munge (apt-get)"
    # The packages' maintainer scripts would start their services on a host with an init
    # system: the cluster's daemons are this script's, started below.
    DEBIAN_FRONTEND=noninteractive apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        slurm-wlm munge >/dev/null || die "apt-get install slurm-wlm munge failed"
}

# The munge key, created when missing (munged refuses a key others can read).
ensure_munge_key() {
    if [ ! -s "$MUNGE_KEY" ]; then
        echo "slurm-cluster: creating $MUNGE_KEY"
        install -d -o munge -g munge -m 0700 "$(dirname "$MUNGE_KEY")"
        mungekey --create --keyfile="$MUNGE_KEY"
    fi
    chown munge:munge "$MUNGE_KEY"
    chmod 0400 "$MUNGE_KEY"
}

# Reads the state file into DIR, MUNGED, SLURMCTLD, SLURMD; false when there is none.
read_state() {
    [ -f "$STATE" ] || return 1
    DIR=$(sed -n 's/^dir=//p' "$STATE")
    MUNGED=$(sed -n 's/^munged=//p' "$STATE")
    SLURMCTLD=$(sed -n 's/^slurmctld=//p' "$STATE")
    SLURMD=$(sed -n 's/^slurmd=//p' "$STATE")
    return 0
}

# True when pid $1 is alive and runs program $2 (a pid reused by another program is not
# ours; a zombie, which keeps its name, is dead).
is_ours() {
    local pid=$1 name=$2 stat
    [ -n "$pid" ] && [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$name" ] || return 1
    stat=$(cat "/proc/$pid/stat" 2>/dev/null) || return 1
    # The state is the field after the command name's closing parenthesis.
    stat=${stat##*) }
    [ "${stat%% *}" != Z ]
}

# Fails when something listens on TCP port $1 of this host (another cluster's slurmctld
# would answer this one's clients).
port_free() {
    if (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; then
        die "port $1 is in use (another Slurm?); set SLURM_CLUSTER_PORT to a free one"
    fi
}

# Waits up to $2 s for file $1 to exist.
wait_for_file() {
    local i
    for ((i = 0; i < $2 * 10; i++)); do
        [ -e "$1" ] && return 0
        sleep 0.1
    done
    return 1
}

write_conf() {
    local host cpus mem_mb
    host=$(hostname -s)
    cpus=$(nproc)
    # RealMemory a little under the total, so slurmd never reports less than configured.
    mem_mb=$(free -m | awk '/^Mem:/ { print int($2 * 0.9) }')
    cat >"$DIR/slurm.conf" <<EOF
# Written by scripts/slurm-cluster.sh: a one-node cluster, accounting off.
ClusterName=pmpc
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$DIR/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/slurmctld.log
SlurmdLogFile=$DIR/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MaxArraySize=1001
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
}

# Prints the last lines of a daemon's log and fails.
daemon_failed() {
    echo "slurm-cluster: $1 did not start; the end of $2:" >&2
    tail -n 20 "$2" >&2 2>/dev/null || true
    exit 1
}

start() {
    if read_state; then
        if is_ours "$SLURMCTLD" slurmctld || is_ours "$SLURMD" slurmd || is_ours "$MUNGED" munged; then
            echo "slurm-cluster: a cluster of $STATE is running (folder $DIR); stop it first" >&2
            exit 2
        fi
        # A stale state file of a cluster that died: its folder goes (only one of ours).
        remove_dir
        rm -f -- "$STATE"
    fi
    install_if_missing
    port_free "$PORT"
    port_free "$((PORT + 1))"
    ensure_munge_key
    DIR=$(mktemp -d /tmp/pmpc-slurm.XXXXXX)
    chmod 0755 "$DIR"
    mkdir -p "$DIR/state" "$DIR/spool"
    install -d -o munge -g munge -m 0755 "$DIR/munge"
    MUNGED='' SLURMCTLD='' SLURMD=''
    save_state
    # Any failure from here on stops what was started and leaves nothing behind.
    trap 'echo "slurm-cluster: start failed; stopping what it started" >&2; stop_daemons; remove_dir; rm -f -- "$STATE"' EXIT
    write_conf
    export SLURM_CONF=$DIR/slurm.conf

    # setpriv and the daemons' foreground flags: `$!` is the daemon's own pid.
    setpriv --reuid=munge --regid=munge --init-groups \
        munged --foreground --key-file="$MUNGE_KEY" --socket="$DIR/munge/munge.socket" \
        --pid-file="$DIR/munge/munged.pid" --seed-file="$DIR/munge/munged.seed" \
        --log-file="$DIR/munge/munged.log" </dev/null >"$DIR/munged.out" 2>&1 &
    MUNGED=$!
    save_state
    wait_for_file "$DIR/munge/munge.socket" 10 || daemon_failed munged "$DIR/munge/munged.log"

    slurmctld -D -f "$SLURM_CONF" </dev/null >"$DIR/slurmctld.out" 2>&1 &
    SLURMCTLD=$!
    save_state
    slurmd -D -f "$SLURM_CONF" -N "$(hostname -s)" </dev/null >"$DIR/slurmd.out" 2>&1 &
    SLURMD=$!
    save_state

    local i state=''
    for ((i = 0; i < 300; i++)); do
        is_ours "$SLURMCTLD" slurmctld || daemon_failed slurmctld "$DIR/slurmctld.log"
        is_ours "$SLURMD" slurmd || daemon_failed slurmd "$DIR/slurmd.log"
        state=$(sinfo -h -N -o '%t' 2>/dev/null | head -n 1 || true)
        case "$state" in idle | mix | alloc) break ;; esac
        sleep 0.1
    done
    case "$state" in
    idle | mix | alloc) ;;
    *) daemon_failed "the node (state '${state:-none}' after 30 s)" "$DIR/slurmd.log" ;;
    esac
    trap - EXIT
    echo "slurm-cluster: up (folder $DIR; munged $MUNGED, slurmctld $SLURMCTLD, slurmd $SLURMD)"
    echo "export SLURM_CONF=$SLURM_CONF"
}

save_state() {
    printf 'dir=%s\nmunged=%s\nslurmctld=%s\nslurmd=%s\n' "$DIR" "$MUNGED" "$SLURMCTLD" "$SLURMD" \
        >"$STATE.tmp"
    mv "$STATE.tmp" "$STATE"
}

# Sends TERM to pid $1 when it runs $2, waits up to 10 s, then KILL.
stop_one() {
    local pid=$1 name=$2 i
    is_ours "$pid" "$name" || return 0
    kill -TERM "$pid" 2>/dev/null || true
    for ((i = 0; i < 100; i++)); do
        is_ours "$pid" "$name" || return 0
        sleep 0.1
    done
    echo "slurm-cluster: $name ($pid) still runs after 10 s; killing it" >&2
    kill -KILL "$pid" 2>/dev/null || true
}

# Cancels the cluster's jobs (their processes belong to slurmstepd, which slurmd started),
# then stops the daemons in the reverse order of their start.
stop_daemons() {
    local i
    if is_ours "$SLURMCTLD" slurmctld && [ -f "$DIR/slurm.conf" ]; then
        export SLURM_CONF=$DIR/slurm.conf
        if [ -n "$(squeue -h -o %i 2>/dev/null || true)" ]; then
            scancel --full --quiet $(squeue -h -o %i) 2>/dev/null || true
            for ((i = 0; i < 100; i++)); do
                [ -z "$(squeue -h -o %i 2>/dev/null || true)" ] && break
                sleep 0.1
            done
        fi
    fi
    stop_one "$SLURMD" slurmd
    stop_one "$SLURMCTLD" slurmctld
    stop_one "$MUNGED" munged
}

# Removes the cluster's folder DIR, when it is one `start` makes.
remove_dir() {
    case "$DIR" in
    /tmp/pmpc-slurm.*) rm -rf -- "$DIR" ;;
    '') ;;
    *) echo "slurm-cluster: not removing $DIR (not a folder this script makes)" >&2 ;;
    esac
}

stop() {
    if ! read_state; then
        echo "slurm-cluster: no cluster ($STATE does not exist)"
        return 0
    fi
    stop_daemons
    remove_dir
    rm -f -- "$STATE"
    echo "slurm-cluster: stopped"
}

status() {
    if ! read_state; then
        echo "slurm-cluster: no cluster ($STATE does not exist)"
        return 1
    fi
    local up=0 name pid
    echo "folder $DIR"
    for name in munged slurmctld slurmd; do
        case $name in
        munged) pid=$MUNGED ;;
        slurmctld) pid=$SLURMCTLD ;;
        slurmd) pid=$SLURMD ;;
        esac
        if is_ours "$pid" "$name"; then
            echo "$name $pid running"
        else
            echo "$name ${pid:-?} not running"
            up=1
        fi
    done
    if [ "$up" = 0 ]; then
        SLURM_CONF=$DIR/slurm.conf sinfo
    fi
    return "$up"
}

case "${1:-}" in
start) start ;;
stop) stop ;;
status) status ;;
env)
    read_state || die "no cluster ($STATE does not exist)"
    echo "export SLURM_CONF=$DIR/slurm.conf"
    ;;
*)
    echo "usage: $0 start|stop|status|env" >&2
    exit 2
    ;;
esac

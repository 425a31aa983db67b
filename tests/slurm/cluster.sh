#!/usr/bin/env bash
# A private, single-node Slurm cluster for tests: Debian's slurm-wlm + munge,
# started without systemd, everything under one state directory.
#
# Usage:
#   eval "$(tests/slurm/cluster.sh start)"   # installs what is missing, starts munged,
#                                            # slurmctld, slurmd; waits for the node to
#                                            # be idle; prints `export SLURM_CONF=...`
#   tests/slurm/cluster.sh env               # print the exports again
#   tests/slurm/cluster.sh status            # sinfo/squeue of the private cluster
#   tests/slurm/cluster.sh logs              # print the daemons' logs
#   tests/slurm/cluster.sh stop              # cancel jobs, stop every daemon started
#   tests/slurm/cluster.sh install           # only install the packages
#
# stdout carries only the `export` lines (for eval); all messages go to stderr.
#
# Environment:
#   SLURM_TEST_DIR        state directory (default: a new mktemp -d, removed by stop)
#   SLURM_TEST_KEEP=1     stop keeps the state directory (logs) even if start created it
#                         (a directory created here is root-owned; $SLURM_TEST_WORK, i.e.
#                         $SLURM_TEST_DIR/work, belongs to the invoking user)
#   SLURM_TEST_TIMEOUT    seconds to wait for each daemon / the idle node (default 60)
#   SLURM_TEST_NODE_NAME  node name (default: `hostname -s`; slurmd is started with -N,
#                         SlurmctldHost is always `hostname -s`, as slurmctld requires)
#   SLURM_TEST_PORT       slurmctld port; slurmd uses PORT+1 (default: a free pair
#                         picked in 20000-29999)
#   SLURM_TEST_NO_INSTALL=1  never run apt-get (fail if something is missing)
#
# Needs root, or a user with passwordless sudo (daemons run as root / munge).
set -euo pipefail

TIMEOUT=${SLURM_TEST_TIMEOUT:-60}

log() { printf '[slurm-test] %s\n' "$*" >&2; }
die() { printf '[slurm-test] ERROR: %s\n' "$*" >&2; exit 1; }

# ---------------------------------------------------------------- privileges
SUDO=()
setup_privileges() {
    if [ "$(id -u)" -eq 0 ]; then
        SUDO=()
    elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
        SUDO=(sudo -n)
    else
        die "needs root or passwordless sudo (id: $(id -un), sudo: $(command -v sudo || echo missing))"
    fi
}
as_root() { "${SUDO[@]}" "$@"; }
as_munge() {
    if [ "$(id -u)" -eq 0 ]; then
        runuser -u munge -- "$@"
    else
        sudo -n -u munge -- "$@"
    fi
}

# ---------------------------------------------------------------- install
NEEDED_CMDS=(munged munge unmunge slurmctld slurmd sbatch squeue sinfo scontrol scancel)
missing_cmds() {
    local c out=()
    for c in "${NEEDED_CMDS[@]}"; do
        # slurmctld/slurmd/munged live in /usr/sbin, which a non-root PATH may lack
        command -v "$c" >/dev/null 2>&1 || [ -x "/usr/sbin/$c" ] || out+=("$c")
    done
    echo "${out[*]:-}"
}

install_packages() {
    local missing
    missing=$(missing_cmds)
    if [ -z "$missing" ] && getent passwd munge >/dev/null; then
        log "packages already installed ($(slurm_version))"
        return 0
    fi
    [ "${SLURM_TEST_NO_INSTALL:-0}" = 1 ] && die "missing: ${missing:-munge user}; SLURM_TEST_NO_INSTALL=1"
    command -v apt-get >/dev/null || die "missing: $missing, and no apt-get to install it"
    log "installing slurmctld slurmd slurm-client munge (missing: ${missing:-munge user})"
    local t0=$SECONDS
    # Keep the packages' postinst from starting the system-wide services (no systemd
    # here; invoke-rc.d would run /etc/init.d scripts otherwise). Only if the machine
    # has no policy of its own, and removed again afterwards.
    local policy_added=0
    if [ ! -e /usr/sbin/policy-rc.d ]; then
        printf '#!/bin/sh\nexit 101\n' | as_root tee /usr/sbin/policy-rc.d >/dev/null
        as_root chmod 755 /usr/sbin/policy-rc.d
        policy_added=1
    fi
    local rc=0
    {
        as_root env DEBIAN_FRONTEND=noninteractive apt-get update -q \
        && as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
            --no-install-recommends slurmctld slurmd slurm-client munge
    } >&2 || rc=$?
    [ "$policy_added" = 1 ] && as_root rm -f /usr/sbin/policy-rc.d
    [ "$rc" = 0 ] || die "apt-get install failed (rc=$rc)"
    missing=$(missing_cmds)
    [ -z "$missing" ] || die "still missing after install: $missing"
    log "installed in $((SECONDS - t0))s: $(slurm_version)"
}

slurm_version() {
    local v
    v=$(dpkg-query -W -f='${Package} ${Version}, ' slurmctld slurmd slurm-client munge 2>/dev/null || true)
    echo "${v%, }"
}

# ---------------------------------------------------------------- helpers
PATH="$PATH:/usr/sbin:/sbin"

pid_alive() { # pid: running and not a zombie
    local pid=$1 st
    [ -n "$pid" ] && [ -r "/proc/$pid/stat" ] || return 1
    st=$(sed -E 's/^.*\) (.).*$/\1/' "/proc/$pid/stat" 2>/dev/null) || return 1
    [ "$st" != Z ] && [ "$st" != X ]
}

# pid file -> pid, only if that process is alive and its command line names our dir
# (guards against a reused pid).
our_pid() {
    local f=$1 pid
    pid=$(as_root cat "$f" 2>/dev/null | tr -dc 0-9) || return 1
    pid_alive "$pid" || return 1
    tr '\0' ' ' <"/proc/$pid/cmdline" 2>/dev/null | grep -qF -- "$D" || return 1
    echo "$pid"
}

port_free() { ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }

pick_ports() {
    if [ -n "${SLURM_TEST_PORT:-}" ]; then
        CTLD_PORT=$SLURM_TEST_PORT
    else
        local p
        for _ in $(seq 1 50); do
            p=$((20000 + (RANDOM % 5000) * 2))
            if port_free "$p" && port_free "$((p + 1))"; then CTLD_PORT=$p; break; fi
        done
        [ -n "${CTLD_PORT:-}" ] || die "no free port pair found in 20000-29999"
    fi
    SLURMD_PORT=$((CTLD_PORT + 1))
}

# wait_for [--watch NAME PIDFILE] DESCRIPTION TIMEOUT COMMAND...
# Polls COMMAND every 0.2 s; with --watch, gives up early once the daemon has died
# (its pid file names no live process, or never appeared within 10 s).
wait_for() {
    local wname="" wfile=""
    if [ "$1" = --watch ]; then wname=$2; wfile=$3; shift 3; fi
    local what=$1 t=$2; shift 2
    local start=$SECONDS end=$((SECONDS + t))
    until "$@" >/dev/null 2>&1; do
        if [ -n "$wfile" ] && ! our_pid "$wfile" >/dev/null; then
            if as_root test -s "$wfile" || [ $((SECONDS - start)) -ge 10 ]; then
                log "$wname is not running (pid file $wfile) while waiting for $what"
                return 1
            fi
        fi
        if [ "$SECONDS" -ge "$end" ]; then
            log "timed out after ${t}s waiting for $what"
            return 1
        fi
        sleep 0.2
    done
}

print_logs() {
    local f
    for f in "$D/munge/munged.log" "$D/slurm/log/slurmctld.log" "$D/slurm/log/slurmd.log"; do
        if as_root test -e "$f"; then
            echo "----- $f (last 60 lines)" >&2
            as_root tail -n 60 "$f" >&2 || true
        fi
    done
}

env_lines() {
    printf 'export SLURM_TEST_DIR=%q\n' "$D"
    printf 'export SLURM_CONF=%q\n' "$D/slurm.conf"
    printf 'export SLURM_TEST_WORK=%q\n' "$D/work"
}

# 0 if munged will accept DIR: it and every folder above are owned by root or munge
# and not group/other-writable unless sticky
munge_path_secure() {
    local d=$1 muid u m
    muid=$(id -u munge)
    while :; do
        read -r u m < <(stat -c '%u %a' "$d") || return 1
        [ "$u" = 0 ] || [ "$u" = "$muid" ] || return 1
        m=$((8#$m))
        if [ $((m & 8#022)) -ne 0 ] && [ $((m & 8#1000)) -eq 0 ]; then return 1; fi
        [ "$d" = / ] && return 0
        d=$(dirname "$d")
    done
}

# ---------------------------------------------------------------- start
start_munge() {
    local M=$D/munge
    as_root mkdir -p "$M"
    as_root chown munge:munge "$M"
    as_root chmod 0755 "$M" # world-executable: clients must reach the socket
    # every folder above must be traversable by the munge user
    as_munge test -x "$M" || die "munge user cannot traverse to $M (make every parent folder o+x)"
    if ! as_root test -s "$M/munge.key"; then
        as_root dd if=/dev/urandom of="$M/munge.key" bs=1024 count=1 status=none
    fi
    as_root chown munge:munge "$M/munge.key"
    as_root chmod 0600 "$M/munge.key"
    MUNGE_SOCKET=$M/munge.socket
    local force=()
    if ! munge_path_secure "$D"; then
        log "a folder above $M is not root-owned or is writable by others: munged --force"
        force=(--force)
    fi
    log "starting munged (socket $MUNGE_SOCKET)"
    as_munge munged ${force[@]+"${force[@]}"} --socket="$MUNGE_SOCKET" --key-file="$M/munge.key" \
        --pid-file="$M/munged.pid" --log-file="$M/munged.log" \
        --seed-file="$M/munged.seed" \
        || die "munged failed to start"
    # shellcheck disable=SC2016
    wait_for --watch munged "$M/munged.pid" "munge round trip" "$TIMEOUT" \
        bash -c 'munge -n -S "$1" | unmunge -S "$1"' _ "$MUNGE_SOCKET" \
        || { print_logs; die "munged does not answer on $MUNGE_SOCKET"; }
}

write_slurm_conf() {
    local S=$D/slurm cpus mem
    as_root mkdir -p "$S/state" "$S/spool" "$S/log" "$S/run"
    local hw
    hw=$(slurmd -C 2>/dev/null | head -n1) || die "slurmd -C failed"
    cpus=$(sed -nE 's/.* CPUs=([0-9]+).*/\1/p' <<<"$hw")
    mem=$(sed -nE 's/.* RealMemory=([0-9]+).*/\1/p' <<<"$hw")
    if [ -z "$cpus" ] || [ -z "$mem" ]; then die "cannot parse 'slurmd -C': $hw"; fi
    # the hardware layout as slurmd sees it (Boards, SocketsPerBoard, CoresPerSocket,
    # ThreadsPerCore), so that slurmd registers without "reconfigured" complaints
    local layout="" kv
    for kv in $hw; do
        case "$kv" in Boards=* | SocketsPerBoard=* | CoresPerSocket=* | ThreadsPerCore=*) layout+=" $kv" ;; esac
    done
    # a little under the measured memory, so that slurmd never finds less than configured
    mem=$((mem * 95 / 100))
    as_root touch "$S/plugstack.conf.empty"
    local conf
    conf=$(cat <<EOF
# generated by tests/slurm/cluster.sh
ClusterName=drivesweep-test
SlurmctldHost=$CTLD_HOST(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$MUNGE_SOCKET
CredType=cred/munge
StateSaveLocation=$S/state
SlurmdSpoolDir=$S/spool
SlurmctldPidFile=$S/run/slurmctld.pid
SlurmdPidFile=$S/run/slurmd.pid
SlurmctldLogFile=$S/log/slurmctld.log
SlurmdLogFile=$S/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
PlugStackConfig=$S/plugstack.conf.empty
MailProg=/bin/true
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SchedulerParameters=batch_sched_delay=0,sched_min_interval=0
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
MessageTimeout=10
InactiveLimit=0
KillWait=5
MinJobAge=60
Waittime=0
MaxArraySize=10001
NodeName=$NODE NodeAddr=127.0.0.1 NodeHostname=$NODE CPUs=$cpus$layout RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$NODE Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
EOF
)
    printf '%s\n' "$conf" | as_root tee "$D/slurm.conf" >/dev/null
    as_root chmod 0644 "$D/slurm.conf"
    log "slurm.conf: node $NODE CPUs=$cpus$layout RealMemory=$mem ports $CTLD_PORT/$SLURMD_PORT"
}

node_state() { sinfo -h -N -n "$NODE" -o %T 2>/dev/null | head -n1; }
node_idle() { [ "$(node_state)" = idle ]; }

start_cluster() {
    setup_privileges
    install_packages

    local created=0
    if [ -z "${SLURM_TEST_DIR:-}" ]; then
        SLURM_TEST_DIR=$(mktemp -d "${TMPDIR:-/tmp}/drivesweep-slurm.XXXXXX")
        created=1
    fi
    mkdir -p "$SLURM_TEST_DIR" 2>/dev/null || as_root mkdir -p "$SLURM_TEST_DIR"
    D=$(cd "$SLURM_TEST_DIR" && pwd -P)
    [ "$created" = 1 ] && touch "$D/.created-by-cluster-sh"
    as_root touch "$D/.slurm-test-dir"
    # munged wants every folder above its files owned by root (or munge) and not
    # writable by others (unless sticky, like /tmp): a folder we created is handed to
    # root; the invoking user gets $D/work for job scripts and outputs.
    if [ -e "$D/.created-by-cluster-sh" ]; then as_root chown 0:0 "$D"; fi
    as_root chmod 0755 "$D" # mktemp -d makes 0700: munge and the job's user must traverse
    as_root mkdir -p "$D/work"
    as_root chown "$(id -u):$(id -g)" "$D/work"
    export SLURM_TEST_DIR=$D
    export SLURM_CONF=$D/slurm.conf
    export SLURM_TEST_WORK=$D/work

    # slurmctld only runs where SlurmctldHost names this host; the node may be any name
    CTLD_HOST=$(hostname -s 2>/dev/null || uname -n | cut -d. -f1)
    NODE=${SLURM_TEST_NODE_NAME:-$CTLD_HOST}

    # already up? (idempotent start)
    if our_pid "$D/slurm/run/slurmctld.pid" >/dev/null && our_pid "$D/slurm/run/slurmd.pid" >/dev/null \
        && our_pid "$D/munge/munged.pid" >/dev/null && scontrol ping 2>/dev/null | grep -q UP; then
        log "cluster already running in $D"
        env_lines
        return 0
    fi

    # from here on, a failure stops whatever was started
    trap 'rc=$?; if [ $rc -ne 0 ]; then log "start failed (rc=$rc), logs follow"; print_logs; stop_daemons || true; fi; exit $rc' EXIT

    # a partial cluster from an earlier start in this directory: stop it, start afresh
    stop_daemons >/dev/null 2>&1 || true
    as_root rm -f "$D/munge/munged.pid" "$D/slurm/run/slurmctld.pid" "$D/slurm/run/slurmd.pid"

    local t0=$SECONDS
    start_munge
    pick_ports
    write_slurm_conf

    # Every daemon gets SLURM_TEST_MARK in its environment; slurmstepd inherits it,
    # which lets stop find stragglers precisely.
    local denv=(env "SLURM_CONF=$D/slurm.conf" "SLURM_TEST_MARK=$D")
    log "starting slurmctld"
    as_root "${denv[@]}" slurmctld -f "$D/slurm.conf" \
        || die "slurmctld failed to start"
    # ping prints UP/DOWN; check the text
    wait_for --watch slurmctld "$D/slurm/run/slurmctld.pid" "slurmctld UP" "$TIMEOUT" \
        bash -c 'scontrol ping | grep -q UP' \
        || die "slurmctld is not UP"
    log "starting slurmd -N $NODE"
    as_root "${denv[@]}" slurmd -f "$D/slurm.conf" -N "$NODE" \
        || die "slurmd failed to start"
    if ! wait_for --watch slurmd "$D/slurm/run/slurmd.pid" "node $NODE idle" "$TIMEOUT" node_idle; then
        log "node state: $(node_state || true)"
        sinfo -N -l >&2 || true
        die "node $NODE did not become idle"
    fi
    trap - EXIT
    log "cluster up in $((SECONDS - t0))s: $D (SLURM_CONF=$D/slurm.conf)"
    env_lines
}

# ---------------------------------------------------------------- stop
kill_pidfile() { # name pidfile
    local name=$1 f=$2 pid
    pid=$(our_pid "$f") || return 0
    log "stopping $name (pid $pid)"
    as_root kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 1 100); do
        pid_alive "$pid" || return 0
        sleep 0.1
    done
    log "$name did not exit after 10s: SIGKILL"
    as_root kill -KILL "$pid" 2>/dev/null || true
    for _ in $(seq 1 50); do pid_alive "$pid" || return 0; sleep 0.1; done
    log "WARNING: $name (pid $pid) still alive"
    return 1
}

# Processes our cluster left behind: slurmstepd (inherits SLURM_TEST_MARK from slurmd)
# and job processes (environment from sbatch: SLURM_JOB_ID plus our SLURM_CONF).
stragglers() {
    # shellcheck disable=SC2016
    as_root bash -c '
        D=$1; self=$2
        for p in /proc/[0-9]*; do
            pid=${p#/proc/}
            [ "$pid" = "$self" ] || [ "$pid" = "$$" ] && continue
            e=$(tr "\0" "\n" 2>/dev/null <"$p/environ") || continue
            if grep -qxF "SLURM_TEST_MARK=$D" <<<"$e" \
               || { grep -qxF "SLURM_CONF=$D/slurm.conf" <<<"$e" && grep -q "^SLURM_JOB_ID=" <<<"$e"; }; then
                st=$(sed -E "s/^.*\) (.).*$/\1/" "$p/stat" 2>/dev/null) || continue
                [ "$st" = Z ] || echo "$pid"
            fi
        done' _ "$D" "$$"
}

stop_daemons() {
    set +e
    local ok=0 ctld_up=0
    if our_pid "$D/slurm/run/slurmctld.pid" >/dev/null; then ctld_up=1; fi
    if [ "$ctld_up" = 1 ] && [ -r "$D/slurm.conf" ]; then
        local jobs
        jobs=$(SLURM_CONF=$D/slurm.conf timeout 10 squeue -h -o %A 2>/dev/null | sort -u)
        if [ -n "$jobs" ]; then
            log "cancelling jobs: ${jobs//$'\n'/ }"
            # shellcheck disable=SC2086
            SLURM_CONF=$D/slurm.conf timeout 10 scancel $jobs 2>/dev/null
            local _
            for _ in $(seq 1 75); do
                [ -z "$(SLURM_CONF=$D/slurm.conf timeout 5 squeue -h -o %A 2>/dev/null)" ] && break
                sleep 0.2
            done
        fi
    fi
    kill_pidfile slurmd "$D/slurm/run/slurmd.pid" || ok=1
    kill_pidfile slurmctld "$D/slurm/run/slurmctld.pid" || ok=1
    local left
    left=$(stragglers)
    if [ -n "$left" ]; then
        log "killing leftover job processes: ${left//$'\n'/ }"
        # shellcheck disable=SC2086
        as_root kill -KILL $left 2>/dev/null
        sleep 0.5
        left=$(stragglers)
        [ -z "$left" ] || { log "WARNING: still alive: ${left//$'\n'/ }"; ok=1; }
    fi
    kill_pidfile munged "$D/munge/munged.pid" || ok=1
    set -e
    return "$ok"
}

stop_cluster() {
    setup_privileges
    [ -n "${SLURM_TEST_DIR:-}" ] || die "stop: SLURM_TEST_DIR is not set"
    [ -d "$SLURM_TEST_DIR" ] || { log "stop: $SLURM_TEST_DIR does not exist, nothing to do"; return 0; }
    D=$(cd "$SLURM_TEST_DIR" && pwd -P)
    if [ ! -e "$D/.slurm-test-dir" ]; then
        [ -e "$D/.created-by-cluster-sh" ] || die "stop: $D is not a cluster.sh state directory"
        log "stop: cluster never started in $D; removing it"
        as_root rm -rf -- "$D"
        return 0
    fi
    [ "${SLURM_TEST_PRINT_LOGS:-0}" = 1 ] && print_logs
    local rc=0
    stop_daemons || rc=1
    if [ -e "$D/.created-by-cluster-sh" ] && [ "${SLURM_TEST_KEEP:-0}" != 1 ]; then
        as_root rm -rf -- "$D"
        log "stopped; removed $D"
    else
        log "stopped; state kept in $D"
    fi
    [ "$rc" = 0 ] || die "stop: some processes could not be stopped"
}

# ---------------------------------------------------------------- main
need_dir() {
    [ -n "${SLURM_TEST_DIR:-}" ] || die "SLURM_TEST_DIR is not set"
    D=$(cd "$SLURM_TEST_DIR" && pwd -P)
}

case "${1:-}" in
    start) start_cluster ;;
    stop) stop_cluster ;;
    env) need_dir; env_lines ;;
    status) need_dir; export SLURM_CONF=$D/slurm.conf; sinfo -N -l; squeue ;;
    logs) setup_privileges; need_dir; print_logs ;;
    install) setup_privileges; install_packages ;;
    *) echo "usage: $0 start|stop|env|status|logs|install" >&2; exit 2 ;;
esac

#!/usr/bin/env bash
# shellcheck disable=SC2317  # the functions are reached through the traps
# Run a command against a private single-node Slurm cluster:
#
#   tests/slurm/with_cluster.sh COMMAND [ARGS...]
#
# starts the cluster (tests/slurm/cluster.sh start), runs COMMAND with SLURM_CONF,
# SLURM_TEST_DIR and SLURM_TEST_WORK (a folder of the invoking user's) exported, then stops every daemon it started and removes the state
# directory, whatever happens (EXIT trap; INT/TERM/HUP too). Exits with COMMAND's exit
# code (or the start failure's). On failure the daemons' logs are printed before the
# stop. SLURM_TEST_KEEP=1 keeps the state directory; see cluster.sh for other knobs.
set -uo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
CLUSTER=$HERE/cluster.sh

if [ $# -eq 0 ]; then
    echo "usage: $0 COMMAND [ARGS...]" >&2
    exit 2
fi

if [ -z "${SLURM_TEST_DIR:-}" ]; then
    SLURM_TEST_DIR=$(mktemp -d "${TMPDIR:-/tmp}/drivesweep-slurm.XXXXXX") || exit 1
    # tells cluster.sh stop that it may remove the directory
    touch "$SLURM_TEST_DIR/.created-by-cluster-sh"
fi
export SLURM_TEST_DIR

# pids of PID's descendants (from /proc, so no procps needed), deepest last
descendants() {
    local p kids
    kids=$(for st in /proc/[0-9]*/stat; do
        sed -E 's/^([0-9]+) .*\) . ([0-9]+) .*/\1 \2/' "$st" 2>/dev/null
    done | awk -v p="$1" '$2 == p { print $1 }')
    for p in $kids; do
        echo "$p"
        descendants "$p"
    done
}

alive() { # running, not a zombie
    local st
    st=$(sed -E 's/^.*\) (.).*$/\1/' "/proc/$1/stat" 2>/dev/null) || return 1
    [ -n "$st" ] && [ "$st" != Z ] && [ "$st" != X ]
}

# stop the command (and everything it started) if it is still running
stop_command() {
    [ -n "$cmd_pid" ] && alive "$cmd_pid" || return 0
    local pids p left
    pids="$cmd_pid $(descendants "$cmd_pid" | tr '\n' ' ')"
    echo "[with_cluster] terminating the command (pids $pids)" >&2
    # shellcheck disable=SC2086
    kill -TERM $pids 2>/dev/null
    for _ in $(seq 1 50); do
        left=
        for p in $pids; do alive "$p" && left+=" $p"; done
        [ -z "$left" ] && break
        sleep 0.1
    done
    # shellcheck disable=SC2086
    [ -n "$left" ] && kill -KILL $left 2>/dev/null
    wait "$cmd_pid" 2>/dev/null
    return 0
}

started=0
cmd_pid=
cleanup() {
    local rc=$?
    trap - EXIT INT TERM HUP
    stop_command
    # a failed start has printed the logs already
    [ "$rc" -ne 0 ] && [ "$started" = 1 ] && export SLURM_TEST_PRINT_LOGS=1
    local t0=$SECONDS
    if ! bash "$CLUSTER" stop; then
        echo "[with_cluster] ERROR: cluster stop failed" >&2
        [ "$rc" -eq 0 ] && rc=1
    fi
    echo "[with_cluster] cluster stopped in $((SECONDS - t0))s; exit $rc" >&2
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
trap 'exit 129' HUP

t0=$SECONDS
envs=$(bash "$CLUSTER" start) || exit $?
started=1
eval "$envs"
echo "[with_cluster] cluster started in $((SECONDS - t0))s; running: $*" >&2

# In the background, so that a signal to this script is handled at once (bash defers
# traps until a foreground child exits); stdin passed on explicitly.
if { true <&0; } 2>/dev/null; then
    "$@" <&0 &
else
    "$@" </dev/null &
fi
cmd_pid=$!
wait "$cmd_pid"
rc=$?
cmd_pid=
exit "$rc"

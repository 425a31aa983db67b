#!/usr/bin/env bash
# CI test: a job array on a real, private single-node Slurm cluster.
#
#   tests/slurm/array_test.sh [JOB_SCRIPT [CHECK_COMMAND [ARGS...]]]
#
# Starts the cluster (with_cluster.sh), submits JOB_SCRIPT as an array of
# $ARRAY_TASKS tasks (default 4: --array=0-3), waits until every task has left the
# queue, requires every task to be COMPLETED with exit code 0, then runs
# CHECK_COMMAND, prints the array's wall time, and stops the cluster (also on
# failure).
#
# Defaults: a built-in job script where task I writes "task I of N" to
# $ARRAY_TEST_OUT/task-I, and a built-in check that exactly those N files exist with
# those contents.
#
# The job script and the check see (exported):
#   ARRAY_TEST_OUT   shared output directory (default: $SLURM_TEST_WORK/out, created empty)
#   ARRAY_TASKS      number of tasks N
#   plus, in the job, Slurm's SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT /
#   SLURM_ARRAY_JOB_ID, and everything else in the caller's environment (--export=ALL).
# The job runs as the calling user with the caller's working directory (--chdir).
#
# Other environment:
#   ARRAY_TEST_SBATCH_ARGS  extra sbatch arguments (word-split), e.g. "--cpus-per-task=1"
#   ARRAY_TEST_TIMEOUT      seconds to wait for the array (default 300)
# and cluster.sh's (SLURM_TEST_DIR, SLURM_TEST_KEEP, ...).
set -euo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)

if [ "${ARRAY_TEST_INSIDE:-}" != 1 ]; then
    export ARRAY_TEST_INSIDE=1
    exec bash "$HERE/with_cluster.sh" bash "$HERE/array_test.sh" "$@"
fi
unset ARRAY_TEST_INSIDE

log() { printf '[array_test] %s\n' "$*" >&2; }
fail() {
    printf '[array_test] FAILED: %s\n' "$*" >&2
    echo "slurm: 0 passed, 1 failed"
    exit 1
}
now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", b - a }'; }

: "${SLURM_CONF:?not set: run through with_cluster.sh}"
: "${SLURM_TEST_WORK:?not set: run through with_cluster.sh}"

export ARRAY_TASKS=${ARRAY_TASKS:-4}
export ARRAY_TEST_OUT=${ARRAY_TEST_OUT:-$SLURM_TEST_WORK/out}
TIMEOUT=${ARRAY_TEST_TIMEOUT:-300}
case "$ARRAY_TASKS" in '' | *[!0-9]* | 0) fail "ARRAY_TASKS must be a positive integer" ;; esac

rm -rf -- "$ARRAY_TEST_OUT"
mkdir -p "$ARRAY_TEST_OUT"
LOGS=$SLURM_TEST_WORK/job-logs
mkdir -p "$LOGS"

# ---------------------------------------------------------------- job script
if [ $# -ge 1 ]; then
    JOB=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
    shift
    [ -r "$JOB" ] || fail "job script $JOB not readable"
else
    JOB=$SLURM_TEST_WORK/default-job.sh
    cat >"$JOB" <<'EOF'
#!/usr/bin/env bash
set -euo pipefail
i=$SLURM_ARRAY_TASK_ID
echo "start $(date +%s.%N) task $i on $(hostname)"
sleep "${ARRAY_TEST_SLEEP:-1}"
printf 'task %s of %s\n' "$i" "$SLURM_ARRAY_TASK_COUNT" >"$ARRAY_TEST_OUT/task-$i.tmp"
mv "$ARRAY_TEST_OUT/task-$i.tmp" "$ARRAY_TEST_OUT/task-$i"
echo "end $(date +%s.%N) task $i"
EOF
fi

default_check() {
    local i want got n
    for ((i = 0; i < ARRAY_TASKS; i++)); do
        [ -f "$ARRAY_TEST_OUT/task-$i" ] || { echo "missing $ARRAY_TEST_OUT/task-$i" >&2; return 1; }
        want="task $i of $ARRAY_TASKS"
        got=$(cat "$ARRAY_TEST_OUT/task-$i")
        [ "$got" = "$want" ] || { echo "task-$i: got '$got', want '$want'" >&2; return 1; }
    done
    n=$(find "$ARRAY_TEST_OUT" -mindepth 1 | wc -l)
    [ "$n" -eq "$ARRAY_TASKS" ] || { echo "expected $ARRAY_TASKS files, found $n" >&2; ls -la "$ARRAY_TEST_OUT" >&2; return 1; }
    echo "all $ARRAY_TASKS task files present and correct" >&2
}

show_task_logs() {
    local f
    for f in "$LOGS"/*; do
        [ -e "$f" ] || continue
        echo "----- $f" >&2
        cat "$f" >&2
    done
}

# ---------------------------------------------------------------- submit and wait
read -r -a extra <<<"${ARRAY_TEST_SBATCH_ARGS:-}"
t_submit=$(now)
jobid=$(sbatch --parsable --array=0-$((ARRAY_TASKS - 1)) --job-name=array-test \
    --output="$LOGS/%A_%a.out" --chdir="$PWD" --export=ALL \
    ${extra[@]+"${extra[@]}"} "$JOB") || fail "sbatch failed"
jobid=${jobid%%;*}
log "submitted array job $jobid ($ARRAY_TASKS tasks): $JOB"

# No slurmdbd, so no sacct: poll squeue until the array has left the queue (faster than
# sbatch --wait, which polls every ~10 s), then read the states from slurmctld, which
# keeps finished jobs for MinJobAge seconds.
end=$((SECONDS + TIMEOUT))
while :; do
    q=$(squeue -h -j "$jobid" -o '%i %T' 2>/dev/null) || q="?"
    [ -z "$q" ] && break
    if [ "$SECONDS" -ge "$end" ]; then
        log "queue after ${TIMEOUT}s:"; echo "$q" >&2
        show_task_logs
        fail "array job $jobid did not finish within ${TIMEOUT}s"
    fi
    sleep 0.25
done
t_done=$(now)
wall=$(elapsed "$t_submit" "$t_done")

states=$(scontrol -o show job "$jobid" 2>/dev/null |
    sed -nE 's/.*ArrayTaskId=([0-9]+) .*JobState=([A-Z_]+) .*ExitCode=([0-9]+:[0-9]+).*/\1 \2 \3/p' | sort -n)
log "task states (id state exit):"
while read -r line; do echo "    $line"; done <<<"$states" >&2
ntasks=$(grep -c . <<<"$states" || true)
nok=$(grep -cE '^[0-9]+ COMPLETED 0:0$' <<<"$states" || true)
if [ "$ntasks" -ne "$ARRAY_TASKS" ] || [ "$nok" -ne "$ARRAY_TASKS" ]; then
    show_task_logs
    fail "expected $ARRAY_TASKS tasks COMPLETED with exit 0:0, got $nok of $ntasks"
fi

# ---------------------------------------------------------------- check
if [ $# -ge 1 ]; then
    log "check: $*"
    "$@" || { show_task_logs; fail "check command failed: $*"; }
else
    default_check || { show_task_logs; fail "default check failed"; }
fi

# concurrency, from the default job's start/end stamps (informational)
if grep -qh '^start ' "$LOGS"/* 2>/dev/null; then
    awk '$1 == "start" { s[$4] = $2 } $1 == "end" { e[$4] = $2 }
         END { n = 0; for (i in s) for (j in s) if (i < j && s[i] < e[j] && s[j] < e[i]) n++;
               printf "[array_test] overlapping task pairs: %d\n", n }' "$LOGS"/* >&2
fi
log "array of $ARRAY_TASKS tasks: wall time ${wall}s (submit to last task out of the queue)"
echo "slurm: 1 passed, 0 failed"

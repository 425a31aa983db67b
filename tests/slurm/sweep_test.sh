#!/usr/bin/env bash
# The Slurm issue's CI test: `sweep slurm` writes a job array for tests/slurm/grid.yaml,
# a real single-node Slurm cluster (started and stopped by array_test.sh) runs its 4 tasks,
# and the union of the parts must equal the same sweep run without shards, row for row.
#
#   bash tests/slurm/sweep_test.sh            (needs target/release/sweep; SWEEP_BIN overrides)
set -euo pipefail
cd "$(dirname "$0")/../.."
SWEEP_BIN=${SWEEP_BIN:-$PWD/target/release/sweep}
export SWEEP_BIN
tmp=$(mktemp -d)
chmod 0755 "$tmp"
trap 'rm -rf "$tmp"' EXIT
"$SWEEP_BIN" slurm tests/slurm/grid.yaml --shards 4 --cpus-per-task 1 --out "$tmp/sharded"
"$SWEEP_BIN" run tests/slurm/grid.yaml --out "$tmp/unsharded" --quiet
ARRAY_TASKS=4 ARRAY_TEST_SBATCH_ARGS="--cpus-per-task=1" \
    bash tests/slurm/array_test.sh "$tmp/sharded/sweep.sbatch" \
    python3 tests/slurm/union_check.py "$tmp/sharded" "$tmp/unsharded"

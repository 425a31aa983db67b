#!/usr/bin/env bash
# Template of the job array `sweep slurm GRID.yaml --shards N` writes (as <output>/sweep.sbatch,
# with every value below filled in). To use this one by hand, edit the four settings, then
#   sbatch sweeps/slurm/sweep.sbatch
# Every task writes its parts into the one output folder; `--resume` makes a resubmitted array
# (or `sbatch --array=3,5 sweep.sbatch` for failed tasks 3 and 5) redo only missing parts.
# The number of tasks may not exceed the sweep's number of parts (`sweep plan` prints it).
#SBATCH --job-name=sweep
#SBATCH --array=0-7
#SBATCH --cpus-per-task=8
#SBATCH --ntasks=1
#SBATCH --output=slurm-%A_%a.out
##SBATCH --partition=compute
##SBATCH --time=02:00:00
set -euo pipefail
SWEEP_BIN="${SWEEP_BIN:-sweep}"              # the sweep program
GRID="${GRID:-sweeps/monte-carlo.yaml}"      # the sweep file
OUT="${OUT:-results/monte-carlo}"            # the one output folder of every task
SHARDS="${SLURM_ARRAY_TASK_COUNT:-8}"        # = the --array size
exec "$SWEEP_BIN" run "$GRID" --out "$OUT" --shard "${SLURM_ARRAY_TASK_ID}/${SHARDS}" --resume --quiet \
    --threads "${SLURM_CPUS_PER_TASK:-1}"

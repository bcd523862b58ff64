#!/bin/bash
# A path render split over a Slurm array job, then merged: every task renders its share of the
# eye's pixels (tprf reads SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT),
# and a job that depends on the array puts the shards together, the same bits as one run.
#
#   sbatch --array=0-7 examples/render-array.sbatch scenes/cornell-box.json out/cornell
#   sbatch --dependency=afterok:<array job id> --wrap "tprf merge out/cornell-part-*.json -o out/cornell.json"
#
#SBATCH --job-name=tprf-render
#SBATCH --cpus-per-task=2
#SBATCH --output=tprf-render-%A_%a.log
set -euo pipefail
scene="$1"
prefix="$2"
mkdir -p "$(dirname "$prefix")"
tprf render "$scene" --seed "${SEED:-0}" ${SAMPLES:+--samples "$SAMPLES"} \
  --threads "${SLURM_CPUS_PER_TASK:-1}" -o "${prefix}-part-${SLURM_ARRAY_TASK_ID}.json"

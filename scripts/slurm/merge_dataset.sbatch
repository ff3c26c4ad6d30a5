#!/usr/bin/env bash
# Joins the shards of a dataset once every array task is done: verifies every sample, writes the
# split CSVs and dataset.json (submit with --dependency=afterok:<array job id>).
#   sbatch --dependency=afterok:JOB scripts/slurm/merge_dataset.sbatch OUT_DIR
#SBATCH --job-name=bv-merge-dataset
set -euo pipefail
if [ $# -ne 1 ]; then
  echo "usage: merge_dataset.sbatch OUT_DIR" >&2
  exit 2
fi
exec "${BATVISION:-batvision}" merge-dataset "$1"

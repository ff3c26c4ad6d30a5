#!/usr/bin/env bash
# One shard of a dataset as one task of a Slurm array job: task K of N makes the samples i with
# i mod N == K (make-dataset --shard K/N); the bytes do not depend on the split into tasks, on the
# node or on the thread count. A task that is cancelled, preempted or requeued resumes where it
# stopped (finished samples are verified by checksum and kept).
#
#   sbatch --array=0-15 scripts/slurm/make_dataset.sbatch OUT_DIR --scenes ... --samples N [options]
#   (then merge_dataset.sbatch with --dependency=afterok:<array job id>; submit_dataset.sh does both)
#
# BATVISION names the executable (default: batvision on PATH). The task's CPUs
# (SLURM_CPUS_PER_TASK, from --cpus-per-task) become make-dataset's --threads.
#SBATCH --job-name=bv-make-dataset
#SBATCH --requeue
#SBATCH --open-mode=append
set -euo pipefail
if [ $# -lt 1 ]; then
  echo "usage: make_dataset.sbatch OUT_DIR [make-dataset options]" >&2
  exit 2
fi
: "${SLURM_ARRAY_TASK_ID:?not an array task: submit with sbatch --array=0-(N-1)}"
: "${SLURM_ARRAY_TASK_COUNT:?not an array task: submit with sbatch --array=0-(N-1)}"
out="$1"
shift
k=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0}))
n=$SLURM_ARRAY_TASK_COUNT
if [ "$k" -lt 0 ] || [ "$k" -ge "$n" ]; then
  echo "make_dataset.sbatch: task $SLURM_ARRAY_TASK_ID is outside the array's $n tasks (use --array=0-$((n - 1)) with step 1)" >&2
  exit 2
fi
exec "${BATVISION:-batvision}" make-dataset --out "$out" --shard "$k/$n" --threads "${SLURM_CPUS_PER_TASK:-0}" "$@"

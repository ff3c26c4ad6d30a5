#!/usr/bin/env bash
# Submits a dataset as a Slurm array of TASKS shards and the merge job that waits for all of them.
#   scripts/slurm/submit_dataset.sh TASKS OUT_DIR --scenes ... --samples N [make-dataset options]
# Extra sbatch options (partition, time, CPUs) come from SBATCH_* variables or SBATCH_EXTRA, e.g.
#   SBATCH_EXTRA="--partition=cpu --cpus-per-task=8 --time=04:00:00" scripts/slurm/submit_dataset.sh 64 /data/ds ...
# Logs go to SLURM_LOG_DIR (default OUT_DIR/slurm-logs; the dataset readers ignore that folder).
# Prints the two job ids ("array <id>", "merge <id>").
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [ $# -lt 2 ]; then
  echo "usage: submit_dataset.sh TASKS OUT_DIR [make-dataset options]" >&2
  exit 2
fi
tasks="$1"
out="$2"
shift 2
case "$tasks" in '' | *[!0-9]* | 0) echo "submit_dataset.sh: TASKS must be a positive integer, not '$tasks'" >&2; exit 2 ;; esac
logs="${SLURM_LOG_DIR:-$out/slurm-logs}"
mkdir -p "$out" "$logs"
# shellcheck disable=SC2086
array=$(sbatch --parsable ${SBATCH_EXTRA:-} --array="0-$((tasks - 1))" --output="$logs/make-%A_%a.log" \
  "$here/make_dataset.sbatch" "$out" "$@")
array="${array%%;*}"
# shellcheck disable=SC2086
merge=$(sbatch --parsable ${SBATCH_EXTRA:-} --dependency="afterok:$array" --output="$logs/merge-%j.log" \
  "$here/merge_dataset.sbatch" "$out")
echo "array $array"
echo "merge ${merge%%;*}"

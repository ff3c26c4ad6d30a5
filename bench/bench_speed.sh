#!/usr/bin/env bash
# Issue 13's figures in one run on this machine: the renderer against bare Embree (bv_bench_sim),
# the time-to-error table, curve and the pyroomacoustics shoebox (bv_bench_time_to_error), and
# make-dataset's samples/s against the method before, interleaved in one process
# (bv_bench_make_dataset). Each tool's whole output goes to OUT_DIR; the headlines are printed at
# the end. About 3 minutes on 2 cores.
#   bench/bench_speed.sh [out_dir (default: a temporary folder)]   (build first: scripts/build.sh)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build}"
out="${1:-$(mktemp -d)}"
mkdir -p "$out"
for tool in bv_bench_sim bv_bench_time_to_error bv_bench_make_dataset; do
  if [ ! -x "$build/bench/$tool" ]; then
    echo "bench_speed.sh: $build/bench/$tool is missing (build first: scripts/build.sh)" >&2
    exit 1
  fi
done
echo "renderer against bare Embree ..." >&2
"$build/bench/bv_bench_sim" 0 3 > "$out/bench_sim.txt"
echo "time to error and the shoebox ..." >&2
"$build/bench/bv_bench_time_to_error" "$out" > "$out/bench_time_to_error.txt"
echo "make-dataset ..." >&2
"$build/bench/bv_bench_make_dataset" 12 3 2>/dev/null > "$out/bench_make_dataset.txt"

echo "== renderer / bare Embree (goal >= 0.7)"
grep -E '^ratio renderer / bare' "$out/bench_sim.txt"
echo "== time to error (table, csv and png in $out)"
grep -E '^(office|shoebox)(:| defaults)' "$out/bench_time_to_error.txt"
echo "== shoebox, CPU time per RIR against pyroomacoustics"
grep -E '^ +[0-9]+ rays:' "$out/bench_time_to_error.txt"
echo "== make-dataset (goal 2x)"
sed -n '/^make-dataset, default office/,$p' "$out/bench_make_dataset.txt"

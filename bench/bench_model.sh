#!/usr/bin/env bash
# The network's speed against the PyTorch reference, measured in one run on this machine:
# bv_bench_model (libtorch C++) and bench/reference_model.py bench (Debian's python3-torch, the same
# 1.13 build) time one GAN training iteration of the full-size GCC model at batch 16 and 4 and the
# inference per sample, interleaved (C++, Python, C++, Python) under the same allocator settings,
# with glibc's defaults and with malloc kept from returning memory (REFERENCES.md: page faults are
# expensive on these machines). With a dataset (DATA=dir) the loader's batch time is measured too.
#   bench/bench_model.sh [threads] [reps]        (build first: scripts/build.sh)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build}"
threads="${1:-2}"
reps="${2:-3}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cpp="$build/bench/bv_bench_model"
py=(/usr/bin/python3 "$root/bench/reference_model.py" bench --spec "$tmp/spec.json" --threads "$threads" --reps "$reps")
data_args=()
[ -n "${DATA:-}" ] && data_args=(--data "$DATA")
"$cpp" --threads "$threads" --reps 1 --batches 4 --spec-out "$tmp/spec.json" > /dev/null
for alloc in default keep; do
  if [ "$alloc" = keep ]; then
    export MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=1073741824 MALLOC_TOP_PAD_=268435456
  fi
  for round in 1 2; do
    "$cpp" --threads "$threads" --reps "$reps" "${data_args[@]}" | sed "s/^{/{\"impl\": \"cpp\", \"alloc\": \"$alloc\", /" >> "$tmp/results.jsonl"
    "${py[@]}" | sed "s/^{/{\"impl\": \"python\", \"alloc\": \"$alloc\", /" >> "$tmp/results.jsonl"
  done
done
/usr/bin/python3 - "$tmp/results.jsonl" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
best, means = {}, {}
for r in rows:
    if r["what"] in ("train_step", "inference_per_sample"):
        key = (r["alloc"], r["what"], r["batch"], r["impl"])
        best[key] = min(best.get(key, 1e30), r["seconds"])
        means.setdefault(key, []).append(r.get("mean_seconds", r["seconds"]))
print("| allocator | what | batch | C++ s (best) | Python s (best) | C++ / Python (best) | C++ / Python (mean) |")
print("|---|---|---|---|---|---|---|")
for (alloc, what, batch, impl), s in sorted(best.items()):
    if impl != "cpp":
        continue
    key = (alloc, what, batch, "python")
    p = best.get(key)
    m = (sum(means[(alloc, what, batch, "cpp")]) / len(means[(alloc, what, batch, "cpp")])) / (sum(means[key]) / len(means[key]))
    print(f"| {alloc} | {what} | {batch} | {s:.3f} | {p:.3f} | {s / p:.2f} | {m:.2f} |")
for r in rows:
    if r["what"] == "loader_batch":
        print(f"loader ({r['alloc']}): {r['seconds']:.3f} s per batch of 16 with 2 workers; "
              f"the batch-16 step takes {r['step_over_batch']:.1f}x that")
PY

#!/bin/bash
# The determinism suite, end to end through the commands: the same config and seed give identical
# bytes for any thread count (simulate, make-dataset) and any shard split (make-dataset then
# merge-dataset); training gives identical losses and checkpoints run after run.
# Usage: determinism_test.sh BATVISION_EXE
set -e
exe="$1"
d=$(mktemp -d)
trap 'rm -rf "$d"' EXIT
. "$(dirname "$0")/tiny_configs.sh"
tiny_sim_config "$d/sim.json" 600
same_tree() {  # every file of $1 and $2 byte-identical, none missing (locks and logs aside)
  diff -r -x .lock "$1" "$2" > "$d/diff" || { echo "$3:"; head -5 "$d/diff"; exit 1; }
}

# simulate: the config's thread count changes nothing.
for t in 1 2; do
  python3 -c "import json,sys; j=json.load(open(sys.argv[1])); j['threads']=$t; j['binaural']['threads']=$t; print(json.dumps(j))" \
    "$d/sim.json" > "$d/sim_t$t.json"
  "$exe" -q simulate --scene l-office --config "$d/sim_t$t.json" --out "$d/sim$t" > /dev/null
done
same_tree "$d/sim1" "$d/sim2" "simulate: 1 and 2 threads differ"

# make-dataset: threads and shards change nothing.
scenes=(shoebox l-office "preset:office?seed=3&rooms=2")
"$exe" -q make-dataset --scenes "${scenes[@]}" --samples 9 --config "$d/sim.json" --out "$d/one" --threads 1 > /dev/null 2>&1
"$exe" -q make-dataset --scenes "${scenes[@]}" --samples 9 --config "$d/sim.json" --out "$d/two" --threads 2 > /dev/null 2>&1
same_tree "$d/one" "$d/two" "make-dataset: 1 and 2 threads differ"
for k in 2 0 1; do
  "$exe" -q make-dataset --scenes "${scenes[@]}" --samples 9 --config "$d/sim.json" --out "$d/sharded" --shard $k/3 > /dev/null 2>&1
done
"$exe" -q merge-dataset "$d/sharded" > /dev/null
same_tree "$d/one" "$d/sharded" "make-dataset: three shards merged differ from one run"

# Training (when this build has it): the same seed and thread count give identical losses and
# weights, run after run. Another libtorch thread count splits its reductions differently, so
# there the losses agree to rounding (within 1e-6 relative), not bit for bit.
if "$exe" pretrain --help > /dev/null 2>&1; then
  tiny_train_config "$d/train.json" '"batch_size": 2, "epochs": 3, "patience": 0, "val_batches": 1, "val_pictures": 1,
 "gan": true, "seed": 7'
  for run in 2a 2b 1; do
    "$exe" -q pretrain --data "$d/one" --out "$d/run$run" --config "$d/train.json" --threads ${run:0:1} > /dev/null
    "$exe" -q evaluate --ckpt "$d/run$run/last.ckpt" --data "$d/one" --split train --out "$d/eval$run" > /dev/null
  done
  cmp "$d/run2a/best.weights.pt" "$d/run2b/best.weights.pt" || { echo "training: two runs give different weights"; exit 1; }
  python3 - "$d" <<'PY'
import json, sys
d = sys.argv[1]
timing = {"seconds", "samples_per_s", "loader_wait_fraction"}
rows = {r: [json.loads(l) for l in open(f"{d}/run{r}/metrics.jsonl")] for r in ("2a", "2b", "1")}
evals = {r: json.load(open(f"{d}/eval{r}/eval.json"))["rows"][0] for r in rows}
assert len(rows["2a"]) == len(rows["2b"]) == len(rows["1"]) == 3
worst = 0.0
for ra, rb, r1 in zip(rows["2a"], rows["2b"], rows["1"]):
    for k in ra:
        if k in timing:
            continue
        assert ra[k] == rb[k], f"training: epoch {ra['epoch']} {k}: {ra[k]} and {rb[k]} in two runs"
        if isinstance(ra[k], float):
            worst = max(worst, abs(ra[k] - r1[k]) / max(1e-12, abs(ra[k])))
for scale in ("normalised", "metres"):
    assert evals["2a"][scale] == evals["2b"][scale], "training: two runs' checkpoints evaluate differently"
assert worst < 1e-6, f"training: 1 and 2 threads differ by {worst:.2e} relative"
print(f"training: two runs identical; 1 and 2 threads within {worst:.1e} relative")
PY
else
  echo "training: skipped, this build has no training commands (no libtorch)"
fi
echo "identical bytes for 1 and 2 threads and for 3 shards"

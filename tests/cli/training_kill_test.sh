#!/bin/bash
# Training killed (SIGKILL) at random points resumes to the uninterrupted run: the same losses in
# every epoch's log row, the same checkpoint (evaluated to identical metrics), no corrupt or
# half-written file. The kill times are printed (and can be replayed: KILL_DELAYS="1.3 0.4 ...").
# Usage: training_kill_test.sh BATVISION_EXE
set -e
exe="$1"
d=$(mktemp -d)
trap 'kill -9 $pid 2>/dev/null || true; rm -rf "$d"' EXIT
. "$(dirname "$0")/tiny_configs.sh"
tiny_sim_config "$d/sim.json" 400
tiny_train_config "$d/train.json" '"batch_size": 4, "epochs": 30, "patience": 0, "val_batches": 1, "val_pictures": 1,
 "checkpoint_every_steps": 1, "log_every_steps": 1, "gan": true, "seed": 5'
"$exe" -q make-dataset --scenes shoebox l-office "preset:office?seed=3&rooms=2" --samples 24 --config "$d/sim.json" \
  --out "$d/data" --threads 2 > /dev/null
t0=$(date +%s%N)
"$exe" -q pretrain --data "$d/data" --out "$d/whole" --config "$d/train.json" --threads 1 > /dev/null
whole_ms=$(( ($(date +%s%N) - t0) / 1000000 ))

# Kill the run at random moments, resume, until it finishes. Each try is killed once it has saved
# a new checkpoint (so every kill lands after progress), after a further random delay of up to
# 15 % of the uninterrupted run's wall time, measured above. The first three tries then cover at
# most about half the run on any machine, fast or slow, and under any load that changes between
# the measurement and the tries (a fixed delay from the measurement alone let a run measured under
# load finish before its third kill). The checkpoint comes every step, so the kill may land in the
# middle of one being written.
delays=${KILL_DELAYS:-$(for i in 1 2 3 4 5 6; do
  ms=$(( whole_ms * (RANDOM % 151) / 1000 )); printf '%d.%03d ' $((ms / 1000)) $((ms % 1000)); done)}
echo "uninterrupted run: $whole_ms ms; kill delays after a new checkpoint (s): $delays"
kills=0
advanced=0
for delay in $delays; do
  resume=""
  [ -f "$d/part/last.ckpt" ] && resume="--resume"
  before=$( { cksum < "$d/part/last.ckpt"; } 2>/dev/null || true)
  "$exe" -q pretrain --data "$d/data" --out "$d/part" --config "$d/train.json" --threads 1 $resume > "$d/log" 2>&1 &
  pid=$!
  # Until this try has saved a new checkpoint, or ended (at most 120 s).
  for _ in $(seq 1 2400); do
    now=$( { cksum < "$d/part/last.ckpt"; } 2>/dev/null || true)
    [ -n "$now" ] && [ "$now" != "$before" ] && break
    kill -0 $pid 2>/dev/null || break
    sleep 0.05
  done
  sleep "$delay"
  if kill -9 $pid 2>/dev/null; then
    kills=$((kills + 1))
    after=$( { cksum < "$d/part/last.ckpt"; } 2>/dev/null || true)
    [ -n "$after" ] && [ "$after" != "$before" ] && advanced=$((advanced + 1))
  fi
  wait $pid 2>/dev/null || true
  # Nothing half-written is ever visible under its own name: every file present is complete.
  for f in "$d"/part/*.ckpt; do
    [ -f "$f" ] || continue
    "$exe" -q evaluate --ckpt "$f" --data "$d/data" --split val --out "$d/probe" > /dev/null 2>&1 ||
      { echo "after a kill at $delay s: $f is unreadable"; exit 1; }
  done
done
resume=""
[ -f "$d/part/last.ckpt" ] && resume="--resume"
"$exe" -q pretrain --data "$d/data" --out "$d/part" --config "$d/train.json" --threads 1 $resume > "$d/log" 2>&1 ||
  { cat "$d/log"; exit 1; }
echo "killed $kills times, $advanced of them after the run had saved new steps"
test $kills -ge 3 || { echo "fewer than 3 kills landed inside a run: the test proves too little"; exit 1; }
test $advanced -ge 2 || { echo "fewer than 2 kills came after new steps were saved: the test proves too little"; exit 1; }

# The same losses and validation metrics in every epoch (timing columns aside) ...
/usr/bin/python3 - "$d/whole/metrics.jsonl" "$d/part/metrics.jsonl" <<'PY'
import json, sys
timing = {"seconds", "samples_per_s", "loader_wait_fraction"}
rows = [[json.loads(l) for l in open(p)] for p in sys.argv[1:]]
a, b = rows
assert len(a) == len(b), f"{len(a)} epoch rows uninterrupted, {len(b)} after the kills"
for ra, rb in zip(a, b):
    for k in ra:
        if k not in timing:
            assert ra[k] == rb[k], f"epoch {ra['epoch']}: {k} {ra[k]} uninterrupted, {rb[k]} after the kills"
print(len(a), "epoch rows identical")
PY
# ... and checkpoints that evaluate to identical metrics (every digit) on every split.
for c in last best; do
  for split in train test; do
    "$exe" -q evaluate --ckpt "$d/whole/$c.ckpt" --data "$d/data" --split $split --out "$d/ew_$c$split" > /dev/null
    "$exe" -q evaluate --ckpt "$d/part/$c.ckpt" --data "$d/data" --split $split --out "$d/ep_$c$split" > /dev/null
    /usr/bin/python3 - "$d/ew_$c$split/eval.json" "$d/ep_$c$split/eval.json" "$c.ckpt on $split" <<'PY'
import json, sys
a, b = (json.load(open(p))["rows"][0] for p in sys.argv[1:3])
for k in ("normalised", "metres", "error_by_distance_m"):
    assert a[k] == b[k], f"{sys.argv[3]}: {k} {a[k]} uninterrupted, {b[k]} after the kills"
PY
  done
done
cmp "$d/whole/best.weights.pt" "$d/part/best.weights.pt" || { echo "best.weights.pt differs after the kills"; exit 1; }
ls "$d/part" | grep -q 'tmp-' && { echo "temporaries left in the run folder"; ls "$d/part"; exit 1; }
echo "resumed to the uninterrupted run"

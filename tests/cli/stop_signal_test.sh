#!/bin/bash
# SIGTERM and SIGINT are a checkpoint, not a loss. A training run stopped between its periodic
# checkpoints (one per epoch here) writes last.ckpt at the step it reached, exits 128 + the signal
# within seconds, and resumes at the next step to the uninterrupted run's losses and weights;
# make-dataset stops taking samples, exits the same way, and a rerun completes the bytes of an
# uninterrupted run. The signal times are printed (replay: STOP_DELAYS="1.3 0.4 ...").
# Usage: stop_signal_test.sh BATVISION_EXE
set -e
exe="$1"
d=$(mktemp -d)
pid=""
trap '[ -n "$pid" ] && kill -9 $pid 2>/dev/null; rm -rf "$d"' EXIT
. "$(dirname "$0")/tiny_configs.sh"
tiny_sim_config "$d/sim.json" 400
scenes=(shoebox l-office "preset:office?seed=3&rooms=2")

# make-dataset: stopped, then completed by a rerun, equals one uninterrupted run.
"$exe" -q make-dataset --scenes "${scenes[@]}" --samples 160 --config "$d/sim.json" --out "$d/big" --threads 2 > /dev/null 2>&1
"$exe" -q make-dataset --scenes "${scenes[@]}" --samples 160 --config "$d/sim.json" --out "$d/part_big" --threads 2 \
  > /dev/null 2> "$d/err" &
pid=$!
# Once its scenes are loaded (generation.json written, the stop handlers in place long before),
# and a moment later, mid-way through the samples.
for i in $(seq 1 300); do [ -f "$d/part_big/generation.json" ] && break; sleep 0.1; done
sleep 0.5
kill -TERM $pid
start=$(date +%s)
rc=0; wait $pid || rc=$?
pid=""
test $rc -eq 143 || { echo "make-dataset after SIGTERM: exit $rc, expected 143"; cat "$d/err"; exit 1; }
test $(( $(date +%s) - start )) -le 30 || { echo "make-dataset took more than 30 s to stop"; exit 1; }
tail -1 "$d/err" | grep -q "^batvision: stopped by SIGTERM: make-dataset stopped with [0-9]* of 160 samples on disk" ||
  { echo "make-dataset after SIGTERM:"; cat "$d/err"; exit 1; }
echo "make-dataset: $(tail -1 "$d/err")"
"$exe" -q make-dataset --scenes "${scenes[@]}" --samples 160 --config "$d/sim.json" --out "$d/part_big" --threads 2 > /dev/null 2>&1
diff -r -x .lock "$d/big" "$d/part_big" > "$d/diff" || { echo "make-dataset stopped and rerun differs:"; head -5 "$d/diff"; exit 1; }
"$exe" -q make-dataset --scenes "${scenes[@]}" --samples 40 --config "$d/sim.json" --out "$d/data" --threads 2 > /dev/null 2>&1

# Training: last.ckpt is written at epoch ends only (every few steps), unless a signal comes.
tiny_train_config "$d/train.json" '"batch_size": 4, "epochs": 40, "patience": 0, "val_batches": 1, "val_pictures": 1,
 "log_every_steps": 1, "gan": true, "seed": 5'
t0=$(date +%s%N)
"$exe" pretrain --data "$d/data" --out "$d/whole" --config "$d/train.json" --threads 1 > /dev/null 2>&1
whole_ms=$(( ($(date +%s%N) - t0) / 1000000 ))
# Each signal comes 3-20 % of the uninterrupted run's wall time after the run's first step, so that
# on a fast machine or a slow one the four signals land inside runs that still have work to do.
delays=${STOP_DELAYS:-$(for i in 1 2 3 4; do
  ms=$(( whole_ms * (30 + RANDOM % 171) / 1000 )); printf '%d.%03d ' $((ms / 1000)) $((ms % 1000)); done)}
echo "uninterrupted run: $whole_ms ms; signal delays (s): $delays"
stops=0
between=0
i=0
for delay in $delays; do
  sig=TERM; code=143
  [ $((i % 2)) -eq 1 ] && sig=INT && code=130
  i=$((i + 1))
  resume=""
  [ -f "$d/part/last.ckpt" ] && resume="--resume"
  # A job started in the background ignores SIGINT unless job control is on: on, as in a terminal.
  set -m
  "$exe" pretrain --data "$d/data" --out "$d/part" --config "$d/train.json" --threads 1 $resume > "$d/log" 2>&1 &
  pid=$!
  set +m
  # The delay counts from the run's first step (before it, the process is still starting).
  for t in $(seq 1 300); do grep -q "step [0-9]*/" "$d/log" && break; sleep 0.1; done
  sleep "$delay"
  kill -$sig $pid 2>/dev/null || true
  start=$(date +%s)
  rc=0; wait $pid || rc=$?
  pid=""
  [ $rc -eq 0 ] && break  # finished before the signal
  test $rc -eq $code || { echo "pretrain after SIG$sig: exit $rc, expected $code"; tail -3 "$d/log"; exit 1; }
  test $(( $(date +%s) - start )) -le 30 || { echo "pretrain took more than 30 s to stop"; exit 1; }
  msg=$(grep "^batvision: stopped by SIG$sig: training stopped after step" "$d/log") ||
    { echo "pretrain after SIG$sig: no stop line"; tail -3 "$d/log"; exit 1; }
  step=$(echo "$msg" | sed 's/.*after step \([0-9]*\) .*/\1/')
  last=$(grep -o "step [0-9]*/" "$d/log" | tail -1 | tr -dc 0-9)
  test "$step" = "$last" || { echo "stopped after step $step but the log's last step is $last"; exit 1; }
  per=$(grep -o "(batch [0-9]*/[0-9]*)" "$d/log" | head -1 | sed 's|.*/\([0-9]*\))|\1|')
  [ $((step % per)) -ne 0 ] && between=$((between + 1))
  stops=$((stops + 1))
  # The resumed run starts at the next step: nothing done before the signal is redone or lost.
  "$exe" pretrain --data "$d/data" --out "$d/part" --config "$d/train.json" --threads 1 --resume > "$d/log2" 2>&1 &
  pid=$!
  for t in $(seq 1 100); do grep -q "step [0-9]*/" "$d/log2" && break; sleep 0.1; done
  kill -9 $pid 2>/dev/null || true
  wait $pid 2>/dev/null || true
  pid=""
  first=$(grep -o "step [0-9]*/" "$d/log2" | head -1 | tr -dc 0-9)
  test "$first" = $((step + 1)) || { echo "stopped after step $step, resumed at step $first"; exit 1; }
  echo "SIG$sig after $delay s: stopped after step $step, resumed at $first"
done
test $stops -ge 2 || { echo "fewer than 2 signals landed inside a run: the test proves too little"; exit 1; }
test $between -ge 1 || { echo "no signal landed between two periodic checkpoints"; exit 1; }
resume=""
[ -f "$d/part/last.ckpt" ] && resume="--resume"
"$exe" -q pretrain --data "$d/data" --out "$d/part" --config "$d/train.json" --threads 1 $resume > "$d/log" 2>&1 ||
  { cat "$d/log"; exit 1; }
/usr/bin/python3 - "$d/whole/metrics.jsonl" "$d/part/metrics.jsonl" <<'PY'
import json, sys
timing = {"seconds", "samples_per_s", "loader_wait_fraction"}
a, b = ([json.loads(l) for l in open(p)] for p in sys.argv[1:])
assert len(a) == len(b), f"{len(a)} rows uninterrupted, {len(b)} after the signals"
for ra, rb in zip(a, b):
    for k in ra:
        if k not in timing:
            assert ra[k] == rb[k], f"epoch {ra['epoch']}: {k} {ra[k]} uninterrupted, {rb[k]} after the signals"
print(len(a), "epoch rows identical")
PY
cmp "$d/whole/best.weights.pt" "$d/part/best.weights.pt" || { echo "best.weights.pt differs after the signals"; exit 1; }
echo "stopped $stops times ($between between periodic checkpoints); resumed to the uninterrupted run"

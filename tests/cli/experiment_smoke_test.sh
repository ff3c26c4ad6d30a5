#!/bin/sh
# The four learning experiments at the smoke scale (a few samples, one step per run): every table
# cell and curve point is produced and finite, the pictures are written, a second invocation trains
# nothing and rewrites the same tables, a run folder re-evaluates (batvision evaluate) to the numbers
# in its table, the transfer report embeds the experiments, and a run folder made by another plan
# is refused; --only trains just the runs it names, and refuses a name of no run and a run whose
# source would not be there.
# Usage: experiment_smoke_test.sh BATVISION_EXE
set -e
exe="$1"
d=$(mktemp -d)
trap 'rm -rf "$d"' EXIT
for e in learning-curve transfer seed-table ablation; do
  "$exe" -q experiment "$e" --scale smoke --out "$d/x" > "$d/$e.out"
  cp "$d/x/$e/table.json" "$d/$e.first.json"
done
for e in learning-curve transfer seed-table ablation; do
  "$exe" -q experiment "$e" --scale smoke --out "$d/x" > "$d/$e.again"
  grep -q "(0 trained now)" "$d/$e.again" || { echo "$e trained again on a second invocation"; exit 1; }
  cmp "$d/x/$e/table.json" "$d/$e.first.json" || { echo "$e: the tables changed on a second invocation"; exit 1; }
  for p in $(/usr/bin/python3 -c "import json,sys; print(' '.join(json.load(open(sys.argv[1]))['pictures']))" "$d/x/$e/table.json"); do
    test -s "$d/x/$e/$p.png" && test -s "$d/x/$e/$p.svg" || { echo "$e: picture $p missing"; exit 1; }
  done
done
# Re-evaluate one run of each experiment.
"$exe" -q evaluate --ckpt "$d/x/runs/lc_curve_spectrogram_n8_x3_s0/best.ckpt" --data "$d/x/data/lc_curve" --out "$d/e1" > /dev/null
"$exe" -q evaluate --ckpt "$d/x/runs/tr_reallike_finetune_f30_s0/best.ckpt" --data "$d/x/data/reallike" --out "$d/e2" > /dev/null
"$exe" -q evaluate --ckpt "$d/x/runs/st_lc_calibrated_direct_spectrogram_gan_n8_s0/best.ckpt" --data "$d/x/data/lc_calibrated" --out "$d/e3" > /dev/null
"$exe" -q evaluate --ckpt "$d/x/runs/ab_echoes_s0/best.ckpt" --data "$d/x/data/ood_open_plan" --out "$d/e4" > /dev/null
# Every table's first line says how the best network compares with the probe.
for e in learning-curve transfer seed-table ablation; do
  head -1 "$d/x/$e/table.md" | grep -q "^# $e" || { echo "$e: no title"; exit 1; }
  sed -n 3p "$d/x/$e/table.md" | grep -q "^\*\*Best network: .* the ridge probe" || { echo "$e:"; head -3 "$d/x/$e/table.md"; exit 1; }
done
/usr/bin/python3 - "$d" <<'PY'
import json, math, sys
d = sys.argv[1]
metrics = ["abs_rel", "sq_rel", "rmse", "rmse_log", "d1", "d2", "d3", "l1"]
# learning curve: 2 sizes x (2 inputs + 3 baselines, and out of domain 2 inputs + 2 baselines);
# transfer: 3 fractions x (4 methods, 3 of them out-of-domain too, and the probe in and out of domain);
# seed table: 3 inputs in and out of domain at the steps and at 3 x the steps, 2 out-of-domain
#   baselines, the GCC-PHAT probe in and out of domain, and Table 1's 10 rows + 3 baselines;
# ablation: 22 rows at seed 0 and the 3 finalists at seed 1, in- and out-of-domain, and 2 baselines each
expected_cells = {"learning-curve": 2 * (5 + 4), "transfer": 3 * (4 + 3 + 2), "seed-table": 2 * 3 * 2 + 2 + 2 + 10 + 3,
                  "ablation": 2 * (22 + 3) + 4}
for e, n in expected_cells.items():
    t = json.load(open(f"{d}/x/{e}/table.json"))
    cells = t["cells"]
    assert len(cells) == n, f"{e}: {len(cells)} cells, expected {n}"
    assert t["pending"] == 0, f"{e}: {t['pending']} pending"
    for c in cells:
        assert c["status"] == "done", f"{e}: {c} not done"
        for scale in ("normalised", "metres"):
            for m in metrics:
                v = c["metrics"][scale][m]
                assert math.isfinite(v), f"{e}: {c['group']}/{c['row']} {scale} {m} = {v}"
    md = open(f"{d}/x/{e}/table.md").read()
    assert "pending" not in md, f"{e}: table.md says pending"
st = json.load(open(f"{d}/x/seed-table/table.json"))
assert sorted(st["ranking"]) == ["gcc", "spectrogram", "waveform"], st["ranking"]
assert sorted(st["ranking_long"]) == ["gcc", "spectrogram", "waveform"], st["ranking_long"]
for e in expected_cells:
    h = json.load(open(f"{d}/x/{e}/table.json"))["headline"]
    assert h and math.isfinite(h["gain_vs_probe"]) and math.isfinite(h["gain_vs_mean_image"]), f"{e}: headline {h}"
def cell(e, group, row, x=None):
    for c in json.load(open(f"{d}/x/{e}/table.json"))["cells"]:
        if c["group"] == group and c["row"] == row and (x is None or c["x"] == x):
            return c["metrics"]
    raise SystemExit(f"no cell {e} {group} {row} {x}")
checks = [("e1", cell("learning-curve", "lc_curve", "spectrogram", 8)),
          ("e4", cell("ablation", "out_of_domain", "echoes")),
          ("e2", cell("transfer", "fraction_30", "pretrain_finetune")),
          ("e3", cell("seed-table", "seed_table", "direct_spectrogram_gan"))]
# Both run libtorch on every core (threads 0), so re-evaluation repeats the table's digits; with
# other thread counts they would agree only to float32 rounding (2e-9 relative was measured).
for folder, want in checks:
    got = json.load(open(f"{d}/{folder}/eval.json"))["rows"][0]
    for scale in ("normalised", "metres"):
        for m in metrics:
            assert abs(got[scale][m] - want[scale][m]) <= 1e-9 * max(1, abs(want[scale][m])), \
                f"{folder}: {scale} {m} re-evaluates to {got[scale][m]}, the table has {want[scale][m]}"
page = open(f"{d}/x/transfer/report/report.html").read()
assert page.count("<h2>Experiment:") >= 2 and "<svg" in page, "the transfer report does not embed the experiments"
print("every cell done and finite; re-evaluation matches; report embeds", page.count("<h2>Experiment:"), "experiments")
PY
# A run folder made by another plan is refused, naming its plan.json.
run="$d/x/runs/tr_reallike_scratch_f10_s0"
rm "$run/done.json"
sed -i 's/"max_steps": 1/"max_steps": 2/' "$run/plan.json"
if "$exe" -q experiment transfer --scale smoke --out "$d/x" 2> "$d/err"; then echo "a changed plan was accepted"; exit 1; fi
grep -q "plan.json: this run folder was made by another plan" "$d/err" || { cat "$d/err"; exit 1; }
# A finished dataset made with other options is not reused: refused, naming its generation.json.
sed -i 's/"max_steps": 2/"max_steps": 1/' "$run/plan.json"
/usr/bin/python3 -c "import json,sys; p=sys.argv[1]; j=json.load(open(p)); j['seed'] += 1; open(p,'w').write(json.dumps(j, indent=2))" "$d/x/data/reallike/generation.json"
if "$exe" -q experiment transfer --scale smoke --out "$d/x" 2> "$d/err"; then echo "a dataset of other options was reused"; exit 1; fi
grep -q "reallike/generation.json: this folder holds a dataset generated with other options" "$d/err" || { cat "$d/err"; exit 1; }
echo "a changed plan and a dataset of other options are refused"
# --only: a run whose source is not trained is refused (in a new root); the named runs train,
# every other run stays pending.
if "$exe" -q experiment transfer --scale smoke --out "$d/o" --only finetune_f10 2> "$d/err"; then echo "a finetune without its source was accepted"; exit 1; fi
grep -q "starts from run lc_calibrated_spectrogram_n8_x3_s0, which is not done: add it to --only" "$d/err" || { cat "$d/err"; exit 1; }
"$exe" -q experiment seed-table --scale smoke --out "$d/o" --only _x3_ > "$d/only.out"
/usr/bin/python3 - "$d/o/seed-table/plan.md" <<'PY'
import sys
plan = open(sys.argv[1]).read().split("## Runs", 1)[1]
rows = [l.split("|")[1:3] for l in plan.splitlines() if l.startswith("| lc_") or l.startswith("| st_")]
named = [(r.strip(), s.strip()) for r, s in rows]
assert any("_x3_" in r for r, _ in named) and any("_x3_" not in r for r, _ in named), named
for r, s in named:
    assert s == ("done" if "_x3_" in r else "pending"), f"--only _x3_: run {r} is {s}"
print("--only trained", sum("_x3_" in r for r, _ in named), "of", len(named), "runs")
PY
if "$exe" -q experiment seed-table --scale smoke --out "$d/o" --only no_such_run 2> "$d/err"; then echo "--only of no run was accepted"; exit 1; fi
grep -q "'no_such_run' names no run of this plan" "$d/err" || { cat "$d/err"; exit 1; }
echo "--only trains what it names and refuses what cannot run"

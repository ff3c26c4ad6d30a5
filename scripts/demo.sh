#!/usr/bin/env bash
# The main job on the built-in defaults: install, build, and run the whole chain end to end.
#   1. make-scene:   a procedural office (mesh, sidecar, top-down plan with rig poses)
#   2. simulate:     one rig pose in it (IRs, two-ear recording, depth and gray images, pictures)
#   3. make-dataset: the source domain, synthetic offices (train / val / test by scene)
#   4. make-dataset: a "real-like" target domain - other scenes and presets, another speaker and
#                    microphone response, latency, more noise, the depth-sensor model on
#   5. pretrain:     a tiny GCC-PHAT + RRDB network with the SN-PatchGAN on the source domain
#   6. finetune:     that checkpoint on the real-like domain (and a target-only run to compare)
#   7. evaluate:     both on the real-like test split, with the mean-depth baselines
#   8. predict:      the real BatVision V2 recording shipped in tests/data/bv2-sample
#   9. report:       the source domain against that real recording (report.html, .md, .json)
#  10. experiment:   the learning curve, transfer study and seed table at the smoke scale
# Outputs go to OUT_DIR (default: out/demo). SAMPLES (default 240) and TARGET_SAMPLES (default 120)
# set the dataset sizes. Under 15 minutes on 2 cores with the defaults.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${OUT_DIR:-$root/out/demo}"
samples="${SAMPLES:-240}"
target_samples="${TARGET_SAMPLES:-120}"
configs="$root/scripts/configs"
"$root/scripts/install-deps.sh"
export BUILD_DIR="${BUILD_DIR:-$root/build}"
"$root/scripts/build.sh"
bv="$BUILD_DIR/apps/batvision"
mkdir -p "$out"
start=$(date +%s)

echo "== batvision --version"
"$bv" --version

echo "== make-scene: office, seed 7"
"$bv" make-scene --preset office --seed 7 --out "$out/office.glb" --preview "$out/office_plan.png"

echo "== simulate: one sampled pose in that office"
"$bv" simulate --scene "$out/office.glb" --out "$out/simulate"

echo "== make-dataset: source domain, $samples samples from six offices"
rm -rf "$out/source" "$out/target" "$out/pretrain" "$out/finetune" "$out/target_only" "$out/eval"
"$bv" make-dataset --scenes "preset:office?seed=1" "preset:office?seed=2" "preset:office?seed=3" \
  "preset:office?seed=4" "preset:office?seed=5" "preset:office?seed=6" \
  --samples "$samples" --seed 1 --splits 0.67,0.16,0.17 --config "$configs/demo_sim.json" --out "$out/source"

echo "== make-dataset: real-like target domain, $target_samples samples (hallways, conference rooms, other sensor)"
"$bv" make-dataset --scenes "preset:hallway?seed=11" "preset:conference?seed=12" "preset:office?seed=13" \
  "preset:hallway?seed=14" "preset:conference?seed=15" "preset:office?seed=16" \
  --samples "$target_samples" --seed 2 --splits 0.67,0.16,0.17 --config "$configs/demo_real_like.json" --out "$out/target"

echo "== pretrain: GCC-PHAT + RRDB generator + SN-PatchGAN (tiny widths) on the source domain"
"$bv" pretrain --data "$out/source" --input gcc --arch rrdb --gan --config "$configs/demo_train.json" --out "$out/pretrain"

echo "== finetune: the pretrained checkpoint on the real-like domain"
"$bv" finetune --from "$out/pretrain/best.ckpt" --data "$out/target" --config "$configs/demo_train.json" --gan \
  --epochs 6 --out "$out/finetune"

echo "== pretrain on the real-like domain alone (the comparison a sceptic asks for)"
"$bv" pretrain --data "$out/target" --input gcc --arch rrdb --gan --config "$configs/demo_train.json" --epochs 6 \
  --out "$out/target_only"

echo "== evaluate on the real-like test split"
"$bv" evaluate --ckpt "$out/pretrain/best.ckpt" "$out/finetune/best.ckpt" "$out/target_only/best.ckpt" \
  --data "$out/target" --split test --out "$out/eval"

real="$root/tests/data/bv2-sample/audio_47.wav"
if [ -f "$real" ]; then
  echo "== predict: the real BatVision V2 recording $real"
  "$bv" predict --ckpt "$out/finetune/best.ckpt" --audio "$real" --out "$out/predict/real_bv2_depth.png"
  echo "== report: the synthetic source domain against the real BatVision V2 sample, with the runs"
  rm -rf "$out/report" "$out/calibrated" "$out/report_calibrated"
  "$bv" report --sim "$out/source" --real "$(dirname "$real")" --attach "$out/pretrain" "$out/finetune" "$out/target_only" \
    --out "$out/report"
  echo "== report: 24 samples with the shipped calibrated defaults (no --config) against the same recording"
  "$bv" make-dataset --scenes "preset:office?seed=1" "preset:hallway?seed=2" "preset:conference?seed=3" \
    --samples 24 --seed 3 --format bv2 --out "$out/calibrated"
  "$bv" report --sim "$out/calibrated" --real "$(dirname "$real")" --out "$out/report_calibrated"
fi

echo "== experiment: the three learning experiments at the smoke scale (scripts the small and paper scales share)"
rm -rf "$out/experiments"
for e in learning-curve transfer seed-table; do
  "$bv" -q experiment "$e" --scale smoke --out "$out/experiments" > /dev/null
done

echo
echo "demo: done in $(( $(date +%s) - start )) s; outputs in $out"
echo "  office.glb, office_plan.png        the scene and its plan with rig poses"
echo "  simulate/                          recording.wav, binaural_ir.wav, echogram.png, recording.png, depth.png, camera.png ..."
echo "  source/, target/                   the two datasets: <scene>/{audio,depth,camera}/, train/val/test.csv, dataset.json"
echo "  pretrain/, finetune/, target_only/ runs: config.json, best.ckpt, last.ckpt, best.weights.pt (PyTorch),"
echo "                                     metrics.csv, metrics.jsonl, val_<epoch>.png (camera, depth, prediction)"
echo "  eval/eval.md                       the evaluation table (also eval.csv, eval.json)"
[ -f "$real" ] && echo "  predict/                           depth of the real BV2 recording: .png, .exr (metres), _gray.png"
echo "  experiments/<experiment>/          learning-curve, transfer, seed-table at the smoke scale: table.md, pictures;"
echo "                                     'batvision experiment learning-curve --scale small --out DIR' runs the real one"
[ -f "$real" ] && echo "  report/report.html                 synthetic vs real: envelopes, spectra, noise, interaural, GCC, depth (also .md, .json)"
exit 0

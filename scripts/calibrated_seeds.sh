#!/bin/sh
# The check of cli.calibrated_defaults_match_the_real_sample at dataset seeds 1-6: per seed, a
# 15-sample bv2 dataset of three scenes the calibration did not see, its report against the real
# sample, and the distances on one line.
#   scripts/calibrated_seeds.sh OUT_DIR [CONFIG]   (CONFIG: a simulation config; default: the shipped one)
set -eu
root="$(cd "$(dirname "$0")/.." && pwd)"
exe="${BATVISION:-$root/build/apps/batvision}"
out="$1"
config="${2:-}"
mkdir -p "$out"
for s in 1 2 3 4 5 6; do
  rm -rf "$out/sim$s" "$out/r$s"
  "$exe" -q make-dataset --scenes 'preset:office?seed=1' 'preset:hallway?seed=2' 'preset:conference?seed=3' \
    --samples 15 --format bv2 --seed "$s" --out "$out/sim$s" ${config:+--config "$config"}
  "$exe" -q report --sim "$out/sim$s" --real "$root/tests/data/bv2-sample" --out "$out/r$s"
  /usr/bin/python3 - "$out/r$s/report.json" "$s" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))["distances"]
keys = ["early_band_max_db", "direct_to_echo_db", "envelope_rms_db", "noise_floor_db", "noise_shape_max_db",
        "interaural_corr", "valid_pixels_points"]
print("seed", sys.argv[2], " ".join(f"{k}={d[k]['value']:.2f}" for k in keys))
PY
done

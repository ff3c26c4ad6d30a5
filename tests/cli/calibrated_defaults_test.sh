#!/bin/sh
# The shipped calibrated defaults against the real BatVision V2 sample: a small bv2 dataset made
# with no --config, in scenes the calibration did not see, is within the acceptance distances of
# issue 10 (octave shares 4 dB, direct-to-echo 4 dB, envelope 5 dB rms, noise floor 2 dB and shape
# 4 dB, interaural correlation 0.2, valid pixels 10 points).
# Usage: calibrated_defaults_test.sh BATVISION_EXE REAL_SAMPLE_DIR
set -e
exe="$1"
real="$2"
d=$(mktemp -d)
trap 'rm -rf "$d"' EXIT
"$exe" -q make-dataset --scenes 'preset:office?seed=1' 'preset:hallway?seed=2' 'preset:conference?seed=3' \
  --samples 15 --format bv2 --out "$d/sim"
"$exe" -q report --sim "$d/sim" --real "$real" --out "$d/r"
/usr/bin/python3 - "$d/r/report.json" <<'PY'
import json, math, sys
d = json.load(open(sys.argv[1]))["distances"]
limits = {"early_band_max_db": 4, "direct_to_echo_db": 4, "envelope_rms_db": 5, "noise_floor_db": 2,
          "noise_shape_max_db": 4, "interaural_corr": 0.2, "valid_pixels_points": 10}
bad = [f"{k} = {d[k]['value']:.3f} (limit {v})" for k, v in limits.items()
       if not (math.isfinite(d[k]["value"]) and d[k]["value"] <= v)]
print("; ".join(f"{k} {d[k]['value']:.2f}" for k in limits))
sys.exit("outside the acceptance: " + ", ".join(bad) if bad else 0)
PY

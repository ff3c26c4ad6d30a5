#!/bin/bash
# An installed tree runs on its own: `cmake --install` into a new prefix, then, in a private mount
# namespace whose source and build folders are empty tmpfs mounts (so nothing can be read from
# them), the installed batvision runs simulate on a shipped scene, make-dataset on presets and,
# where batvision-train is built, pretrain for a few steps. Skipped (77) where no mount namespace
# can be made (an unprivileged container).
# Usage: install_test.sh BUILD_DIR SOURCE_DIR WITH_TORCH(0/1)
set -e
build="$1"
src="$2"
torch="$3"
d=$(mktemp -d /tmp/bv-install.XXXXXX)
trap 'rm -rf "$d"' EXIT
case "$d" in "$src"/* | "$build"/*) echo "the temporary folder $d lies under the source or build folder"; exit 1 ;; esac
unshare -m --propagation private true 2> /dev/null || { echo "no mount namespace here: skipped"; exit 77; }
cmake --install "$build" --prefix "$d/p" > "$d/install.log"
for f in bin/batvision share/batvision/scenes/materials.json share/batvision/scenes/material_mapping.json \
         share/batvision/scenes/scenes/shoebox.plan.json share/batvision/configs/bv2_sample_calibrated.json; do
  test -s "$d/p/$f" || { echo "not installed: $f"; exit 1; }
done
. "$(dirname "$0")/tiny_configs.sh"
tiny_sim_config "$d/sim.json" 300
tiny_train_config "$d/train.json" '"batch_size": 4, "epochs": 1, "max_steps": 3, "patience": 0, "val_batches": 1, "val_pictures": 0'
cat > "$d/run.sh" <<SCRIPT
set -e
mount -t tmpfs none "$src"
if [ -d "$build" ] && [ -n "\$(ls -A "$build")" ]; then mount -t tmpfs none "$build"; fi
test -z "\$(ls -A "$src")"
unset BATVISION_SCENES_DATA
bv="$d/p/bin/batvision"
"\$bv" -q simulate --scene shoebox --pose 3,2,0.3,0 --config "$d/sim.json" --out "$d/sim"
test -s "$d/sim/recording.wav" && test -s "$d/sim/depth.exr"
"\$bv" -q make-dataset --scenes "preset:office?seed=1&rooms=2" "preset:hallway?seed=2" "preset:conference?seed=3" \
  --samples 12 --config "$d/sim.json" --out "$d/data"
test -s "$d/data/dataset.json"
if [ "$torch" = 1 ]; then
  "\$bv" -q pretrain --data "$d/data" --out "$d/run" --config "$d/train.json" --threads 1
  test -s "$d/run/last.ckpt"
fi
echo "the installed tree ran with the source and build folders hidden"
SCRIPT
unshare -m --propagation private bash "$d/run.sh"

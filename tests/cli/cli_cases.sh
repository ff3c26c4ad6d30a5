#!/bin/sh
# The command line as a user meets it: exit codes, what is printed and what is written. One shell
# function per ctest test: cli.NAME runs the function NAME below (registered by bv_cli_case in
# CMakeLists.txt), in a fresh temporary folder $d removed on exit.
# Usage: cli_cases.sh BATVISION_EXE CASE
#   BV_VERSION: the project version (for the case version); BV_REAL_SAMPLE: the real BatVision V2
#   recording (default: tests/data/bv2-sample). CTest sets both.
set -eu
exe="$1"
case_name="$2"
here=$(cd "$(dirname "$0")" && pwd)
real="${BV_REAL_SAMPLE:-$here/../data/bv2-sample}"
t=$(mktemp -d)
trap 'rm -rf "$t"' EXIT
d="$t/d"  # the case's folder (empty at the start); the helpers keep their files beside it
mkdir "$d"

# --- Helpers -------------------------------------------------------------------------------------

fail() {  # MESSAGE: the case fails, saying why
  echo "FAIL (cli.$case_name): $*"
  exit 1
}
run() {  # CMD...: runs CMD, its stdout and stderr in $t/out, its exit code in $rc
  last_cmd="$*"
  rc=0
  "$@" > "$t/out" 2>&1 || rc=$?
}
show_output() {
  echo "--- output of: $last_cmd"
  cat "$t/out"
  echo "---"
}
expect_exit() {  # CODE CMD...: CMD exits with CODE ("nonzero": any code but 0)
  want="$1"
  shift
  run "$@"
  case "$want" in
    nonzero) [ "$rc" -ne 0 ] && return ;;
    *) [ "$rc" -eq "$want" ] && return ;;
  esac
  show_output
  fail "exit $rc, expected $want"
}
# REGEX is matched as CTest's PASS_REGULAR_EXPRESSION matched it: an extended regular expression
# over the whole of stdout and stderr at once ('.' matches a newline, '^' is the start of the output).
output_has() {  # REGEX: the last command's output matches REGEX
  grep -Ezq -e "$1" "$t/out" && return
  show_output
  fail "the output does not match: $1"
}
expect_rc() {  # CODE: the last command exited with CODE
  [ "$rc" -eq "$1" ] && return
  show_output
  fail "exit $rc, expected $1"
}
expect_output() {  # REGEX CMD...: CMD's output matches REGEX, whatever its exit code
  re="$1"
  shift
  run "$@"
  output_has "$re"
}
expect_no_output() {  # the last command printed nothing
  [ ! -s "$t/out" ] && return
  show_output
  fail "expected no output"
}
expect_files() {  # DIR FILE...: every DIR/FILE exists and is not empty
  dir="$1"
  shift
  for f in "$@"; do
    [ -s "$dir/$f" ] || fail "missing or empty: $dir/$f"
  done
}
expect_missing() {  # PATH...: none of them exists
  for p in "$@"; do
    [ ! -e "$p" ] || fail "written although it should not be: $p"
  done
}
expect_empty_dir() {  # DIR: nothing was written in DIR
  written=$(find "$1" -mindepth 1 -maxdepth 1 -printf '%f ')
  [ -z "$written" ] || fail "written although nothing should be: $written"
}
# A simulation config that runs every stage in milliseconds.
fast_config() {  # FILE
  echo '{"rays": 1000, "duration_s": 0.05, "camera": {"width": 32, "height": 18}, "recording": {"sensor": {"frames": 4000}}}' > "$1"
}

# --- Usage, version, bad flags -------------------------------------------------------------------

help() {
  expect_output 'Usage:.*batvision.*make-scene.*simulate.*make-dataset.*merge-dataset' "$exe" --help
  expect_rc 0
}
version() {
  v="${BV_VERSION:?BV_VERSION: the project version (CTest sets it)}"
  expect_output "batvision $v.*Embree 3\.[0-9]+.*FFTW 3\.[0-9]+.*libsndfile 1\.[0-9]+.*OpenEXR 3\.[0-9]+.*assimp 5\.[0-9]+.*libtorch" \
    "$exe" --version
  expect_rc 0
}
bad_flag_exits_2() {
  expect_exit 2 "$exe" --no-such-flag
}
unknown_command_exits_2() {
  expect_exit 2 "$exe" no-such-command
}
bad_flag_prints_usage_hint() {
  expect_output '--no-such-flag.*batvision --help' "$exe" --no-such-flag
  expect_rc 2
}

# --- make-scene (scenes/): mesh + sidecar + preview; a bad preset is a one-line error with exit code 1.

make_scene_writes_mesh_sidecar_preview() {
  expect_exit 0 "$exe" make-scene --preset office --seed 7 --out "$d/office.glb" --preview "$d/plan.png"
  expect_files "$d" office.glb office.glb.scene.json plan.png
}
make_scene_same_seed_same_bytes() {
  expect_exit 0 "$exe" -q make-scene --preset mixed --seed 3 --out "$d/a.glb"
  expect_exit 0 "$exe" -q make-scene --preset mixed --seed 3 --out "$d/b.glb"
  cmp "$d/a.glb" "$d/b.glb" || fail "the same seed gave different bytes"
}
make_scene_bad_preset_exits_1() {
  expect_exit 1 "$exe" make-scene --preset castle --out "$d/x.glb"
  expect_missing "$d/x.glb"
}
make_scene_bad_preset_message() {
  expect_output "unknown preset 'castle'" "$exe" make-scene --preset castle --out "$d/x.glb"
  expect_rc 1
  expect_missing "$d/x.glb"
}
make_scene_converts_shipped_scene() {
  expect_exit 0 "$exe" -q make-scene --scene l-office --out "$d/l.obj" --preview "$d/l.png" --pose-mode trajectory
  expect_files "$d" l.mtl
}

# --- simulate and make-dataset: every output is written; bad input is one line with exit code 1.

simulate_writes_every_output() {
  fast_config "$d/c.json"
  expect_exit 0 "$exe" -q simulate --scene shoebox --pose 3,2,0.3,0 --config "$d/c.json" --arrivals --out "$d/o"
  expect_files "$d/o" recording.wav binaural_ir.wav ir.wav arrivals.csv echogram.png recording.png binaural_ir.png \
    depth.exr depth.png camera.png
}
# A free-field scene runs from the command line: the shipped plate at a given pose.
simulate_free_field_plate() {
  fast_config "$d/c.json"
  expect_exit 0 "$exe" -q simulate --scene plate --pose 0,0,0,0 --config "$d/c.json" --out "$d/o"
  expect_files "$d/o" recording.wav
}
# simulate takes the mesh-import flags that its error messages name.
simulate_takes_import_flags() {
  expect_output '--default-material.*--arrivals|--unit-scale.*--default-material' "$exe" simulate --help
  expect_rc 0
}
# A bare preset name is the preset.
make_dataset_bare_preset_name() {
  fast_config "$d/c.json"
  expect_exit 0 "$exe" -q make-dataset --scenes office --samples 1 --config "$d/c.json" --out "$d/o"
  expect_files "$d/o" dataset.json
}
# arrivals.csv (tens of MB for a room) only on request.
simulate_arrivals_only_on_request() {
  fast_config "$d/c.json"
  expect_exit 0 "$exe" -q simulate --scene shoebox --pose 3,2,0.3,0 --config "$d/c.json" --out "$d/o"
  expect_files "$d/o" recording.wav
  expect_missing "$d/o/arrivals.csv"
}
simulate_unknown_config_key() {
  echo '{"rayz": 10}' > "$d/c.json"
  expect_exit nonzero "$exe" simulate --scene shoebox --pose 3,2,0.3,0 --config "$d/c.json" --out "$d/o"
}
simulate_unknown_config_key_message() {
  echo '{"rayz": 10}' > "$d/c.json"
  expect_output "c.json: rayz: unknown key \(did you mean 'rays'\?\)" \
    "$exe" simulate --scene shoebox --pose 3,2,0.3,0 --config "$d/c.json" --out "$d/o"
}
make_dataset_bad_shard() {
  expect_output "--shard: bad shard '3/3'" "$exe" make-dataset --samples 2 --out "$d/never-written" --shard 3/3
  expect_rc 1
  expect_missing "$d/never-written"
}
merge_dataset_not_a_dataset() {
  expect_exit 1 "$exe" merge-dataset /nonexistent/dataset
}

# --- Bad input found by trying the CLI as a user (one line naming the file, exit code 1).

simulate_missing_sofa_file_message() {
  echo '{"hrtf": {"sofa_path": "nosuch.sofa"}}' > "$d/c.json"
  expect_exit 1 "$exe" simulate --scene shoebox --pose 3,2,0.3,0 --config "$d/c.json" --out "$d/o"
  output_has 'nosuch.sofa: HRTF file not found'
}
simulate_pose_outside_scene() {
  expect_exit 1 "$exe" simulate --scene shoebox --pose 30,2,0.3,0 --out "$d/o"
  output_has "--pose: pose '30,2,0.3,0' in scene 'shoebox': no floor under it"
  expect_missing "$d/o"
}
simulate_pose_trailing_comma() {
  expect_exit 1 "$exe" simulate --scene shoebox --pose 3,2,0.3,0, --out "$d/o"
  output_has "--pose: bad pose '3,2,0.3,0,'"
}
quiet_flag_after_command() {
  expect_exit 0 "$exe" make-scene --scene shoebox --out "$d/s.obj" -q
  expect_no_output
}
bad_flag_after_command_exits_2() {
  expect_exit 2 "$exe" make-scene --out "$d/never.glb" --bogus
  expect_missing "$d/never.glb"
}
make_scene_bad_preview_options_write_nothing() {
  expect_exit 1 "$exe" make-scene --out "$d/a.glb" --preview "$d/p.png" --poses 0
  output_has 'count: out of range'
  expect_empty_dir "$d"
}
make_scene_preview_must_be_png() {
  expect_exit 1 "$exe" make-scene --out "$d/a.glb" --preview "$d/p.jpg"
  output_has 'p.jpg: --preview: the plan picture is a PNG file'
  expect_empty_dir "$d"
}
make_scene_faceless_obj_is_empty() {
  printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\n' > "$d/n.obj"
  expect_exit 1 "$exe" make-scene --scene "$d/n.obj" --out "$d/a.glb"
  output_has 'n.obj: mesh is empty: no triangles'
}
make_dataset_negative_samples_is_usage_error() {
  expect_exit 2 "$exe" make-dataset --samples -2 --out "$d/never-written"
  expect_missing "$d/never-written"
  output_has "--samples: '-2' is not a non-negative integer"
}
make_scene_negative_seed_exits_2() {
  expect_exit 2 "$exe" make-scene --seed -1 --out "$d/never.glb"
  expect_missing "$d/never.glb"
}

# --- The network's commands (model/): bad input is one line naming the file, exit code 1.

help_lists_the_network_commands() {
  expect_output 'pretrain.*finetune.*evaluate.*predict' "$exe" --help
  expect_rc 0
}
pretrain_missing_dataset_exits_1() {
  expect_exit 1 "$exe" pretrain --data "$d/none" --out "$d/run"
}
train_config_unknown_key_names_it() {
  echo '{"batch_sise": 4}' > "$d/t.json"
  expect_exit 1 "$exe" pretrain --data "$d" --config "$d/t.json" --out "$d/run"
  output_has 't.json.*batch_sise'
}
predict_corrupt_checkpoint_names_it() {
  echo garbage > "$d/c.ckpt"
  expect_exit 1 "$exe" predict --ckpt "$d/c.ckpt" --audio "$d/x.wav" --out "$d/p.png"
  output_has 'c.ckpt.*not a usable batvision checkpoint'
}
evaluate_unknown_split_is_a_usage_error() {
  expect_exit 2 "$exe" evaluate --ckpt "$d/c.ckpt" --data "$d" --split testing --out "$d/e"
}
finetune_bad_fraction_message() {
  expect_exit 2 "$exe" finetune --from "$d/c.ckpt" --data "$d" --out "$d/r" --fraction 0
  output_has "'0' is not a number in \(0, 1\]"
}

# --- report: the HTML page opens offline in headless Chromium without console errors, its
# screenshot is not blank (a white page is a few KB of PNG; the report's is hundreds), and its DOM
# holds every section heading.

report_html_opens_in_chromium() {
  fast_config "$d/c.json"
  expect_exit 0 "$exe" -q make-dataset --scenes 'preset:office?seed=1' 'preset:hallway?seed=2' --samples 6 \
    --config "$d/c.json" --out "$d/sim"
  expect_exit 0 "$exe" -q report --sim "$d/sim" --real "$real" --out "$d/r"
  chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --enable-logging=stderr --window-size=1200,4000 \
    --screenshot="$d/shot.png" "file://$d/r/report.html" 2> "$d/console.log" || fail "chromium --screenshot: exit $?"
  chromium --headless --no-sandbox --disable-gpu --dump-dom "file://$d/r/report.html" > "$d/dom.html" 2> /dev/null ||
    fail "chromium --dump-dom: exit $?"
  if grep -q 'CONSOLE' "$d/console.log"; then
    cat "$d/console.log"
    fail "console messages"
  fi
  size=$(stat -c %s "$d/shot.png")
  [ "$size" -gt 50000 ] || fail "the screenshot is $size bytes: a blank page"
  for h in 'Summary distances' 'Onset, levels and interaural statistics' 'Energy envelope 0-60 ms' 'Octave-band spectra' \
           'Noise floor' 'GCC-PHAT features' 'Depth' 'What the recordings say about the scene' 'Sample pairs'; do
    grep -q "<h2>$h</h2>" "$d/dom.html" || fail "missing heading: $h"
  done
}

# --- calibrate: an unknown parameter group is one clear error and writes nothing.

calibrate_unknown_group() {
  expect_exit 1 "$exe" calibrate --real "$real" --fit speed --out "$d/c.json"
  output_has "unknown parameter group 'speed'"
  expect_missing "$d/c.json"
}

# --- Lean start-up: batvision does not load libtorch; the training commands run in batvision-train,
# reached through batvision with the same command line (options, --help and exit codes included).

batvision_does_not_load_libtorch() {
  if ldd "$exe" | grep -q torch; then
    fail "batvision loads libtorch"
  fi
  ldd "$(dirname "$exe")/batvision-train" | grep -q torch || fail "batvision-train does not load libtorch"
}
experiment_unknown_kind() {
  expect_exit 2 "$exe" experiment castle --out "$d/never-written"
  expect_missing "$d/never-written"
  output_has 'castle'
}
training_command_help_is_forwarded() {
  expect_output 'batvision pretrain.*--data' "$exe" -q pretrain --help
  expect_rc 0
}
training_command_usage_error_is_forwarded() {
  expect_exit 2 "$exe" pretrain --bogus
}

# --- -q silences the progress line too: nothing on stderr from a successful make-dataset.

quiet_make_dataset_prints_nothing_on_stderr() {
  rc=0
  "$exe" -q make-dataset --samples 2 --scenes shoebox --out "$d/x" 2> "$t/err" > /dev/null || rc=$?
  if [ "$rc" -ne 0 ] || [ -s "$t/err" ]; then
    cat "$t/err"
    fail "exit $rc, expected 0 and nothing on stderr"
  fi
}

# --- A build without libtorch names the training commands it lacks in one line (exit 1), instead of
# failing to parse their options.

training_commands_not_built_say_so() {
  expect_exit 1 "$exe" pretrain --data x --out y --threads 2
  output_has "^batvision: error: 'pretrain' is not built: .*libtorch.*scripts/build.sh"
}

# --- A config that is a device (read for ever) or huge is refused up front, naming the file.

config_from_a_device_is_refused() {
  expect_exit 1 "$exe" simulate --scene shoebox --pose 3,2,0.3,0 --config /dev/zero --out "$d/never-written"
  expect_missing "$d/never-written"
  output_has '/dev/zero: is not a regular file'
}

# --- Requests that would exhaust time, memory or disk are refused up front with the estimate and the
# key that causes it; nothing is written.

refuses_exhausting() {  # CONFIG_JSON REGEX
  echo "$1" > "$d/c.json"
  expect_exit 1 "$exe" simulate --scene shoebox --pose 3,2,0.3,0 --config "$d/c.json" --out "$d/o"
  output_has "c.json: $2"
  expect_missing "$d/o"
}
refuses_exhausting_rays_1e12() {
  refuses_exhausting '{"rays": 1000000000000}' 'rays: one pose would take about .* days'
}
refuses_exhausting_duration_1e6() {
  refuses_exhausting '{"duration_s": 1000000}' 'duration_s: is 1e\+06, out of range \(expected 1e-3 ... 30 s\)'
}
refuses_exhausting_filter_length_1e9() {
  refuses_exhausting '{"synthesis": {"filter_length": 999999999}}' 'synthesis.filter_length: is 999999999, out of range'
}
refuses_exhausting_frames_1e9() {
  refuses_exhausting '{"recording": {"sensor": {"frames": 1000000000}}}' 'recording.sensor.frames: one pose would need about'
}
refuses_exhausting_binaural_threads_1e6() {
  refuses_exhausting '{"binaural": {"threads": 1000000}}' 'binaural.threads: out of range'
}
# A sample count far past any disk is refused at once with the estimate (it was counted in a loop
# over the samples: a minute of silence at 1e14).
refuses_exhausting_samples_1e14() {
  expect_exit 1 "$exe" make-dataset --scenes shoebox --samples 99999999999999 --out "$d/o"
  output_has '--samples: 99999999999999 samples would take about .* GB'
  expect_missing "$d/o/dataset.json"
}
refuses_a_dataset_larger_than_the_disk() {
  expect_exit 1 "$exe" make-dataset --samples 1000000000 --out "$d/o/ds"
  output_has '--samples: 1000000000 samples would take about .* GB .* free'
  expect_missing "$d/o"
}

# --- Run the case named on the command line ------------------------------------------------------

grep -q "^$case_name() {" "$0" || fail "no such case in $0"
"$case_name"

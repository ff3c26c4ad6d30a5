# The command line as a user meets it: exit codes and what is printed.
set(BV_EXE $<TARGET_FILE:batvision>)
set(BV_REAL_SAMPLE ${PROJECT_SOURCE_DIR}/tests/data/bv2-sample)  # the real BatVision V2 recording the repo ships
add_test(NAME cli.help COMMAND ${BV_EXE} --help)
set_tests_properties(cli.help PROPERTIES PASS_REGULAR_EXPRESSION "Usage:.*batvision.*make-scene.*simulate.*make-dataset.*merge-dataset")
add_test(NAME cli.version COMMAND ${BV_EXE} --version)
set_tests_properties(cli.version PROPERTIES
  PASS_REGULAR_EXPRESSION "batvision ${PROJECT_VERSION}.*Embree 3\\.[0-9]+.*FFTW 3\\.[0-9]+.*libsndfile 1\\.[0-9]+.*OpenEXR 3\\.[0-9]+.*assimp 5\\.[0-9]+.*libtorch")
add_test(NAME cli.bad_flag_exits_2 COMMAND sh -c "'${BV_EXE}' --no-such-flag; test $? -eq 2")
add_test(NAME cli.unknown_command_exits_2 COMMAND sh -c "'${BV_EXE}' no-such-command; test $? -eq 2")
add_test(NAME cli.bad_flag_prints_usage_hint COMMAND ${BV_EXE} --no-such-flag)
set_tests_properties(cli.bad_flag_prints_usage_hint PROPERTIES PASS_REGULAR_EXPRESSION "--no-such-flag.*batvision --help")

# make-scene (scenes/): mesh + sidecar + preview; a bad preset is a one-line error with exit code 1.
add_test(NAME cli.make_scene_writes_mesh_sidecar_preview
  COMMAND sh -c "d=$(mktemp -d) && '${BV_EXE}' make-scene --preset office --seed 7 --out $d/office.glb --preview $d/plan.png && test -s $d/office.glb && test -s $d/office.glb.scene.json && test -s $d/plan.png && rm -r $d")
add_test(NAME cli.make_scene_same_seed_same_bytes
  COMMAND sh -c "d=$(mktemp -d) && '${BV_EXE}' -q make-scene --preset mixed --seed 3 --out $d/a.glb && '${BV_EXE}' -q make-scene --preset mixed --seed 3 --out $d/b.glb && cmp $d/a.glb $d/b.glb && rm -r $d")
add_test(NAME cli.make_scene_bad_preset_exits_1 COMMAND sh -c "'${BV_EXE}' make-scene --preset castle --out /tmp/x.glb; test $? -eq 1")
add_test(NAME cli.make_scene_bad_preset_message COMMAND ${BV_EXE} make-scene --preset castle --out /tmp/x.glb)
set_tests_properties(cli.make_scene_bad_preset_message PROPERTIES PASS_REGULAR_EXPRESSION "unknown preset 'castle'")
add_test(NAME cli.make_scene_converts_shipped_scene
  COMMAND sh -c "d=$(mktemp -d) && '${BV_EXE}' -q make-scene --scene l-office --out $d/l.obj --preview $d/l.png --pose-mode trajectory && test -s $d/l.mtl && rm -r $d")

# simulate and make-dataset: every output is written; bad input is one line with exit code 1.
set(BV_FAST_CONFIG "{\\\"rays\\\": 1000, \\\"duration_s\\\": 0.05, \\\"camera\\\": {\\\"width\\\": 32, \\\"height\\\": 18}, \\\"recording\\\": {\\\"sensor\\\": {\\\"frames\\\": 4000}}}")
add_test(NAME cli.simulate_writes_every_output
  COMMAND sh -c "d=$(mktemp -d) && echo \"${BV_FAST_CONFIG}\" > $d/c.json && '${BV_EXE}' -q simulate --scene shoebox --pose 3,2,0.3,0 --config $d/c.json --arrivals --out $d/o && for f in recording.wav binaural_ir.wav ir.wav arrivals.csv echogram.png recording.png binaural_ir.png depth.exr depth.png camera.png; do test -s $d/o/$f || exit 1; done && rm -r $d")
# A free-field scene runs from the command line: the shipped plate at a given pose.
add_test(NAME cli.simulate_free_field_plate
  COMMAND sh -c "d=$(mktemp -d) && echo \"${BV_FAST_CONFIG}\" > $d/c.json && '${BV_EXE}' -q simulate --scene plate --pose 0,0,0,0 --config $d/c.json --out $d/o && test -s $d/o/recording.wav && rm -r $d")
# simulate takes the mesh-import flags that its error messages name.
add_test(NAME cli.simulate_takes_import_flags COMMAND ${BV_EXE} simulate --help)
set_tests_properties(cli.simulate_takes_import_flags PROPERTIES PASS_REGULAR_EXPRESSION "--default-material.*--arrivals|--unit-scale.*--default-material")
# A bare preset name is the preset.
add_test(NAME cli.make_dataset_bare_preset_name
  COMMAND sh -c "d=$(mktemp -d) && echo \"${BV_FAST_CONFIG}\" > $d/c.json && '${BV_EXE}' -q make-dataset --scenes office --samples 1 --config $d/c.json --out $d/o && test -s $d/o/dataset.json && rm -r $d")
# arrivals.csv (tens of MB for a room) only on request.
add_test(NAME cli.simulate_arrivals_only_on_request
  COMMAND sh -c "d=$(mktemp -d) && echo \"${BV_FAST_CONFIG}\" > $d/c.json && '${BV_EXE}' -q simulate --scene shoebox --pose 3,2,0.3,0 --config $d/c.json --out $d/o && test -s $d/o/recording.wav && test ! -e $d/o/arrivals.csv && rm -r $d")
add_test(NAME cli.simulate_unknown_config_key
  COMMAND sh -c "d=$(mktemp -d) && echo '{\"rayz\": 10}' > $d/c.json && '${BV_EXE}' simulate --scene shoebox --pose 3,2,0.3,0 --config $d/c.json --out $d/o; rc=$?; rm -r $d; exit $rc")
set_tests_properties(cli.simulate_unknown_config_key PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.simulate_unknown_config_key_message
  COMMAND sh -c "d=$(mktemp -d) && echo '{\"rayz\": 10}' > $d/c.json && '${BV_EXE}' simulate --scene shoebox --pose 3,2,0.3,0 --config $d/c.json --out $d/o 2>&1; rm -r $d")
set_tests_properties(cli.simulate_unknown_config_key_message PROPERTIES PASS_REGULAR_EXPRESSION "c.json: rayz: unknown key \\(did you mean 'rays'\\?\\)")
add_test(NAME cli.make_dataset_bad_shard COMMAND ${BV_EXE} make-dataset --samples 2 --out /tmp/bv-never-written --shard 3/3)
set_tests_properties(cli.make_dataset_bad_shard PROPERTIES PASS_REGULAR_EXPRESSION "--shard: bad shard '3/3'")
add_test(NAME cli.merge_dataset_not_a_dataset COMMAND sh -c "'${BV_EXE}' merge-dataset /nonexistent/dataset; test $? -eq 1")

# Bad input found by trying the CLI as a user (one line naming the file, exit code 1).
add_test(NAME cli.simulate_missing_sofa_file_message
  COMMAND sh -c "d=$(mktemp -d) && echo '{\"hrtf\": {\"sofa_path\": \"nosuch.sofa\"}}' > $d/c.json && '${BV_EXE}' simulate --scene shoebox --pose 3,2,0.3,0 --config $d/c.json --out $d/o 2>&1; echo rc=$?; rm -r $d")
set_tests_properties(cli.simulate_missing_sofa_file_message PROPERTIES PASS_REGULAR_EXPRESSION "nosuch.sofa: HRTF file not found.*rc=1")
add_test(NAME cli.simulate_pose_outside_scene
  COMMAND sh -c "d=$(mktemp -d) && '${BV_EXE}' simulate --scene shoebox --pose 30,2,0.3,0 --out $d/o 2>&1; echo rc=$?; test ! -e $d/o && rm -r $d")
set_tests_properties(cli.simulate_pose_outside_scene PROPERTIES PASS_REGULAR_EXPRESSION "--pose: pose '30,2,0.3,0' in scene 'shoebox': no floor under it.*rc=1")
add_test(NAME cli.simulate_pose_trailing_comma
  COMMAND sh -c "d=$(mktemp -d) && '${BV_EXE}' simulate --scene shoebox --pose 3,2,0.3,0, --out $d/o 2>&1; echo rc=$?; rm -r $d")
set_tests_properties(cli.simulate_pose_trailing_comma PROPERTIES PASS_REGULAR_EXPRESSION "--pose: bad pose '3,2,0.3,0,'.*rc=1")
add_test(NAME cli.quiet_flag_after_command
  COMMAND sh -c "d=$(mktemp -d) && '${BV_EXE}' make-scene --scene shoebox --out $d/s.obj -q 2>&1; echo rc=$?; rm -r $d")
set_tests_properties(cli.quiet_flag_after_command PROPERTIES PASS_REGULAR_EXPRESSION "^rc=0")
add_test(NAME cli.bad_flag_after_command_exits_2 COMMAND sh -c "'${BV_EXE}' make-scene --out /tmp/bv-never.glb --bogus; test $? -eq 2")
add_test(NAME cli.make_scene_bad_preview_options_write_nothing
  COMMAND sh -c "d=$(mktemp -d) && '${BV_EXE}' make-scene --out $d/a.glb --preview $d/p.png --poses 0 2>&1; echo rc=$?; ls $d; rm -r $d")
set_tests_properties(cli.make_scene_bad_preview_options_write_nothing PROPERTIES PASS_REGULAR_EXPRESSION "count: out of range.*rc=1\n$")
add_test(NAME cli.make_scene_preview_must_be_png
  COMMAND sh -c "d=$(mktemp -d) && '${BV_EXE}' make-scene --out $d/a.glb --preview $d/p.jpg 2>&1; echo rc=$?; ls $d; rm -r $d")
set_tests_properties(cli.make_scene_preview_must_be_png PROPERTIES PASS_REGULAR_EXPRESSION "p.jpg: --preview: the plan picture is a PNG file.*rc=1\n$")
add_test(NAME cli.make_scene_faceless_obj_is_empty
  COMMAND sh -c "d=$(mktemp -d) && printf 'v 0 0 0\\nv 1 0 0\\nv 0 1 0\\n' > $d/n.obj && '${BV_EXE}' make-scene --scene $d/n.obj --out $d/a.glb 2>&1; echo rc=$?; rm -r $d")
set_tests_properties(cli.make_scene_faceless_obj_is_empty PROPERTIES PASS_REGULAR_EXPRESSION "n.obj: mesh is empty: no triangles.*rc=1")
add_test(NAME cli.make_dataset_negative_samples_is_usage_error
  COMMAND sh -c "'${BV_EXE}' make-dataset --samples -2 --out /tmp/bv-never-written 2>&1; echo rc=$?")
set_tests_properties(cli.make_dataset_negative_samples_is_usage_error PROPERTIES PASS_REGULAR_EXPRESSION "--samples: '-2' is not a non-negative integer.*rc=2")
add_test(NAME cli.make_scene_negative_seed_exits_2 COMMAND sh -c "'${BV_EXE}' make-scene --seed -1 --out /tmp/bv-never.glb; test $? -eq 2")

# The network's commands (model/): bad input is one line naming the file, exit code 1.
if(BV_WITH_TORCH)
  add_test(NAME cli.help_lists_the_network_commands COMMAND ${BV_EXE} --help)
  set_tests_properties(cli.help_lists_the_network_commands PROPERTIES PASS_REGULAR_EXPRESSION "pretrain.*finetune.*evaluate.*predict")
  add_test(NAME cli.pretrain_missing_dataset_exits_1
    COMMAND sh -c "d=$(mktemp -d); '${BV_EXE}' pretrain --data $d/none --out $d/run; rc=$?; rm -r $d; test $rc -eq 1")
  add_test(NAME cli.train_config_unknown_key_names_it
    COMMAND sh -c "d=$(mktemp -d); echo '{\"batch_sise\": 4}' > $d/t.json; '${BV_EXE}' pretrain --data $d --config $d/t.json --out $d/run 2>&1; rc=$?; rm -r $d; test $rc -eq 1")
  set_tests_properties(cli.train_config_unknown_key_names_it PROPERTIES PASS_REGULAR_EXPRESSION "t.json.*batch_sise")
  add_test(NAME cli.predict_corrupt_checkpoint_names_it
    COMMAND sh -c "d=$(mktemp -d); echo garbage > $d/c.ckpt; '${BV_EXE}' predict --ckpt $d/c.ckpt --audio $d/x.wav --out $d/p.png 2>&1; rc=$?; rm -r $d; test $rc -eq 1")
  set_tests_properties(cli.predict_corrupt_checkpoint_names_it PROPERTIES PASS_REGULAR_EXPRESSION "c.ckpt.*not a usable batvision checkpoint")
  add_test(NAME cli.evaluate_unknown_split_is_a_usage_error
    COMMAND sh -c "d=$(mktemp -d); '${BV_EXE}' evaluate --ckpt $d/c.ckpt --data $d --split testing --out $d/e; rc=$?; rm -r $d; test $rc -eq 2")
  add_test(NAME cli.finetune_bad_fraction_message
    COMMAND sh -c "d=$(mktemp -d); '${BV_EXE}' finetune --from $d/c.ckpt --data $d --out $d/r --fraction 0 2>&1; rc=$?; rm -r $d; test $rc -eq 2")
  set_tests_properties(cli.finetune_bad_fraction_message PROPERTIES PASS_REGULAR_EXPRESSION "'0' is not a number in \\(0, 1\\]")
endif()

# report: the HTML page opens offline in headless Chromium without console errors, its screenshot is
# not blank (a white page is a few KB of PNG; the report's is hundreds), and its DOM holds every
# section heading.
add_test(NAME cli.report_html_opens_in_chromium
  COMMAND sh -c "set -e; d=$(mktemp -d); echo \"${BV_FAST_CONFIG}\" > $d/c.json; \
    '${BV_EXE}' -q make-dataset --scenes 'preset:office?seed=1' 'preset:hallway?seed=2' --samples 6 --config $d/c.json --out $d/sim; \
    '${BV_EXE}' -q report --sim $d/sim --real '${BV_REAL_SAMPLE}' --out $d/r; \
    chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --enable-logging=stderr --window-size=1200,4000 \
      --screenshot=$d/shot.png file://$d/r/report.html 2> $d/console.log; \
    chromium --headless --no-sandbox --disable-gpu --dump-dom file://$d/r/report.html > $d/dom.html 2>/dev/null; \
    if grep -q 'CONSOLE' $d/console.log; then cat $d/console.log; exit 1; fi; \
    test $(stat -c %s $d/shot.png) -gt 50000; \
    for h in 'Summary distances' 'Onset, levels and interaural statistics' 'Energy envelope 0-60 ms' 'Octave-band spectra' \
             'Noise floor' 'GCC-PHAT features' 'Depth' 'What the recordings say about the scene' 'Sample pairs'; do \
      grep -q \"<h2>$h</h2>\" $d/dom.html || { echo \"missing heading: $h\"; exit 1; }; done; \
    rm -r $d")

# The shipped calibrated defaults (scripts/configs/bv2_sample_calibrated.json, compiled in) meet the
# sim-vs-real acceptance distances against the real sample, on scenes the calibration did not see.
add_test(NAME cli.calibrated_defaults_match_the_real_sample
  COMMAND sh "${CMAKE_CURRENT_SOURCE_DIR}/calibrated_defaults_test.sh" "${BV_EXE}"
    "${BV_REAL_SAMPLE}")
# calibrate: an unknown parameter group is one clear error and writes nothing.
add_test(NAME cli.calibrate_unknown_group
  COMMAND sh -c "d=$(mktemp -d); '${BV_EXE}' calibrate --real '${BV_REAL_SAMPLE}' --fit speed --out $d/c.json 2>&1; echo rc=$?; test ! -e $d/c.json && rm -r $d")
set_tests_properties(cli.calibrate_unknown_group PROPERTIES PASS_REGULAR_EXPRESSION "unknown parameter group 'speed'.*rc=1")

# Lean start-up: batvision does not load libtorch; the training commands run in batvision-train,
# reached through batvision with the same command line (options, --help and exit codes included).
if(BV_WITH_TORCH)
  add_test(NAME cli.batvision_does_not_load_libtorch
    COMMAND sh -c "ldd '${BV_EXE}' | grep -q torch && exit 1; ldd \"$(dirname '${BV_EXE}')/batvision-train\" | grep -q torch")
  # The learning experiments at the smoke scale (issue 12's acceptance): every cell finite, resumable,
  # re-evaluable, in the report; a changed plan refused.
  add_test(NAME cli.experiments_smoke
    COMMAND sh "${CMAKE_CURRENT_SOURCE_DIR}/experiment_smoke_test.sh" "${BV_EXE}")
  add_test(NAME cli.experiment_unknown_kind COMMAND sh -c "'${BV_EXE}' experiment castle --out /tmp/bv-never-written 2>&1; echo rc=$?")
  set_tests_properties(cli.experiment_unknown_kind PROPERTIES PASS_REGULAR_EXPRESSION "castle.*rc=2")
  add_test(NAME cli.training_command_help_is_forwarded COMMAND ${BV_EXE} -q pretrain --help)
  set_tests_properties(cli.training_command_help_is_forwarded PROPERTIES PASS_REGULAR_EXPRESSION "batvision pretrain.*--data")
  add_test(NAME cli.training_command_usage_error_is_forwarded
    COMMAND sh -c "'${BV_EXE}' pretrain --bogus 2>&1; echo rc=$?")
  set_tests_properties(cli.training_command_usage_error_is_forwarded PROPERTIES PASS_REGULAR_EXPRESSION "rc=2")
  # Training SIGKILLed at six random moments resumes to the uninterrupted run (issue 11's faults).
  add_test(NAME cli.training_killed_resumes_to_the_same_run
    COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/training_kill_test.sh" "${BV_EXE}")
  set_tests_properties(cli.training_killed_resumes_to_the_same_run PROPERTIES TIMEOUT 600)
  # SIGTERM and SIGINT checkpoint a training run at its step and stop make-dataset cleanly; both
  # resume to the uninterrupted bytes.
  add_test(NAME cli.stop_signals_checkpoint_and_resume
    COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/stop_signal_test.sh" "${BV_EXE}")
  set_tests_properties(cli.stop_signals_checkpoint_and_resume PROPERTIES TIMEOUT 600)
endif()

# -q silences the progress line too: nothing on stderr from a successful make-dataset.
add_test(NAME cli.quiet_make_dataset_prints_nothing_on_stderr
  COMMAND sh -c "d=\$(mktemp -d) && '${BV_EXE}' -q make-dataset --samples 2 --scenes shoebox --out \$d/x 2>\$d/err >/dev/null && test ! -s \$d/err; r=\$?; cat \$d/err; rm -rf \$d; exit \$r")

# The determinism suite through the commands: threads and shards change no byte; training repeats
# bit for bit (and agrees to rounding across libtorch thread counts).
add_test(NAME cli.determinism_threads_shards_training
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/determinism_test.sh" "${BV_EXE}")

# Out of memory (address-space limits 120-420 MB) is one clear error, never a crash or a bug report.
# Skipped (77) in a sanitizer build: ASan reserves terabytes of shadow address space at start-up,
# which no such limit admits.
add_test(NAME cli.out_of_memory_is_an_error_not_a_crash
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/memory_limit_test.sh" "${BV_EXE}")
set_tests_properties(cli.out_of_memory_is_an_error_not_a_crash PROPERTIES SKIP_RETURN_CODE 77
  ENVIRONMENT "BV_SANITIZED=$<BOOL:${BV_SANITIZE}>")

# A build without libtorch names the training commands it lacks in one line (exit 1), instead of
# failing to parse their options.
if(NOT BV_WITH_TORCH)
  add_test(NAME cli.training_commands_not_built_say_so
    COMMAND sh -c "'${BV_EXE}' pretrain --data x --out y --threads 2 2>&1; echo rc=$?")
  set_tests_properties(cli.training_commands_not_built_say_so PROPERTIES
    PASS_REGULAR_EXPRESSION "^batvision: error: 'pretrain' is not built: .*libtorch.*scripts/build.sh.*\nrc=1")
endif()

# A config that is a device (read for ever) or huge is refused up front, naming the file.
add_test(NAME cli.config_from_a_device_is_refused
  COMMAND sh -c "'${BV_EXE}' simulate --scene shoebox --pose 3,2,0.3,0 --config /dev/zero --out /tmp/bv-never-written 2>&1; echo rc=$?")
set_tests_properties(cli.config_from_a_device_is_refused PROPERTIES PASS_REGULAR_EXPRESSION "/dev/zero: is not a regular file.*rc=1")

# Cluster generation (scripts/slurm/): the array script with the Slurm variables set by hand, and a
# real one-node Slurm cluster (munged, slurmctld, slurmd on localhost) with a task requeued mid-way;
# both give the bytes of one process. The cluster test is skipped (77) where the daemons cannot run.
add_test(NAME cli.slurm_array_by_hand
  COMMAND sh "${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh" by-hand "${BV_EXE}" "${PROJECT_SOURCE_DIR}/scripts/slurm")
add_test(NAME cli.slurm_cluster_array_requeue_merge
  COMMAND sh "${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh" cluster "${BV_EXE}" "${PROJECT_SOURCE_DIR}/scripts/slurm")
set_tests_properties(cli.slurm_cluster_array_requeue_merge PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)

# Requests that would exhaust time, memory or disk are refused up front with the estimate and the
# key that causes it; nothing is written.
foreach(case "rays_1e12|{\\\"rays\\\": 1000000000000}|rays: one pose would take about .* days"
              "duration_1e6|{\\\"duration_s\\\": 1000000}|duration_s: is 1e\\+06, out of range \\(expected 1e-3 ... 30 s\\)"
              "filter_length_1e9|{\\\"synthesis\\\": {\\\"filter_length\\\": 999999999}}|synthesis.filter_length: is 999999999, out of range"
              "frames_1e9|{\\\"recording\\\": {\\\"sensor\\\": {\\\"frames\\\": 1000000000}}}|recording.sensor.frames: one pose would need about"
              "binaural_threads_1e6|{\\\"binaural\\\": {\\\"threads\\\": 1000000}}|binaural.threads: out of range")
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 name)
  list(GET parts 1 json)
  list(GET parts 2 expected)
  add_test(NAME cli.refuses_exhausting_${name}
    COMMAND sh -c "d=$(mktemp -d) && echo \"${json}\" > $d/c.json && '${BV_EXE}' simulate --scene shoebox --pose 3,2,0.3,0 --config $d/c.json --out $d/o 2>&1; echo rc=$?; test ! -e $d/o; rm -r $d")
  set_tests_properties(cli.refuses_exhausting_${name} PROPERTIES PASS_REGULAR_EXPRESSION "c.json: ${expected}.*rc=1" TIMEOUT 20)
endforeach()
# A sample count far past any disk is refused at once with the estimate (it was counted in a loop
# over the samples: a minute of silence at 1e14).
add_test(NAME cli.refuses_exhausting_samples_1e14
  COMMAND sh -c "d=$(mktemp -d) && '${BV_EXE}' make-dataset --scenes shoebox --samples 99999999999999 --out $d/o 2>&1; echo rc=$?; test ! -e $d/o/dataset.json; rm -r $d")
set_tests_properties(cli.refuses_exhausting_samples_1e14 PROPERTIES
  PASS_REGULAR_EXPRESSION "--samples: 99999999999999 samples would take about .* GB.*rc=1" TIMEOUT 20)
add_test(NAME cli.refuses_a_dataset_larger_than_the_disk
  COMMAND sh -c "d=$(mktemp -d) && '${BV_EXE}' make-dataset --samples 1000000000 --out $d/o/ds 2>&1; echo rc=$?; test ! -e $d/o; rm -r $d")
set_tests_properties(cli.refuses_a_dataset_larger_than_the_disk PROPERTIES PASS_REGULAR_EXPRESSION "--samples: 1000000000 samples would take about .* GB .* free.*rc=1")

# An installed tree runs with the source and build folders hidden (a private mount namespace);
# skipped (77) where none can be made.
add_test(NAME cli.installed_tree_runs_without_the_source
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh" "${CMAKE_BINARY_DIR}" "${PROJECT_SOURCE_DIR}"
    "$<BOOL:${BV_WITH_TORCH}>")
set_tests_properties(cli.installed_tree_runs_without_the_source PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

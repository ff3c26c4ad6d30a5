# The command line as a user meets it: exit codes, what is printed and what is written. Every test
# is a shell script: the short cases are the functions of cli_cases.sh (cli.NAME runs its function
# NAME), the longer ones scripts of their own.
set(BV_EXE $<TARGET_FILE:batvision>)
set(BV_REAL_SAMPLE ${PROJECT_SOURCE_DIR}/tests/data/bv2-sample)  # the real BatVision V2 recording the repo ships

# bv_cli_case(NAME [PROPERTY VALUE ...]): the test cli.NAME, the function NAME of cli_cases.sh, with
# these test properties.
function(bv_cli_case name)
  add_test(NAME cli.${name} COMMAND sh "${CMAKE_CURRENT_SOURCE_DIR}/cli_cases.sh" "${BV_EXE}" ${name})
  set_tests_properties(cli.${name} PROPERTIES
    ENVIRONMENT "BV_VERSION=${PROJECT_VERSION};BV_REAL_SAMPLE=${BV_REAL_SAMPLE}" ${ARGN})
endfunction()

bv_cli_case(help)
bv_cli_case(version)
bv_cli_case(bad_flag_exits_2)
bv_cli_case(unknown_command_exits_2)
bv_cli_case(bad_flag_prints_usage_hint)

# make-scene (scenes/): mesh + sidecar + preview; a bad preset is a one-line error with exit code 1.
bv_cli_case(make_scene_writes_mesh_sidecar_preview)
bv_cli_case(make_scene_same_seed_same_bytes)
bv_cli_case(make_scene_bad_preset_exits_1)
bv_cli_case(make_scene_bad_preset_message)
bv_cli_case(make_scene_converts_shipped_scene)

# simulate and make-dataset: every output is written; bad input is one line with exit code 1.
bv_cli_case(simulate_writes_every_output)
bv_cli_case(simulate_free_field_plate)
bv_cli_case(simulate_takes_import_flags)
bv_cli_case(make_dataset_bare_preset_name)
bv_cli_case(simulate_arrivals_only_on_request)
bv_cli_case(simulate_unknown_config_key)
bv_cli_case(simulate_unknown_config_key_message)
bv_cli_case(make_dataset_bad_shard)
bv_cli_case(merge_dataset_not_a_dataset)

# Bad input found by trying the CLI as a user (one line naming the file, exit code 1).
bv_cli_case(simulate_missing_sofa_file_message)
bv_cli_case(simulate_pose_outside_scene)
bv_cli_case(simulate_pose_trailing_comma)
bv_cli_case(quiet_flag_after_command)
bv_cli_case(bad_flag_after_command_exits_2)
bv_cli_case(make_scene_bad_preview_options_write_nothing)
bv_cli_case(make_scene_preview_must_be_png)
bv_cli_case(make_scene_faceless_obj_is_empty)
bv_cli_case(make_dataset_negative_samples_is_usage_error)
bv_cli_case(make_scene_negative_seed_exits_2)

# The network's commands (model/): bad input is one line naming the file, exit code 1.
if(BV_WITH_TORCH)
  bv_cli_case(help_lists_the_network_commands)
  bv_cli_case(pretrain_missing_dataset_exits_1)
  bv_cli_case(train_config_unknown_key_names_it)
  bv_cli_case(predict_corrupt_checkpoint_names_it)
  bv_cli_case(evaluate_unknown_split_is_a_usage_error)
  bv_cli_case(finetune_bad_fraction_message)
endif()

# report: the HTML page opens offline in headless Chromium without console errors, with every section.
bv_cli_case(report_html_opens_in_chromium)

# The shipped calibrated defaults (scripts/configs/bv2_sample_calibrated.json, compiled in) meet the
# sim-vs-real acceptance distances against the real sample, on scenes the calibration did not see.
add_test(NAME cli.calibrated_defaults_match_the_real_sample
  COMMAND sh "${CMAKE_CURRENT_SOURCE_DIR}/calibrated_defaults_test.sh" "${BV_EXE}"
    "${BV_REAL_SAMPLE}")
# calibrate: an unknown parameter group is one clear error and writes nothing.
bv_cli_case(calibrate_unknown_group)

# Lean start-up: batvision does not load libtorch; the training commands run in batvision-train,
# reached through batvision with the same command line (options, --help and exit codes included).
if(BV_WITH_TORCH)
  bv_cli_case(batvision_does_not_load_libtorch)
  # The learning experiments at the smoke scale (issue 12's acceptance): every cell finite, resumable,
  # re-evaluable, in the report; a changed plan refused.
  add_test(NAME cli.experiments_smoke
    COMMAND sh "${CMAKE_CURRENT_SOURCE_DIR}/experiment_smoke_test.sh" "${BV_EXE}")
  bv_cli_case(experiment_unknown_kind)
  bv_cli_case(training_command_help_is_forwarded)
  bv_cli_case(training_command_usage_error_is_forwarded)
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
bv_cli_case(quiet_make_dataset_prints_nothing_on_stderr)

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

# A build without libtorch names the training commands it lacks in one line (exit 1).
if(NOT BV_WITH_TORCH)
  bv_cli_case(training_commands_not_built_say_so)
endif()

# A config that is a device (read for ever) or huge is refused up front, naming the file.
bv_cli_case(config_from_a_device_is_refused)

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
bv_cli_case(refuses_exhausting_rays_1e12 TIMEOUT 20)
bv_cli_case(refuses_exhausting_duration_1e6 TIMEOUT 20)
bv_cli_case(refuses_exhausting_filter_length_1e9 TIMEOUT 20)
bv_cli_case(refuses_exhausting_frames_1e9 TIMEOUT 20)
bv_cli_case(refuses_exhausting_binaural_threads_1e6 TIMEOUT 20)
bv_cli_case(refuses_exhausting_samples_1e14 TIMEOUT 20)
bv_cli_case(refuses_a_dataset_larger_than_the_disk)

# An installed tree runs with the source and build folders hidden (a private mount namespace);
# skipped (77) where none can be made.
add_test(NAME cli.installed_tree_runs_without_the_source
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh" "${CMAKE_BINARY_DIR}" "${PROJECT_SOURCE_DIR}"
    "$<BOOL:${BV_WITH_TORCH}>")
set_tests_properties(cli.installed_tree_runs_without_the_source PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

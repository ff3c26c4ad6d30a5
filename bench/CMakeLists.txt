# Speed targets live here, never in timed unit tests. Each benchmark reports against a baseline
# measured in the same run.
add_executable(bv_bench_core bench_core.cpp)
target_link_libraries(bv_bench_core PRIVATE bv::warnings bv::core benchmark::benchmark benchmark::benchmark_main)

add_executable(bv_bench_dataset bench_dataset.cpp)
target_link_libraries(bv_bench_dataset PRIVATE bv::warnings bv::dataset benchmark::benchmark benchmark::benchmark_main)

# The acoustic renderer vs bare Embree on the default office (a plain executable: it prints its
# own comparison). Run: bv_bench_sim [threads] [repetitions]
add_executable(bv_bench_sim bench_sim.cpp)
target_link_libraries(bv_bench_sim PRIVATE bv::warnings bv::sim bv::scenes TBB::tbb)

# Time to error (issue 13's headline): the error of the energy response against a 50x-rays
# reference as a function of time, per ray cut-off; and the shoebox figures beside
# pyroomacoustics. Run: bv_bench_time_to_error [out_dir]
add_executable(bv_bench_time_to_error bench_time_to_error.cpp)
target_link_libraries(bv_bench_time_to_error PRIVATE bv::warnings bv::sim bv::scenes)

add_executable(bv_bench_scenes bench_scenes.cpp)
target_link_libraries(bv_bench_scenes PRIVATE bv::warnings bv::scenes benchmark::benchmark benchmark::benchmark_main)

add_executable(bv_bench_binaural bench_binaural.cpp)
target_link_libraries(bv_bench_binaural PRIVATE bv::warnings bv::sim bv::hrtf bv::scenes benchmark::benchmark benchmark::benchmark_main)

# The network (needs libtorch): a GAN training iteration and inference of the full-size GCC model,
# and the loader against the step. bench/bench_model.sh runs it beside the PyTorch reference.
if(TARGET bv::model)
  add_executable(bv_bench_model bench_model.cpp)
  target_link_libraries(bv_bench_model PRIVATE bv::warnings bv_torch_warnings bv::model)  # see model/
endif()

# make-dataset's samples/s, today's defaults against the method before them (the 0.15 m receiver
# sphere at 20 000 rays), interleaved in one process. Run: bv_bench_make_dataset [samples] [rounds]
add_executable(bv_bench_make_dataset bench_make_dataset.cpp)
target_link_libraries(bv_bench_make_dataset PRIVATE bv::warnings bv::dataset)

# The cost of edge diffraction on the default office, against propagate() without it in the same
# run. Run: bv_bench_diffraction [threads] [repetitions]
add_executable(bv_bench_diffraction bench_diffraction.cpp)
target_link_libraries(bv_bench_diffraction PRIVATE bv::warnings bv::sim bv::scenes)

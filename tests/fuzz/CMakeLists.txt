# The fuzz targets for the readers of user files: npy, CSV, WAV, simulation config, floor plan, and
# meshes: a glTF file through importMesh (mesh), and each format from memory through importMeshBytes
# (obj, gltf, glb: no file system in the loop, hundreds of times faster). Each target is one
# LLVMFuzzerTestOneInput.
#  - BV_FUZZ=ON (clang; scripts/fuzz.sh): fuzz_<target>, coverage-guided by libFuzzer, every library
#    built with -fsanitize=fuzzer-no-link (and ASan + UBSan with BV_SANITIZE).
#  - Otherwise (the tests' build, any compiler): fuzz_<target>_replay, the same target driven by
#    replay_main.cpp (the seed files, then fixed-seed mutants of them); CTest runs them.
set(BV_FUZZ_TARGETS npy csv wav config plan mesh obj gltf glb)
foreach(target ${BV_FUZZ_TARGETS})
  if(BV_FUZZ)
    add_executable(fuzz_${target} fuzz_${target}.cpp)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
    set(exe fuzz_${target})
  else()
    add_executable(fuzz_${target}_replay fuzz_${target}.cpp replay_main.cpp)
    set(exe fuzz_${target}_replay)
  endif()
  target_link_libraries(${exe} PRIVATE bv::warnings bv::core bv::scenes bv::sim bv::dataset)
endforeach()

if(NOT BV_FUZZ)
  # CI: each target on its seed files and fixed-seed mutants of them (seconds each); the seeds are
  # small valid files (tests/fuzz/seeds, the shipped scenes and configs).
  set(seeds ${CMAKE_CURRENT_SOURCE_DIR}/seeds)
  set(scenes_dir ${PROJECT_SOURCE_DIR}/scenes/data/scenes)
  set(BV_FUZZ_SEEDS_npy ${seeds}/depth.npy ${seeds}/float.npy)
  set(BV_FUZZ_SEEDS_csv ${seeds}/v2.csv)
  set(BV_FUZZ_SEEDS_wav ${seeds}/stereo16.wav)
  set(BV_FUZZ_SEEDS_config ${PROJECT_SOURCE_DIR}/scripts/configs/demo_real_like.json ${PROJECT_SOURCE_DIR}/scripts/configs/bv2_sample_calibrated.json)
  set(BV_FUZZ_SEEDS_plan ${scenes_dir}/shoebox.plan.json ${scenes_dir}/l_office.plan.json)
  set(BV_FUZZ_SEEDS_mesh ${seeds}/triangle.gltf)
  set(BV_FUZZ_SEEDS_obj ${seeds}/triangle.obj ${scenes_dir}/plate.obj)
  set(BV_FUZZ_SEEDS_gltf ${seeds}/triangle.gltf)
  set(BV_FUZZ_SEEDS_glb ${seeds}/triangle.glb)
  foreach(target ${BV_FUZZ_TARGETS})
    set(mutations 3000)
    if(target STREQUAL "plan" OR target STREQUAL "mesh" OR target STREQUAL "config")
      set(mutations 1500)  # each input builds a scene or a full config
    endif()
    add_test(NAME fuzz.${target}_seeds_and_mutants
      COMMAND fuzz_${target}_replay --mutations ${mutations} --seed 1 ${BV_FUZZ_SEEDS_${target}})
  endforeach()
endif()

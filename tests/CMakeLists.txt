include(GoogleTest)

# bv_add_test(NAME name SOURCES ... LIBS ...): one GoogleTest executable, its tests discovered by
# ctest. Fixture paths reach tests as compile definitions, never through the working directory.
function(bv_add_test)
  cmake_parse_arguments(T "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE bv::warnings ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${T_NAME} PRIVATE
    BV_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    BV_REAL_SAMPLE_DIR="${PROJECT_SOURCE_DIR}/tests/data/bv2-sample")
  gtest_discover_tests(${T_NAME} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

bv_add_test(NAME core_tests
  SOURCES core/rng_test.cpp core/config_test.cpp core/check_test.cpp core/math_test.cpp
          core/progress_test.cpp core/fs_test.cpp core/plot_test.cpp core/stop_test.cpp
  LIBS bv::core)

# Each module's tests live in tests/<module>/ and are globbed, one executable per module.
foreach(module io scenes hrtf sim dataset simreal model)
  file(GLOB _bv_test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${module}/*_test.cpp")
  if(_bv_test_sources AND TARGET bv::${module})
    bv_add_test(NAME ${module}_tests SOURCES ${_bv_test_sources} LIBS bv::${module})
  endif()
endforeach()

# The generator's kill-and-resume test drives the real command.
if(TARGET dataset_tests)
  add_dependencies(dataset_tests batvision)
  target_compile_definitions(dataset_tests PRIVATE BV_BATVISION_EXE="$<TARGET_FILE:batvision>")
  target_link_libraries(dataset_tests PRIVATE nlohmann_json::nlohmann_json)  # reads dataset.json
endif()



# The model's tests read run folders' JSON (metrics, eval tables).
if(TARGET model_tests)
  # The data-parallel test runs ranks as separate `batvision pretrain` processes.
  add_dependencies(model_tests batvision)
  target_compile_definitions(model_tests PRIVATE BV_BATVISION_EXE="$<TARGET_FILE:batvision>")
  target_link_libraries(model_tests PRIVATE nlohmann_json::nlohmann_json)
  target_link_libraries(model_tests PRIVATE bv_torch_warnings)  # libtorch's headers, see model/
endif()
add_subdirectory(cli)

# Every C++ source formatted as .clang-format says (scripts/format.sh rewrites them).
add_test(NAME format.clang_format COMMAND ${PROJECT_SOURCE_DIR}/scripts/format.sh --check)
set_tests_properties(format.clang_format PROPERTIES SKIP_RETURN_CODE 77)
if(NOT BV_FUZZ)
  add_subdirectory(fuzz)  # the fuzz targets driven by replay_main.cpp (tests/fuzz/CMakeLists.txt)
endif()

cmake_minimum_required(VERSION 3.18)
project(batvision VERSION 0.1.0 DESCRIPTION "Sound-to-vision: acoustic simulation and depth from echoes" LANGUAGES C CXX)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(BV_BUILD_TESTS "Build the unit tests" ON)
option(BV_BUILD_BENCH "Build the benchmarks (Google Benchmark)" ON)
option(BV_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
option(BV_FUZZ "Build the libFuzzer targets (tests/fuzz; clang; scripts/fuzz.sh)" OFF)
# BV_WITH_TORCH defaults to ON when libtorch is found (see cmake/BvDependencies.cmake).

include(BvCompilerSettings)
include(BvDependencies)

add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(scenes)
add_subdirectory(hrtf)
add_subdirectory(sim)
add_subdirectory(dataset)
add_subdirectory(simreal)
add_subdirectory(model)
add_subdirectory(experiments)
add_subdirectory(apps)

if(BV_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(BV_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(BV_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# `cmake --install build --prefix P`: the commands in P/bin, the materials, mapping rules and
# shipped scenes in P/share/batvision/scenes (found relative to the executable: scenes/materials.cpp),
# the shipped configs in P/share/batvision/configs. The calibrated defaults are compiled in.
include(GNUInstallDirs)
install(TARGETS batvision RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
if(TARGET batvision-train)
  install(TARGETS batvision-train RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
install(DIRECTORY scenes/data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/batvision/scenes)
install(DIRECTORY scripts/configs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/batvision/configs)

message(STATUS "batvision ${PROJECT_VERSION}: build type ${CMAKE_BUILD_TYPE}, tests ${BV_BUILD_TESTS}, "
               "torch ${BV_WITH_TORCH}, sanitize ${BV_SANITIZE}, fuzz ${BV_FUZZ}")

# Compiler launcher, warnings and sanitizers shared by every target.

find_program(BV_CCACHE ccache)
if(BV_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_C_COMPILER_LAUNCHER "${BV_CCACHE}")
  set(CMAKE_CXX_COMPILER_LAUNCHER "${BV_CCACHE}")
  message(STATUS "Using ccache: ${BV_CCACHE}")
endif()

# Every project target links bv_warnings; third-party headers come in as SYSTEM so that their
# warnings do not drown ours.
add_library(bv_warnings INTERFACE)
add_library(bv::warnings ALIAS bv_warnings)
target_compile_options(bv_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>
  $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local>
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wnon-virtual-dtor -Wcast-align -Woverloaded-virtual -Wnull-dereference>)

if(BV_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "BV_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link -g)
endif()
if(BV_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# bv_add_module(NAME name SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# One library target per module: public headers under <module>/include/bv/<module>/, sources private.
function(bv_add_module)
  cmake_parse_arguments(M "" "NAME" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(bv_${M_NAME} ${M_SOURCES})
  add_library(bv::${M_NAME} ALIAS bv_${M_NAME})
  target_include_directories(bv_${M_NAME} PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
  target_include_directories(bv_${M_NAME} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
  target_link_libraries(bv_${M_NAME} PUBLIC ${M_PUBLIC_DEPS} PRIVATE bv::warnings ${M_PRIVATE_DEPS})
endfunction()

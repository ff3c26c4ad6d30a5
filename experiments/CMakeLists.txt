# bv::experiments: the learning experiments (`batvision experiment`): plans over datasets, runs and
# probes under one root, resumable, and their tables and pictures. Above model (training and
# evaluation through its libtorch-free headers) and simreal (the report); built with the model.
if(NOT BV_WITH_TORCH)
  return()
endif()
file(GLOB BV_EXPERIMENTS_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
bv_add_module(NAME experiments
  SOURCES ${BV_EXPERIMENTS_SOURCES}
  PUBLIC_DEPS bv::model bv::simreal
  PRIVATE_DEPS nlohmann_json::nlohmann_json)

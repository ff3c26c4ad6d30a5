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
  # bv_torch_warnings (model/): GCC 12's -Wnull-dereference reports inside the inlined header code of
  # nlohmann::json here as in libtorch's, at -O2; not in our code.
  PRIVATE_DEPS bv_torch_warnings nlohmann_json::nlohmann_json)

# bv::model: the networks (libtorch), their training, evaluation and prediction. The only module
# that links libtorch; built when BV_WITH_TORCH is ON. Headers under include/bv/model/torch/
# include libtorch and are for this module and its tests; the others are libtorch-free.
if(NOT BV_WITH_TORCH)
  return()
endif()
bv_add_module(NAME model
  SOURCES src/version.cpp src/spec.cpp src/encoder.cpp src/generator.cpp src/discriminator.cpp
  PUBLIC_DEPS bv::dataset
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
# Tests include the torch headers, so libtorch's include paths are public.
target_link_libraries(bv_model PUBLIC torch)

# bv::model: the networks (libtorch), their training, evaluation and prediction. The only module
# that links libtorch; built when BV_WITH_TORCH is ON. Headers under include/bv/model/torch/
# include libtorch and are for this module and its tests; the others (spec.h, metrics.h, loader.h,
# training.h) are libtorch-free, so the apps compile without libtorch's headers.
if(NOT BV_WITH_TORCH)
  return()
endif()
# GCC 12 reports null dereferences inside libtorch's inlined header code (IValue, flat_hash_map)
# at -O2; they are not in our code and cannot be fixed here. Linked after bv::warnings, so that
# this flag comes after -Wnull-dereference on the command line.
add_library(bv_torch_warnings INTERFACE)
target_compile_options(bv_torch_warnings INTERFACE -Wno-null-dereference)
bv_add_module(NAME model
  SOURCES
    # libtorch-free
    src/spec.cpp src/metrics.cpp src/loader.cpp src/train_config.cpp src/prediction_grid.cpp src/probe.cpp
    # libtorch: one translation unit per network part, then the loop, the file format, evaluation
    src/version.cpp src/encoder.cpp src/depth_generator.cpp src/discriminator.cpp
    src/checkpoint.cpp src/session.cpp src/train_setup.cpp src/trainer.cpp src/evaluate.cpp src/distributed.cpp
  PUBLIC_DEPS bv::dataset
  PRIVATE_DEPS bv_torch_warnings nlohmann_json::nlohmann_json)
# The tests include the torch headers, so libtorch's include paths and libraries are public.
target_link_libraries(bv_model PUBLIC torch)

# bv::dataset: the BatVision V1 / V2 / synthetic readers and the writer, the generator, depth and
# grayscale preparation, and the audio encodings (waveform, spectrogram, GCC-PHAT) with their
# training augmentations; the file formats are bv::io's.
file(GLOB BV_DATASET_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
bv_add_module(NAME dataset
  SOURCES ${BV_DATASET_SOURCES}
  PUBLIC_DEPS bv::sim bv::io
  PRIVATE_DEPS nlohmann_json::nlohmann_json TBB::tbb)
# The shipped calibrated config, compiled in (calibrate.h: shippedCalibratedConfig()).
set(BV_CALIBRATED_CONFIG "${PROJECT_SOURCE_DIR}/scripts/configs/bv2_sample_calibrated.json")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${BV_CALIBRATED_CONFIG}")
file(READ "${BV_CALIBRATED_CONFIG}" BV_CALIBRATED_JSON)
configure_file(src/shipped_config.h.in "${CMAKE_CURRENT_BINARY_DIR}/generated/shipped_config.h" @ONLY)
target_include_directories(bv_dataset PRIVATE "${CMAKE_CURRENT_BINARY_DIR}/generated")

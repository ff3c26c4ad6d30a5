# bv::dataset: the BatVision V1 / V2 / synthetic readers and the writer, the generator, depth and
# grayscale preparation, and the audio encodings (waveform, spectrogram, GCC-PHAT) with their
# training augmentations; the file formats are bv::io's.
file(GLOB BV_DATASET_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
bv_add_module(NAME dataset
  SOURCES ${BV_DATASET_SOURCES}
  PUBLIC_DEPS bv::sim bv::io
  PRIVATE_DEPS nlohmann_json::nlohmann_json TBB::tbb)

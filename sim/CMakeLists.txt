file(GLOB BV_SIM_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
bv_add_module(NAME sim
  SOURCES ${BV_SIM_SOURCES}
  PUBLIC_DEPS bv::scenes bv::hrtf
  PRIVATE_DEPS embree PkgConfig::FFTW3F PkgConfig::SNDFILE OpenEXR::OpenEXR TBB::tbb nlohmann_json::nlohmann_json bv_stb)
# The shipped calibrated config, compiled in (defaults.h: shippedCalibratedConfig()).
set(BV_CALIBRATED_CONFIG "${PROJECT_SOURCE_DIR}/scripts/configs/bv2_sample_calibrated.json")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${BV_CALIBRATED_CONFIG}")
file(READ "${BV_CALIBRATED_CONFIG}" BV_CALIBRATED_JSON)
configure_file(src/shipped_config.h.in "${CMAKE_CURRENT_BINARY_DIR}/generated/shipped_config.h" @ONLY)
target_include_directories(bv_sim PRIVATE "${CMAKE_CURRENT_BINARY_DIR}/generated")

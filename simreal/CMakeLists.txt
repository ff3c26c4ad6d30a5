# bv::simreal: simulated recordings against real ones. The recording statistics, the sim-vs-real
# distances, the HTML report and the calibration of the simulation config against a real sample.
# Above dataset (it reads datasets and makes them); below the experiments.
file(GLOB BV_SIMREAL_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
bv_add_module(NAME simreal
  SOURCES ${BV_SIMREAL_SOURCES}
  PUBLIC_DEPS bv::dataset
  PRIVATE_DEPS nlohmann_json::nlohmann_json TBB::tbb)

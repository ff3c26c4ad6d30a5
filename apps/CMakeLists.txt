add_executable(batvision src/main.cpp src/commands.cpp
  src/cmd_simulate.cpp
  src/cmd_make_scene.cpp
  src/cmd_make_dataset.cpp
  src/cmd_report.cpp
  src/cmd_calibrate.cpp)
# The shipped calibrated config, compiled in: the default of --config.
set(BV_CALIBRATED_CONFIG "${PROJECT_SOURCE_DIR}/scripts/configs/bv2_sample_calibrated.json")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${BV_CALIBRATED_CONFIG}")
file(READ "${BV_CALIBRATED_CONFIG}" BV_CALIBRATED_JSON)
configure_file(src/default_config.h.in "${CMAKE_CURRENT_BINARY_DIR}/generated/default_config.h" @ONLY)
target_include_directories(batvision PRIVATE "${CMAKE_CURRENT_BINARY_DIR}/generated")
target_link_libraries(batvision PRIVATE bv::warnings bv::core bv::scenes bv::hrtf bv::sim bv::dataset CLI11::CLI11)
if(BV_WITH_TORCH)
  target_sources(batvision PRIVATE src/cmd_train.cpp)
  target_link_libraries(batvision PRIVATE bv::model)
  target_compile_definitions(batvision PRIVATE BV_WITH_TORCH=1)
endif()

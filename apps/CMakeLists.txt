add_executable(batvision src/main.cpp src/commands.cpp
  src/cmd_simulate.cpp
  src/cmd_make_scene.cpp
  src/cmd_make_dataset.cpp
  src/cmd_report.cpp
  src/cmd_calibrate.cpp)
target_link_libraries(batvision PRIVATE bv::warnings bv::core bv::scenes bv::hrtf bv::sim bv::dataset CLI11::CLI11)
if(BV_WITH_TORCH)
  target_sources(batvision PRIVATE src/cmd_train.cpp)
  target_link_libraries(batvision PRIVATE bv::model)
  target_compile_definitions(batvision PRIVATE BV_WITH_TORCH=1)
endif()

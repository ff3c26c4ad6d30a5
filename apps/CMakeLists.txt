# batvision: every command. The training commands (pretrain, finetune, evaluate, predict) run in
# batvision-train, the only executable that loads libtorch: batvision hands them over (exec), so the
# other commands start without libtorch's load time and memory.
set(BV_APP_SOURCES src/commands.cpp src/cmd_simulate.cpp src/cmd_make_scene.cpp src/cmd_make_dataset.cpp
  src/cmd_report.cpp src/cmd_calibrate.cpp)
add_executable(batvision src/main.cpp ${BV_APP_SOURCES})
target_link_libraries(batvision PRIVATE bv::warnings bv::core bv::scenes bv::hrtf bv::sim bv::dataset bv::simreal CLI11::CLI11)
if(BV_WITH_TORCH)
  add_executable(batvision-train src/main.cpp src/commands.cpp src/cmd_train.cpp src/cmd_experiment.cpp)
  target_link_libraries(batvision-train PRIVATE bv::warnings bv::core bv::scenes bv::hrtf bv::sim bv::dataset bv::simreal bv::model bv::experiments
    CLI11::CLI11)
  target_compile_definitions(batvision-train PRIVATE BV_WITH_TORCH=1 BV_TRAIN_EXECUTABLE=1)
  target_compile_definitions(batvision PRIVATE BV_FORWARD_TRAINING=1 BV_TORCH_VERSION="${Torch_VERSION}")
  add_dependencies(batvision batvision-train)
endif()

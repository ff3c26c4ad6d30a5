bv_add_module(NAME core
  SOURCES src/error.cpp src/stop.cpp src/config.cpp src/log.cpp src/progress.cpp src/rng.cpp src/fs.cpp src/version.cpp src/math.cpp src/plot.cpp
  PUBLIC_DEPS Eigen3::Eigen spdlog::spdlog
  PRIVATE_DEPS nlohmann_json::nlohmann_json bv_random123 Threads::Threads)
target_compile_definitions(bv_core PRIVATE BV_VERSION_STRING="${PROJECT_VERSION}")

file(GLOB BV_SCENES_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
bv_add_module(NAME scenes
  SOURCES ${BV_SCENES_SOURCES}
  PUBLIC_DEPS bv::core
  PRIVATE_DEPS assimp::assimp nlohmann_json::nlohmann_json bv_stb TinyGLTF::TinyGLTF)
target_compile_definitions(bv_scenes PUBLIC BV_SCENES_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
# Where an installed executable finds the data, relative to its own folder (see the install rules
# in the top-level CMakeLists.txt).
include(GNUInstallDirs)
file(RELATIVE_PATH BV_SCENES_INSTALLED_RELATIVE "${CMAKE_INSTALL_FULL_BINDIR}" "${CMAKE_INSTALL_FULL_DATADIR}/batvision/scenes")
target_compile_definitions(bv_scenes PRIVATE BV_SCENES_INSTALLED_RELATIVE="${BV_SCENES_INSTALLED_RELATIVE}")

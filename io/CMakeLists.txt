# bv::io: the file formats batvision reads and writes beside its configs: NumPy .npy, CSV, and
# images (PNG and JPEG through stb, depth EXR through OpenEXR), and report attachments. Depends only on
# core.
file(GLOB BV_IO_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
bv_add_module(NAME io
  SOURCES ${BV_IO_SOURCES}
  PUBLIC_DEPS bv::core
  PRIVATE_DEPS OpenEXR::OpenEXR bv_stb nlohmann_json::nlohmann_json)

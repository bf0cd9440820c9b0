# The CPU reference: scene model, loaders, sampling/shading kernels and the tile-parallel renderer.
file(GLOB VOLSHADOW_REFERENCE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(volshadow_reference STATIC ${VOLSHADOW_REFERENCE_SOURCES})
target_include_directories(volshadow_reference PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(volshadow_reference
  PUBLIC volshadow_options glm::glm nlohmann_json::nlohmann_json TBB::tbb fmt::fmt
  PRIVATE OpenVDB::openvdb OpenImageIO::OpenImageIO ZLIB::ZLIB embree assimp::assimp)

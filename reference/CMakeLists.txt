# The CPU reference: scene model, loaders, sampling/shading kernels and the tile-parallel renderer.
file(GLOB VOLSHADOW_REFERENCE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(volshadow_reference STATIC ${VOLSHADOW_REFERENCE_SOURCES})
target_include_directories(volshadow_reference PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(volshadow_reference
  PUBLIC volshadow_options glm::glm nlohmann_json::nlohmann_json TBB::tbb fmt::fmt
  PRIVATE OpenVDB::openvdb OpenImageIO::OpenImageIO ZLIB::ZLIB embree assimp::assimp hwy::hwy)

# The same sources in double (Real = double): `volshadow decompose` runs volshadow_double, built
# on it, for the float build's rounding error. Only a float build needs the twin.
if(VOLSHADOW_DOUBLE_TWIN AND NOT VOLSHADOW_DOUBLE)
  add_library(volshadow_reference_double STATIC ${VOLSHADOW_REFERENCE_SOURCES})
  target_include_directories(volshadow_reference_double PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(volshadow_reference_double PUBLIC VOLSHADOW_DOUBLE=1)
  target_link_libraries(volshadow_reference_double
    PUBLIC volshadow_options glm::glm nlohmann_json::nlohmann_json TBB::tbb fmt::fmt
    PRIVATE OpenVDB::openvdb OpenImageIO::OpenImageIO ZLIB::ZLIB embree assimp::assimp hwy::hwy)
endif()

# The CPU reference: scene model, loaders, sampling/shading kernels and the tile-parallel renderer.
# Its folders, bottom floor first: a file includes headers of its own folder and of the folders
# before it, never after (tests/check_include_floors.py reads this list and checks every include).
set(VOLSHADOW_REFERENCE_FOLDERS kernels base volume march techniques exact scene mesh simd frame
  analysis)
set(VOLSHADOW_REFERENCE_SOURCES)
foreach(folder ${VOLSHADOW_REFERENCE_FOLDERS})
  add_subdirectory(${folder})
endforeach()

function(volshadow_reference_library name)
  add_library(${name} STATIC ${VOLSHADOW_REFERENCE_SOURCES})
  # Includes are written from this folder: "techniques/shadow_map.h".
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name}
    PUBLIC volshadow_options glm::glm nlohmann_json::nlohmann_json TBB::tbb fmt::fmt
    PRIVATE OpenVDB::openvdb OpenImageIO::OpenImageIO ZLIB::ZLIB embree assimp::assimp hwy::hwy)
endfunction()
volshadow_reference_library(volshadow_reference)

# The same sources in double (Real = double): `volshadow decompose` runs volshadow_double, built
# on it, for the float build's rounding error. Only a float build needs the twin.
if(VOLSHADOW_DOUBLE_TWIN AND NOT VOLSHADOW_DOUBLE)
  volshadow_reference_library(volshadow_reference_double)
  target_compile_definitions(volshadow_reference_double PUBLIC VOLSHADOW_DOUBLE=1)
endif()

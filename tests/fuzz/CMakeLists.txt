# libFuzzer targets for the parsers (built only with -DVOLSHADOW_FUZZ=ON, by tools/fuzz).
# Each fuzz_<name>.cpp is one target; its seed corpus is corpus/<name>/.

# The parsers and what they call, instrumented: the reference files the targets reach, not the
# renderer (a smaller build on shared cores).
set(reference ${CMAKE_SOURCE_DIR}/reference)
add_library(volshadow_parsers STATIC
  ${reference}/scene/scene.cpp ${reference}/scene/builtin_scenes.cpp
  ${reference}/volume/transfer_function.cpp ${reference}/volume/volume.cpp
  ${reference}/volume/volume_raw.cpp ${reference}/volume/volume_vdb.cpp
  ${reference}/base/atomic_file.cpp ${reference}/base/memory_limit.cpp ${reference}/mesh/mesh.cpp)
target_include_directories(volshadow_parsers PUBLIC ${reference})
target_link_libraries(volshadow_parsers
  PUBLIC volshadow_options glm::glm nlohmann_json::nlohmann_json TBB::tbb fmt::fmt ZLIB::ZLIB
  PRIVATE OpenVDB::openvdb assimp::assimp)

file(GLOB VOLSHADOW_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(source ${VOLSHADOW_FUZZ_SOURCES})
  get_filename_component(target ${source} NAME_WE)
  add_executable(${target} ${source})
  target_link_libraries(${target} PRIVATE volshadow_parsers)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()

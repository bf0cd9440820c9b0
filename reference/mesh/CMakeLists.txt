# Triangle meshes: loading (assimp, built-in shapes), the Embree scene, the meshes' light-space
# depth map.
list(APPEND VOLSHADOW_REFERENCE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/mesh.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/mesh_scene.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/mesh_shadow.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/mesh_tiles.cpp)
set(VOLSHADOW_REFERENCE_SOURCES ${VOLSHADOW_REFERENCE_SOURCES} PARENT_SCOPE)

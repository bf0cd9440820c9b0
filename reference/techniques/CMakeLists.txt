# The table of techniques and each technique's discrete form: shadow rays, the shadow map, the deep
# shadow map and its compressions, the shadow volumes and their builds.
list(APPEND VOLSHADOW_REFERENCE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/deep_shadow_compression.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/deep_shadow_map.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/shadow_map.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/shadow_volume.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/shadow_volume_sparse.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/shadow_volume_sweep.cpp)
set(VOLSHADOW_REFERENCE_SOURCES ${VOLSHADOW_REFERENCE_SOURCES} PARENT_SCOPE)

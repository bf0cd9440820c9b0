# The volume: its grid and readers (raw, Voreen .dat, NRRD, VDB), the procedural fog, cropping, the
# transfer function and its pre-integrated table, the empty-space grid.
list(APPEND VOLSHADOW_REFERENCE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/empty_space.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/fog_cloud.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/preintegrated_table.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/transfer_function.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/volume.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/volume_crop.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/volume_raw.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/volume_vdb.cpp)
set(VOLSHADOW_REFERENCE_SOURCES ${VOLSHADOW_REFERENCE_SOURCES} PARENT_SCOPE)

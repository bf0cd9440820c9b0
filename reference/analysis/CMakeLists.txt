# Error analysis: the deep shadow map's polyline error and optimal floor, the error decomposition.
list(APPEND VOLSHADOW_REFERENCE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/decompose.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/dsm_error.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/polyline_error.cpp)
set(VOLSHADOW_REFERENCE_SOURCES ${VOLSHADOW_REFERENCE_SOURCES} PARENT_SCOPE)

# The primary march (beginRay / marchStep / endRay) and the light's frame.
list(APPEND VOLSHADOW_REFERENCE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/light_space.cpp)
set(VOLSHADOW_REFERENCE_SOURCES ${VOLSHADOW_REFERENCE_SOURCES} PARENT_SCOPE)

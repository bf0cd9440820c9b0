# One frame: the prepared scene, the render plan and memory budget, the technique's shadow data and
# its cache, the pixel driver and the tile-parallel renderer.
list(APPEND VOLSHADOW_REFERENCE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/frame_channels.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/memory_budget.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/prepared_scene.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/render_plan.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/renderer.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/shadow_technique.cpp)
set(VOLSHADOW_REFERENCE_SOURCES ${VOLSHADOW_REFERENCE_SOURCES} PARENT_SCOPE)

# The exact forms: the continuous shadow and the error-controlled exact raycast.
list(APPEND VOLSHADOW_REFERENCE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/exact_raycast.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/exact_shadow.cpp)
set(VOLSHADOW_REFERENCE_SOURCES ${VOLSHADOW_REFERENCE_SOURCES} PARENT_SCOPE)

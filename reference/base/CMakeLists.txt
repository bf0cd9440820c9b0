# What every other folder may use: errors, outputs committed atomically, images and their files, the
# memory limit, timing, a non-owning callable reference (function_ref.h).
list(APPEND VOLSHADOW_REFERENCE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/atomic_file.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/image.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/image_io.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/memory_limit.cpp)
set(VOLSHADOW_REFERENCE_SOURCES ${VOLSHADOW_REFERENCE_SOURCES} PARENT_SCOPE)

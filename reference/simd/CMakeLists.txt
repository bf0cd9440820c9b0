# The primary march and the light sweep in SIMD lanes (Highway, runtime dispatch), bitwise the
# scalar code.
list(APPEND VOLSHADOW_REFERENCE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/simd_march.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/simd_sweep.cpp)
set(VOLSHADOW_REFERENCE_SOURCES ${VOLSHADOW_REFERENCE_SOURCES} PARENT_SCOPE)

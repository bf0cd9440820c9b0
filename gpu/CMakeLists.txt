# The GLSL GPU path: GL contexts (OSMesa, required; EGL, optional), the shaders embedded at build
# time, the GPU raycaster and shadow passes, and the CPU/GPU parity oracle.
find_path(OSMESA_INCLUDE_DIR GL/osmesa.h)
find_library(OSMESA_LIBRARY OSMesa)
if(NOT OSMESA_INCLUDE_DIR OR NOT OSMESA_LIBRARY)
  message(FATAL_ERROR "OSMesa not found: install libosmesa6-dev (tools/setup does)")
endif()
find_path(EGL_INCLUDE_DIR EGL/egl.h)
find_library(EGL_LIBRARY EGL)
if(EGL_INCLUDE_DIR AND EGL_LIBRARY)
  set(VOLSHADOW_EGL ON)
else()
  set(VOLSHADOW_EGL OFF)
  message(WARNING "EGL not found (libegl-dev): the --gl egl backend is not built")
endif()

# Shaders -> C++ raw strings; a changed .glsl re-runs the script and rebuilds.
set(VOLSHADOW_SHADER_FILES
  ${PROJECT_SOURCE_DIR}/shaders/common.glsl
  ${PROJECT_SOURCE_DIR}/shaders/light_space.glsl
  ${PROJECT_SOURCE_DIR}/shaders/mesh.glsl
  ${PROJECT_SOURCE_DIR}/shaders/shadow_rays.glsl
  ${PROJECT_SOURCE_DIR}/shaders/shadow_map.glsl
  ${PROJECT_SOURCE_DIR}/shaders/deep_shadow_map.glsl
  ${PROJECT_SOURCE_DIR}/shaders/shadow_volume.glsl
  ${PROJECT_SOURCE_DIR}/shaders/shadow_volume_sweep.glsl
  ${PROJECT_SOURCE_DIR}/shaders/raycaster.glsl
  ${PROJECT_SOURCE_DIR}/shaders/box.vert.glsl
  ${PROJECT_SOURCE_DIR}/shaders/fullscreen.vert.glsl)
set(VOLSHADOW_SHADERS_CPP ${CMAKE_CURRENT_BINARY_DIR}/shaders_embedded.cpp)
add_custom_command(OUTPUT ${VOLSHADOW_SHADERS_CPP}
  COMMAND ${CMAKE_COMMAND} "-DOUTPUT=${VOLSHADOW_SHADERS_CPP}"
          "-DSOURCES=${VOLSHADOW_SHADER_FILES}" -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  DEPENDS ${VOLSHADOW_SHADER_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  COMMENT "Embedding shaders/*.glsl"
  VERBATIM)

set(VOLSHADOW_GPU_SOURCES gl_context.cpp gl_context_osmesa.cpp gl_program.cpp gpu_renderer.cpp
  parity.cpp shader_sources.cpp ${VOLSHADOW_SHADERS_CPP})
if(VOLSHADOW_EGL)
  list(APPEND VOLSHADOW_GPU_SOURCES gl_context_egl.cpp)
endif()
add_library(volshadow_gpu STATIC ${VOLSHADOW_GPU_SOURCES})
target_include_directories(volshadow_gpu PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  PRIVATE ${OSMESA_INCLUDE_DIR})
target_link_libraries(volshadow_gpu PUBLIC volshadow_reference PRIVATE ${OSMESA_LIBRARY}
  OpenImageIO::OpenImageIO)
if(VOLSHADOW_EGL)
  target_include_directories(volshadow_gpu PRIVATE ${EGL_INCLUDE_DIR})
  target_link_libraries(volshadow_gpu PRIVATE ${EGL_LIBRARY})
  target_compile_definitions(volshadow_gpu PUBLIC VOLSHADOW_EGL=1)
endif()
# KHR_debug messages of error type become exceptions in Debug builds.
target_compile_definitions(volshadow_gpu PRIVATE $<$<CONFIG:Debug>:VOLSHADOW_GL_DEBUG=1>)

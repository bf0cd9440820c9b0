cmake_minimum_required(VERSION 3.20)
project(volshadow VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(VOLSHADOW_DOUBLE "Run the reference math in double precision" OFF)
option(VOLSHADOW_DOUBLE_TWIN
  "In a float build, also build volshadow_double (the reference in double) for decompose's float error" ON)
option(VOLSHADOW_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(VOLSHADOW_TESTS "Build the test suites" ON)
option(VOLSHADOW_FUZZ "Build only the parsers' libFuzzer targets (clang; see tools/fuzz)" OFF)

# ccache where it is installed: worktrees of one checkout share their objects (paths are hashed
# relative to the source directory).
find_program(VOLSHADOW_CCACHE ccache)
if(VOLSHADOW_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${CMAKE_SOURCE_DIR}
      CCACHE_NOHASHDIR=1 ${VOLSHADOW_CCACHE})
  set(CMAKE_C_COMPILER_LAUNCHER ${CMAKE_CXX_COMPILER_LAUNCHER})
endif()

# Warnings and the floating-point contract live in one INTERFACE target every target links.
add_library(volshadow_options INTERFACE)
target_compile_options(volshadow_options INTERFACE -Wall -Wextra -Wno-deprecated-declarations
  # No FMA contraction: the shaders' arithmetic is what the reference must reproduce.
  -ffp-contract=off
  # No errno from libm: lets sqrt inline and log2(0) skip the error path; values are unchanged.
  -fno-math-errno)
# x86-64-v2 (SSE4.2) gives floor() as one instruction; the march loop calls it per sample.
set(VOLSHADOW_ARCH "x86-64-v2" CACHE STRING "-march value for x86-64 builds (empty: compiler default)")
if(VOLSHADOW_ARCH AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  target_compile_options(volshadow_options INTERFACE -march=${VOLSHADOW_ARCH})
endif()
if(VOLSHADOW_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "VOLSHADOW_FUZZ needs clang (tools/fuzz sets CXX=clang++-14)")
  endif()
  # Coverage hooks for libFuzzer in every object; the fuzz targets link the fuzzer's main.
  target_compile_options(volshadow_options INTERFACE -g -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(volshadow_options INTERFACE -fsanitize=address,undefined)
endif()
if(VOLSHADOW_DOUBLE)
  target_compile_definitions(volshadow_options INTERFACE VOLSHADOW_DOUBLE=1)
endif()
if(VOLSHADOW_SANITIZE)
  target_compile_options(volshadow_options INTERFACE -fsanitize=address,undefined
    -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(volshadow_options INTERFACE -fsanitize=address,undefined)
endif()

# Dependencies: Debian packages only.
find_package(TBB CONFIG REQUIRED)
list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB
  /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB)
find_package(OpenVDB REQUIRED)
find_package(OpenImageIO CONFIG REQUIRED)
find_package(glm CONFIG QUIET)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(fmt CONFIG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(embree 3 CONFIG REQUIRED)
find_package(assimp CONFIG REQUIRED)
find_package(hwy CONFIG REQUIRED)  # Google Highway: the SIMD march's runtime dispatch

if(VOLSHADOW_FUZZ)
  add_subdirectory(tests/fuzz)
  return()  # the fuzz build holds the parsers and their targets, nothing else
endif()
add_subdirectory(reference)
add_subdirectory(gpu)
add_subdirectory(tools)
if(VOLSHADOW_TESTS)
  enable_testing()
  find_package(GTest CONFIG REQUIRED)
  add_subdirectory(tests)
endif()

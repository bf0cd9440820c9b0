# One GoogleTest binary; each file pins one behaviour and is named after it.
file(GLOB VOLSHADOW_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(volshadow_tests ${VOLSHADOW_TEST_SOURCES})
target_link_libraries(volshadow_tests PRIVATE volshadow_reference volshadow_gpu volshadow_stress volshadow_sweep volshadow_sheet OpenVDB::openvdb
  GTest::gtest_main)
target_compile_definitions(volshadow_tests PRIVATE
  VOLSHADOW_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}/test-output"
  VOLSHADOW_CLI="$<TARGET_FILE:volshadow>"
  VOLSHADOW_DOUBLE_CLI="$<$<TARGET_EXISTS:volshadow_double>:$<TARGET_FILE:volshadow_double>>"
  VOLSHADOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(VOLSHADOW_MPI)
  # The sweep's MPI test launches two ranks.
  target_compile_definitions(volshadow_tests PRIVATE VOLSHADOW_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
include(GoogleTest)
gtest_discover_tests(volshadow_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

# Every embedded shader, expanded as the GL path compiles it, passes the reference compiler.
find_program(GLSLANG_VALIDATOR glslangValidator)
if(NOT GLSLANG_VALIDATOR)
  message(FATAL_ERROR "glslangValidator not found: install glslang-tools (tools/setup does)")
endif()
add_test(NAME ShadersPassGlslangValidator
  COMMAND ${CMAKE_COMMAND} -DVOLSHADOW=$<TARGET_FILE:volshadow> -DGLSLANG=${GLSLANG_VALIDATOR}
          -DDIR=${CMAKE_BINARY_DIR}/test-output/glslang -P ${CMAKE_CURRENT_SOURCE_DIR}/glslang_check.cmake)

# The source tree's layout: reference/'s includes run down its floors (and the check catches a
# planted one that runs back up).
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME IncludesRunDownTheFloors
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_include_floors.py ${PROJECT_SOURCE_DIR})
add_test(NAME IncludeFloorCheckCatchesAPlantedFault
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_include_floors.py --self-test)
# No function of the C++ sources over 120 lines (the SIMD lane programs left out), and the check
# catches a planted one.
add_test(NAME FunctionsStayShort
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_function_length.py ${PROJECT_SOURCE_DIR})
add_test(NAME FunctionLengthCheckCatchesAPlantedFault
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_function_length.py --self-test)

# The documents: every relative link and #anchor in every tracked .md file resolves (and the
# check catches a planted broken link and a planted broken anchor).
add_test(NAME DocumentLinksResolve
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_links.py ${PROJECT_SOURCE_DIR})
add_test(NAME LinkCheckCatchesPlantedFaults
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_links.py --self-test)

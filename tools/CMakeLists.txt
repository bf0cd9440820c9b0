# The stress suite: a library, so the tests run the same cases the command does.
add_library(volshadow_stress STATIC stress/stress.cpp stress/stress_cases.cpp
  stress/stress_checks.cpp)
target_include_directories(volshadow_stress PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/stress)
target_link_libraries(volshadow_stress PUBLIC volshadow_reference)

add_executable(volshadow volshadow.cpp gpu_commands.cpp double_twin.cpp)
target_link_libraries(volshadow PRIVATE volshadow_reference volshadow_stress volshadow_gpu CLI11::CLI11)

# The reference in double, one frame to EXR: what `volshadow decompose` compares the float build
# with (its float error). Beside volshadow, where decompose looks for it by default.
if(TARGET volshadow_reference_double)
  add_executable(volshadow_double volshadow_double.cpp)
  target_link_libraries(volshadow_double PRIVATE volshadow_reference_double CLI11::CLI11)
  add_dependencies(volshadow volshadow_double)
endif()

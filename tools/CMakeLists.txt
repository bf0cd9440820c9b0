# The stress suite: a library, so the tests run the same cases the command does.
add_library(volshadow_stress STATIC stress/stress.cpp stress/stress_cases.cpp
  stress/stress_checks.cpp)
target_include_directories(volshadow_stress PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/stress)
target_link_libraries(volshadow_stress PUBLIC volshadow_reference)

add_executable(volshadow volshadow.cpp gpu_commands.cpp plan_command.cpp)
target_link_libraries(volshadow PRIVATE volshadow_reference volshadow_stress volshadow_gpu CLI11::CLI11)

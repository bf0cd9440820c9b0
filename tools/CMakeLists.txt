add_executable(volshadow volshadow.cpp gpu_commands.cpp)
target_link_libraries(volshadow PRIVATE volshadow_reference volshadow_gpu CLI11::CLI11)

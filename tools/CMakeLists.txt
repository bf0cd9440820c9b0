add_executable(volshadow volshadow.cpp)
target_link_libraries(volshadow PRIVATE volshadow_reference CLI11::CLI11)

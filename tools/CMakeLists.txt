# The stress suite: a library, so the tests run the same cases the command does.
add_library(volshadow_stress STATIC stress/stress.cpp stress/stress_cases.cpp
  stress/stress_checks.cpp)
target_include_directories(volshadow_stress PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/stress)
target_link_libraries(volshadow_stress PUBLIC volshadow_reference)

# The sweep (error against run time): a library, so the tests reach its metrics and front.
add_library(volshadow_sweep STATIC sweep/sweep.cpp sweep/sweep_heat_map.cpp sweep/sweep_jobs.cpp
  sweep/sweep_metrics.cpp sweep/sweep_mpi.cpp sweep/sweep_pareto.cpp sweep/sweep_plan.cpp
  sweep/sweep_report.cpp)
target_include_directories(volshadow_sweep PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/sweep
  ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(volshadow_sweep PUBLIC volshadow_reference CLI11::CLI11)
target_compile_definitions(volshadow_sweep PRIVATE
  VOLSHADOW_SWEEP_PLOT="${CMAKE_CURRENT_SOURCE_DIR}/sweep/plot_pareto.py")
# The MPI driver of the sweep (OpenMPI: libopenmpi-dev); the build works without it.
find_package(MPI COMPONENTS CXX QUIET)
option(VOLSHADOW_MPI "Build the sweep's MPI driver" ${MPI_CXX_FOUND})
if(VOLSHADOW_MPI)
  find_package(MPI COMPONENTS CXX REQUIRED)
  target_link_libraries(volshadow_sweep PUBLIC MPI::MPI_CXX)
  target_compile_definitions(volshadow_sweep PUBLIC VOLSHADOW_MPI=1)
endif()

# The contact sheet (every technique, the exact reference, error heat maps): a library, so the
# tests reach its layout and heat maps. Labels by OpenImageIO's render_text (fonts-dejavu-core).
add_library(volshadow_sheet STATIC sheet/sheet_layout.cpp sheet/sheet_render.cpp)
target_include_directories(volshadow_sheet PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/sheet)
target_link_libraries(volshadow_sheet PUBLIC volshadow_reference volshadow_sweep
  PRIVATE OpenImageIO::OpenImageIO)

add_executable(volshadow cli/volshadow.cpp cli/bench_scene.cpp cli/command.cpp cli/double_twin.cpp
  cli/output_dir.cpp cli/progress.cpp cli/render_stats_json.cpp cli/scene_options.cpp
  cli/technique_selection.cpp
  commands/bench.cpp commands/bench_gpu.cpp commands/bench_techniques.cpp commands/decompose.cpp
  commands/demo.cpp commands/dsm_error.cpp commands/fog_vdb.cpp commands/info.cpp
  commands/parity.cpp commands/plan.cpp commands/render.cpp commands/scenes.cpp commands/shaders.cpp
  commands/sheet.cpp commands/stress.cpp commands/sweep.cpp commands/techniques.cpp)
target_include_directories(volshadow PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# dsm-error runs its plot script from the source tree.
target_compile_definitions(volshadow PRIVATE VOLSHADOW_TOOLS_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(volshadow PRIVATE volshadow_reference volshadow_stress volshadow_gpu
  volshadow_sweep volshadow_sheet CLI11::CLI11)

# The reference in double, one frame to EXR: what `volshadow decompose` compares the float build
# with (its float error). Beside volshadow, where decompose looks for it by default.
if(TARGET volshadow_reference_double)
  add_executable(volshadow_double cli/volshadow_double.cpp cli/scene_options.cpp)
  target_include_directories(volshadow_double PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(volshadow_double PRIVATE volshadow_reference_double CLI11::CLI11)
  add_dependencies(volshadow volshadow_double)
endif()

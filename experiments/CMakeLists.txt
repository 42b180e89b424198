# The sweep engine, the metrics, the file formats (csv, summary, parts, problems), reproduce and compare:
# torch-free, whatever PNPBENCH_WITH_TORCH says.
add_library(pnpbench_experiments
  csv.cc metrics.cc config.cc sweep.cc summary.cc parts.cc problem_io.cc compare.cc reproduce.cc solve.cc
  score.cc)
target_link_libraries(pnpbench_experiments
  PUBLIC pnpbench_solvers pnpbench_synth pnpbench_file_io
  PRIVATE pnpbench_toml pnpbench_scene_toml OpenMP::OpenMP_CXX)
pnpbench_target_defaults(pnpbench_experiments)

# register_all_solvers(): the classical solvers, and the learned ones where nets/ is built. With the CLI's
# train commands, the only part of experiments/ that links nets/ (and so LibTorch).
add_library(pnpbench_register register_all.cc)
target_link_libraries(pnpbench_register PUBLIC pnpbench_solvers)
if(PNPBENCH_WITH_TORCH)
  target_link_libraries(pnpbench_register PRIVATE pnpbench_nets)
  target_compile_definitions(pnpbench_register PRIVATE PNPBENCH_WITH_TORCH=1)
else()
  target_compile_definitions(pnpbench_register PRIVATE PNPBENCH_WITH_TORCH=0)
endif()
pnpbench_target_defaults(pnpbench_register)

# Everything a test or a tool links to get the whole pipeline (nets/ first where built: its OpenBLAS must
# come before the BLAS that Ceres pulls in, see nets/CMakeLists.txt).
add_library(pnpbench INTERFACE)
target_link_libraries(pnpbench INTERFACE pnpbench_experiments pnpbench_register)
if(PNPBENCH_WITH_TORCH)
  target_link_libraries(pnpbench INTERFACE pnpbench_nets)
endif()
target_link_libraries(pnpbench INTERFACE pnpbench_solvers pnpbench_synth)
add_library(pnpbench::pnpbench ALIAS pnpbench)

# The command line: one file per group of subcommands (cli/commands.h).
set(PNPBENCH_CLI_SOURCES cli/main.cc cli/solve_commands.cc cli/sweep_commands.cc cli/report_commands.cc)
if(PNPBENCH_WITH_TORCH)
  list(APPEND PNPBENCH_CLI_SOURCES cli/train_commands.cc)
endif()
# `pnpbench --version`: the commit, regenerated at every build (rewritten only when it changes).
find_package(Git QUIET)
set(PNPBENCH_BUILD_ID_CC ${CMAKE_CURRENT_BINARY_DIR}/generated/build_id.cc)
add_custom_target(pnpbench_build_id
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${PNPBENCH_BUILD_ID_CC}
          -DGIT_EXECUTABLE=${GIT_EXECUTABLE}
          -P ${PROJECT_SOURCE_DIR}/cmake/PnpbenchBuildId.cmake
  BYPRODUCTS ${PNPBENCH_BUILD_ID_CC}
  COMMENT "pnpbench build id"
  VERBATIM)
add_executable(pnpbench_cli ${PNPBENCH_CLI_SOURCES} ${PNPBENCH_BUILD_ID_CC})
add_dependencies(pnpbench_cli pnpbench_build_id)
set_target_properties(pnpbench_cli PROPERTIES OUTPUT_NAME pnpbench)
target_link_libraries(pnpbench_cli PRIVATE pnpbench::pnpbench CLI11::CLI11 ${OpenCV_LIBS})
# `pnpbench --plugin P`: the plugin's pnpbench symbols resolve to the binary's (solvers/plugin.h), so the binary
# exports them, and those alone.
if(APPLE)
  set_target_properties(pnpbench_cli PROPERTIES ENABLE_EXPORTS ON)
else()
  target_link_options(pnpbench_cli PRIVATE "LINKER:--dynamic-list=${CMAKE_CURRENT_SOURCE_DIR}/cli/plugin_exports.list")
  set_property(TARGET pnpbench_cli APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/plugin_exports.list)
endif()
if(PNPBENCH_WITH_TORCH)
  target_compile_definitions(pnpbench_cli PRIVATE PNPBENCH_WITH_TORCH=1)
else()
  target_compile_definitions(pnpbench_cli PRIVATE PNPBENCH_WITH_TORCH=0)
endif()
pnpbench_target_defaults(pnpbench_cli)

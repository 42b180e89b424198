add_library(pnpbench_experiments
  csv.cc metrics.cc config.cc sweep.cc summary.cc parts.cc problem_io.cc register_all.cc compare.cc reproduce.cc)
target_link_libraries(pnpbench_experiments
  PUBLIC pnpbench_solvers pnpbench_synth
  PRIVATE tomlplusplus::tomlplusplus OpenMP::OpenMP_CXX)
pnpbench_target_defaults(pnpbench_experiments)

# Everything a test or a tool links to get the whole pipeline.
add_library(pnpbench INTERFACE)
target_link_libraries(pnpbench INTERFACE pnpbench_experiments pnpbench_nets pnpbench_solvers pnpbench_synth)
add_library(pnpbench::pnpbench ALIAS pnpbench)

add_executable(pnpbench_cli main.cc)
set_target_properties(pnpbench_cli PROPERTIES OUTPUT_NAME pnpbench)
target_link_libraries(pnpbench_cli PRIVATE pnpbench::pnpbench CLI11::CLI11 ${OpenCV_LIBS})
pnpbench_target_defaults(pnpbench_cli)

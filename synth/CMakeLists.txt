add_library(pnpbench_synth problem.cc generator.cc)
target_include_directories(pnpbench_synth PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pnpbench_synth PUBLIC Eigen3::Eigen)
pnpbench_target_defaults(pnpbench_synth)

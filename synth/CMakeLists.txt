add_library(pnpbench_synth problem.cc generator.cc)
target_include_directories(pnpbench_synth PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                                $<INSTALL_INTERFACE:${PNPBENCH_INSTALL_INCLUDEDIR}>)
target_link_libraries(pnpbench_synth PUBLIC Eigen3::Eigen pnpbench_parse)
pnpbench_target_defaults(pnpbench_synth)

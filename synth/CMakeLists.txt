add_library(pnpbench_synth problem.cc scene.cc scene_family.cc generator.cc)
target_include_directories(pnpbench_synth PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                                $<INSTALL_INTERFACE:${PNPBENCH_INSTALL_INCLUDEDIR}>)
target_link_libraries(pnpbench_synth PUBLIC Eigen3::Eigen pnpbench_parse)
pnpbench_target_defaults(pnpbench_synth)

# The scene of a config file (synth/scene_toml.h): the one reader that sweep and training configs share.
add_library(pnpbench_scene_toml scene_toml.cc)
target_link_libraries(pnpbench_scene_toml PUBLIC pnpbench_synth pnpbench_toml)
pnpbench_target_defaults(pnpbench_scene_toml)

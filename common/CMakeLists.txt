# Helpers below every stage: checked number parsing (every reader), the one TOML reader of the config
# files that experiments/ and nets/ share, and atomic output files with the checks on output paths.
add_library(pnpbench_parse parse.cc)
target_include_directories(pnpbench_parse PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                                $<INSTALL_INTERFACE:${PNPBENCH_INSTALL_INCLUDEDIR}>)
pnpbench_target_defaults(pnpbench_parse)

add_library(pnpbench_toml toml_config.cc)
target_include_directories(pnpbench_toml PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                                $<INSTALL_INTERFACE:${PNPBENCH_INSTALL_INCLUDEDIR}>)
target_link_libraries(pnpbench_toml PUBLIC tomlplusplus::tomlplusplus pnpbench_parse)
pnpbench_target_defaults(pnpbench_toml)

add_library(pnpbench_file_io file_io.cc)
target_include_directories(pnpbench_file_io PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                                   $<INSTALL_INTERFACE:${PNPBENCH_INSTALL_INCLUDEDIR}>)
target_link_libraries(pnpbench_file_io PUBLIC pnpbench_parse)
pnpbench_target_defaults(pnpbench_file_io)

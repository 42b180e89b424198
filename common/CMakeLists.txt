# Helpers below every stage that both experiments/ and nets/ use: the one TOML reader of the config files.
add_library(pnpbench_toml toml_config.cc)
target_include_directories(pnpbench_toml PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pnpbench_toml PUBLIC tomlplusplus::tomlplusplus)
pnpbench_target_defaults(pnpbench_toml)

# An example solver plugin (solvers/plugin.h, docs/adding_a_solver.md): example-sqpnp, built against an
# installed pnpbench and loaded by its binary at run time:
#   cmake -S examples/plugin -B build-plugin -DCMAKE_PREFIX_PATH=PREFIX && cmake --build build-plugin
#   PREFIX/bin/pnpbench --plugin build-plugin/libransac_sqpnp.so list
# The suite builds it and sweeps with it (tests/test_consumer.sh).
cmake_minimum_required(VERSION 3.18)
project(pnpbench_example_plugin LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(pnpbench 0.1 REQUIRED)
# What `pnpbench list` shows and errors name; the digest of the built file is what keeps two builds apart.
set(RANSAC_SQPNP_VERSION "1.0" CACHE STRING "The plugin's version string")

# A MODULE library (loaded with dlopen, never linked) that links pnpbench::plugin, not pnpbench::pnpbench: its
# pnpbench symbols are the pnpbench binary's. OpenCV's calib3d for the SOLVEPNP_SQPNP flag (found by
# find_package(pnpbench)).
add_library(ransac_sqpnp MODULE ransac_sqpnp.cc)
target_link_libraries(ransac_sqpnp PRIVATE pnpbench::plugin opencv_calib3d)
target_compile_definitions(ransac_sqpnp PRIVATE RANSAC_SQPNP_VERSION="${RANSAC_SQPNP_VERSION}")

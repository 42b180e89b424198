# pnpbench_add_test_groups(TARGET TIMEOUT): registers the GoogleTest program TARGET in CTest one process per
# group of tests instead of one per test (gtest_discover_tests). A test program that links LibTorch spends
# about a CPU-second loading its shared libraries before the first test, and a fixture's SetUpTestSuite
# (the Nets fixture trains two networks) runs again in every process: one process per test cost the suite
# more than its tests did. A group is a test suite ("Cli": every Cli.* test), and for a value-parameterised
# suite one parameter ("AllRegistered/SolverProperties/epnp": every property of epnp), so that the groups
# stay small enough to spread over the cores. A failing group's log names the failing test; run it alone with
# `TEST_PROGRAM --gtest_filter=Suite.Test`. The list is made after each build (like gtest_discover_tests),
# by running the program with --gtest_list_tests.
function(pnpbench_add_test_groups target timeout)
  set(_list "${CMAKE_CURRENT_BINARY_DIR}/${target}_groups.cmake")
  add_custom_command(TARGET ${target} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -D "EXE=$<TARGET_FILE:${target}>" -D "OUT=${_list}" -D "TIMEOUT=${timeout}"
            -P "${PROJECT_SOURCE_DIR}/cmake/PnpbenchDiscoverGroups.cmake"
    VERBATIM)
  set(_include "${CMAKE_CURRENT_BINARY_DIR}/${target}_include.cmake")
  file(WRITE "${_include}"
    "if(EXISTS \"${_list}\")\n  include(\"${_list}\")\nelse()\n  add_test(${target}_NOT_BUILT ${target}_NOT_BUILT)\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${_include}")
endfunction()

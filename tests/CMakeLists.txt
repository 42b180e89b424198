include(GoogleTest)

# pnpbench_add_test(NAME SOURCES... [LIBS libs...]): one GoogleTest program per module, registered in CTest.
function(pnpbench_add_test name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE pnpbench::pnpbench GTest::gtest_main ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE
    PNPBENCH_EXE="$<TARGET_FILE:pnpbench_cli>"
    PNPBENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  pnpbench_target_defaults(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

pnpbench_add_test(test_generator test_generator.cc)
pnpbench_add_test(test_solvers test_solvers.cc)
pnpbench_add_test(test_sweep test_sweep.cc LIBS OpenMP::OpenMP_CXX)
pnpbench_add_test(test_cli test_cli.cc)
add_dependencies(test_cli pnpbench_cli)
pnpbench_add_test(test_pvnet test_pvnet.cc)
pnpbench_add_test(test_compare test_compare.cc)
add_dependencies(test_compare pnpbench_cli)
pnpbench_add_test(test_reproduce test_reproduce.cc)
if(PNPBENCH_WITH_TORCH)
  pnpbench_add_test(test_nets test_nets.cc LIBS pnpbench_nets)
endif()

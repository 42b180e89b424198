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
pnpbench_add_test(test_generator_stats test_generator_stats.cc)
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
  pnpbench_add_test(test_train_kernels test_train_kernels.cc LIBS pnpbench_nets)
  pnpbench_add_test(test_lm_refine test_lm_refine.cc)
  pnpbench_add_test(test_hybrid test_hybrid.cc)
endif()

# The Python scripts of plots/ (summary_csv, table, claims, plot_sweep), one CTest test per class of
# test_plots.py, run by Debian's interpreter (the one `reproduce` draws with). Exit 77 is a skip: the
# interpreter is missing, or (for PlotSweep) it cannot import matplotlib.
set(PNPBENCH_TEST_PYTHON /usr/bin/python3 CACHE FILEPATH "Python interpreter of tests/test_plots.py")
foreach(case SummaryCsv Table Claims PlotSweep)
  add_test(NAME Plots.${case}
    COMMAND sh -c "if [ -x \"$0\" ]; then exec \"$0\" \"$1\" \"$2\" -v; else echo \"SKIPPED: $0 not found\"; exit 77; fi"
            "${PNPBENCH_TEST_PYTHON}" "${CMAKE_CURRENT_SOURCE_DIR}/test_plots.py" ${case}Test)
  set_tests_properties(Plots.${case} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endforeach()

# A sharded sweep on a real single-node Slurm (slurm-wlm and munge from Debian; skipped with a message
# where they are not installed). It starts its own daemons on free loopback ports, so it runs alone.
add_test(NAME Slurm.ShardedSweepEqualsUnsharded
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/test_slurm.sh $<TARGET_FILE:pnpbench_cli> ${PROJECT_SOURCE_DIR})
set_tests_properties(Slurm.ShardedSweepEqualsUnsharded PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 RUN_SERIAL TRUE)

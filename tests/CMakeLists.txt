include(PnpbenchTestGroups)

# pnpbench_add_test(NAME SOURCES... [ONLY libs...] [LIBS libs...]): one GoogleTest program per module,
# registered in CTest a process per suite (cmake/PnpbenchTestGroups.cmake says why). It links the whole
# pipeline (pnpbench::pnpbench, LibTorch included where built), or with ONLY just the libraries named, so
# that a test of a stage below nets/ links and rebuilds without LibTorch.
function(pnpbench_add_test name)
  cmake_parse_arguments(ARG "" "" "ONLY;LIBS" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  if(ARG_ONLY)
    target_link_libraries(${name} PRIVATE ${ARG_ONLY} GTest::gtest_main ${ARG_LIBS})
  else()
    target_link_libraries(${name} PRIVATE pnpbench::pnpbench GTest::gtest_main ${ARG_LIBS})
  endif()
  target_compile_definitions(${name} PRIVATE
    PNPBENCH_EXE="$<TARGET_FILE:pnpbench_cli>"
    PNPBENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  pnpbench_target_defaults(${name})
  pnpbench_add_test_groups(${name} 600)
endfunction()

# The stages below the solvers link only themselves (Link.TorchFreeTests checks it).
set(PNPBENCH_TORCH_FREE_TESTS test_parse test_file_io test_generator test_generator_stats test_compare
  test_streams test_scene)
pnpbench_add_test(test_parse test_parse.cc ONLY pnpbench_parse)
pnpbench_add_test(test_file_io test_file_io.cc ONLY pnpbench_file_io)
pnpbench_add_test(test_generator test_generator.cc ONLY pnpbench_synth)
pnpbench_add_test(test_generator_stats test_generator_stats.cc ONLY pnpbench_synth)
pnpbench_add_test(test_solvers test_solvers.cc)
pnpbench_add_test(test_opencv_family test_opencv_family.cc)
pnpbench_add_test(test_validity test_validity.cc)
pnpbench_add_test(test_sweep test_sweep.cc LIBS OpenMP::OpenMP_CXX)
pnpbench_add_test(test_cli test_cli.cc)
# One budget for every robust estimator (issue 37); it counts solvePnPRansac's hypotheses by taking OpenCV's own
# calls to cv::solvePnP (dlsym).
pnpbench_add_test(test_budget test_budget.cc LIBS OpenMP::OpenMP_CXX ${CMAKE_DL_LIBS})
add_dependencies(test_budget pnpbench_cli)
# hybrid-lm (its RANSAC base takes the budget) is registered where LibTorch is built.
target_compile_definitions(test_budget PRIVATE PNPBENCH_WITH_TORCH=$<BOOL:${PNPBENCH_WITH_TORCH}>)
add_dependencies(test_cli pnpbench_cli)
# Solver plugins (solvers/plugin.h) through the command line: the test plugins of plugins/test_plugins.cc, a
# MODULE library per kind, built against pnpbench::plugin as an installed plugin is.
pnpbench_add_test(test_plugin test_plugin.cc)
add_dependencies(test_plugin pnpbench_cli)
# Its in-process test loads plugins too: it exports its pnpbench symbols as the binary does.
target_link_options(test_plugin PRIVATE "LINKER:--dynamic-list=${PROJECT_SOURCE_DIR}/experiments/cli/plugin_exports.list")
foreach(kind GOOD GOOD_V2 THROWS DUPLICATE BAD_NAME NONE FOREIGN_ABI FAILS NO_ENTRY HOSTILE)
  string(TOLOWER ${kind} _lower)
  set(_plugin test_plugin_${_lower})
  add_library(${_plugin} MODULE plugins/test_plugins.cc)
  target_link_libraries(${_plugin} PRIVATE pnpbench::plugin)
  if(kind STREQUAL "GOOD_V2")
    target_compile_definitions(${_plugin} PRIVATE TEST_PLUGIN_KIND=TEST_PLUGIN_GOOD TEST_PLUGIN_VERSION="2.0")
  else()
    target_compile_definitions(${_plugin} PRIVATE TEST_PLUGIN_KIND=TEST_PLUGIN_${kind} TEST_PLUGIN_VERSION="1.0")
  endif()
  pnpbench_target_defaults(${_plugin})
  add_dependencies(test_plugin ${_plugin})
  target_compile_definitions(test_plugin PRIVATE TEST_PLUGIN_${kind}_PATH="$<TARGET_FILE:${_plugin}>")
endforeach()
pnpbench_add_test(test_pvnet test_pvnet.cc)
pnpbench_add_test(test_compare test_compare.cc ONLY pnpbench_experiments)
add_dependencies(test_compare pnpbench_cli)
pnpbench_add_test(test_reproduce test_reproduce.cc)
pnpbench_add_test(test_score test_score.cc)
add_dependencies(test_score pnpbench_cli)
# nets/ without LibTorch: the kernels, the training config and checkpoint readers (every configuration);
# test_train_kernels compares with LibTorch where it is built.
pnpbench_add_test(test_nets_core test_nets_core.cc LIBS pnpbench_nets_core)
pnpbench_add_test(test_streams test_streams.cc ONLY pnpbench_experiments pnpbench_nets_core)
pnpbench_add_test(test_scene test_scene.cc ONLY pnpbench_experiments pnpbench_nets_core)
if(PNPBENCH_WITH_TORCH)
  pnpbench_add_test(test_train_kernels test_train_kernels.cc LIBS pnpbench_nets)
  target_compile_definitions(test_train_kernels PRIVATE PNPBENCH_WITH_TORCH=1)
else()
  pnpbench_add_test(test_train_kernels test_train_kernels.cc LIBS pnpbench_nets_core)
  target_compile_definitions(test_train_kernels PRIVATE PNPBENCH_WITH_TORCH=0)
endif()
if(PNPBENCH_WITH_TORCH)
  pnpbench_add_test(test_nets test_nets.cc LIBS pnpbench_nets)
  pnpbench_add_test(test_lm_refine test_lm_refine.cc)
  pnpbench_add_test(test_hybrid test_hybrid.cc)
endif()

if(PNPBENCH_WITH_TORCH)
  set(_torch_free_exes)
  foreach(t ${PNPBENCH_TORCH_FREE_TESTS})
    list(APPEND _torch_free_exes $<TARGET_FILE:${t}>)
  endforeach()
  add_test(NAME Link.TorchFreeTests
    COMMAND sh -c "for exe; do if ldd \"$exe\" | grep -q 'libtorch\\|libc10'; then echo \"$exe links LibTorch\"; exit 1; fi; done; echo \"$# programs without LibTorch\""
            sh ${_torch_free_exes})
endif()

# The Python scripts of plots/ (summary_csv, table, claims, plot_sweep), one CTest test per class of
# test_plots.py, run by Debian's interpreter (the one `reproduce` draws with). Exit 77 is a skip: the
# interpreter is missing, or (for PlotSweep) it cannot import matplotlib.
set(PNPBENCH_TEST_PYTHON /usr/bin/python3 CACHE FILEPATH "Python interpreter of tests/test_plots.py")
foreach(case SummaryCsv Table Claims PlotSweep Paired CheckProse)
  add_test(NAME Plots.${case}
    COMMAND sh -c "if [ -x \"$0\" ]; then exec \"$0\" \"$1\" \"$2\" -v; else echo \"SKIPPED: $0 not found\"; exit 77; fi"
            "${PNPBENCH_TEST_PYTHON}" "${CMAKE_CURRENT_SOURCE_DIR}/test_plots.py" ${case}Test)
  set_tests_properties(Plots.${case} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endforeach()
# Claims runs claims.py on the committed results/paper/, whose paired intervals (every level of eight figures,
# from their per-problem errors) take about a minute on an idle core: more room on a loaded machine.
set_tests_properties(Plots.Claims PROPERTIES TIMEOUT 600)
# CheckProse checks the project's documents twice (as they are, and with a quoted CSV edited), each time running
# the commands of their generated blocks (claims.py on results/paper the slowest): 300 s ran out beside two sweeps.
set_tests_properties(Plots.CheckProse PROPERTIES TIMEOUT 600)

# A sharded sweep on a real single-node Slurm (slurm-wlm and munge from Debian; skipped with a message
# where they are not installed). It starts its own daemons on free loopback ports, so it runs alone.
add_test(NAME Slurm.ShardedSweepEqualsUnsharded
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/test_slurm.sh $<TARGET_FILE:pnpbench_cli> ${PROJECT_SOURCE_DIR})
set_tests_properties(Slurm.ShardedSweepEqualsUnsharded PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 RUN_SERIAL TRUE)

# The Python module (python/): one CTest test per class of test_python.py, run by the interpreter it was
# built for with PYTHONPATH=build/python, as a user runs it; exit 77 (skipped) only where that interpreter
# is missing.
if(PNPBENCH_BUILD_PYTHON)
  foreach(case Solvers Problem Files Solve Score Sweep Outputs Interrupt Writing Plugin Gil PythonSolver ConfigName
               Robustness)
    add_test(NAME Python.${case}
      COMMAND sh -c "if [ -x \"$0\" ]; then exec \"$0\" \"$1\" \"$2\" -v; else echo \"SKIPPED: $0 not found\"; exit 77; fi"
              "${PNPBENCH_PYTHON}" "${CMAKE_CURRENT_SOURCE_DIR}/test_python.py" ${case}Test)
    set_tests_properties(Python.${case} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600
      ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;PNPBENCH_EXE=$<TARGET_FILE:pnpbench_cli>;PNPBENCH_TEST_PLUGIN=$<TARGET_FILE:test_plugin_good>")
  endforeach()
endif()

# The installed package: `cmake --install` into a temporary prefix, examples/consumer built against it with
# find_package(pnpbench) and run, and the installed binary and module checked.
if(PNPBENCH_BUILD_PYTHON)
  set(_consumer_python ${PNPBENCH_PYTHON})
  set(_consumer_site ${PNPBENCH_PYTHON_INSTALL_DIR})
else()
  set(_consumer_python "")
  set(_consumer_site "")
endif()
# A sanitizer build's libraries need the sanitizer runtime linked into the consumer too, and the consumer is
# built by the same compiler (a downstream project builds with the compiler its dependencies were built by).
set(_consumer_link_flags "")
if(PNPBENCH_SANITIZE)
  string(REPLACE ";" "," _san "${PNPBENCH_SANITIZE}")
  set(_consumer_link_flags "-fsanitize=${_san}")
endif()
add_test(NAME Install.ConsumerFindsThePackage
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_consumer.sh ${CMAKE_COMMAND} ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR}
          "${_consumer_python}" "${_consumer_site}" "${_consumer_link_flags}" ${CMAKE_CXX_COMPILER})
set_tests_properties(Install.ConsumerFindsThePackage PROPERTIES TIMEOUT 600)

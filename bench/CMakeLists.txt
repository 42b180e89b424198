# pnpbench_add_bench(NAME SOURCES... [LIBS libs...]): one Google Benchmark program per module.
function(pnpbench_add_bench name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE pnpbench::pnpbench benchmark::benchmark ${ARG_LIBS})
  pnpbench_target_defaults(${name})
endfunction()

pnpbench_add_bench(bench_classical bench_classical.cc LIBS ${OpenCV_LIBS})
pnpbench_add_bench(bench_pvnet bench_pvnet.cc LIBS ${OpenCV_LIBS})

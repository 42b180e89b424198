# `cmake --install BUILD --prefix P`: the headers under P/include/pnpbench/ (the source layout, so that
# "solvers/solver.h" is included as in the tree), the static libraries, the pnpbench binary, the Python
# module (python/CMakeLists.txt) and the CMake package P/lib/cmake/pnpbench/, whose pnpbench::pnpbench links
# the whole pipeline and finds its dependencies (pnpbenchConfig.cmake.in), and whose pnpbench::plugin is what a
# solver plugin builds against (solvers/plugin.h). Every installed header compiles on its own in a consumer
# of pnpbench::pnpbench (tests/test_consumer.sh).
include(CMakePackageConfigHelpers)

set(_pnpbench_header_dirs common synth solvers experiments)
set(_pnpbench_libraries pnpbench_parse pnpbench_toml pnpbench_file_io pnpbench_synth pnpbench_scene_toml
                        pnpbench_solvers pnpbench_experiments pnpbench_register pnpbench pnpbench_plugin)
if(PNPBENCH_WITH_TORCH)
  list(APPEND _pnpbench_header_dirs nets)  # nets/pose_net.h and train.h include LibTorch's headers
  list(APPEND _pnpbench_libraries pnpbench_nets_core pnpbench_nets)
endif()
foreach(dir ${_pnpbench_header_dirs})
  file(GLOB _headers CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${dir}/*.h)
  install(FILES ${_headers} DESTINATION ${PNPBENCH_INSTALL_INCLUDEDIR}/${dir})
endforeach()
install(FILES ${PNPBENCH_GENERATED_INCLUDEDIR}/solvers/version.h DESTINATION ${PNPBENCH_INSTALL_INCLUDEDIR}/solvers)

install(TARGETS ${_pnpbench_libraries} EXPORT pnpbenchTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS pnpbench_cli EXPORT pnpbenchTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The shipped weights, where the installed binary looks for them first (nets/net_solvers.h, weights_dirs).
if(PNPBENCH_WITH_TORCH)
  file(GLOB _pnpbench_weights CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/results/models/*.pnw)
  install(FILES ${_pnpbench_weights} DESTINATION ${CMAKE_INSTALL_DATADIR}/pnpbench/models)
endif()

# The shipped sweep configs, which the installed Python module finds by name (pnpbench.sweep("noiseless")).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/experiments/ DESTINATION ${CMAKE_INSTALL_DATADIR}/pnpbench/experiments
        FILES_MATCHING PATTERN "*.toml" PATTERN "cli" EXCLUDE)

set(PNPBENCH_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/pnpbench)
install(EXPORT pnpbenchTargets NAMESPACE pnpbench:: DESTINATION ${PNPBENCH_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/pnpbenchConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/pnpbenchConfig.cmake INSTALL_DESTINATION ${PNPBENCH_CMAKE_DIR})
# 0.x: a minor version may change the API.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/pnpbenchConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/pnpbenchConfig.cmake ${PROJECT_BINARY_DIR}/pnpbenchConfigVersion.cmake
        DESTINATION ${PNPBENCH_CMAKE_DIR})

add_library(pnpbench_solvers
  solver.cc pose_validity.cc registry.cc opencv_pnp.cc opencv_family.cc ransac_epnp.cc ransac_p3p.cc epnp_all.cc classical.cc magsac.cc opengv_p3p.cc lm_refine.cc ransac_epnp_tuned.cc budget.cc
  pvnet_voting.cc pvnet_uncertainty.cc pvnet_solvers.cc plugin.cc)
# opencv_core is public: solvers/opencv_pnp.h includes its header (a consumer of the installed package gets its
# include path through the exported target); the rest of OpenCV is the library's own business.
target_link_libraries(pnpbench_solvers PUBLIC pnpbench_synth opencv_core PRIVATE ${OpenCV_LIBS} OpenMP::OpenMP_CXX)
target_include_directories(pnpbench_solvers PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(pnpbench_solvers PRIVATE Ceres::ceres opengv ${CMAKE_DL_LIBS})
# solvers/version.h (the version a plugin's ABI key carries, solvers/plugin.h), generated into the build tree
# and installed beside the other headers.
configure_file(version.h.in ${PNPBENCH_GENERATED_INCLUDEDIR}/solvers/version.h @ONLY)
target_include_directories(pnpbench_solvers PUBLIC $<BUILD_INTERFACE:${PNPBENCH_GENERATED_INCLUDEDIR}>)
pnpbench_target_defaults(pnpbench_solvers)

# What a solver plugin (solvers/plugin.h) builds against: the headers and their dependencies' headers, and no
# pnpbench library. A plugin's pnpbench symbols resolve at load time to those the pnpbench binary exports
# (experiments/cli/plugin_exports.list), so that plugin and host share one registry and one copy of each
# class.
add_library(pnpbench_plugin INTERFACE)
target_include_directories(pnpbench_plugin INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<BUILD_INTERFACE:${PNPBENCH_GENERATED_INCLUDEDIR}>
  $<INSTALL_INTERFACE:${PNPBENCH_INSTALL_INCLUDEDIR}>)
target_link_libraries(pnpbench_plugin INTERFACE Eigen3::Eigen opencv_core)
# macOS links a module with undefined symbols only when told they come from the loading binary.
target_link_options(pnpbench_plugin INTERFACE $<$<PLATFORM_ID:Darwin>:LINKER:-undefined,dynamic_lookup>)
set_target_properties(pnpbench_plugin PROPERTIES EXPORT_NAME plugin)  # pnpbench::plugin when installed
add_library(pnpbench::plugin ALIAS pnpbench_plugin)

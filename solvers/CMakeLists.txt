add_library(pnpbench_solvers
  solver.cc pose_validity.cc registry.cc opencv_pnp.cc opencv_family.cc ransac_epnp.cc ransac_p3p.cc epnp_all.cc classical.cc magsac.cc opengv_p3p.cc lm_refine.cc ransac_epnp_tuned.cc
  pvnet_voting.cc pvnet_uncertainty.cc pvnet_solvers.cc)
target_link_libraries(pnpbench_solvers PUBLIC pnpbench_synth PRIVATE ${OpenCV_LIBS} OpenMP::OpenMP_CXX)
target_include_directories(pnpbench_solvers PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(pnpbench_solvers PRIVATE Ceres::ceres opengv)
pnpbench_target_defaults(pnpbench_solvers)

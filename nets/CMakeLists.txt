# The torch-free part of nets/, built in every configuration: the weight-file container, the training
# config and checkpoint readers, and the inference and training kernels (tested and fuzzed without LibTorch).
add_library(pnpbench_nets_core local_mlp.cc train_kernels.cc net_format.cc train_config.cc train_checkpoint.cc)
target_link_libraries(pnpbench_nets_core
  PUBLIC pnpbench_synth
  PRIVATE pnpbench_toml pnpbench_scene_toml pnpbench_file_io OpenMP::OpenMP_CXX)
pnpbench_target_defaults(pnpbench_nets_core)

if(NOT PNPBENCH_WITH_TORCH)
  return()
endif()

# LibTorch lives here only: the learned solvers, their training and benchmarks (built with PNPBENCH_WITH_TORCH).
# Torch headers are included by pose_net.cc, train.cc and net_solvers.cc only (they compile slowly).
add_library(pnpbench_nets pose_net.cc train.cc net_solvers.cc hybrid_lm.cc)
target_link_libraries(pnpbench_nets
  PUBLIC pnpbench_nets_core pnpbench_solvers pnpbench_synth
  PRIVATE ${TORCH_LIBRARIES} pnpbench_toml pnpbench_file_io)
# Torch's own headers warn under -Wextra; they are not ours to fix.
target_include_directories(pnpbench_nets SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
target_compile_definitions(pnpbench_nets PRIVATE PNPBENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
pnpbench_target_defaults(pnpbench_nets)
# at::parallel_for is a header template: LibTorch's OpenMP backend only splits work in a translation unit
# compiled with OpenMP; without it every at::parallel_for here ran on one thread (measured: 104 % CPU).
find_package(OpenMP REQUIRED)
target_link_libraries(pnpbench_nets PRIVATE OpenMP::OpenMP_CXX)
# Ceres pulls ATLAS's libf77blas into every executable, and its sgemm_ would then shadow the OpenBLAS that
# LibTorch was built against (3 to 5 times slower here, measured). Linking OpenBLAS directly puts it first.
find_library(PNPBENCH_OPENBLAS NAMES openblas libopenblas.so.0 REQUIRED)
target_link_libraries(pnpbench_nets PUBLIC ${PNPBENCH_OPENBLAS})

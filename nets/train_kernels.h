// Training kernels of pnpbench's own for the pose networks (nets/pose_net.h): the forward pass, the 3D
// reconstruction loss, the backward pass and Adam, in fp32 without LibTorch. Every sum runs in a fixed
// order that depends on neither the thread count nor the timing: a sample's forward and backward pass run
// on one thread, a weight gradient is the sum of per-sample parts in sample order, and a matrix product's
// element is one chain of fused multiply-adds over its inner index. So a training run is bit-reproducible
// whatever the thread count. The forward pass computes the same bits as the inference path
// (LocalMlp::pool in fp32 and dense_rows).
// The backward pass of the max-pool touches only the maximising rows (one per cluster and channel): the
// shared MLP's backward runs on those "active" rows only, which are kept from the forward pass.
// On a CPU with AVX-512 the matrix products run on 6 x 64 register tiles; elsewhere portable C++ computes
// the same bits, slowly.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "nets/net_format.h"

namespace pnpbench {

// The trainable parameters of a pose network (or their gradients, or Adam's moments): flat fp32 arrays,
// each weight [in][out] row-major as PoseNetImpl stores it.
struct NetParams {
  NetParams() = default;
  NetParams(NetArch arch, int num_keypoints);  // zero-filled
  NetArch arch = NetArch::kGrouped;
  int num_keypoints = 0, in_dim = 0, pooled = 0, global_in = 0;
  std::vector<float> local1_w, local1_b, local2_w, local2_b, local3_w, local3_b;
  // kGeneric only (empty otherwise, and not among tensors()): the MLP on [cluster feature, keypoint],
  // 131 -> 128 (leaky ReLU) -> 256, max-pooled over the clusters.
  std::vector<float> cluster1_w, cluster1_b, cluster2_w, cluster2_b;
  std::vector<float> fc1_w, fc1_b, fc2_w, fc2_b, fc3_w, fc3_b;
  // (name, array) in PoseNetImpl's registration order; the names are its parameter names.
  std::vector<std::pair<std::string, std::vector<float>*>> tensors();
  std::vector<std::pair<std::string, const std::vector<float>*>> tensors() const;
  size_t size() const;  // floats in all
};

// Buffers reused between steps.
struct TrainWorkspace;
struct TrainWorkspaceDeleter {
  void operator()(TrainWorkspace* ws) const;
};
using TrainWorkspacePtr = std::unique_ptr<TrainWorkspace, TrainWorkspaceDeleter>;
TrainWorkspacePtr make_train_workspace();

struct BatchShape {
  int batch = 0;     // B problems
  int m = 0;         // candidates per cluster (every cluster padded to m)
  int clusters = 0;  // n clusters per problem of a kGeneric batch (other networks: their num_keypoints)
};

// The mean over the batch and the keypoints of || R(q) p + t - target || (reconstruction_loss of
// nets/pose_net.h) and its gradient with respect to every parameter. input: [B][n][m][in_dim] floats
// (encode_problem), target: [B][n][3] (encode_target), keypoints: [n][3] in the object frame; for kGeneric
// target and keypoints are per problem, [B][n][3] (encode_generic_target, encode_generic_keypoints), and
// the translation box is its own (translation_min(arch)). `threads` OpenMP threads; the result does not
// depend on it. portable: force the portable kernels (for tests).
double loss_and_gradients(const NetParams& params, const float* input, const float* target,
                          const float* keypoints, BatchShape shape, int threads, NetParams* grads,
                          TrainWorkspace* ws, bool portable = false);

// Adam as torch::optim::Adam with its defaults (betas 0.9, 0.999, eps 1e-8, no weight decay), in fp32.
struct AdamState {
  int64_t step = 0;
  NetParams exp_avg, exp_avg_sq;
};
AdamState make_adam_state(const NetParams& params);
void adam_step(NetParams* params, const NetParams& grads, double lr, AdamState* state, int threads);

// True when this CPU runs vector kernels (AVX-512, else AVX2 + FMA), which give the portable kernels' bits.
bool train_kernels_native();
// The kernels this CPU runs: "avx512", "avx2" or "portable".
const char* train_kernels_isa();

}  // namespace pnpbench

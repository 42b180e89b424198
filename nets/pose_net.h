// The networks of Hu et al., "Single-Stage 6D Object Pose Estimation" (CVPR 2020), in LibTorch: a shared
// per-correspondence MLP (4 -> 128 -> 128 -> 128, LeakyReLU 0.1 after the first two layers), max-pooling
// (per cluster for the grouped network g, over all correspondences for the ablations) and FC layers
// 1024 -> 512 -> 256 -> 7; the generic network (net_format.h, kGeneric) puts a cluster MLP (131 -> 128 ->
// 256) and a max-pool over the clusters between them. Internal to nets/: the only header that includes torch.
#pragma once

#include <torch/torch.h>

#include <string>

#include "nets/local_mlp.h"
#include "nets/net_format.h"
#include "nets/train_kernels.h"

namespace pnpbench {

class PoseNetImpl : public torch::nn::Module {
 public:
  PoseNetImpl(NetArch arch, int num_keypoints);
  // x: [B, n, m, net_input_dim] floats. Returns the raw outputs, [B, 7].
  torch::Tensor forward(const torch::Tensor& x);
  // The pooled feature the FC layers see: [B, n * 128] (grouped), [B, 128 or 1024] (ungrouped) or [B, 256]
  // (generic: the max over the clusters of the cluster MLP on [cluster feature, keypoint]).
  torch::Tensor pooled_features(const torch::Tensor& x);
  // The same without autograd, a few problems at a time (cache-sized blocks).
  torch::Tensor blocked_pooled_features(const torch::Tensor& x);
  // The FC layers on pooled features: [B, n * 128 or 128 or 1024] -> raw outputs [B, 7].
  torch::Tensor global_forward(torch::Tensor f);
  // The same for inference, on `rows` rows of pooled features, with dense_rows (nets/local_mlp.h): a
  // problem's pose does not depend on the batch it came in or on the thread count.
  void global_forward_rows(const float* f, int64_t rows, float* out) const;
  // Generic: the cluster MLP and its max-pool for inference, with dense_rows: z holds [cluster feature,
  // keypoint] rows (131 floats), problem i's rows begin[i] .. begin[i + 1] - 1; writes count rows of 256.
  // The max is exactly symmetric, so a problem's row does not depend on the order of its clusters.
  void cluster_pool_rows(const float* z, const int64_t* begin, int64_t count, float* global) const;
  // The shared MLP and its max-pool for inference (weights copied, and packed for bf16).
  LocalMlp local_mlp(Precision precision) const;
  NetArch arch() const { return arch_; }
  int num_keypoints() const { return num_keypoints_; }

 private:
  NetArch arch_;
  int num_keypoints_;
  // Weights are stored [in, out] so that every layer is one untransposed matrix product.
  torch::Tensor local1_w_, local1_b_, local2_w_, local2_b_, local3_w_, local3_b_;
  torch::Tensor cluster1_w_, cluster1_b_, cluster2_w_, cluster2_b_;  // generic only
  torch::Tensor fc1_w_, fc1_b_, fc2_w_, fc2_b_, fc3_w_, fc3_b_;
};
TORCH_MODULE(PoseNet);

// max over the m rows of each of G groups of (h W): h [G * m, K], W [K, C] -> [G, C], without ever holding
// the [G * m, C] product (computed in row blocks). Differentiable in h and W; the backward pass touches only
// the maximising rows (one per group and channel), so it costs G * C * K instead of two [G * m, K, C]
// products.
torch::Tensor grouped_max_linear(const torch::Tensor& h, const torch::Tensor& W, int64_t groups);

// Keypoints in the camera frame under the decoded outputs: out [B, 7], keypoints [n, 3] (generic: per
// problem, [B, n, 3], in its KeypointFrame) -> [B, n, 3], translations in `arch`'s box.
torch::Tensor predicted_keypoints(const torch::Tensor& out, const torch::Tensor& keypoints_obj,
                                  NetArch arch = NetArch::kGrouped);
// The 3D reconstruction loss: mean over the batch and the keypoints of || pred_i - target_i ||.
torch::Tensor reconstruction_loss(const torch::Tensor& out, const torch::Tensor& keypoints_obj,
                                  const torch::Tensor& target, NetArch arch = NetArch::kGrouped);

// The module's parameters as flat arrays (nets/train_kernels.h), and back.
NetParams params_of(const PoseNet& net);
void set_params(PoseNet& net, const NetParams& params);

// Parameters as LibTorch archive bytes, and back (shapes are checked against the module's).
std::string module_to_bytes(const PoseNet& net);
void module_from_bytes(PoseNet& net, const std::string& bytes, const std::string& source);

// A weight file: the network and what it was trained for.
struct LoadedNet {
  PoseNet net{nullptr};
  NetContract contract;
  std::map<std::string, std::string> meta;
};
// Throws std::runtime_error "PATH: ..." for a foreign, truncated or corrupt file, a checkpoint, or one
// whose metadata do not describe a network this build can run.
LoadedNet load_weights(const std::string& path);
void save_weights(const PoseNet& net, const NetContract& contract, std::map<std::string, std::string> meta,
                  const std::string& path);

// Runs the network on `count` problems: fills `out` with count x 7 floats. The shared MLP and the pooling
// run on `mlp` (made by net->local_mlp()), split by cluster (grouped) or by problem across LibTorch's
// threads, the FC layers on dense_rows in fp32: the result does not depend on the thread count or batch.
void infer(const PoseNet& net, const NetContract& contract, const Problem* const* problems, int count,
           float* out, const LocalMlp& mlp);

// Once per process: intra-op threads for LibTorch and a single inter-op thread.
void set_torch_threads(int threads);

}  // namespace pnpbench

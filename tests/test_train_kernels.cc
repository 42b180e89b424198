// The training kernels (nets/train_kernels.h) against LibTorch's autograd and Adam on the same batch (where
// LibTorch is built), and their determinism: the same bits for every thread count and for the portable and
// AVX-512 kernels.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "nets/net_format.h"
#include "nets/train.h"
#include "nets/train_kernels.h"
#include "synth/generator.h"
#include "tests/test_problems.h"

namespace pnpbench {
namespace {

// PyTorch's default initialisation, U(-1/sqrt(fan_in), 1/sqrt(fan_in)), with a fixed seed.
NetParams random_params(NetArch arch, uint32_t seed) {
  const int n = static_cast<int>(preset_keypoints(Preset::kPaper).size());
  NetParams p(arch, n);
  std::mt19937 rng(seed);
  auto tensors = p.tensors();
  // (weight, bias) pairs: a layer's fan-in is its weight's size over its bias's.
  for (size_t i = 0; i < tensors.size(); i += 2) {
    const size_t fan_in = tensors[i].second->size() / tensors[i + 1].second->size();
    const float bound = 1.0f / std::sqrt(static_cast<float>(fan_in));
    std::uniform_real_distribution<float> u(-bound, bound);
    for (size_t j = i; j < i + 2; ++j)
      for (float& v : *tensors[j].second) v = u(rng);
  }
  return p;
}

// `p` with n clusters, for the generic network: its first n, or for more than it has, its clusters again
// with their keypoints shifted by (3, 0, 0) (another keypoint set; the image data repeat).
Problem with_clusters(const Problem& p, int n) {
  Problem q = p;
  q.scene.clear();
  // Copies of p's clusters, round after round, their keypoints shifted by 3 more each round.
  for (int i = 0; q.num_keypoints() < n; ++i) {
    const int k = i % p.num_keypoints();
    q.keypoints_obj.push_back(p.keypoints_obj[k] + Eigen::Vector3d(3.0 * (1 + i / p.num_keypoints()), 0, 0));
    q.corrs.insert(q.corrs.end(), p.corrs.begin() + p.cluster_begin[k],
                   p.corrs.begin() + p.cluster_begin[k + 1]);
    q.is_outlier.insert(q.is_outlier.end(), p.is_outlier.begin() + p.cluster_begin[k],
                        p.is_outlier.begin() + p.cluster_begin[k + 1]);
    q.cluster_begin.push_back(static_cast<int>(q.corrs.size()));
  }
  q.keypoints_obj.resize(n);
  q.cluster_begin.resize(n + 1);
  q.corrs.resize(q.cluster_begin[n]);
  q.is_outlier.resize(q.cluster_begin[n]);
  return q;
}

struct Batch {
  std::vector<float> input, target, keypoints;
  BatchShape shape;
};

// B problems of the paper preset (5 px, 20 % outliers), m candidates per cluster, encoded for `arch`
// (kGeneric: their first `clusters` clusters, 0 for all, with per-problem targets and keypoints).
// spread_inputs: the correspondences' features replaced by U(-0.5, 0.5) draws (the 3D keypoint columns of
// the ungrouped nets kept), so that no two candidates of a cluster come within rounding of the same
// maximum: the candidates of a real cluster lie a few pixels apart, and where two tie within float
// rounding, LibTorch's products (another summation order) may pick the other one for the gradient.
Batch make_batch(NetArch arch, int B, int m, bool spread_inputs = false, int clusters = 0) {
  Batch b;
  const std::vector<Eigen::Vector3d> kps = preset_keypoints(Preset::kPaper);
  const bool generic = arch == NetArch::kGeneric;
  const int n = clusters > 0 ? clusters : static_cast<int>(kps.size()), dim = net_input_dim(arch);
  b.shape = {B, m, n};
  b.input.resize(static_cast<size_t>(B) * n * m * dim);
  b.target.resize(static_cast<size_t>(B) * n * 3);
  if (generic) b.keypoints.resize(b.target.size());
  for (int i = 0; i < B; ++i) {
    const Problem p =
        with_clusters(testing::make_problem(5.0, 0.2, i, CorrType::kPoint, Preset::kPaper, m), n);
    encode_problem(p, arch, m, b.input.data() + static_cast<size_t>(n) * m * dim * i);
    if (generic) {
      encode_generic_target(p, b.target.data() + static_cast<size_t>(n) * 3 * i);
      encode_generic_keypoints(p, b.keypoints.data() + static_cast<size_t>(n) * 3 * i);
    } else {
      encode_target(p, b.target.data() + static_cast<size_t>(n) * 3 * i);
    }
  }
  if (spread_inputs) {
    std::mt19937 rng(9);
    std::uniform_real_distribution<float> u(-0.5f, 0.5f);
    for (size_t i = 0; i < b.input.size(); ++i)
      if (static_cast<int>(i % dim) >= dim - 4) b.input[i] = u(rng);
  }
  if (!generic)
    for (const Eigen::Vector3d& k : kps)
      for (int i = 0; i < 3; ++i) b.keypoints.push_back(static_cast<float>(k[i]));
  return b;
}

#if PNPBENCH_WITH_TORCH
// max |a - b| / max |b| over one tensor.
double relative_error(const std::vector<float>& a, const std::vector<float>& b) {
  double worst = 0, scale = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    worst = std::max(worst, std::fabs(double{a[i]} - b[i]));
    scale = std::max(scale, std::fabs(double{b[i]}));
  }
  return scale > 0 ? worst / scale : worst;
}
#endif  // PNPBENCH_WITH_TORCH

bool same_bits(const NetParams& a, const NetParams& b) {
  const auto ta = a.tensors(), tb = b.tensors();
  for (size_t t = 0; t < ta.size(); ++t)
    if (std::memcmp(ta[t].second->data(), tb[t].second->data(), ta[t].second->size() * sizeof(float)) != 0)
      return false;
  return true;
}

const NetArch kArchs[] = {NetArch::kGrouped, NetArch::kUngrouped, NetArch::kUngroupedWide, NetArch::kGeneric};

#if PNPBENCH_WITH_TORCH
// m = 23: neither the clusters (grouped) nor the 184 rows of an ungrouped problem fill whole 6-row tiles.
TEST(TrainKernels, GradientsMatchLibTorchAutograd) {
  for (const NetArch arch : kArchs) {
    const NetParams params = random_params(arch, 11);
    const Batch b = make_batch(arch, 5, 23, true);
    NetParams ours(arch, params.num_keypoints), ref(arch, params.num_keypoints);
    TrainWorkspacePtr ws = make_train_workspace();
    const double loss = loss_and_gradients(params, b.input.data(), b.target.data(), b.keypoints.data(),
                                           b.shape, 2, &ours, ws.get());
    const double ref_loss = reference_loss_and_gradients(params, b.input.data(), b.target.data(),
                                                         b.keypoints.data(), b.shape, &ref);
    EXPECT_NEAR(loss, ref_loss, 1e-6 * ref_loss) << to_string(arch);
    const auto to = ours.tensors(), tr = ref.tensors();
    for (size_t t = 0; t < to.size(); ++t) {
      // Float rounding only: both sum the same terms in fp32, in different orders (and the loss's
      // gradient is taken in double here). Measured: 0.8e-6 to 2.4e-6 of each tensor's largest entry.
      const double err = relative_error(*to[t].second, *tr[t].second);
      EXPECT_LT(err, 3e-6) << to_string(arch) << " " << to[t].first;
    }
  }
}

// The generic network's cluster MLP and max-pool over the clusters on batches of 4, 5 and 20 clusters
// (with_clusters).
TEST(TrainKernels, GenericGradientsMatchLibTorchAutogradForAnyClusterCount) {
  const NetParams params = random_params(NetArch::kGeneric, 14);
  for (const int n : {4, 5, 20}) {
    const Batch b = make_batch(NetArch::kGeneric, 4, 23, true, n);
    NetParams ours(NetArch::kGeneric, params.num_keypoints), ref = ours;
    TrainWorkspacePtr ws = make_train_workspace();
    const double loss = loss_and_gradients(params, b.input.data(), b.target.data(), b.keypoints.data(),
                                           b.shape, 2, &ours, ws.get());
    const double ref_loss = reference_loss_and_gradients(params, b.input.data(), b.target.data(),
                                                         b.keypoints.data(), b.shape, &ref);
    EXPECT_NEAR(loss, ref_loss, 1e-6 * ref_loss) << n;
    const auto to = ours.tensors(), tr = ref.tensors();
    for (size_t t = 0; t < to.size(); ++t) {
      EXPECT_LT(relative_error(*to[t].second, *tr[t].second), 3e-6) << n << " " << to[t].first;
      EXPECT_GT(relative_error(std::vector<float>(tr[t].second->size(), 0.0f), *tr[t].second), 0.5)
          << n << " " << to[t].first << ": a gradient of zeros";
    }
  }
}

#endif  // PNPBENCH_WITH_TORCH

TEST(TrainKernels, GradientsAreTheSameBitsForEveryThreadCountAndKernel) {
  for (const NetArch arch : kArchs) {
    const NetParams params = random_params(arch, 12);
    const Batch b = make_batch(arch, 7, 20);
    NetParams one(arch, params.num_keypoints), two = one, three = one, portable = one;
    TrainWorkspacePtr ws = make_train_workspace();
    const double l1 = loss_and_gradients(params, b.input.data(), b.target.data(), b.keypoints.data(), b.shape,
                                         1, &one, ws.get());
    const double l2 = loss_and_gradients(params, b.input.data(), b.target.data(), b.keypoints.data(), b.shape,
                                         2, &two, ws.get());
    TrainWorkspacePtr fresh = make_train_workspace();
    const double l3 = loss_and_gradients(params, b.input.data(), b.target.data(), b.keypoints.data(), b.shape,
                                         3, &three, fresh.get());
    EXPECT_EQ(l1, l2);
    EXPECT_EQ(l1, l3);
    EXPECT_TRUE(same_bits(one, two)) << to_string(arch);
    EXPECT_TRUE(same_bits(one, three)) << to_string(arch);
    if (train_kernels_native()) {
      const double lp = loss_and_gradients(params, b.input.data(), b.target.data(), b.keypoints.data(),
                                           b.shape, 2, &portable, ws.get(), true);
      EXPECT_EQ(l1, lp);
      EXPECT_TRUE(same_bits(one, portable)) << to_string(arch);
    }
  }
}

#if PNPBENCH_WITH_TORCH
TEST(TrainKernels, AdamMatchesTorchOptimAdam) {
  NetParams ours = random_params(NetArch::kGrouped, 13), ref = ours, one_thread = ours;
  AdamState s_ours = make_adam_state(ours), s_ref = make_adam_state(ref), s_one = make_adam_state(ours);
  std::mt19937 rng(5);
  std::normal_distribution<float> g(0.0f, 1e-2f);
  for (int step = 0; step < 3; ++step) {
    NetParams grads(NetArch::kGrouped, ours.num_keypoints);
    for (auto& t : grads.tensors())
      for (float& v : *t.second) v = g(rng);
    adam_step(&ours, grads, 1e-3, &s_ours, 2);
    adam_step(&one_thread, grads, 1e-3, &s_one, 1);
    reference_adam_step(&ref, grads, 1e-3, &s_ref);
  }
  EXPECT_TRUE(same_bits(ours, one_thread));
  EXPECT_TRUE(same_bits(s_ours.exp_avg_sq, s_one.exp_avg_sq));
  EXPECT_EQ(s_ours.step, 3);
  EXPECT_EQ(s_ref.step, 3);
  const auto a = ours.tensors(), b = ref.tensors();
  const auto ma = s_ours.exp_avg.tensors(), mb = s_ref.exp_avg.tensors();
  const auto va = s_ours.exp_avg_sq.tensors(), vb = s_ref.exp_avg_sq.tensors();
  for (size_t t = 0; t < a.size(); ++t) {
    EXPECT_LT(relative_error(*a[t].second, *b[t].second), 1e-6) << a[t].first;
    EXPECT_LT(relative_error(*ma[t].second, *mb[t].second), 1e-6) << a[t].first;
    EXPECT_LT(relative_error(*va[t].second, *vb[t].second), 1e-6) << a[t].first;
  }
}
#endif  // PNPBENCH_WITH_TORCH

}  // namespace
}  // namespace pnpbench

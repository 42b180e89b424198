#include "nets/train_kernels.h"

#include <omp.h>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <vector>

#include "nets/cpu_features.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define PNPBENCH_TK_HAVE_NATIVE 1
#endif

namespace pnpbench {

namespace {

constexpr int kFc1 = 512, kFc2 = 256;  // widths of the FC layers (PoseNetImpl)
constexpr int kOutPad = 16;            // the 7 outputs padded to one vector

// The shapes of one step.
constexpr int kClusterIn = kLocalWidth + 3;  // kGeneric: cluster feature and keypoint

// The shapes of one step.
struct Dims {
  int n = 0, dim = 0, C = 0, gps = 0;  // keypoints, input width, pooled width, pooled groups per sample
  int64_t rows = 0;                    // rows per pooled group: m (grouped) or n * m (ungrouped)
  int64_t cap = 0;                     // active rows of a sample at most
  bool generic = false;                // the cluster MLP and the max-pool over clusters follow
  // Offsets of a sample's gradient parts in SampleState::part: local1 w and b, local2 w and b, local3 w
  // transposed ([C][128]) and b; kGeneric: then cluster1 w and b, cluster2 w transposed ([256][128]) and b.
  int64_t off_w1 = 0, off_b1 = 0, off_w2 = 0, off_b2 = 0, off_w3t = 0, off_b3 = 0;
  int64_t off_c1w = 0, off_c1b = 0, off_c2t = 0, off_c2b = 0, part_size = 0;
};

Dims make_dims(const NetParams& P, BatchShape shape) {
  Dims d;
  d.generic = P.arch == NetArch::kGeneric;
  d.n = d.generic ? shape.clusters : P.num_keypoints;
  d.dim = P.in_dim;
  d.C = P.pooled;
  const bool grouped = P.arch == NetArch::kGrouped || d.generic;
  d.gps = grouped ? d.n : 1;
  d.rows = grouped ? shape.m : int64_t{d.n} * shape.m;
  d.cap = d.gps * std::min<int64_t>(d.C, d.rows);
  d.off_w1 = 0;
  d.off_b1 = d.off_w1 + int64_t{d.dim} * kLocalWidth;
  d.off_w2 = d.off_b1 + kLocalWidth;
  d.off_b2 = d.off_w2 + int64_t{kLocalWidth} * kLocalWidth;
  d.off_w3t = d.off_b2 + kLocalWidth;
  d.off_b3 = d.off_w3t + int64_t{d.C} * kLocalWidth;
  d.off_c1w = d.off_b3 + d.C;
  d.part_size = d.off_c1w;
  if (d.generic) {
    d.off_c1b = d.off_c1w + int64_t{kClusterIn} * kClusterWidth;
    d.off_c2t = d.off_c1b + kClusterWidth;
    d.off_c2b = d.off_c2t + int64_t{kGlobalPooled} * kClusterWidth;
    d.part_size = d.off_c2b + kGlobalPooled;
  }
  return d;
}

// What a sample's backward pass needs of its forward pass: the rows that attain a cluster's maximum in
// some channel ("active", in cluster and row order), their inputs and activations, and for every cluster
// and channel the index of its maximising row among them. part: the sample's gradient parts. kGeneric: the
// cluster MLP's input z ([n][131]) and hidden layer c1 ([n][128]), for every global channel its maximising
// cluster, and dcluster, the gradient of the cluster features ([n][128]).
struct SampleState {
  std::vector<float> x, h1, h2, part;
  std::vector<int32_t> act_of;
  int count = 0;
  std::vector<float> z, c1, dcluster;
  std::vector<int32_t> cluster_of;
};

// The loss (mean over the batch and keypoints of the keypoint distance) and its gradient with respect to
// the raw outputs, in double: out and dout are [B][kOutPad], dout's last columns 0.
// kGeneric (per_sample): keypoints [B][n][3] and its own translation box.
double loss_backward(const float* out, const float* target, const float* keypoints, int B, int n,
                     bool per_sample, float* dout) {
  const NetArch box = per_sample ? NetArch::kGeneric : NetArch::kGrouped;
  const Eigen::Vector3d lo = translation_min(box), hi = translation_max(box), span = hi - lo;
  const double scale = 1.0 / (static_cast<double>(B) * n);
  double total = 0;
  for (int b = 0; b < B; ++b) {
    const float* o = out + b * kOutPad;
    const double q[4] = {o[0], o[1], o[2], o[3]};
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    const double nq = std::max(norm, 1e-8);
    const double w = q[0] / nq, x = q[1] / nq, y = q[2] / nq, z = q[3] / nq;
    Eigen::Matrix3d R;
    R << 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y), 2 * (x * y + w * z),
        1 - 2 * (x * x + z * z), 2 * (y * z - w * x), 2 * (x * z - w * y), 2 * (y * z + w * x),
        1 - 2 * (x * x + y * y);
    Eigen::Vector3d t;
    for (int i = 0; i < 3; ++i) t[i] = (o[4 + i] + 0.5) * span[i] + lo[i];
    Eigen::Matrix3d dR = Eigen::Matrix3d::Zero();
    Eigen::Vector3d dt = Eigen::Vector3d::Zero();
    const float* kp = keypoints + (per_sample ? static_cast<size_t>(b) * n * 3 : 0);
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector3d p(kp[3 * k], kp[3 * k + 1], kp[3 * k + 2]);
      const float* tk = target + (static_cast<size_t>(b) * n + k) * 3;
      const Eigen::Vector3d diff = R * p + t - Eigen::Vector3d(tk[0], tk[1], tk[2]);
      const double e = diff.norm();
      total += e;
      if (e == 0) continue;  // LibTorch's norm has gradient 0 there
      const Eigen::Vector3d g = diff * (scale / e);
      dt += g;
      dR += g * p.transpose();
    }
    // d loss / d (w, x, y, z) of the unit quaternion, through R's entries.
    const double gw = -2 * z * dR(0, 1) + 2 * y * dR(0, 2) + 2 * z * dR(1, 0) - 2 * x * dR(1, 2) -
                      2 * y * dR(2, 0) + 2 * x * dR(2, 1);
    const double gx = 2 * y * dR(0, 1) + 2 * z * dR(0, 2) + 2 * y * dR(1, 0) - 4 * x * dR(1, 1) -
                      2 * w * dR(1, 2) + 2 * z * dR(2, 0) + 2 * w * dR(2, 1) - 4 * x * dR(2, 2);
    const double gy = -4 * y * dR(0, 0) + 2 * x * dR(0, 1) + 2 * w * dR(0, 2) + 2 * x * dR(1, 0) +
                      2 * z * dR(1, 2) - 2 * w * dR(2, 0) + 2 * z * dR(2, 1) - 4 * y * dR(2, 2);
    const double gz = -4 * z * dR(0, 0) - 2 * w * dR(0, 1) + 2 * x * dR(0, 2) + 2 * w * dR(1, 0) -
                      4 * z * dR(1, 1) + 2 * y * dR(1, 2) + 2 * x * dR(2, 0) + 2 * y * dR(2, 1);
    const double u[4] = {w, x, y, z}, gu[4] = {gw, gx, gy, gz};
    // Through q / max(|q|, 1e-8): the norm's gradient is cut where the clamp holds.
    const double dot = u[0] * gu[0] + u[1] * gu[1] + u[2] * gu[2] + u[3] * gu[3];
    float* d = dout + b * kOutPad;
    for (int i = 0; i < 4; ++i)
      d[i] = static_cast<float>(norm > 1e-8 ? (gu[i] - u[i] * dot) / norm : gu[i] / nq);
    for (int i = 0; i < 3; ++i) d[4 + i] = static_cast<float>(dt[i] * span[i]);
    for (int i = kNetOutputs; i < kOutPad; ++i) d[i] = 0.0f;
  }
  return total * scale;
}

}  // namespace

struct TrainWorkspace {
  std::vector<SampleState> samples;
  std::vector<float> pooled, a1, a2, out, dout, tmp, da2, da1, dpool, sum;
  std::vector<float> fc3p, fc3bp, fc3t, fc2t, fc1t, w2t, w3t;
  std::vector<float> global, dglobal, c1t, c2t;  // kGeneric: the FC layers' input and its gradient

  void prepare(const Dims& d, int B) {
    samples.resize(B);
    for (SampleState& s : samples) {
      s.x.resize(static_cast<size_t>(d.cap) * d.dim);
      s.h1.resize(static_cast<size_t>(d.cap) * kLocalWidth);
      s.h2.resize(static_cast<size_t>(d.cap) * kLocalWidth);
      s.act_of.resize(static_cast<size_t>(d.gps) * d.C);
      s.part.resize(d.part_size);
      if (d.generic) {
        s.z.resize(static_cast<size_t>(d.n) * kClusterIn);
        s.c1.resize(static_cast<size_t>(d.n) * kClusterWidth);
        s.dcluster.resize(static_cast<size_t>(d.n) * d.C);
        s.cluster_of.resize(kGlobalPooled);
      }
    }
    pooled.resize(B * static_cast<size_t>(d.gps) * d.C);
    dpool.resize(pooled.size());
    // The FC layers' input width: the pooled features, or kGeneric's global feature.
    const size_t gi = d.generic ? kGlobalPooled : static_cast<size_t>(d.gps) * d.C;
    if (d.generic) {
      global.resize(B * gi);
      dglobal.resize(B * gi);
      c1t.resize(static_cast<size_t>(kClusterWidth) * kClusterIn);
      c2t.resize(static_cast<size_t>(kGlobalPooled) * kClusterWidth);
    }
    a1.resize(static_cast<size_t>(B) * kFc1);
    da1.resize(a1.size());
    a2.resize(static_cast<size_t>(B) * kFc2);
    da2.resize(a2.size());
    out.resize(static_cast<size_t>(B) * kOutPad);
    dout.resize(out.size());
    tmp.resize(static_cast<size_t>(kFc2) * kOutPad);
    sum.resize(d.part_size);
    fc3p.resize(static_cast<size_t>(kFc2) * kOutPad);
    fc3bp.resize(kOutPad);
    fc3t.resize(static_cast<size_t>(kNetOutputs) * kFc2);
    fc2t.resize(static_cast<size_t>(kFc1) * kFc2);
    fc1t.resize(gi * kFc1);
    w2t.resize(static_cast<size_t>(kLocalWidth) * kLocalWidth);
    w3t.resize(static_cast<size_t>(d.C) * kLocalWidth);
  }
};

void TrainWorkspaceDeleter::operator()(TrainWorkspace* ws) const { delete ws; }
TrainWorkspacePtr make_train_workspace() { return TrainWorkspacePtr(new TrainWorkspace); }

#ifdef PNPBENCH_TK_HAVE_NATIVE
#if defined(__clang__)
// clang has no target pragma: the attribute goes on every function of the native kernels instead.
#pragma clang attribute push(__attribute__((target("avx512f,avx512bw,avx512vl,avx512dq,fma"))), \
                             apply_to = function)
#else
// GCC 12's _mm512_max_ps starts from _mm512_undefined_ps(), which -Wmaybe-uninitialized misreports.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC push_options
#pragma GCC target("avx512f,avx512bw,avx512vl,avx512dq,fma")
#endif
namespace tk_native {
#define PNPBENCH_TK_NATIVE 1
#include "nets/train_kernels_impl.inc"
#undef PNPBENCH_TK_NATIVE
}  // namespace tk_native
#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#pragma GCC diagnostic pop
#endif
#endif

#ifdef PNPBENCH_TK_HAVE_NATIVE
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2,fma"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx2,fma")
#endif
namespace tk_avx2 {
#define PNPBENCH_TK_NATIVE 2
#include "nets/train_kernels_impl.inc"
#undef PNPBENCH_TK_NATIVE
}  // namespace tk_avx2
#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif
#endif

namespace tk_portable {
#define PNPBENCH_TK_NATIVE 0
#include "nets/train_kernels_impl.inc"
#undef PNPBENCH_TK_NATIVE
}  // namespace tk_portable

bool train_kernels_native() { return cpu::avx512() || cpu::avx2_fma(); }

const char* train_kernels_isa() { return cpu::avx512() ? "avx512" : cpu::avx2_fma() ? "avx2" : "portable"; }

NetParams::NetParams(NetArch a, int n)
    : arch(a), num_keypoints(n), in_dim(net_input_dim(a)), pooled(net_pooled_dim(a)) {
  global_in = a == NetArch::kGrouped ? n * pooled : a == NetArch::kGeneric ? kGlobalPooled : pooled;
  const auto layer = [](std::vector<float>* w, std::vector<float>* b, int64_t in, int64_t out) {
    w->assign(static_cast<size_t>(in * out), 0.0f);
    b->assign(static_cast<size_t>(out), 0.0f);
  };
  layer(&local1_w, &local1_b, in_dim, kLocalWidth);
  layer(&local2_w, &local2_b, kLocalWidth, kLocalWidth);
  layer(&local3_w, &local3_b, kLocalWidth, pooled);
  if (a == NetArch::kGeneric) {
    layer(&cluster1_w, &cluster1_b, kClusterIn, kClusterWidth);
    layer(&cluster2_w, &cluster2_b, kClusterWidth, kGlobalPooled);
  }
  layer(&fc1_w, &fc1_b, global_in, kFc1);
  layer(&fc2_w, &fc2_b, kFc1, kFc2);
  layer(&fc3_w, &fc3_b, kFc2, kNetOutputs);
}

std::vector<std::pair<std::string, std::vector<float>*>> NetParams::tensors() {
  std::vector<std::pair<std::string, std::vector<float>*>> t = {
      {"local1_weight", &local1_w}, {"local1_bias", &local1_b},   {"local2_weight", &local2_w},
      {"local2_bias", &local2_b},   {"local3_weight", &local3_w}, {"local3_bias", &local3_b}};
  if (arch == NetArch::kGeneric)
    t.insert(t.end(), {{"cluster1_weight", &cluster1_w},
                       {"cluster1_bias", &cluster1_b},
                       {"cluster2_weight", &cluster2_w},
                       {"cluster2_bias", &cluster2_b}});
  t.insert(t.end(), {{"fc1_weight", &fc1_w},
                     {"fc1_bias", &fc1_b},
                     {"fc2_weight", &fc2_w},
                     {"fc2_bias", &fc2_b},
                     {"fc3_weight", &fc3_w},
                     {"fc3_bias", &fc3_b}});
  return t;
}

std::vector<std::pair<std::string, const std::vector<float>*>> NetParams::tensors() const {
  std::vector<std::pair<std::string, const std::vector<float>*>> out;
  for (const auto& t : const_cast<NetParams*>(this)->tensors()) out.emplace_back(t.first, t.second);
  return out;
}

size_t NetParams::size() const {
  size_t n = 0;
  for (const auto& t : tensors()) n += t.second->size();
  return n;
}

double loss_and_gradients(const NetParams& params, const float* input, const float* target,
                          const float* keypoints, BatchShape shape, int threads, NetParams* grads,
                          TrainWorkspace* ws, bool portable) {
  if (shape.batch < 1 || shape.m < 1) throw std::invalid_argument("loss_and_gradients: empty batch");
  if (grads->arch != params.arch || grads->num_keypoints != params.num_keypoints)
    throw std::invalid_argument("loss_and_gradients: gradients of another network");
  if (params.arch == NetArch::kGeneric &&
      (shape.clusters < kGenericMinClusters || shape.clusters > kGenericMaxClusters))
    throw std::invalid_argument(
        "loss_and_gradients: a generic network takes " + std::to_string(kGenericMinClusters) + " to " +
        std::to_string(kGenericMaxClusters) + " clusters, the batch has " + std::to_string(shape.clusters));
  threads = std::max(threads, 1);
#ifdef PNPBENCH_TK_HAVE_NATIVE
  if (!portable && cpu::avx512())
    return tk_native::step_impl(params, input, target, keypoints, shape, threads, grads, ws);
  if (!portable && cpu::avx2_fma())
    return tk_avx2::step_impl(params, input, target, keypoints, shape, threads, grads, ws);
#endif
  (void)portable;
  return tk_portable::step_impl(params, input, target, keypoints, shape, threads, grads, ws);
}

AdamState make_adam_state(const NetParams& params) {
  AdamState s;
  s.exp_avg = NetParams(params.arch, params.num_keypoints);
  s.exp_avg_sq = NetParams(params.arch, params.num_keypoints);
  return s;
}

void adam_step(NetParams* params, const NetParams& grads, double lr, AdamState* state, int threads) {
  threads = std::max(threads, 1);
#ifdef PNPBENCH_TK_HAVE_NATIVE
  if (cpu::avx512()) return tk_native::adam_impl(params, grads, lr, state, threads);
  if (cpu::avx2_fma()) return tk_avx2::adam_impl(params, grads, lr, state, threads);
#endif
  tk_portable::adam_impl(params, grads, lr, state, threads);
}

}  // namespace pnpbench

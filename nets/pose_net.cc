#include "nets/pose_net.h"

#include <malloc.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "common/parse.h"
#include "nets/train.h"

namespace pnpbench {

namespace {

// Forward of grouped_max_linear; fills argmax[g][c] (row within the group) when it is given.
torch::Tensor grouped_max_linear_forward(const torch::Tensor& h, const torch::Tensor& W, int64_t groups,
                                         torch::Tensor* argmax) {
  const int64_t rows = h.size(0), C = W.size(1);
  const int64_t m = rows / groups;
  torch::Tensor pooled = torch::empty({groups, C}, h.options());
  torch::Tensor idx;
  if (argmax) idx = torch::empty({groups, C}, h.options().dtype(torch::kInt32));
  // Blocks of whole groups, about 4096 rows: the product block stays in cache while it is pooled.
  const int64_t per_block = std::max<int64_t>(1, 4096 / std::max<int64_t>(m, 1));
  float* out = pooled.data_ptr<float>();
  int32_t* arg = argmax ? idx.data_ptr<int32_t>() : nullptr;
  for (int64_t g0 = 0; g0 < groups; g0 += per_block) {
    const int64_t g1 = std::min(groups, g0 + per_block);
    const torch::Tensor y = torch::mm(h.slice(0, g0 * m, g1 * m), W).contiguous();
    const float* py = y.data_ptr<float>();
    at::parallel_for(g0, g1, 1, [&](int64_t a, int64_t b) {
      for (int64_t g = a; g < b; ++g) {
        const float* block = py + (g - g0) * m * C;
        float* best = out + g * C;
        int32_t* best_j = arg ? arg + g * C : nullptr;
        std::copy(block, block + C, best);
        if (best_j) std::fill(best_j, best_j + C, 0);
        for (int64_t j = 1; j < m; ++j) {
          const float* row = block + j * C;
          if (best_j) {
            for (int64_t c = 0; c < C; ++c)
              if (row[c] > best[c]) {
                best[c] = row[c];
                best_j[c] = static_cast<int32_t>(j);
              }
          } else {
            for (int64_t c = 0; c < C; ++c) best[c] = std::max(best[c], row[c]);
          }
        }
      }
    });
  }
  if (argmax) *argmax = idx;
  return pooled;
}

class GroupedMaxLinear : public torch::autograd::Function<GroupedMaxLinear> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& h,
                               const torch::Tensor& W, int64_t groups) {
    torch::Tensor argmax;
    torch::Tensor pooled = grouped_max_linear_forward(h, W, groups, &argmax);
    ctx->save_for_backward({h, W, argmax});
    ctx->saved_data["groups"] = groups;
    return pooled;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor h = saved[0].contiguous(), Wt = saved[1].t().contiguous(), argmax = saved[2];
    const int64_t groups = ctx->saved_data["groups"].toInt();
    const int64_t K = h.size(1), C = Wt.size(0), m = h.size(0) / groups;
    const torch::Tensor g = grads[0].contiguous();
    torch::Tensor dh = torch::zeros_like(h);
    torch::Tensor dWt = torch::zeros({C, K}, h.options());
    const float *ph = h.data_ptr<float>(), *pw = Wt.data_ptr<float>(), *pg = g.data_ptr<float>();
    const int32_t* pa = argmax.data_ptr<int32_t>();
    float *pdh = dh.data_ptr<float>(), *pdw = dWt.data_ptr<float>();
    // d h[row] += g[gr][c] * W[:, c]: the rows of one group are written by one thread only.
    at::parallel_for(0, groups, 1, [&](int64_t a, int64_t b) {
      for (int64_t gr = a; gr < b; ++gr)
        for (int64_t c = 0; c < C; ++c) {
          const float gv = pg[gr * C + c];
          float* dst = pdh + (gr * m + pa[gr * C + c]) * K;
          const float* w = pw + c * K;
          for (int64_t k = 0; k < K; ++k) dst[k] += gv * w[k];
        }
    });
    // d W[:, c] = sum over groups of g[gr][c] * h[row]: one thread per channel block.
    at::parallel_for(0, C, 16, [&](int64_t a, int64_t b) {
      for (int64_t c = a; c < b; ++c) {
        float* dst = pdw + c * K;
        for (int64_t gr = 0; gr < groups; ++gr) {
          const float gv = pg[gr * C + c];
          const float* src = ph + (gr * m + pa[gr * C + c]) * K;
          for (int64_t k = 0; k < K; ++k) dst[k] += gv * src[k];
        }
      }
    });
    return {dh, dWt.t(), torch::Tensor()};
  }
};

// PyTorch's default initialisation of a Linear layer: U(-1/sqrt(in), 1/sqrt(in)) for weight and bias.
torch::Tensor uniform_init(std::vector<int64_t> shape, int64_t fan_in) {
  const double bound = 1.0 / std::sqrt(static_cast<double>(fan_in));
  return torch::rand(shape) * (2 * bound) - bound;
}

}  // namespace

torch::Tensor grouped_max_linear(const torch::Tensor& h, const torch::Tensor& W, int64_t groups) {
  TORCH_CHECK(h.dim() == 2 && W.dim() == 2 && h.size(1) == W.size(0) && h.size(0) % groups == 0,
              "grouped_max_linear: shapes do not match");
  TORCH_CHECK(h.scalar_type() == torch::kFloat32 && W.scalar_type() == torch::kFloat32, "float32 only");
  if (torch::GradMode::is_enabled() && (h.requires_grad() || W.requires_grad()))
    return GroupedMaxLinear::apply(h.contiguous(), W, groups);
  return grouped_max_linear_forward(h.contiguous(), W.contiguous(), groups, nullptr);
}

PoseNetImpl::PoseNetImpl(NetArch arch, int num_keypoints) : arch_(arch), num_keypoints_(num_keypoints) {
  const int64_t in = net_input_dim(arch), pooled = net_pooled_dim(arch);
  const bool generic = arch == NetArch::kGeneric;
  const int64_t global_in = arch == NetArch::kGrouped ? num_keypoints * pooled
                            : generic                 ? kGlobalPooled
                                                      : pooled;
  auto layer = [&](const std::string& name, int64_t fan_in, int64_t fan_out, torch::Tensor* w,
                   torch::Tensor* b) {
    *w = register_parameter(name + "_weight", uniform_init({fan_in, fan_out}, fan_in));
    *b = register_parameter(name + "_bias", uniform_init({fan_out}, fan_in));
  };
  layer("local1", in, kLocalWidth, &local1_w_, &local1_b_);
  layer("local2", kLocalWidth, kLocalWidth, &local2_w_, &local2_b_);
  layer("local3", kLocalWidth, pooled, &local3_w_, &local3_b_);
  if (generic) {
    layer("cluster1", pooled + 3, kClusterWidth, &cluster1_w_, &cluster1_b_);
    layer("cluster2", kClusterWidth, kGlobalPooled, &cluster2_w_, &cluster2_b_);
  }
  layer("fc1", global_in, 512, &fc1_w_, &fc1_b_);
  layer("fc2", 512, 256, &fc2_w_, &fc2_b_);
  layer("fc3", 256, kNetOutputs, &fc3_w_, &fc3_b_);
}

torch::Tensor PoseNetImpl::pooled_features(const torch::Tensor& x) {
  const int64_t B = x.size(0), n = x.size(1), m = x.size(2);
  const bool generic = arch_ == NetArch::kGeneric, grouped = arch_ == NetArch::kGrouped || generic;
  // The shared MLP as matrix products over all B * n * m correspondences at once.
  torch::Tensor h = x.reshape({B * n * m, x.size(3)});
  h = torch::addmm(local1_b_, h, local1_w_);
  torch::leaky_relu_(h, kLeakySlope);
  h = torch::addmm(local2_b_, h, local2_w_);
  torch::leaky_relu_(h, kLeakySlope);
  // The last local layer has no activation, so its bias commutes with the max-pool: added after it.
  torch::Tensor f = grouped_max_linear(h, local3_w_, grouped ? B * n : B) + local3_b_;
  if (generic) {
    // Each cluster's keypoint is the first 3 inputs of any of its rows.
    const torch::Tensor kp = x.select(2, 0).slice(2, 0, 3).reshape({B * n, 3});
    torch::Tensor c = torch::addmm(cluster1_b_, torch::cat({f, kp}, 1), cluster1_w_);
    torch::leaky_relu_(c, kLeakySlope);
    return grouped_max_linear(c, cluster2_w_, B) + cluster2_b_;
  }
  return grouped ? f.reshape({B, -1}) : f;  // grouped: the n cluster features in keypoint order
}

LocalMlp PoseNetImpl::local_mlp(Precision precision) const {
  const auto c = [](const torch::Tensor& t) { return t.detach().contiguous(); };
  const torch::Tensor w1 = c(local1_w_), b1 = c(local1_b_), w2 = c(local2_w_), b2 = c(local2_b_),
                      w3 = c(local3_w_), b3 = c(local3_b_);
  return LocalMlp(precision, static_cast<int>(w1.size(0)), kLocalWidth, static_cast<int>(w3.size(1)),
                  w1.data_ptr<float>(), b1.data_ptr<float>(), w2.data_ptr<float>(), b2.data_ptr<float>(),
                  w3.data_ptr<float>(), b3.data_ptr<float>(), kLeakySlope);
}

torch::Tensor PoseNetImpl::forward(const torch::Tensor& x) {
  return global_forward(torch::GradMode::is_enabled() ? pooled_features(x) : blocked_pooled_features(x));
}

torch::Tensor PoseNetImpl::blocked_pooled_features(const torch::Tensor& x) {
  // Without autograd nothing needs the activations afterwards: run the MLP a few problems at a time so that
  // they stay in cache and are never allocated at the size of the whole batch.
  const int64_t B = x.size(0), rows = x.size(1) * x.size(2);
  const int64_t per_block = std::max<int64_t>(1, 8192 / std::max<int64_t>(rows, 1));
  std::vector<torch::Tensor> parts;
  for (int64_t b = 0; b < B; b += per_block)
    parts.push_back(pooled_features(x.slice(0, b, std::min(B, b + per_block))));
  return parts.size() == 1 ? parts[0] : torch::cat(parts, 0);
}

torch::Tensor PoseNetImpl::global_forward(torch::Tensor f) {
  f = torch::addmm(fc1_b_, f, fc1_w_);
  torch::leaky_relu_(f, kLeakySlope);
  f = torch::addmm(fc2_b_, f, fc2_w_);
  torch::leaky_relu_(f, kLeakySlope);
  return torch::addmm(fc3_b_, f, fc3_w_);
}

void PoseNetImpl::global_forward_rows(const float* f, int64_t rows, float* out) const {
  const auto c = [](const torch::Tensor& t) { return t.detach().contiguous(); };
  const torch::Tensor w1 = c(fc1_w_), b1 = c(fc1_b_), w2 = c(fc2_w_), b2 = c(fc2_b_);
  // The last layer's 7 columns padded to 16 with zeros.
  constexpr int kPad = 16;
  const torch::Tensor w3 = torch::zeros({fc3_w_.size(0), kPad}), b3 = torch::zeros({kPad});
  w3.slice(1, 0, kNetOutputs).copy_(fc3_w_.detach());
  b3.slice(0, 0, kNetOutputs).copy_(fc3_b_.detach());
  const int in = static_cast<int>(w1.size(0)), n1 = static_cast<int>(w1.size(1)),
            n2 = static_cast<int>(w2.size(1));
  at::parallel_for(0, rows, 16, [&](int64_t a, int64_t b) {
    std::vector<float> h1((b - a) * n1), h2((b - a) * n2), o((b - a) * kPad);
    dense_rows(f + a * in, b - a, in, w1.data_ptr<float>(), b1.data_ptr<float>(), n1, kLeakySlope, h1.data());
    dense_rows(h1.data(), b - a, n1, w2.data_ptr<float>(), b2.data_ptr<float>(), n2, kLeakySlope, h2.data());
    dense_rows(h2.data(), b - a, n2, w3.data_ptr<float>(), b3.data_ptr<float>(), kPad, 0.0f, o.data());
    for (int64_t r = 0; r < b - a; ++r)
      std::copy(o.begin() + r * kPad, o.begin() + r * kPad + kNetOutputs, out + (a + r) * kNetOutputs);
  });
}

void PoseNetImpl::cluster_pool_rows(const float* z, const int64_t* begin, int64_t count,
                                    float* global) const {
  const auto c = [](const torch::Tensor& t) { return t.detach().contiguous(); };
  const torch::Tensor w1 = c(cluster1_w_), b1 = c(cluster1_b_), w2 = c(cluster2_w_), b2 = c(cluster2_b_);
  const int in = static_cast<int>(w1.size(0));
  // The bias is added after the max, as the training kernels do (the product's sum starts from 0).
  const std::vector<float> zero(kGlobalPooled, 0.0f);
  at::parallel_for(0, count, 8, [&](int64_t a, int64_t b) {
    std::vector<float> h, y;
    for (int64_t i = a; i < b; ++i) {
      const int64_t rows = begin[i + 1] - begin[i];
      h.resize(rows * kClusterWidth);
      y.resize(rows * kGlobalPooled);
      dense_rows(z + begin[i] * in, rows, in, w1.data_ptr<float>(), b1.data_ptr<float>(), kClusterWidth,
                 kLeakySlope, h.data());
      dense_rows(h.data(), rows, kClusterWidth, w2.data_ptr<float>(), zero.data(), kGlobalPooled, 0.0f,
                 y.data());
      float* g = global + i * kGlobalPooled;
      std::copy(y.begin(), y.begin() + kGlobalPooled, g);
      for (int64_t r = 1; r < rows; ++r)
        for (int ch = 0; ch < kGlobalPooled; ++ch) g[ch] = std::max(g[ch], y[r * kGlobalPooled + ch]);
      for (int ch = 0; ch < kGlobalPooled; ++ch) g[ch] += b2.data_ptr<float>()[ch];
    }
  });
}

torch::Tensor predicted_keypoints(const torch::Tensor& out, const torch::Tensor& keypoints_obj,
                                  NetArch arch) {
  torch::Tensor q = out.slice(1, 0, 4);
  q = q / q.norm(2, {1}, true).clamp_min(1e-8);
  const torch::Tensor w = q.select(1, 0), x = q.select(1, 1), y = q.select(1, 2), z = q.select(1, 3);
  const torch::Tensor R = torch::stack({1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                                        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                                        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)},
                                       1)
                              .view({-1, 3, 3});
  const Eigen::Vector3d lo = translation_min(arch), hi = translation_max(arch);
  const torch::Tensor t_lo = torch::tensor({lo.x(), lo.y(), lo.z()}, torch::kFloat32);
  const torch::Tensor t_span =
      torch::tensor({hi.x() - lo.x(), hi.y() - lo.y(), hi.z() - lo.z()}, torch::kFloat32);
  const torch::Tensor t = (out.slice(1, 4, 7) + 0.5) * t_span + t_lo;
  return torch::matmul(keypoints_obj, R.transpose(1, 2)) + t.unsqueeze(1);
}

torch::Tensor reconstruction_loss(const torch::Tensor& out, const torch::Tensor& keypoints_obj,
                                  const torch::Tensor& target, NetArch arch) {
  return (predicted_keypoints(out, keypoints_obj, arch) - target).norm(2, {2}).mean();
}

NetParams params_of(const PoseNet& net) {
  NetParams params(net->arch(), net->num_keypoints());
  std::map<std::string, std::vector<float>*> by_name;
  for (auto& t : params.tensors()) by_name[t.first] = t.second;
  for (const auto& p : net->named_parameters()) {
    std::vector<float>* dst = by_name.at(p.key());
    const torch::Tensor t = p.value().detach().contiguous();
    if (static_cast<size_t>(t.numel()) != dst->size())
      throw std::logic_error("params_of: parameter '" + p.key() + "' has an unexpected size");
    std::copy(t.data_ptr<float>(), t.data_ptr<float>() + t.numel(), dst->begin());
  }
  return params;
}

void set_params(PoseNet& net, const NetParams& params) {
  std::map<std::string, const std::vector<float>*> by_name;
  for (const auto& t : params.tensors()) by_name[t.first] = t.second;
  torch::NoGradGuard no_grad;
  for (auto& p : net->named_parameters()) {
    const std::vector<float>* src = by_name.at(p.key());
    if (static_cast<size_t>(p.value().numel()) != src->size() || !p.value().is_contiguous())
      throw std::logic_error("set_params: parameter '" + p.key() + "' has an unexpected size");
    std::copy(src->begin(), src->end(), p.value().data_ptr<float>());
  }
}

double reference_loss_and_gradients(const NetParams& params, const float* input, const float* target,
                                    const float* keypoints, BatchShape shape, NetParams* grads) {
  PoseNet net(params.arch, params.num_keypoints);
  set_params(net, params);
  const bool generic = params.arch == NetArch::kGeneric;
  const int64_t B = shape.batch, n = generic ? shape.clusters : params.num_keypoints;
  const torch::Tensor x = torch::from_blob(const_cast<float*>(input), {B, n, shape.m, params.in_dim});
  const torch::Tensor y = torch::from_blob(const_cast<float*>(target), {B, n, 3});
  const torch::Tensor kp = generic ? torch::from_blob(const_cast<float*>(keypoints), {B, n, 3})
                                   : torch::from_blob(const_cast<float*>(keypoints), {n, 3});
  torch::AutoGradMode grad_mode(true);
  torch::Tensor loss = reconstruction_loss(net->forward(x), kp, y, params.arch);
  loss.backward();
  std::map<std::string, std::vector<float>*> by_name;
  for (auto& t : grads->tensors()) by_name[t.first] = t.second;
  for (const auto& p : net->named_parameters()) {
    const torch::Tensor g = p.value().grad().contiguous();
    std::copy(g.data_ptr<float>(), g.data_ptr<float>() + g.numel(), by_name.at(p.key())->begin());
  }
  return loss.item<double>();
}

void reference_adam_step(NetParams* params, const NetParams& grads, double lr, AdamState* state) {
  PoseNet net(params->arch, params->num_keypoints);
  set_params(net, *params);
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(lr));
  const auto g = grads.tensors();
  const auto m = state->exp_avg.tensors(), v = state->exp_avg_sq.tensors();
  auto tensor = [](const std::vector<float>& a) {
    return torch::from_blob(const_cast<float*>(a.data()), {static_cast<int64_t>(a.size())}).clone();
  };
  size_t i = 0;
  for (auto& p : net->named_parameters()) {
    p.value().mutable_grad() = tensor(*g[i].second).view(p.value().sizes());
    if (state->step > 0) {
      auto st = std::make_unique<torch::optim::AdamParamState>();
      st->step(state->step);
      st->exp_avg(tensor(*m[i].second).view(p.value().sizes()));
      st->exp_avg_sq(tensor(*v[i].second).view(p.value().sizes()));
      adam.state()[c10::guts::to_string(p.value().unsafeGetTensorImpl())] = std::move(st);
    }
    ++i;
  }
  adam.step();
  *params = params_of(net);
  i = 0;
  for (auto& p : net->named_parameters()) {
    auto& st = static_cast<torch::optim::AdamParamState&>(
        *adam.state()[c10::guts::to_string(p.value().unsafeGetTensorImpl())]);
    const torch::Tensor a = st.exp_avg().contiguous(), b = st.exp_avg_sq().contiguous();
    std::copy(a.data_ptr<float>(), a.data_ptr<float>() + a.numel(), m[i].second->begin());
    std::copy(b.data_ptr<float>(), b.data_ptr<float>() + b.numel(), v[i].second->begin());
    ++i;
  }
  ++state->step;
}

std::string module_to_bytes(const PoseNet& net) {
  torch::serialize::OutputArchive archive;
  net->save(archive);
  std::ostringstream os;
  archive.save_to(os);
  return os.str();
}

void module_from_bytes(PoseNet& net, const std::string& bytes, const std::string& source) {
  torch::serialize::InputArchive archive;
  try {
    std::istringstream is(bytes);
    archive.load_from(is);
  } catch (const std::exception& e) {
    throw std::runtime_error(source + ": unreadable network parameters (" +
                             std::string(e.what()).substr(0, 200) + ")");
  }
  torch::NoGradGuard no_grad;
  for (auto& p : net->named_parameters()) {
    torch::Tensor t;
    try {
      archive.read(p.key(), t);
    } catch (const std::exception&) {
      throw std::runtime_error(source + ": the network parameters lack '" + p.key() + "'");
    }
    if (!t.defined() || t.sizes() != p.value().sizes() || t.scalar_type() != p.value().scalar_type())
      throw std::runtime_error(source + ": parameter '" + p.key() + "' has the wrong shape or type for a " +
                               to_string(net->arch()) + " network");
    p.value().copy_(t);
  }
}

LoadedNet load_weights(const std::string& path) {
  const NetFile file = read_net_file(path);
  if (file.kind != "weights")
    throw std::runtime_error(
        path + ": holds a '" + file.kind +
        "', not network weights (a checkpoint is resumed with `pnpbench train --resume`)");
  LoadedNet loaded;
  try {
    loaded.contract.arch = parse_net_arch(file.get("arch"));
    loaded.contract.corr_type = parse_corr_type(file.get("corr_type"));
    loaded.contract.scene = scene_of_entries(file.meta);
    const std::string normalisation = net_normalisation(loaded.contract.arch);
    if (file.get("normalisation") != normalisation)
      throw std::runtime_error("inputs normalised as '" + file.get("normalisation") +
                               "', this build encodes '" + normalisation + "'");
    if (loaded.contract.arch == NetArch::kGeneric) {
      NetContract& c = loaded.contract;
      c.keypoint_scale_min = parse_real(file.get("keypoint_scale_min"), "keypoint_scale_min", 0, 1e6);
      c.keypoint_scale_max = parse_real(file.get("keypoint_scale_max"), "keypoint_scale_max", 0, 1e6);
      if (!(c.keypoint_scale_min > 0 && c.keypoint_scale_min <= c.keypoint_scale_max))
        throw std::runtime_error("keypoint_scale_min and keypoint_scale_max must satisfy 0 < min <= max");
    }
    const int n = static_cast<int>(parse_integer(file.get("num_keypoints"), "num_keypoints", 1, 1000));
    // A generic network serves any cluster count: its num_keypoints is the largest of its training (a
    // family's count_max, else its scene's), within the counts it can serve; the others, their scene's.
    if (loaded.contract.arch == NetArch::kGeneric) {
      if (n < kGenericMinClusters || n > kGenericMaxClusters)
        throw std::runtime_error("num_keypoints " + std::to_string(n) + " is outside the " +
                                 std::to_string(kGenericMinClusters) + " to " +
                                 std::to_string(kGenericMaxClusters) + " clusters a generic network serves");
    } else if (n != static_cast<int>(loaded.contract.scene.keypoints.size()))
      throw std::runtime_error("num_keypoints " + std::to_string(n) + " differs from the " +
                               std::to_string(loaded.contract.scene.keypoints.size()) +
                               " keypoints of scene '" + loaded.contract.scene.name + "'");
    loaded.net = PoseNet(loaded.contract.arch, n);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  module_from_bytes(loaded.net, file.payload, path);
  loaded.net->eval();
  loaded.meta = file.meta;
  return loaded;
}

void save_weights(const PoseNet& net, const NetContract& contract, std::map<std::string, std::string> meta,
                  const std::string& path) {
  NetFile file;
  file.kind = "weights";
  file.meta = std::move(meta);
  file.meta["arch"] = to_string(contract.arch);
  file.meta["corr_type"] = to_string(contract.corr_type);
  put_scene_entries(contract.scene, &file.meta);
  file.meta["normalisation"] = net_normalisation(contract.arch);
  file.meta["num_keypoints"] = std::to_string(net->num_keypoints());
  if (contract.arch == NetArch::kGeneric) {
    file.meta["keypoint_scale_min"] = toml_double(contract.keypoint_scale_min);
    file.meta["keypoint_scale_max"] = toml_double(contract.keypoint_scale_max);
  }
  file.payload = module_to_bytes(net);
  write_net_file(file, path);
}

void infer(const PoseNet& net, const NetContract& contract, const Problem* const* problems, int count,
           float* out, const LocalMlp& mlp) {
  if (count == 0) return;
  const bool generic = contract.arch == NetArch::kGeneric;
  const int dim = net_input_dim(contract.arch);
  // Problem i's clusters are groups begin[i] .. begin[i + 1] - 1 (a generic network's problems may have
  // different numbers of clusters).
  std::vector<int64_t> begin(count + 1, 0);
  int m_pad = 1;
  for (int i = 0; i < count; ++i) {
    const int n = generic ? problems[i]->num_keypoints() : net->num_keypoints();
    begin[i + 1] = begin[i] + n;
    for (int k = 0; k < n; ++k) m_pad = std::max(m_pad, problems[i]->cluster_size(k));
  }
  const size_t per_cluster = static_cast<size_t>(m_pad) * dim;
  std::vector<float> input(per_cluster * begin[count]);
  at::parallel_for(0, count, 16, [&](int64_t a, int64_t b) {
    for (int64_t i = a; i < b; ++i)
      encode_problem(*problems[i], contract.arch, m_pad, input.data() + per_cluster * begin[i]);
  });
  // Grouped and generic: one pooled row per cluster, in keypoint order; ungrouped: one per problem.
  const bool grouped = contract.arch == NetArch::kGrouped || generic;
  const int64_t groups = grouped ? begin[count] : count, m = grouped ? m_pad : begin[count] / count * m_pad;
  const int64_t width = mlp.pooled_dim();
  std::vector<float> pooled(groups * width);
  at::parallel_for(0, groups, grouped ? 8 : 1, [&](int64_t a, int64_t b) {
    mlp.pool(input.data() + a * m * dim, b - a, m, pooled.data() + a * width);
  });
  if (!generic) return net->global_forward_rows(pooled.data(), count, out);
  // [cluster feature, keypoint] per cluster, the keypoint from the cluster's first input row.
  const int64_t zw = width + 3;
  std::vector<float> z(groups * zw), global(static_cast<size_t>(count) * kGlobalPooled);
  for (int64_t g = 0; g < groups; ++g) {
    std::copy(pooled.begin() + g * width, pooled.begin() + (g + 1) * width, z.begin() + g * zw);
    std::copy(input.begin() + g * per_cluster, input.begin() + g * per_cluster + 3,
              z.begin() + g * zw + width);
  }
  net->cluster_pool_rows(z.data(), begin.data(), count, global.data());
  net->global_forward_rows(global.data(), count, out);
}

void set_torch_threads(int threads) {
  static std::once_flag once;
  std::call_once(once, [] {
    // The activations of a training batch are tens of MB. glibc serves such blocks by mmap and returns them
    // on free, so every step would fault fresh zero pages in (half of all time, measured); keep them.
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    try {
      at::set_num_interop_threads(1);
    } catch (const std::exception&) {
      // Already fixed by an earlier parallel call; harmless.
    }
  });
  if (threads > 0 && torch::get_num_threads() != threads) torch::set_num_threads(threads);
}

}  // namespace pnpbench

#include "nets/net_solvers.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <utility>
#include <vector>

#include "nets/hybrid_lm.h"
#include "nets/pose_net.h"
#include "synth/generator.h"
#include "synth/scene.h"

#ifndef PNPBENCH_SOURCE_DIR
#error "PNPBENCH_SOURCE_DIR must name the source tree (set by nets/CMakeLists.txt)"
#endif

namespace pnpbench {
namespace {

constexpr int kInferenceBatch = 256;

// The (named scene, correspondence type) pairs a learned solver looks for shipped weights of, in this order:
// every named scene (synth/scene.h; the paper scene's files are required, the others optional), point then
// vector. The generic network serves every scene: its files are those of the paper scene's name,
// net-generic-TYPE.pnw.
std::vector<std::pair<std::string, CorrType>> shipped_contracts(NetArch arch) {
  std::vector<std::pair<std::string, CorrType>> contracts;
  const std::vector<std::string> scenes =
      arch == NetArch::kGeneric ? std::vector<std::string>{"paper"} : scene_names();
  for (const std::string& scene : scenes)
    for (const CorrType type : {CorrType::kPoint, CorrType::kVector}) contracts.emplace_back(scene, type);
  return contracts;
}
constexpr int kMaxInferenceBatch = 4096;

class NetSolver : public Solver {
 public:
  NetSolver(std::string name, std::vector<LoadedNet> nets, int batch, Precision precision)
      : name_(std::move(name)), nets_(std::move(nets)), batch_(batch) {
    for (const LoadedNet& net : nets_) mlps_.push_back(net.net->local_mlp(precision));
  }

  std::string name() const override { return name_; }

  bool accepts(CorrType type) const override { return find(type) != nullptr; }

  Estimate solve(const Problem& problem) const override {
    return do_solve_batch({&problem}, 1, PoseValidity::kRaw).front();
  }

 protected:
  // The network's poses as decoded; solve_batch judges them (a non-finite one is a failure there). Each
  // problem goes to the first network whose contract it fits (its correspondence type and its scene); a
  // problem that fits none fails with the reason (the two scenes, where they differ). The network reads only
  // the candidates that carry evidence (net_format.h).
  std::vector<Estimate> do_solve_batch(const std::vector<const Problem*>& problems, int threads,
                                       PoseValidity) const override {
    set_torch_threads(threads > 0 ? threads : 1);
    std::vector<Estimate> out(problems.size());
    std::vector<std::vector<size_t>> todo(nets_.size());
    for (size_t i = 0; i < problems.size(); ++i) {
      std::string defect = problems[i]->validate();
      if (defect.empty()) {
        const int which = pick(*problems[i], &defect);
        if (which >= 0) todo[which].push_back(i);
      }
      if (!defect.empty()) out[i].message = name_ + ": " + defect;
    }
    std::vector<float> raw;
    std::vector<const Problem*> chunk;
    std::vector<Problem> kept;  // the problems with candidates that carry no evidence, without those
    for (size_t which = 0; which < nets_.size(); ++which) {
      const LoadedNet& net = nets_[which];
      for (size_t b = 0; b < todo[which].size(); b += batch_) {
        const auto t0 = std::chrono::steady_clock::now();
        const size_t count = std::min<size_t>(batch_, todo[which].size() - b);
        chunk.clear();
        kept.clear();
        kept.reserve(count);  // chunk points into it
        for (size_t i = 0; i < count; ++i) {
          const Problem* p = problems[todo[which][b + i]];
          if (!all_carry_evidence(*p)) {
            kept.push_back(evidence_only(*p));
            p = &kept.back();
          }
          chunk.push_back(p);
        }
        raw.resize(count * kNetOutputs);
        infer(net.net, net.contract, chunk.data(), static_cast<int>(count), raw.data(), mlps_[which]);
        const double ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() / count;
        for (size_t i = 0; i < count; ++i) {
          Estimate& e = out[todo[which][b + i]];
          const Pose pose = decode_pose(net.contract.arch, raw.data() + i * kNetOutputs, *chunk[i]);
          e.success = true;
          e.R = pose.R;
          e.t = pose.t;
          e.ms = ms;
        }
      }
    }
    return out;
  }

 private:
  const LoadedNet* find(CorrType type) const {
    for (const LoadedNet& n : nets_)
      if (n.contract.corr_type == type) return &n;
    return nullptr;
  }

  // The index of the first network whose contract `problem` fits, or -1 with the reason in *why: the
  // defect found by the first network of its correspondence type, or that there is none.
  int pick(const Problem& problem, std::string* why) const {
    why->clear();
    for (size_t k = 0; k < nets_.size(); ++k) {
      if (nets_[k].contract.corr_type != problem.corr_type) continue;
      std::string defect = nets_[k].contract.check(problem);
      if (defect.empty()) {
        why->clear();
        return static_cast<int>(k);
      }
      if (why->empty()) *why = std::move(defect);
    }
    if (why->empty()) *why = "no weights for " + to_string(problem.corr_type) + " correspondences";
    return -1;
  }

  std::string name_;
  std::vector<LoadedNet> nets_;
  std::vector<LocalMlp> mlps_;  // per net
  int batch_;
};

// Solver option `precision`: "fp32" (the default) or "bf16" (the shared MLP's products in bfloat16).
Precision parse_precision(const SolverParams& params) {
  const std::string p = params.get_string("precision", "fp32");
  if (p != "fp32" && p != "bf16")
    throw std::invalid_argument("solver option 'precision' must be \"fp32\" or \"bf16\", got \"" + p + "\"");
  return p == "bf16" ? Precision::kBf16 : Precision::kFp32;
}

std::string config_stem(NetArch arch) {
  std::string s = to_string(arch);
  std::replace(s.begin(), s.end(), '-', '_');
  return s;
}

LoadedNet load_for(NetArch arch, const std::string& path) {
  LoadedNet net = load_weights(path);
  if (net.contract.arch != arch)
    throw std::invalid_argument(path + ": holds a " + to_string(net.contract.arch) + " network, solver " +
                                solver_name(arch) + " needs a " + to_string(arch) + " one");
  return net;
}

std::unique_ptr<Solver> make_net_solver(NetArch arch, const SolverParams& params) {
  // A batch's network input is batch x 1600 x 7 floats, and its activations 128 times that.
  const int batch = params.get_int("batch", kInferenceBatch, 1, kMaxInferenceBatch);
  std::vector<LoadedNet> nets;
  if (params.has("weights")) {
    nets.push_back(load_for(arch, params.get_string("weights", "")));
  } else {
    std::string missing;
    for (const auto& [scene, type] : shipped_contracts(arch)) {
      const std::string path = default_weights_path(arch, type, scene);
      if (std::filesystem::exists(path)) {
        nets.push_back(load_for(arch, path));
      } else if (scene == "paper") {  // the other scenes' networks are optional
        missing += "\n  " + path + " (made by `" + default_weights_command(arch, type, scene) + "`)";
      }
    }
    if (nets.empty()) {
      std::string dirs;
      for (const std::string& dir : weights_dirs()) dirs += (dirs.empty() ? "" : ", ") + dir;
      throw std::invalid_argument(solver_name(arch) + ": no weights: option 'weights' is not set and no " +
                                  "shipped weight file exists (looked in " + dirs + "):" + missing);
    }
  }
  return std::make_unique<NetSolver>(solver_name(arch), std::move(nets), batch, parse_precision(params));
}

// The weight files make_net_solver(arch, params) loads, in the order it loads them.
std::vector<std::string> weight_files(NetArch arch, const SolverParams& params) {
  if (params.has("weights")) return {params.get_string("weights", "")};
  std::vector<std::string> paths;
  for (const auto& [scene, type] : shipped_contracts(arch))
    if (std::string path = default_weights_path(arch, type, scene); std::filesystem::exists(path))
      paths.push_back(std::move(path));
  return paths;
}

}  // namespace

std::vector<std::string> weights_dirs() {
  std::vector<std::string> dirs;
  if (const char* env = std::getenv("PNPBENCH_MODELS_DIR"); env != nullptr && *env != '\0') return {env};
  // An installed binary: PREFIX/bin/pnpbench reads PREFIX/share/pnpbench/models
  // (cmake/PnpbenchInstall.cmake).
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const std::filesystem::path installed = exe.parent_path().parent_path() / "share/pnpbench/models";
    if (std::filesystem::is_directory(installed, ec)) dirs.push_back(installed.string());
  }
  dirs.push_back(std::string(PNPBENCH_SOURCE_DIR) + "/results/models");
  return dirs;
}

// The stem of the shipped files and configs: net-ARCH-TYPE on the paper scene, net-ARCH-SCENE-TYPE on the
// other named ones.
std::string scene_infix(const std::string& scene) { return scene == "paper" ? "" : scene + "-"; }

std::string default_weights_path(NetArch arch, CorrType type, const std::string& scene) {
  const std::string file = solver_name(arch) + "-" + scene_infix(scene) + to_string(type) + ".pnw";
  const std::vector<std::string> dirs = weights_dirs();
  for (const std::string& dir : dirs)
    if (std::filesystem::exists(dir + "/" + file)) return dir + "/" + file;
  return dirs.back() + "/" + file;
}

std::string default_weights_command(NetArch arch, CorrType type, const std::string& scene) {
  std::string infix = scene_infix(scene);
  std::replace(infix.begin(), infix.end(), '-', '_');
  return "pnpbench train --config experiments/train_" + config_stem(arch) + "_" + infix + to_string(type) +
         ".toml";
}

void register_net_solvers(SolverRegistry& registry) {
  const char* const what[] = {
      "Grouped network g of Hu et al. 2020: per-cluster max-pool, pose regressed from the 8 cluster features",
      "Ungrouped ablation: 3D keypoint appended to each correspondence, one max-pool over all (128 wide)",
      "Ungrouped ablation with a 1024-wide pooled feature (width-matched to the grouped concatenation)",
      "Generic network, one set of weights for any object: clusters with their 3D keypoints (4 to 20, any "
      "order), a max-pool per cluster, a cluster MLP, a max-pool over the clusters"};
  const NetArch archs[] = {NetArch::kGrouped, NetArch::kUngrouped, NetArch::kUngroupedWide,
                           NetArch::kGeneric};
  // Loose guards for the property suite (max err3d over the diameter on its 10 noiseless problems), set with
  // the first 128 000-sample weights (grouped 0.335 point, 0.339 vector; ungrouped 1.24; wide 0.569); the
  // shipped networks are held to tight bounds by tests/test_solvers.cc, ShippedNetworks.
  // net-generic has no trained weights yet (issue 27): its bound is a placeholder as loose as ungrouped's.
  const double bound[] = {0.5, 1.6, 0.8, 1.6};
  for (int i = 0; i < 4; ++i) {
    const NetArch arch = archs[i];
    const std::string files =
        arch == NetArch::kGeneric
            ? "-TYPE.pnw, for every scene"
            : "-TYPE.pnw and, for the reference and planar scenes, " + solver_name(arch) + "-SCENE-TYPE.pnw";
    registry.add({solver_name(arch),
                  std::string(what[i]) + "; option weights=FILE (default results/models/" +
                      solver_name(arch) + files + "), precision=fp32|bf16",
                  {"weights", "batch", "precision"},
                  [arch](const SolverParams& p) { return make_net_solver(arch, p); },
                  bound[i],
                  /*learned=*/true,
                  [arch](const SolverParams& p) {
                    const std::vector<std::string> files = weight_files(arch, p);
                    return files.empty() ? std::string() : file_digest(files);
                  }});
  }
  register_hybrid_lm(registry);
}

namespace {

// A freshly initialised network of `arch` as its solver, and `problems` problems of the paper's scene at
// 5 px and 10 % outliers: what bench_inference and bench_latency time.
struct BenchSetup {
  std::unique_ptr<NetSolver> solver;
  std::vector<Problem> set;
  std::vector<const Problem*> ptrs;
};

BenchSetup bench_setup(NetArch arch, CorrType type, int problems, int threads, Precision precision) {
  set_torch_threads(threads);
  torch::manual_seed(0);
  LoadedNet net;
  net.contract = make_contract(arch, type, named_scene("paper"));
  net.net = PoseNet(arch, static_cast<int>(net.contract.scene.keypoints.size()));
  net.net->eval();
  std::vector<LoadedNet> nets;
  nets.push_back(std::move(net));
  BenchSetup b;
  b.solver = std::make_unique<NetSolver>(solver_name(arch), std::move(nets), kInferenceBatch, precision);
  GeneratorOptions opts;
  opts.corr_type = type;
  opts.noise_px = 5.0;
  opts.outlier_ratio = 0.1;
  for (int i = 0; i < problems; ++i) b.set.push_back(generate_problem(opts, 2020, 0, i));
  for (const Problem& p : b.set) b.ptrs.push_back(&p);
  // One batch first, so that no timing includes the first call's allocations.
  b.solver->solve_batch(
      std::vector<const Problem*>(b.ptrs.begin(), b.ptrs.begin() + std::min(problems, kInferenceBatch)),
      threads);
  return b;
}

void expect_solved(const std::vector<Estimate>& estimates, const char* what) {
  for (const Estimate& e : estimates)
    if (!e.success) throw std::runtime_error(std::string(what) + ": a solve failed: " + e.message);
}

}  // namespace

std::vector<double> bench_inference(NetArch arch, CorrType type, int problems, int threads, int repeats,
                                    Precision precision) {
  const BenchSetup b = bench_setup(arch, type, problems, threads, precision);
  std::vector<double> rates;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<Estimate> est = b.solver->solve_batch(b.ptrs, threads);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    expect_solved(est, "bench_inference");
    rates.push_back(problems / s);
  }
  return rates;
}

std::vector<double> bench_latency(NetArch arch, CorrType type, int problems, int threads,
                                  Precision precision) {
  const BenchSetup b = bench_setup(arch, type, problems, threads, precision);
  std::vector<double> ms;
  for (const Problem* p : b.ptrs) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<Estimate> est = b.solver->solve_batch({p}, threads);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    expect_solved(est, "bench_latency");
  }
  return ms;
}

}  // namespace pnpbench

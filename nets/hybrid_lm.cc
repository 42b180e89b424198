#include "nets/hybrid_lm.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>
#include <utility>

#include "solvers/lm_refine.h"

namespace pnpbench {
namespace {

constexpr const char* kNetPrefix = "net_";
constexpr const char* kRansacPrefix = "ransac_";

bool starts_with(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }

class HybridLmSolver final : public Solver {
 public:
  HybridLmSolver(std::unique_ptr<Solver> net, std::unique_ptr<Solver> ransac, const LmRefineOptions& lm)
      : net_(std::move(net)), ransac_(std::move(ransac)), lm_(lm) {
    // Two bases of one name would share their tags: then each is named with its option.
    net_label_ = net_->name();
    ransac_label_ = ransac_->name();
    if (net_label_ == ransac_label_) {
      net_label_ += " (net_solver)";
      ransac_label_ += " (ransac_solver)";
    }
  }

  std::string name() const override { return kHybridLmName; }
  bool accepts(CorrType type) const override { return type == CorrType::kPoint; }
  Estimate solve(const Problem& problem) const override {
    return do_solve_batch({&problem}, 1, PoseValidity::kRaw).front();
  }

  std::string level_warning(const std::map<std::string, int64_t>& counts, int64_t problems) const override {
    std::string out;
    for (const auto& [label, cure] :
         {std::pair<std::string, std::string>{net_label_,
                                              "on a scene of your own set net_solver = net-generic, or give "
                                              "net_weights the scene's own network"},
          {ransac_label_, "check its ransac_* options"}}) {
      const auto it = counts.find(failed_tag(label));
      if (problems <= 0 || it == counts.end() || it->second < problems) continue;
      const std::string other = label == net_label_ ? ransac_label_ : net_label_;
      out += std::string(out.empty() ? "" : "; ") + kHybridLmName + ": its base " + label + " failed all " +
             std::to_string(problems) + " problems: every pose is " + other + "'s, refined (each problem's " +
             "message says why " + label + " failed); " + cure;
    }
    return out;
  }

 protected:
  // Both bases keep their batched paths (the network's batched inference); refinement and the choice run
  // per problem. Under kChecked the bases and the refined candidates obey the validity rule, so that the
  // choice is between valid poses only.
  std::vector<Estimate> do_solve_batch(const std::vector<const Problem*>& problems, int threads,
                                       PoseValidity validity) const override {
    const std::vector<Estimate> net = net_->solve_batch(problems, threads, validity);
    const std::vector<Estimate> ransac = ransac_->solve_batch(problems, threads, validity);
    std::vector<Estimate> out(problems.size());
    const long n = static_cast<long>(problems.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads > 0 ? threads : 1)
    for (long i = 0; i < n; ++i) {
      const auto start = std::chrono::steady_clock::now();
      out[i] = choose(*problems[i], net[i], ransac[i], validity);
      out[i].ms = net[i].ms + ransac[i].ms +
                  std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    }
    return out;
  }

 private:
  static std::string kept_tag(const std::string& label) { return "kept " + label; }
  static std::string failed_tag(const std::string& label) { return label + " failed"; }

  // The refined candidate of lower robust cost; on a tie the RANSAC one. A base that failed (or whose
  // refined pose did) is named with its reason in the message, whether or not the other's pose is kept, and
  // the tags say which base's pose was kept and which failed.
  Estimate choose(const Problem& problem, const Estimate& net, const Estimate& ransac,
                  PoseValidity validity) const {
    Estimate best;
    double best_cost = std::numeric_limits<double>::infinity();
    std::string why, best_label;
    std::vector<std::string> failed;
    bool any_invalid = false;
    const std::pair<const std::string*, const Estimate*> candidates[] = {{&ransac_label_, &ransac},
                                                                         {&net_label_, &net}};
    for (const auto& [label, base] : candidates) {
      Estimate refined;
      try {
        refined = refine_pose_lm(problem, *base, lm_);
      } catch (const std::exception& e) {
        refined = Estimate{};
        refined.message = failure_message(e);
      }
      apply_pose_validity(problem, validity, &refined);
      if (!refined.success) {
        any_invalid = any_invalid || refined.invalid;
        why += (why.empty() ? "" : "; ") + *label +
               " failed: " + (refined.message.empty() ? "no pose" : refined.message);
        failed.push_back(failed_tag(*label));
        continue;
      }
      const double cost = lm_robust_cost(problem, refined.pose(), lm_);
      if (!best.success || cost < best_cost) {
        best = refined;
        best_cost = cost;
        best_label = *label;
      }
    }
    if (!best.success) {
      best.message = std::string(kHybridLmName) + ": both bases failed: " + why;
      best.invalid = any_invalid;  // it failed for want of a valid pose
    } else {
      if (!why.empty())
        best.message = (best.message.empty() ? "" : best.message + "; ") + kHybridLmName + ": kept " +
                       best_label + "'s pose; " + why;
      best.tags.push_back(kept_tag(best_label));
    }
    best.tags.insert(best.tags.end(), failed.begin(), failed.end());
    return best;
  }

  std::unique_ptr<Solver> net_, ransac_;
  std::string net_label_, ransac_label_;
  LmRefineOptions lm_;
};

std::unique_ptr<Solver> make_base(const SolverRegistry& registry, const std::string& role,
                                  const std::string& name, const SolverParams& params) {
  const std::string where = std::string("solver '") + kHybridLmName + "', option '" + role + "solver': ";
  const std::string suffix = kLmSuffix;
  if (name == kHybridLmName ||
      (name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0))
    throw std::invalid_argument(where + "'" + name + "' is refined already; name the unrefined solver (" +
                                kHybridLmName + " refines both bases itself)");
  std::unique_ptr<Solver> solver;
  try {
    solver = registry.make(name, params);
  } catch (const std::exception& e) {
    throw std::invalid_argument(where + e.what() + " (its options are given as " + role + "KEY)");
  }
  if (!solver->accepts(CorrType::kPoint))
    throw std::invalid_argument(where + "'" + name + "' takes no point correspondences");
  return solver;
}

// hybrid-lm's options split by role: the two bases' names and options, and the LM's.
struct HybridParams {
  std::string net_name = "net-grouped", ransac_name = "ransac-epnp";
  SolverParams net, ransac, lm;
};

HybridParams split_params(const SolverParams& params) {
  HybridParams h;
  for (const auto& [key, value] : params.values) {
    if (key == std::string(kNetPrefix) + "solver") {
      h.net_name = value;
    } else if (key == std::string(kRansacPrefix) + "solver") {
      h.ransac_name = value;
    } else if (starts_with(key, kNetPrefix)) {
      h.net.values[key.substr(std::string(kNetPrefix).size())] = value;
    } else if (starts_with(key, kRansacPrefix)) {
      h.ransac.values[key.substr(std::string(kRansacPrefix).size())] = value;
    } else {
      h.lm.values[key] = value;  // the registry admits only the declared keys: these are lm_*
    }
  }
  return h;
}

std::unique_ptr<Solver> make_hybrid_lm(const SolverRegistry& registry, const SolverParams& params) {
  const HybridParams h = split_params(params);
  const std::string &net_name = h.net_name, &ransac_name = h.ransac_name;
  const SolverParams &net_params = h.net, &ransac_params = h.ransac, &lm_params = h.lm;
  LmRefineOptions lm;
  try {
    lm = LmRefineOptions::from_params(lm_params);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("solver '") + kHybridLmName + "': " + e.what());
  }
  return std::make_unique<HybridLmSolver>(make_base(registry, kNetPrefix, net_name, net_params),
                                          make_base(registry, kRansacPrefix, ransac_name, ransac_params), lm);
}

}  // namespace

void register_hybrid_lm(SolverRegistry& registry) {
  std::set<std::string> base_keys;
  for (const SolverInfo& info : registry.list())
    base_keys.insert(info.option_keys.begin(), info.option_keys.end());
  std::vector<std::string> keys = {std::string(kNetPrefix) + "solver", std::string(kRansacPrefix) + "solver"};
  for (const char* prefix : {kNetPrefix, kRansacPrefix})
    for (const std::string& k : base_keys) keys.push_back(prefix + k);
  for (const std::string& k : LmRefineOptions::keys()) keys.push_back(k);
  SolverInfo info{
      kHybridLmName,
      "net_solver (default net-grouped) and ransac_solver (default ransac-epnp), each refined by the "
      "robust LM of +lm; keeps the pose of lower robust cost over all correspondences; net_KEY and "
      "ransac_KEY pass KEY to that base, lm_* as for +lm; fails only when both bases fail",
      keys, [&registry](const SolverParams& p) { return make_hybrid_lm(registry, p); }};
  // Its RANSAC base is its robust estimator: a sweep's [budget] reaches it as ransac_KEY.
  info.budget_base = [](const SolverParams& p) {
    return std::make_pair(std::string(kRansacPrefix), split_params(p).ransac_name);
  };
  // Learned through its network base: `reproduce --cache` keys its rows by that base's weights.
  info.learned = true;
  info.weights_digest = [&registry](const SolverParams& p) {
    const HybridParams h = split_params(p);
    return registry.weights_digest(h.net_name, h.net) + registry.weights_digest(h.ransac_name, h.ransac);
  };
  registry.add(std::move(info));
}

}  // namespace pnpbench

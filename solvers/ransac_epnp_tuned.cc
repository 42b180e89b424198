#include "solvers/ransac_epnp_tuned.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <sstream>
#include <stdexcept>

#include "solvers/opencv_pnp.h"

namespace pnpbench {

std::string RansacTuningOptions::check() const {
  if (tuning_samples < 1) return "tuning_samples must be at least 1";
  if (iterations.empty() || (thresholds_px.empty() && threshold_sigmas.empty()))
    return "the tuning grid is empty";
  return "";
}

RansacTuningOptions RansacTuningOptions::from_params(const SolverParams& params) {
  RansacTuningOptions o;
  // Every tuning problem is held in memory and solved once per grid point per level.
  o.tuning_samples = params.get_int("tuning_samples", o.tuning_samples, 1, 10000);
  const std::string err = o.check();
  if (!err.empty()) throw std::invalid_argument(err);
  return o;
}

namespace {

// What a problem scores: err3d, capped at one diameter so that a wild pose weighs no more than a failure.
double capped_err3d(const Problem& p, const Estimate& e) {
  return e.success ? std::min(1.0, p.pose_distance(e.pose(), p.cam_from_obj)) : 1.0;
}

bool is_bad(double err) { return err > kTuningGrossErr3d; }  // a failure scores 1

constexpr int kMinPairedProblems = 20;

TuningScore score_of(std::vector<double> err) {
  TuningScore s;
  for (double v : err) s.bad += is_bad(v);
  std::vector<double> sorted = err;
  std::sort(sorted.begin(), sorted.end());
  const size_t cut = sorted.size() / 10;
  double sum = 0;
  for (size_t i = cut; i < sorted.size() - cut; ++i) sum += sorted[i];  // in sorted order: thread-free
  s.trimmed = sum / static_cast<double>(sorted.size() - 2 * cut);
  s.err = std::move(err);
  return s;
}

}  // namespace

bool ransac_stopped_early(const OpenCvRansacOptions& options, int inliers, int correspondences) {
  // OpenCV 4.6's RANSACPointSetRegistrator::run (calib3d/src/ptsetreg.cpp): its generator is seeded afresh
  // on every call, and its iteration bound falls to RANSACUpdateNumIters(confidence, outlier share, model
  // points, bound) as the best consensus grows; solvePnPRansac's EPnP draws 5-point samples and returns
  // the best consensus as its inliers. A run whose final bound fell below its cap stopped there, and a run
  // with a higher cap draws the same samples and stops at the same one.
  if (inliers <= 0 || correspondences <= 0) return false;
  const double inlier_share = std::min(1.0, static_cast<double>(inliers) / correspondences);
  const double num = std::log(std::max(1.0 - options.confidence, std::numeric_limits<double>::min()));
  const double denom_arg = 1.0 - std::pow(inlier_share, 5);
  if (denom_arg < std::numeric_limits<double>::min()) return true;  // every point an inlier: bound 0
  const double denom = std::log(denom_arg);
  return denom < 0 && -num < options.iterations * (-denom);
}

namespace {

class RansacEpnpTunedSolver final : public Solver {
 public:
  std::string name() const override { return "ransac-epnp-tuned"; }
  bool accepts(CorrType type) const override { return type == CorrType::kPoint; }
  Estimate solve(const Problem& problem) const override {
    return opencv_ransac_pnp(problem, cv::SOLVEPNP_EPNP, OpenCvRansacOptions{});
  }
};

std::string exact(double v) {
  std::ostringstream s;
  s.precision(17);  // round-trips: the level is solved with exactly the threshold tuned
  s << v;
  return s.str();
}

}  // namespace

bool beats_default(const TuningScore& c, const TuningScore& d) {
  if (c.bad > d.bad || c.err.size() != d.err.size()) return false;
  // The problems bad for exactly one of the two, and the paired differences on those good for both.
  int only_d = 0, only_c = 0;
  double sum = 0, sum_sq = 0;
  int both_good = 0;
  for (size_t i = 0; i < c.err.size(); ++i) {
    const bool bc = is_bad(c.err[i]), bd = is_bad(d.err[i]);
    only_d += bd && !bc;
    only_c += bc && !bd;
    if (bc || bd) continue;
    const double diff = d.err[i] - c.err[i];
    sum += diff;
    sum_sq += diff * diff;
    ++both_good;
  }
  if (both_good > 0 && sum < 0) return false;  // worse where both are good
  const int discordant = only_d + only_c;
  const bool fewer_bad = discordant > 0 && only_d - only_c > 2 * std::sqrt(static_cast<double>(discordant));
  if (fewer_bad) return true;
  if (both_good < kMinPairedProblems)
    return false;  // a paired standard error of a few problems means nothing
  const double mean = sum / both_good;
  const double var = std::max(0.0, (sum_sq - both_good * mean * mean) / (both_good - 1));
  return mean > 2 * std::sqrt(var / both_good);
}

std::unique_ptr<Solver> make_ransac_epnp_tuned(const RansacTuningOptions&) {
  return std::make_unique<RansacEpnpTunedSolver>();
}

LevelTuning tune_ransac_epnp(const RansacTuningOptions& options, const GeneratorOptions& level,
                             uint64_t tuning_seed, int threads) {
  std::vector<Problem> tuning(options.tuning_samples);
  for (int i = 0; i < options.tuning_samples; ++i) tuning[i] = generate_problem(level, tuning_seed, 0, i);
  // One candidate on every tuning problem. `previous` (the same threshold at fewer iterations) saves the
  // problems on which that run stopped before its cap: their result cannot change (ransac_stopped_early).
  struct Run {
    TuningScore score;
    std::vector<char> capped;  // the solve ran into its iteration cap, or failed
  };
  const auto run = [&](const OpenCvRansacOptions& o, const Run* previous) {
    std::vector<double> err(tuning.size());
    std::vector<char> capped(tuning.size(), 1);
    const long n = static_cast<long>(tuning.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads > 0 ? threads : 1)
    for (long i = 0; i < n; ++i) {
      if (previous && !previous->capped[i]) {
        err[i] = previous->score.err[i];
        capped[i] = 0;
        continue;
      }
      Estimate e;
      try {
        e = opencv_ransac_pnp(tuning[i], cv::SOLVEPNP_EPNP, o);
      } catch (const std::exception&) {
        e.success = false;
      }
      err[i] = capped_err3d(tuning[i], e);
      capped[i] = !e.success || !ransac_stopped_early(o, e.inliers, static_cast<int>(tuning[i].corrs.size()));
    }
    return Run{score_of(std::move(err)), std::move(capped)};
  };

  const OpenCvRansacOptions fallback;  // OpenCV's defaults: the pair to beat
  // A threshold below the smallest multiple of sigma drops most inliers: no number of iterations finds
  // their consensus, and trying would cost the most. (The default pair is scored whatever its threshold.)
  const double floor_px = options.threshold_sigmas.empty()
                              ? 0.0
                              : level.noise_px * *std::min_element(options.threshold_sigmas.begin(),
                                                                   options.threshold_sigmas.end());
  std::vector<double> thresholds;
  for (double t : options.thresholds_px)
    if (t >= floor_px) thresholds.push_back(t);
  for (double k : options.threshold_sigmas)
    if (level.noise_px > 0) thresholds.push_back(k * level.noise_px);
  if (fallback.reprojection_px >= floor_px) thresholds.push_back(fallback.reprojection_px);
  std::sort(thresholds.begin(), thresholds.end());
  thresholds.erase(std::unique(thresholds.begin(), thresholds.end()), thresholds.end());
  std::vector<int> iterations = options.iterations;
  std::sort(iterations.begin(), iterations.end());

  struct Candidate {
    OpenCvRansacOptions o;
    TuningScore s;
  };
  std::vector<Candidate> candidates;
  const Candidate* baseline = nullptr;
  for (double threshold : thresholds) {
    if (threshold > kMaxThresholdPx) continue;
    int last_bad = -1;
    Run last;
    for (int it : iterations) {
      OpenCvRansacOptions o = fallback;
      o.iterations = it;
      o.reprojection_px = threshold;
      last = run(o, last_bad >= 0 ? &last : nullptr);
      const int bad = last.score.bad;
      candidates.push_back({o, last.score});
      // More iterations only while they still cut the bad problems (and there are any left to cut).
      if (bad == 0 || (last_bad >= 0 && bad >= last_bad)) break;
      last_bad = bad;
    }
  }
  // The default pair is always scored, however the pruning went.
  const auto is_default = [&](const OpenCvRansacOptions& o) {
    return o.iterations == fallback.iterations && o.reprojection_px == fallback.reprojection_px;
  };
  if (std::none_of(candidates.begin(), candidates.end(), [&](const Candidate& c) { return is_default(c.o); }))
    candidates.push_back({fallback, run(fallback, nullptr).score});
  for (const Candidate& c : candidates)
    if (is_default(c.o)) baseline = &c;

  // Ranked by (bad, trimmed), the cheaper (fewer iterations, then lower threshold) first on a tie.
  std::vector<const Candidate*> ranked;
  for (const Candidate& c : candidates) ranked.push_back(&c);
  std::stable_sort(ranked.begin(), ranked.end(), [](const Candidate* a, const Candidate* b) {
    if (a->s.bad != b->s.bad) return a->s.bad < b->s.bad;
    if (a->s.trimmed != b->s.trimmed) return a->s.trimmed < b->s.trimmed;
    if (a->o.iterations != b->o.iterations) return a->o.iterations < b->o.iterations;
    return a->o.reprojection_px < b->o.reprojection_px;
  });
  const Candidate* chosen = baseline;
  for (const Candidate* c : ranked) {
    if (c == baseline) break;  // the rest rank below the default
    if (beats_default(c->s, baseline->s)) {
      chosen = c;
      break;
    }
  }

  LevelTuning out;
  out.solver = "ransac-epnp";
  out.params.values["iterations"] = std::to_string(chosen->o.iterations);
  out.params.values["reprojection_px"] = exact(chosen->o.reprojection_px);
  std::ostringstream note;
  note << "iterations=" << chosen->o.iterations << ";reprojection_px=" << chosen->o.reprojection_px
       << ";bad=" << chosen->s.bad << "/" << tuning.size() << ";default_bad=" << baseline->s.bad << "/"
       << tuning.size();
  out.note = note.str();
  return out;
}

}  // namespace pnpbench

#include "solvers/opencv_family.h"

#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <stdexcept>

namespace pnpbench {
namespace {

std::string short_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

Estimate failure(const std::string& why) {
  Estimate est;
  est.message = why;
  return est;
}

void require_points(const Problem& problem, const std::string& name) {
  if (problem.corr_type != CorrType::kPoint)
    throw std::invalid_argument(name + " needs point correspondences");
}

// rvec, tvec of any depth (USAC returns them as it computed them) to an Estimate.
Estimate estimate_from_any(cv::Mat rvec, cv::Mat tvec) {
  rvec.convertTo(rvec, CV_64F);
  tvec.convertTo(tvec, CV_64F);
  return estimate_from_rvec(rvec, tvec);
}

// cv::solvePnP with `flag` on the given pairs; a failure with OpenCV's words when it throws or fails.
Estimate solve_pnp(const std::vector<cv::Point3d>& obj, const std::vector<cv::Point2d>& img,
                   const Camera& camera, int flag, const std::string& what) {
  cv::Mat rvec, tvec;
  bool ok = false;
  try {
    ok = cv::solvePnP(obj, img, camera_matrix(camera), cv::noArray(), rvec, tvec, false, flag);
  } catch (const cv::Exception& e) {
    return failure(what + ": " + e.what());
  }
  if (!ok || rvec.empty() || tvec.empty()) return failure(what + " failed");
  return estimate_from_any(rvec, tvec);
}

class OpenCvPnpAllSolver final : public Solver {
 public:
  OpenCvPnpAllSolver(std::string name, int flag) : name_(std::move(name)), flag_(flag) {}
  std::string name() const override { return name_; }
  bool accepts(CorrType type) const override { return type == CorrType::kPoint; }
  Estimate solve(const Problem& problem) const override {
    require_points(problem, name_);
    if (flag_ == cv::SOLVEPNP_IPPE) {
      const std::string why = ippe_refusal(problem);
      if (!why.empty()) return failure(why);
    }
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    point_pairs(problem, &obj, &img);
    return solve_pnp(obj, img, problem.camera, flag_, "solvePnP (" + name_ + ")");
  }

 private:
  std::string name_;
  int flag_;
};

double median_of(std::vector<double> v) {
  const size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + h, v.end());
  const double upper = v[h];
  if (v.size() % 2 == 1) return upper;
  return 0.5 * (upper + *std::max_element(v.begin(), v.begin() + h));
}

class IppeSquareSolver final : public Solver {
 public:
  explicit IppeSquareSolver(const IppeSquareOptions& options) : options_(options) {}
  std::string name() const override { return "ippe-square"; }
  bool accepts(CorrType type) const override { return type == CorrType::kPoint; }
  Estimate solve(const Problem& problem) const override {
    require_points(problem, "ippe-square");
    std::array<int, 4> order;
    const std::string why = ippe_square_order(problem, &order);
    if (!why.empty()) return failure(why);
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    for (const int k : order) {  // the keypoints in OpenCV's order of the corners
      const Eigen::Vector3d& X = problem.keypoints_obj[k];
      obj.emplace_back(X.x(), X.y(), X.z());
      const int m = problem.cluster_size(k);
      if (m == 0) return failure("ippe-square: keypoint " + std::to_string(k) + " has no correspondence");
      std::vector<double> u(m), v(m);
      for (int j = 0; j < m; ++j) {
        const Correspondence& c = problem.corr(k, j);
        u[j] = c.x + c.dx;
        v[j] = c.y + c.dy;
      }
      if (options_.cluster_point == "median") {
        img.emplace_back(median_of(u), median_of(v));
      } else {  // mean
        double su = 0, sv = 0;
        for (int j = 0; j < m; ++j) su += u[j], sv += v[j];
        img.emplace_back(su / m, sv / m);
      }
    }
    return solve_pnp(obj, img, problem.camera, cv::SOLVEPNP_IPPE_SQUARE, "solvePnP (ippe-square)");
  }

 private:
  IppeSquareOptions options_;
};

class OpenCvRansacSolver final : public Solver {
 public:
  OpenCvRansacSolver(std::string name, int flag, const OpenCvRansacOptions& options)
      : name_(std::move(name)), flag_(flag), options_(options) {}
  std::string name() const override { return name_; }
  bool accepts(CorrType type) const override { return type == CorrType::kPoint; }
  Estimate solve(const Problem& problem) const override {
    require_points(problem, name_);
    // The refit on the consensus set runs IPPE: it needs coplanar keypoints (hypotheses are EPnP's).
    if (flag_ == cv::SOLVEPNP_IPPE) {
      const std::string why = ippe_refusal(problem);
      if (!why.empty()) return failure(why);
    }
    try {
      return opencv_ransac_pnp(problem, flag_, options_);
    } catch (const cv::Exception& e) {
      return failure("solvePnPRansac (" + name_ + "): " + e.what());
    }
  }

 private:
  std::string name_;
  int flag_;
  OpenCvRansacOptions options_;
};

cv::SamplingMethod sampler_of(const std::string& s) {
  if (s == "prosac") return cv::SAMPLING_PROSAC;
  if (s == "napsac") return cv::SAMPLING_NAPSAC;
  if (s == "progressive-napsac") return cv::SAMPLING_PROGRESSIVE_NAPSAC;
  return cv::SAMPLING_UNIFORM;
}

cv::ScoreMethod score_of(const std::string& s) {
  if (s == "ransac") return cv::SCORE_METHOD_RANSAC;
  if (s == "magsac") return cv::SCORE_METHOD_MAGSAC;
  if (s == "lmeds") return cv::SCORE_METHOD_LMEDS;
  return cv::SCORE_METHOD_MSAC;
}

cv::LocalOptimMethod lo_of(const std::string& s) {
  if (s == "none") return cv::LOCAL_OPTIM_NULL;
  if (s == "inner") return cv::LOCAL_OPTIM_INNER_LO;
  if (s == "gc") return cv::LOCAL_OPTIM_GC;
  if (s == "sigma") return cv::LOCAL_OPTIM_SIGMA;
  return cv::LOCAL_OPTIM_INNER_AND_ITER_LO;
}

class UsacSolver final : public Solver {
 public:
  UsacSolver(std::string name, const UsacOptions& options) : name_(std::move(name)), options_(options) {}
  std::string name() const override { return name_; }
  bool accepts(CorrType type) const override { return type == CorrType::kPoint; }
  Estimate solve(const Problem& problem) const override {
    require_points(problem, name_);
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    point_pairs(problem, &obj, &img);
    cv::UsacParams params;
    params.confidence = options_.confidence;
    params.isParallel = options_.parallel;
    params.loIterations = options_.lo_iterations;
    params.loMethod = lo_of(options_.lo);
    params.loSampleSize = options_.lo_sample_size;
    params.maxIterations = options_.max_iterations;
    params.neighborsSearch = options_.neighbors == "flann-knn" ? cv::NEIGH_FLANN_KNN : cv::NEIGH_GRID;
    params.randomGeneratorState = usac_random_state(options_.random_state, problem);
    params.sampler = sampler_of(options_.sampler);
    params.score = score_of(options_.score);
    params.threshold = options_.threshold_px;
    cv::Mat K = camera_matrix(problem.camera);  // USAC may write to it: a fresh copy per solve
    cv::Mat rvec, tvec, inliers;
    bool ok = false;
    try {
      ok = cv::solvePnPRansac(obj, img, K, cv::noArray(), rvec, tvec, inliers, params);
    } catch (const cv::Exception& e) {
      return failure("USAC (" + name_ + "): " + e.what());
    }
    if (!ok || rvec.empty() || tvec.empty()) return failure("USAC (" + name_ + ") found no model");
    Estimate est = estimate_from_any(rvec, tvec);
    est.inliers = static_cast<int>(inliers.total());
    return est;
  }

 private:
  std::string name_;
  UsacOptions options_;
};

bool one_of(const std::string& s, std::initializer_list<const char*> values) {
  return std::any_of(values.begin(), values.end(), [&](const char* v) { return s == v; });
}

}  // namespace

std::string ippe_refusal(const Problem& problem) {
  const int n = problem.num_keypoints();
  if (n < 4) return "IPPE needs at least 4 coplanar keypoints, got " + std::to_string(n);
  Eigen::Matrix<double, Eigen::Dynamic, 3> points(n, 3);
  for (int k = 0; k < n; ++k) points.row(k) = problem.keypoints_obj[k].transpose();
  points.rowwise() -= points.colwise().mean();
  Eigen::JacobiSVD<Eigen::Matrix<double, Eigen::Dynamic, 3>> svd(points);
  const double rms = svd.singularValues()(2) / std::sqrt(static_cast<double>(n));
  if (rms > kPlanarTolerance * problem.diameter)
    return "IPPE needs coplanar keypoints: these lie " + short_number(rms / problem.diameter) +
           " of the diameter (RMS) from their best-fitting plane";
  return "";
}

std::string ippe_square_order(const Problem& problem, std::array<int, 4>* order) {
  const int n = problem.num_keypoints();
  const std::string square =
      "the 4 corners of a square, (-s/2, s/2, 0), (s/2, s/2, 0), (s/2, -s/2, 0), (-s/2, -s/2, 0) in any "
      "order";
  if (n != 4) return "IPPE_SQUARE needs exactly " + square + ", got " + std::to_string(n) + " keypoints";
  const std::vector<Eigen::Vector3d>& X = problem.keypoints_obj;
  const double s = 2 * std::abs(X[0].x());
  if (!(s > 0) || !std::isfinite(s)) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6g", X[0].x());
    return "IPPE_SQUARE needs " + square + ": keypoint 0 has x = " + buf + " (s/2 is |x| of keypoint 0)";
  }
  // OpenCV's order of the corners (SOLVEPNP_IPPE_SQUARE's object points).
  const Eigen::Vector3d corner[4] = {
      {-s / 2, s / 2, 0}, {s / 2, s / 2, 0}, {s / 2, -s / 2, 0}, {-s / 2, -s / 2, 0}};
  std::array<int, 4> found = {-1, -1, -1, -1};
  for (int k = 0; k < 4; ++k) {
    int nearest = 0;
    for (int j = 1; j < 4; ++j)
      if ((X[k] - corner[j]).norm() < (X[k] - corner[nearest]).norm()) nearest = j;
    const double off = (X[k] - corner[nearest]).norm();
    char buf[200];
    if (!(off <= kPlanarTolerance * s)) {
      std::snprintf(
          buf, sizeof buf,
          "keypoint %d is (%.6g, %.6g, %.6g), %.3g of the side from the nearest corner (%.6g, %.6g, 0)", k,
          X[k].x(), X[k].y(), X[k].z(), off / s, corner[nearest].x(), corner[nearest].y());
      return "IPPE_SQUARE needs " + square + ": " + buf;
    }
    if (found[nearest] >= 0) {
      std::snprintf(buf, sizeof buf, "keypoints %d and %d are the same corner (%.6g, %.6g, 0)",
                    found[nearest], k, corner[nearest].x(), corner[nearest].y());
      return "IPPE_SQUARE needs " + square + ": " + buf;
    }
    found[nearest] = k;
  }
  *order = found;
  return "";
}

std::unique_ptr<Solver> make_opencv_pnp_all(const std::string& name, int flag) {
  return std::make_unique<OpenCvPnpAllSolver>(name, flag);
}

std::string IppeSquareOptions::check() const {
  if (!one_of(cluster_point, {"mean", "median"})) return "cluster_point must be mean or median";
  return "";
}

IppeSquareOptions IppeSquareOptions::from_params(const SolverParams& params) {
  IppeSquareOptions o;
  o.cluster_point = params.get_string("cluster_point", o.cluster_point);
  const std::string err = o.check();
  if (!err.empty()) throw std::invalid_argument(err);
  return o;
}

std::unique_ptr<Solver> make_ippe_square(const IppeSquareOptions& options) {
  return std::make_unique<IppeSquareSolver>(options);
}

std::unique_ptr<Solver> make_opencv_ransac(const std::string& name, int flag,
                                           const OpenCvRansacOptions& options) {
  return std::make_unique<OpenCvRansacSolver>(name, flag, options);
}

// Local optimisation sample sizes below the minimal sample (3) or iterations beyond these are refused: a
// LO step runs lo_iterations non-minimal fits on lo_sample_size points.
constexpr int kMaxLoIterations = 1000;
constexpr int kMaxLoSampleSize = 10000;

std::string UsacOptions::check() const {
  if (!(threshold_px > 0)) return "threshold_px must be > 0";
  if (max_iterations < 1) return "max_iterations must be at least 1";
  if (!(confidence > 0 && confidence < 1)) return "confidence must lie in (0, 1)";
  if (!one_of(sampler, {"uniform", "prosac", "napsac", "progressive-napsac"}))
    return "sampler must be uniform, prosac, napsac or progressive-napsac";
  if (!one_of(score, {"ransac", "msac", "magsac", "lmeds"}))
    return "score must be ransac, msac, magsac or lmeds";
  if (!one_of(lo, {"none", "inner", "inner-iter", "gc", "sigma"}))
    return "lo must be none, inner, inner-iter, gc or sigma";
  if (lo_iterations < 1) return "lo_iterations must be at least 1";
  if (lo_sample_size < 4) return "lo_sample_size must be at least 4";
  if (!one_of(random_state, {kUsacStateOpenCv, kUsacStateProblem}))
    return "random_state must be opencv or problem, got '" + random_state + "'";
  if (!one_of(neighbors, {"grid", "flann-knn"}))
    return "neighbors must be grid or flann-knn, got '" + neighbors + "'";
  return "";
}

int usac_random_state(const std::string& option, const Problem& problem) {
  return option == kUsacStateProblem ? static_cast<int>(problem.seed & 0x7fffffff) : 0;
}

UsacOptions usac_preset_options(const std::string& preset) {
  // OpenCV 4.6: solvePnPRansac's defaults (100 iterations, 8 px, 0.99) reach setParameters(flag, ...), where
  // every preset samples uniformly and scores by MSAC, and for PnP cuts LO iterations above 15 to 15 and
  // the iterative LO to 0 iterations, which leaves inner + iterative LO an inner LO; LO samples are 16.
  UsacOptions o;
  if (preset == "usac-default") {
    o.lo = "inner";  // the flag's inner + iterative LO, its iterative part cut to 0 for PnP
  } else if (preset == "usac-parallel") {
    // The flag's parallel search makes the result depend on thread timing: off unless asked for.
    o.lo = "inner";
  } else if (preset == "usac-fast") {
    o.lo = "inner";  // as usac-default's
    o.lo_iterations = 5;
  } else if (preset == "usac-accurate") {
    o.lo = "gc";
    o.lo_sample_size = 20;
    o.lo_iterations = 15;  // the flag's 25, cut to 15 for PnP
  } else {
    throw std::logic_error("no USAC preset '" + preset + "'");
  }
  return o;
}

UsacOptions UsacOptions::from_params(const std::string& preset, const SolverParams& params) {
  UsacOptions o = usac_preset_options(preset);
  const Budget b = read_budget(params, o.budget());
  o.threshold_px = b.threshold_px;
  o.max_iterations = b.max_iterations;
  o.confidence = b.confidence;
  o.sampler = params.get_string("sampler", o.sampler);
  o.score = params.get_string("score", o.score);
  o.lo = params.get_string("lo", o.lo);
  o.lo_iterations = params.get_int("lo_iterations", o.lo_iterations, 1, kMaxLoIterations);
  o.lo_sample_size = params.get_int("lo_sample_size", o.lo_sample_size, 4, kMaxLoSampleSize);
  const std::string parallel = params.get_string("parallel", o.parallel ? "true" : "false");
  if (parallel != "true" && parallel != "false")
    throw std::invalid_argument("parallel must be true or false");
  o.parallel = parallel == "true";
  o.random_state = params.get_string("random_state", o.random_state);
  o.neighbors = params.get_string("neighbors", o.neighbors);
  const std::string err = o.check();
  if (!err.empty()) throw std::invalid_argument(err);
  return o;
}

std::unique_ptr<Solver> make_usac(const std::string& name, const UsacOptions& options) {
  return std::make_unique<UsacSolver>(name, options);
}

void register_opencv_family(SolverRegistry& registry) {
  registry.add(
      {"iterative",
       "OpenCV solvePnP SOLVEPNP_ITERATIVE (DLT start, Levenberg-Marquardt) on all correspondences, "
       "no RANSAC (non-robust)",
       {},
       [](const SolverParams&) { return make_opencv_pnp_all("iterative", cv::SOLVEPNP_ITERATIVE); }});
  registry.add({"sqpnp",
                "OpenCV solvePnP SOLVEPNP_SQPNP (globally optimal) on all correspondences, no RANSAC "
                "(non-robust)",
                {},
                [](const SolverParams&) { return make_opencv_pnp_all("sqpnp", cv::SOLVEPNP_SQPNP); }});
  registry.add({"ippe",
                "OpenCV solvePnP SOLVEPNP_IPPE on all correspondences, no RANSAC; coplanar keypoints only "
                "(fails other problems)",
                {},
                [](const SolverParams&) { return make_opencv_pnp_all("ippe", cv::SOLVEPNP_IPPE); }});
  registry.add(
      {"ippe-square",
       "OpenCV solvePnP SOLVEPNP_IPPE_SQUARE on each keypoint's cluster median (cluster_point); the 4 "
       "corners of a square centred on the origin in the plane z = 0, in any order, only (fails other "
       "problems)",
       IppeSquareOptions::keys(),
       [](const SolverParams& p) { return make_ippe_square(IppeSquareOptions::from_params(p)); }});
  const struct {
    const char* name;
    int flag;
    const char* what;
  } ransacs[] = {
      {"ransac-ap3p", cv::SOLVEPNP_AP3P, "AP3P on 4-point samples, EPnP refit"},
      {"ransac-sqpnp", cv::SOLVEPNP_SQPNP, "EPnP on 5-point samples, SQPnP refit"},
      {"ransac-iterative", cv::SOLVEPNP_ITERATIVE, "EPnP on 5-point samples, LM refit from the best sample"},
      {"ransac-ippe", cv::SOLVEPNP_IPPE, "EPnP on 5-point samples, IPPE refit; coplanar keypoints only"},
  };
  for (const auto& r : ransacs) {
    const std::string name = r.name;
    const int flag = r.flag;
    registry.add(
        robust_estimator({name, "OpenCV solvePnPRansac, " + std::string(r.what), OpenCvRansacOptions::keys(),
                          [name, flag](const SolverParams& p) {
                            return make_opencv_ransac(name, flag, OpenCvRansacOptions::from_params(p));
                          }},
                         OpenCvRansacOptions{}.budget()));
  }
  const struct {
    const char* name;
    const char* what;
  } usacs[] = {
      {"usac-default", "USAC_DEFAULT's settings: MSAC, inner LO (15 iterations)"},
      {"usac-parallel",
       "USAC_PARALLEL's settings: MSAC, inner LO (its parallel search: parallel = true, not deterministic)"},
      {"usac-fast", "USAC_FAST's settings: MSAC, inner LO, 5 LO iterations"},
      {"usac-accurate",
       "USAC_ACCURATE's settings: MSAC, graph-cut LO (20-point samples) on a grid neighbourhood (OpenCV's "
       "FLANN one: neighbors = flann-knn, not deterministic)"},
  };
  for (const auto& u : usacs) {
    const std::string name = u.name;
    registry.add(robust_estimator(
        {name,
         "OpenCV USAC (UsacParams, P3P), " + std::string(u.what) +
             " (defaults: solvePnPRansac's 8 px, 100 it, 0.99; OpenCV's generator state 0, or random_state "
             "= problem)",
         UsacOptions::keys(),
         [name](const SolverParams& p) { return make_usac(name, UsacOptions::from_params(name, p)); },
         // USAC's final polish stops short of exact, as magsac's: up to 2.6e-6 measured on noiseless
         // inliers (SolverProperties), 7.9e-5 on OpenCV's own test problems (test_opencv_family.cc).
         1e-5},
        usac_preset_options(name).budget()));
  }
}

}  // namespace pnpbench

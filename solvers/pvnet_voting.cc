#include "solvers/pvnet_voting.h"

#include <Eigen/LU>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <stdexcept>

#include "solvers/opencv_pnp.h"
#include "synth/rng.h"

namespace pnpbench {
namespace {

constexpr uint64_t kVotingStream = 0x70766e6574ULL;  // "pvnet": keeps these draws apart from other streams
// |d1 x d2| of unit directions below this: the two lines are taken as parallel and give no hypothesis.
constexpr double kParallelSine = 1e-6;
// Hypotheses farther than this from the image origin are numerically meaningless (and would lose the
// float precision of the vote loop); they are dropped like parallel pairs.
constexpr double kMaxHypothesisPx = 1e7;

// The usable cells of one cluster, structure of arrays. Doubles for hypotheses and the refit, floats for the
// vote loop, which is all the time there is.
struct ClusterLines {
  std::vector<double> x, y, dx, dy;
  std::vector<float> xf, yf, dxf, dyf;
  int size() const { return static_cast<int>(x.size()); }
};

void gather_lines(const Problem& problem, int k, ClusterLines* lines) {
  lines->x.clear(), lines->y.clear(), lines->dx.clear(), lines->dy.clear();
  for (int j = 0; j < problem.cluster_size(k); ++j) {
    const Correspondence& c = problem.corr(k, j);
    const double norm = std::hypot(c.dx, c.dy);
    if (!(norm > 0) || !std::isfinite(norm) || !std::isfinite(c.x) || !std::isfinite(c.y)) continue;
    lines->x.push_back(c.x);
    lines->y.push_back(c.y);
    lines->dx.push_back(c.dx / norm);
    lines->dy.push_back(c.dy / norm);
  }
  lines->xf.assign(lines->x.begin(), lines->x.end());
  lines->yf.assign(lines->y.begin(), lines->y.end());
  lines->dxf.assign(lines->dx.begin(), lines->dx.end());
  lines->dyf.assign(lines->dy.begin(), lines->dy.end());
}

// cos(d, h - c) > t with |d| = 1 and t > 0, without a root or a division: (h - c).d > 0 and
// ((h - c).d)^2 > t^2 |h - c|^2. A cell exactly at h has no direction to h and does not vote.
inline bool votes_for(float hx, float hy, float x, float y, float dx, float dy, float t2) {
  const float ux = hx - x, uy = hy - y;
  const float dot = ux * dx + uy * dy;
  return (dot > 0.f) & (dot * dot > t2 * (ux * ux + uy * uy));
}

int count_votes(const ClusterLines& lines, float hx, float hy, float t2) {
  const float* x = lines.xf.data();
  const float* y = lines.yf.data();
  const float* dx = lines.dxf.data();
  const float* dy = lines.dyf.data();
  const int n = lines.size();
  int count = 0;
#pragma omp simd reduction(+ : count)
  for (int i = 0; i < n; ++i) count += votes_for(hx, hy, x[i], y[i], dx[i], dy[i], t2);
  return count;
}

// Intersection of the lines of cells i and j; false for (nearly) parallel lines.
bool intersect(const ClusterLines& l, int i, int j, Eigen::Vector2d* h) {
  const double cross = l.dx[i] * l.dy[j] - l.dy[i] * l.dx[j];
  if (std::abs(cross) < kParallelSine) return false;
  const double px = l.x[j] - l.x[i], py = l.y[j] - l.y[i];
  const double s = (px * l.dy[j] - py * l.dx[j]) / cross;
  *h = Eigen::Vector2d(l.x[i] + s * l.dx[i], l.y[i] + s * l.dy[i]);
  return std::abs(h->x()) < kMaxHypothesisPx && std::abs(h->y()) < kMaxHypothesisPx;
}

KeypointVote vote_cluster(const Problem& problem, int k, const PvnetVotingOptions& options,
                          double ratio_window, ClusterLines* lines, std::vector<Eigen::Vector2d>* hyps,
                          std::vector<int>* counts) {
  KeypointVote vote;
  gather_lines(problem, k, lines);
  const int n = lines->size();
  vote.cells = n;
  const std::string name = "keypoint " + std::to_string(k) + ": ";
  if (n < 2) {
    vote.message = name + "fewer than 2 cells with a direction";
    return vote;
  }

  const float t2 = static_cast<float>(options.cosine_threshold * options.cosine_threshold);
  Rng rng(derive_seed(problem.seed, kVotingStream, static_cast<uint64_t>(k)));
  hyps->assign(options.hypotheses, Eigen::Vector2d::Zero());
  counts->assign(options.hypotheses, 0);
  int best = -1;
  for (int h = 0; h < options.hypotheses; ++h) {
    const int i = static_cast<int>(rng.index(n));
    int j = static_cast<int>(rng.index(n - 1));
    if (j >= i) ++j;  // two distinct cells
    if (!intersect(*lines, i, j, &(*hyps)[h])) continue;
    (*counts)[h] =
        count_votes(*lines, static_cast<float>((*hyps)[h].x()), static_cast<float>((*hyps)[h].y()), t2);
    if (best < 0 || (*counts)[h] > (*counts)[best]) best = h;
  }
  if (best < 0) {
    vote.message = name + "all sampled line pairs are parallel";
    return vote;
  }
  vote.inliers = (*counts)[best];
  vote.inlier_ratio = static_cast<double>(vote.inliers) / n;
  if (vote.inliers < options.min_inliers || vote.inlier_ratio < options.min_inlier_ratio) {
    vote.message = name + "the best hypothesis has " + std::to_string(vote.inliers) + " voters of " +
                   std::to_string(n) + " cells, too few to be a keypoint";
    return vote;
  }

  // Least squares over the voters' lines: the point closest to all of them, (sum n n^T) x = sum n n^T c.
  const float hx = static_cast<float>((*hyps)[best].x()), hy = static_cast<float>((*hyps)[best].y());
  Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
  for (int i = 0; i < n; ++i) {
    if (!votes_for(hx, hy, lines->xf[i], lines->yf[i], lines->dxf[i], lines->dyf[i], t2)) continue;
    const Eigen::Vector2d normal(-lines->dy[i], lines->dx[i]);
    const Eigen::Matrix2d nnT = normal * normal.transpose();
    A += nnT;
    b += nnT * Eigen::Vector2d(lines->x[i], lines->y[i]);
  }
  // Voters on (nearly) one direction fix no point along it.
  const double det = A.determinant(), trace = A.trace();
  if (!(det > 1e-10 * trace * trace)) {
    vote.message = name + "the voters' lines are parallel";
    return vote;
  }
  vote.point = A.inverse() * b;
  if (!vote.point.allFinite()) {
    vote.message = name + "the least-squares refit is not finite";
    return vote;
  }

  if (ratio_window >= 0) {
    const double best_ratio = vote.inlier_ratio;
    double weight_sum = 0;
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (int h = 0; h < options.hypotheses; ++h) {
      const double ratio = static_cast<double>((*counts)[h]) / n;
      if ((*counts)[h] == 0 || ratio < best_ratio - ratio_window) continue;
      const Eigen::Vector2d d = (*hyps)[h] - vote.point;
      cov += ratio * d * d.transpose();
      weight_sum += ratio;
    }
    vote.covariance = cov / weight_sum;  // weight_sum > 0: the winner itself has weight best_ratio
    if (!vote.covariance.allFinite()) {
      vote.message = name + "the hypothesis covariance is not finite";
      return vote;
    }
  }
  vote.valid = true;
  return vote;
}

class PvnetVotingSolver final : public Solver {
 public:
  explicit PvnetVotingSolver(const PvnetVotingOptions& options) : options_(options) {}
  std::string name() const override { return "pvnet-voting"; }
  bool accepts(CorrType type) const override { return type == CorrType::kVector; }

  Estimate solve(const Problem& problem) const override {
    if (problem.corr_type != CorrType::kVector) throw std::invalid_argument("needs vector correspondences");
    const std::vector<KeypointVote> votes = vote_keypoints(problem, options_);
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    Estimate fail;
    int inliers = 0;
    for (int k = 0; k < problem.num_keypoints(); ++k) {
      if (!votes[k].valid) {
        if (fail.message.empty()) fail.message = votes[k].message;
        continue;
      }
      const Eigen::Vector3d& X = problem.keypoints_obj[k];
      obj.emplace_back(X.x(), X.y(), X.z());
      img.emplace_back(votes[k].point.x(), votes[k].point.y());
      inliers += votes[k].inliers;
    }
    if (obj.size() < 4) {
      fail.message = std::to_string(obj.size()) + " keypoints voted, PnP needs 4 (" + fail.message + ")";
      return fail;
    }
    const cv::Mat K = camera_matrix(problem.camera);
    cv::Mat rvec, tvec;
    if (!cv::solvePnP(obj, img, K, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_EPNP) || rvec.empty()) {
      fail.message = "EPnP on the voted keypoints failed";
      return fail;
    }
    cv::solvePnPRefineLM(obj, img, K, cv::noArray(), rvec, tvec);
    Estimate est = estimate_from_rvec(rvec, tvec);
    for (const Eigen::Vector3d& X : problem.keypoints_obj) {
      if (!((est.R * X + est.t).z() > 0)) {
        fail.message = "the PnP pose puts keypoints behind the camera";
        return fail;
      }
    }
    est.inliers = inliers;
    return est;
  }

 private:
  PvnetVotingOptions options_;
};

}  // namespace

std::string PvnetVotingOptions::check() const {
  if (hypotheses < 1) return "hypotheses must be at least 1";
  if (!(cosine_threshold > 0 && cosine_threshold < 1)) return "cosine_threshold must lie in (0, 1)";
  if (!(min_inlier_ratio >= 0 && min_inlier_ratio <= 1)) return "min_inlier_ratio must lie in [0, 1]";
  if (min_inliers < 2) return "min_inliers must be at least 2 (two lines meet in a point)";
  return "";
}

std::vector<std::string> PvnetVotingOptions::keys() {
  return {"hypotheses", "cosine_threshold", "min_inlier_ratio", "min_inliers"};
}

PvnetVotingOptions PvnetVotingOptions::from_params(const SolverParams& params) {
  PvnetVotingOptions o;
  // Each cluster holds its hypotheses and scores each against every candidate: 10^5 is ~2 MB a thread and
  // 200 times PVNet's 512 in time.
  o.hypotheses = params.get_int("hypotheses", o.hypotheses, 1, 100000);
  o.cosine_threshold = params.get_double("cosine_threshold", o.cosine_threshold, 0, 1);
  o.min_inlier_ratio = params.get_double("min_inlier_ratio", o.min_inlier_ratio, 0, 1);
  o.min_inliers = params.get_int("min_inliers", o.min_inliers, 2, 1000000);
  const std::string err = o.check();
  if (!err.empty()) throw std::invalid_argument(err);
  return o;
}

std::vector<KeypointVote> vote_keypoints(const Problem& problem, const PvnetVotingOptions& options,
                                         double ratio_window) {
  const std::string err = options.check();
  if (!err.empty()) throw std::invalid_argument("pvnet voting: " + err);
  // Offsets are read before validate() may have run; a malformed problem must throw, not read out of range.
  const int n = problem.num_keypoints();
  bool offsets_ok = static_cast<int>(problem.cluster_begin.size()) == n + 1 &&
                    problem.cluster_begin[0] == 0 &&
                    problem.cluster_begin[n] == static_cast<int>(problem.corrs.size());
  for (int k = 0; offsets_ok && k < n; ++k)
    offsets_ok = problem.cluster_begin[k] <= problem.cluster_begin[k + 1];
  if (!offsets_ok)
    throw std::invalid_argument("pvnet voting: cluster offsets do not match the correspondences");
  ClusterLines lines;
  std::vector<Eigen::Vector2d> hyps;
  std::vector<int> counts;
  std::vector<KeypointVote> votes;
  votes.reserve(n);
  for (int k = 0; k < n; ++k)
    votes.push_back(vote_cluster(problem, k, options, ratio_window, &lines, &hyps, &counts));
  return votes;
}

std::unique_ptr<Solver> make_pvnet_voting(const PvnetVotingOptions& options) {
  return std::make_unique<PvnetVotingSolver>(options);
}

}  // namespace pnpbench

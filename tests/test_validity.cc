// The pose-validity rule (solvers/pose_validity.h, README "Pose validity"): each of its parts on poses and
// problems built to break it, the cases of issue 12 that used to come out as "successful" absurd poses, and
// what the rule does to a sweep, raw against checked.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <limits>

#include "experiments/config.h"
#include "experiments/metrics.h"
#include "experiments/parts.h"
#include "experiments/register_all.h"
#include "experiments/summary.h"
#include "experiments/sweep.h"
#include "solvers/registry.h"
#include "tests/temp_path.h"
#include "tests/test_problems.h"

namespace pnpbench {
namespace {

using testing::make_problem;

bool contains(const std::string& text, const std::string& needle) {
  return text.find(needle) != std::string::npos;
}

// Every correspondence of a generated problem replaced by its first one: a picture of one point.
Problem all_correspondences_identical(CorrType type) {
  Problem p = make_problem(1.0, 0.0, 3, type);
  for (Correspondence& c : p.corrs) c = p.corrs.front();
  return p;
}

TEST(PoseRule, TheGroundTruthIsValid) {
  for (uint64_t i = 0; i < 20; ++i) {
    const Problem p = make_problem(0.0, 0.0, i);
    EXPECT_EQ(invalid_pose_reason(p, p.cam_from_obj), "") << "problem " << i;
  }
}

TEST(PoseRule, ANonFiniteOrNonRotationPoseIsInvalid) {
  const Problem p = make_problem(0.0, 0.0, 1);
  Pose nan = p.cam_from_obj;
  nan.t.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(invalid_pose_reason(p, nan), "the pose is not finite");
  Pose scaled = p.cam_from_obj;
  scaled.R *= 1.001;  // |R^T R - I| = 2e-3
  EXPECT_TRUE(contains(invalid_pose_reason(p, scaled), "R is not a rotation"))
      << invalid_pose_reason(p, scaled);
  Pose barely = p.cam_from_obj;
  barely.R *= 1 + 1e-7;  // 2e-7, within the tolerance of 1e-6
  EXPECT_EQ(invalid_pose_reason(p, barely), "");
  Pose mirrored = p.cam_from_obj;
  mirrored.R.col(0) *= -1;  // orthonormal, det -1
  EXPECT_TRUE(contains(invalid_pose_reason(p, mirrored), "R is a reflection"))
      << invalid_pose_reason(p, mirrored);
}

TEST(PoseRule, AKeypointAtOrBehindTheCameraIsInvalid) {
  const Problem p = make_problem(0.0, 0.0, 2);
  // The whole scene turned by pi about the camera's y axis: every depth negated.
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Pose behind{turn * p.cam_from_obj.R, turn * p.cam_from_obj.t};
  const std::string why = invalid_pose_reason(p, behind);
  EXPECT_TRUE(contains(why, "8 of 8 keypoints at or behind the camera")) << why;
  // One keypoint exactly on the camera plane: depth 0 is not in front.
  Pose touching = p.cam_from_obj;
  touching.t.z() -= p.cam_from_obj.apply(p.keypoints_obj[5]).z();
  EXPECT_TRUE(contains(invalid_pose_reason(p, touching), "behind the camera (keypoint "))
      << invalid_pose_reason(p, touching);
}

TEST(PoseRule, AnAbsurdlyDistantPoseIsInvalid) {
  const Problem p = make_problem(0.0, 0.0, 4);
  for (double z : {1e14, 1e30}) {  // what ransac-epnp and epnp-all returned in issue 12
    Pose far = p.cam_from_obj;
    far.t = Eigen::Vector3d(0, 0, z);
    const std::string why = invalid_pose_reason(p, far);
    EXPECT_TRUE(contains(why, "px across")) << why;
  }
  // f * diameter / depth: 800 * 2 / 1000 = 1.6 px is small but within the rule, 800 * 2 / 2000 = 0.8 px not.
  Pose distant = p.cam_from_obj;
  distant.t = Eigen::Vector3d(0, 0, 1000);
  EXPECT_EQ(invalid_pose_reason(p, distant), "");
  distant.t.z() = 2000;
  EXPECT_TRUE(contains(invalid_pose_reason(p, distant), "px across")) << invalid_pose_reason(p, distant);
}

TEST(DegenerateProblem, GeneratedAndCoplanarProblemsAreNot) {
  for (CorrType type : {CorrType::kPoint, CorrType::kVector})
    for (double outliers : {0.0, 0.5})
      for (uint64_t i = 0; i < 10; ++i)
        EXPECT_EQ(degenerate_problem_reason(make_problem(0.0, outliers, i, type)), "") << i;
  Problem planar = make_problem(0.0, 0.0, 5);
  for (Eigen::Vector3d& X : planar.keypoints_obj) X.z() = 0;  // a plane is not a line
  EXPECT_EQ(degenerate_problem_reason(planar), "");
}

TEST(DegenerateProblem, CoincidentOrCollinearImagePointsAre) {
  EXPECT_TRUE(contains(degenerate_problem_reason(all_correspondences_identical(CorrType::kPoint)),
                       "the predicted image points coincide"));
  EXPECT_TRUE(contains(degenerate_problem_reason(all_correspondences_identical(CorrType::kVector)),
                       "the cells of all correspondences coincide"));
  // Point mode judges the predicted points x + dx, not the cells: spread cells predicting points on x = 100.
  Problem shifted = make_problem(0.0, 0.0, 6);
  for (Correspondence& c : shifted.corrs) c.dx = 100 - c.x;
  EXPECT_TRUE(contains(degenerate_problem_reason(shifted), "the predicted image points lie on one line"))
      << degenerate_problem_reason(shifted);
  Problem line = make_problem(0.0, 0.0, 6);
  for (Correspondence& c : line.corrs) c.dy = 0.5 * (c.x + c.dx) + 3 - c.y;
  EXPECT_TRUE(contains(degenerate_problem_reason(line), "lie on one line"))
      << degenerate_problem_reason(line);
  // Issue 28: 1e-5 px off a line of slope 0.5 (8.94e-6 px from it; the points spread over hundreds of
  // pixels) is on it, whatever the image's size: the rule is relative to the points' own spread. 1 px off
  // (RMS) is off it.
  Problem near = line;
  for (size_t i = 0; i < near.corrs.size(); ++i) near.corrs[i].dy += i % 2 ? 1e-5 : -1e-5;
  EXPECT_TRUE(contains(degenerate_problem_reason(near), "lie on one line (RMS distance 8.94e-06 px from it"))
      << degenerate_problem_reason(near);
  near.camera.width = near.camera.height = 100000;
  EXPECT_TRUE(contains(degenerate_problem_reason(near), "lie on one line"))
      << degenerate_problem_reason(near);
  for (size_t i = 0; i < line.corrs.size(); ++i) line.corrs[i].dy += i % 2 ? 1.0 : -1.0;
  EXPECT_EQ(degenerate_problem_reason(line), "");
}

TEST(DegenerateProblem, VectorCellsOnALineAreOnlyWhenEveryDirectionRunsAlongIt) {
  Problem p = make_problem(0.0, 0.0, 7, CorrType::kVector);
  for (size_t i = 0; i < p.corrs.size(); ++i) {
    p.corrs[i].x = static_cast<double>(i % 600);
    p.corrs[i].y = 240;
  }
  EXPECT_EQ(degenerate_problem_reason(p), "") << "the generated directions point off the line";
  for (Correspondence& c : p.corrs) {
    c.dx = (&c - &p.corrs[0]) % 2 ? 1 : -1;
    c.dy = 0;
  }
  EXPECT_TRUE(contains(degenerate_problem_reason(p), "every direction runs along it"))
      << degenerate_problem_reason(p);
}

TEST(DegenerateProblem, CoincidentOrCollinearKeypointsAre) {
  Problem same = make_problem(0.0, 0.0, 8);
  for (Eigen::Vector3d& X : same.keypoints_obj) X = same.keypoints_obj.front();
  EXPECT_TRUE(contains(degenerate_problem_reason(same), "the keypoints coincide"))
      << degenerate_problem_reason(same);
  Problem line = make_problem(0.0, 0.0, 8);
  for (int k = 0; k < line.num_keypoints(); ++k)
    line.keypoints_obj[k] = Eigen::Vector3d(1, 2, 3) * (k - 3.5) / 4;
  EXPECT_TRUE(contains(degenerate_problem_reason(line), "the keypoints lie on one line"))
      << degenerate_problem_reason(line);
  // Relative to their spread: 1e-8 of the diameter off the line is on it, 1e-3 off it is not.
  line.keypoints_obj[2] += Eigen::Vector3d(1, 0, 0) * 1e-8 * line.diameter;
  EXPECT_TRUE(contains(degenerate_problem_reason(line), "the keypoints lie on one line"));
  line.keypoints_obj[2] += Eigen::Vector3d(1, 0, 0) * 1e-3 * line.diameter;
  EXPECT_EQ(degenerate_problem_reason(line), "");
}

// Issue 12: with every correspondence identical these four returned "successes" with t of about 1e14.
TEST(IssueCases, IdenticalCorrespondencesAreAFailureOfEveryRansacAndEpnpSolver) {
  register_all_solvers();
  const Problem p = all_correspondences_identical(CorrType::kPoint);
  for (const char* name : {"ransac-epnp", "epnp-all", "ransac-epnp+lm", "ransac-epnp-tuned"}) {
    const std::unique_ptr<Solver> solver = SolverRegistry::instance().make(name);
    const Estimate checked = timed_solve(*solver, p);
    EXPECT_FALSE(checked.success) << name;
    EXPECT_EQ(checked.message.rfind("degenerate problem: the predicted image points coincide", 0), 0u)
        << name << ": " << checked.message;
    EXPECT_FALSE(checked.invalid) << name << ": no pose was made, so none was invalid";
    // The reference treatment keeps what the solver returns; whatever that is, it is no pose of the object.
    const Estimate raw = timed_solve(*solver, p, PoseValidity::kRaw);
    if (raw.success) {
      EXPECT_TRUE(raw.invalid) << name << ": t = " << raw.t.transpose();
      EXPECT_EQ(raw.message.rfind("invalid pose (kept: pose_validity raw): ", 0), 0u)
          << name << ": " << raw.message;
    } else {
      EXPECT_FALSE(raw.message.empty()) << name;
    }
  }
}

// Issue 12: epnp-all on 4 coplanar keypoints returned t of about 1e30. Here they are the x = -1 face of the
// paper's box (its first 4 keypoints and their clusters) at 10 and 30 % outliers, where raw EPnP puts the
// object 1e13 to 1e90 away on some problems: each of those is now a failure saying why, and every other
// solve is the raw one, in front of the camera and within the rule's depth of f * diameter / 1 px = 1600.
TEST(IssueCases, EpnpAllOnFourCoplanarKeypointsFailsInsteadOfAnAbsurdPose) {
  register_all_solvers();
  const std::unique_ptr<Solver> solver = SolverRegistry::instance().make("epnp-all");
  int absurd = 0, kept = 0;
  for (uint64_t i = 0; i < 80; ++i) {
    Problem p = make_problem(i % 2 ? 5.0 : 0.0, i % 4 < 2 ? 0.1 : 0.3, i);
    p.keypoints_obj.resize(4);
    p.cluster_begin.resize(5);
    p.corrs.resize(p.cluster_begin.back());
    p.is_outlier.resize(p.corrs.size());
    ASSERT_EQ(degenerate_problem_reason(p), "") << "a plane is not degenerate";
    const Estimate raw = timed_solve(*solver, p, PoseValidity::kRaw);
    const Estimate checked = timed_solve(*solver, p);
    ASSERT_TRUE(raw.success) << raw.message;
    EXPECT_EQ(checked.invalid, raw.invalid) << i;
    if (raw.invalid) {
      absurd += raw.t.norm() > 1e10 ? 1 : 0;
      EXPECT_FALSE(checked.success) << i;
      EXPECT_EQ(checked.message.rfind("invalid pose: ", 0), 0u) << checked.message;
    } else {
      ++kept;
      ASSERT_TRUE(checked.success) << checked.message;
      EXPECT_EQ(checked.t, raw.t);
      EXPECT_LT(checked.t.norm(), 1700) << i;
    }
  }
  EXPECT_GE(absurd, 5) << "raw poses 1e10 or more away, of 80";
  EXPECT_GE(kept, 20) << "valid poses, of 80";
}

// ransac-epnp at 50 % outliers, where OpenCV's 100 iterations no longer suffice (results/README: the raw
// means reach 1e103 there).
SweepConfig half_outliers(PoseValidity validity) {
  SweepConfig c = parse_sweep_config(R"(
seed = 2020
samples = 120
solvers = ["ransac-epnp"]
[sweep]
variable = "outlier_ratio"
values = [0.5]
noise_px = 5
)",
                                     "half.toml");
  c.pose_validity = validity;
  return c;
}

SweepRunOptions quiet() {
  SweepRunOptions o;
  o.progress = false;
  o.threads = 2;
  return o;
}

const SweepResults& half_outliers_raw() {
  static const SweepResults r = [] {
    register_all_solvers();
    return run_sweep(half_outliers(PoseValidity::kRaw), quiet());
  }();
  return r;
}

TEST(SweepValidity, RawKeepsTheInvalidPosesThatCheckedFailsAndBothCountThem) {
  register_all_solvers();
  const SweepResults& raw = half_outliers_raw();
  const SweepResults checked = run_sweep(half_outliers(PoseValidity::kChecked), quiet());
  const std::vector<SampleResult>&a = raw.results[0][0], &b = checked.results[0][0];
  ASSERT_EQ(a.size(), b.size());
  int64_t kept = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    // A pure rule: the same pose is invalid under both; a valid one is the same estimate under both.
    EXPECT_EQ(a[i].invalid, b[i].invalid) << i;
    if (a[i].invalid) {
      EXPECT_FALSE(b[i].success) << i;
      kept += a[i].success ? 1 : 0;
    } else {
      EXPECT_EQ(a[i].success, b[i].success) << i;
      if (a[i].success) {
        EXPECT_EQ(a[i].errors.err3d, b[i].errors.err3d) << i;
      }
    }
  }
  const SummaryRow r = summary_rows(raw).at(0), c = summary_rows(checked).at(0);
  std::cerr << "ransac-epnp at 50 % outliers, 120 problems: raw " << r.failures << " failures, " << r.invalid
            << " invalid, err3d_mean " << r.err3d_mean << "; checked " << c.failures << " failures, "
            << c.invalid << " invalid, err3d_mean " << c.err3d_mean << "\n";
  EXPECT_GT(kept, 0) << "raw keeps some invalid poses as successes";
  EXPECT_EQ(r.invalid, c.invalid);
  EXPECT_GE(r.invalid, kept);
  EXPECT_EQ(c.failures, r.failures + kept);
  // Raw: keypoints behind the camera make the reprojection mean infinite. Checked: readable means.
  EXPECT_TRUE(std::isinf(r.err2d_mean_px));
  EXPECT_TRUE(std::isfinite(c.err2d_mean_px));
  EXPECT_LT(c.err3d_mean, 1.0);
  EXPECT_LT(c.err3d_median, 0.05);
}

TEST(SweepValidity, ShardsOfARawSweepWithInvalidPosesMergeIntoTheUnshardedOne) {
  register_all_solvers();
  const SweepResults& full = half_outliers_raw();
  std::vector<std::string> parts;
  for (int k = 1; k <= 3; ++k) {
    SweepRunOptions shard = quiet();
    shard.shard_index = k;
    shard.shard_count = 3;
    shard.threads = k;  // and another thread count per shard
    parts.push_back(pnpbench::testing::temp_path("validity_part" + std::to_string(k) + ".csv"));
    write_part_csv(run_sweep(half_outliers(PoseValidity::kRaw), shard), parts.back());
  }
  const SweepResults merged = merge_parts(parts);
  EXPECT_EQ(merged.config.pose_validity, PoseValidity::kRaw);
  const std::vector<SampleResult>&a = full.results[0][0], &b = merged.results[0][0];
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].success, b[i].success) << i;
    EXPECT_EQ(a[i].invalid, b[i].invalid) << i;
    EXPECT_EQ(a[i].errors.err3d, b[i].errors.err3d) << i;
  }
  const SummaryRow r = summary_rows(full).at(0), m = summary_rows(merged).at(0);
  EXPECT_GT(r.invalid, 0);
  EXPECT_EQ(m.invalid, r.invalid);
  EXPECT_EQ(m.failures, r.failures);
  EXPECT_EQ(m.err3d_median, r.err3d_median);

  // A raw part does not merge with a checked one: the mode is part of the sweep's fingerprint.
  SweepRunOptions shard = quiet();
  shard.shard_index = 2;
  shard.shard_count = 3;
  const std::string checked_part = pnpbench::testing::temp_path("validity_checked2.csv");
  write_part_csv(run_sweep(half_outliers(PoseValidity::kChecked), shard), checked_part);
  try {
    merge_parts({parts[0], checked_part, parts[2]});
    FAIL() << "merged a checked part into a raw sweep";
  } catch (const std::runtime_error& e) {
    EXPECT_TRUE(contains(e.what(), "different sweep")) << e.what();
  }
}

TEST(SweepValidity, TheConfigKeyDefaultsToCheckedAndRejectsOtherValues) {
  const std::string body = "seed = 1\nsolvers = [\"epnp-all\"]\n";
  const std::string sweep = "[sweep]\nvariable = \"noise_px\"\nvalues = [0]\noutlier_ratio = 0\n";
  const SweepConfig plain = parse_sweep_config(body + sweep, "t.toml");
  EXPECT_EQ(plain.pose_validity, PoseValidity::kChecked);
  const SweepConfig raw = parse_sweep_config("pose_validity = \"raw\"\n" + body + sweep, "t.toml");
  EXPECT_EQ(raw.pose_validity, PoseValidity::kRaw);
  EXPECT_NE(raw.fingerprint(), plain.fingerprint());
  EXPECT_EQ(parse_sweep_config("pose_validity = \"checked\"\n" + body + sweep, "t.toml").fingerprint(),
            plain.fingerprint());
  try {
    parse_sweep_config("pose_validity = \"lax\"\n" + body + sweep, "t.toml");
    FAIL() << "accepted pose_validity = lax";
  } catch (const std::runtime_error& e) {
    EXPECT_TRUE(contains(e.what(), "t.toml: pose_validity must be \"checked\" or \"raw\", got \"lax\""))
        << e.what();
  }
}

TEST(SummaryCsv, TheInvalidColumnRoundTripsAndIsUnknownInOlderFiles) {
  SummaryRow row;
  row.solver = "ransac-epnp";
  row.corr_type = "point";
  row.preset = "paper";
  row.noise_px = 5;
  row.outlier_ratio = 0.5;
  row.invalid = 17;
  SummaryRow unknown = row;
  unknown.outlier_ratio = 0.4;
  unknown.invalid = -1;
  const std::string path = pnpbench::testing::temp_path("validity_summary.csv");
  write_summary_csv({row, unknown}, path);
  const SummaryTable table = read_summary_csv(path);
  EXPECT_EQ(table.columns, summary_columns());
  EXPECT_NE(std::find(table.columns.begin(), table.columns.end(), "invalid"), table.columns.end());
  ASSERT_EQ(table.rows.size(), 2u);
  EXPECT_EQ(table.rows[0].invalid, 17);
  EXPECT_EQ(table.rows[1].invalid, -1) << "an empty cell: not recorded";
  // A summary from before the column: not recorded either (not 0, which would claim none was invalid).
  const std::string old = pnpbench::testing::temp_path("validity_old.csv");
  std::ofstream(old) << "solver,corr_type,preset,noise_px,outlier_ratio,failure_rate,err3d_mean,"
                        "err3d_median\nx,point,paper,5,0,0,1,1\n";
  EXPECT_EQ(read_summary_csv(old).rows.at(0).invalid, -1);
}

}  // namespace
}  // namespace pnpbench

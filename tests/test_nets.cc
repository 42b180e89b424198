// The learned solvers through their public seams (train(), the registry, the weight-file container):
// cluster-order semantics, a short training run lowering the loss, save/load, bad weight files, resume.
// Budgets are tiny (m = 16, batch 8) so that the whole file runs in seconds.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "experiments/config.h"
#include "experiments/metrics.h"
#include "experiments/register_all.h"
#include "experiments/reproduce.h"
#include "nets/local_mlp.h"
#include "nets/net_format.h"
#include "nets/net_solvers.h"
#include "nets/train.h"
#include "solvers/registry.h"
#include "synth/scene_family.h"
#include "tests/expect_error.h"
#include "tests/temp_path.h"
#include "tests/test_problems.h"

namespace pnpbench {
namespace {

using testing::expect_error;
using testing::make_problem;

constexpr int kM = 16;

// CTest runs each test in its own process, several at once, and each process trains the suite's tiny
// networks: the process id keeps their files apart.
std::string tmp(const std::string& name) { return pnpbench::testing::temp_path("nets_" + name); }

using pnpbench::testing::file_contents;

void write(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

std::vector<std::vector<std::string>> read_csv(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::vector<std::string> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) row.push_back(cell);
    if (line.back() == ',') row.push_back("");
    rows.push_back(row);
  }
  return rows;
}

TrainConfig tiny_config(const std::string& name, NetArch arch, int64_t steps) {
  TrainConfig c;
  c.name = name;
  c.arch = arch;
  c.cluster_size = kM;
  c.seed = 5;
  c.batch_size = 8;
  c.samples = steps * c.batch_size;
  c.lr_milestones = {0.8};
  c.threads = 1;
  c.log_every = 10;
  c.checkpoint_every = 10;
  c.curve_start = 0;
  c.val_samples = 16;
  c.out = tmp(name + ".pnw");
  c.log = tmp(name + ".csv");
  c.checkpoint = tmp(name + ".ckpt");
  return c;
}

Problem small_problem(double noise, uint64_t index, CorrType type = CorrType::kPoint) {
  return make_problem(noise, 0.1, index, type, Preset::kPaper, kM);
}

// One trained grouped and one ungrouped network, shared by the tests of this file.
class Nets : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    register_all_solvers();
    grouped_ = new TrainConfig(tiny_config("grouped", NetArch::kGrouped, 300));
    train(*grouped_, {false, 0, false});
    ungrouped_ = new TrainConfig(tiny_config("ungrouped", NetArch::kUngrouped, 20));
    train(*ungrouped_, {false, 0, false});
  }
  static void TearDownTestSuite() {
    delete grouped_;
    delete ungrouped_;
  }
  static std::unique_ptr<Solver> solver(const std::string& name, const std::string& weights,
                                        const std::string& precision = "") {
    SolverParams p;
    p.values["weights"] = weights;
    if (!precision.empty()) p.values["precision"] = precision;
    return SolverRegistry::instance().make(name, p);
  }
  static TrainConfig* grouped_;
  static TrainConfig* ungrouped_;
};
TrainConfig* Nets::grouped_ = nullptr;
TrainConfig* Nets::ungrouped_ = nullptr;

TEST_F(Nets, ShortTrainingLowersTheLoss) {
  const auto rows = read_csv(grouped_->log);
  ASSERT_EQ(rows.size(), 30u);  // a row every 10 of 300 steps
  const double first = std::stod(rows.front()[3]), last = std::stod(rows.back()[3]);
  // Measured: 2.90 in the first row (an untrained network is off by more than the object's size), 1.07 in
  // the last after 300 steps of 8 samples (ratio 0.37).
  EXPECT_LT(last, 0.6 * first) << "first " << first << ", last " << last;
  // The last row validates: err3d_mean over the diameter at sigma = 5 and 15 px.
  EXPECT_FALSE(rows.back()[4].empty());
  EXPECT_LT(std::stod(rows.back()[4]), 1.0);
}

TEST_F(Nets, PermutingCandidatesInsideAClusterLeavesThePoseUnchanged) {
  const auto net = solver("net-grouped", grouped_->out);
  for (uint64_t i = 0; i < 3; ++i) {
    const Problem p = small_problem(4.0, i);
    Problem q = p;
    for (int k = 0; k < q.num_keypoints(); ++k)
      std::reverse(q.corrs.begin() + q.cluster_begin[k], q.corrs.begin() + q.cluster_begin[k + 1]);
    std::rotate(q.corrs.begin() + q.cluster_begin[2], q.corrs.begin() + q.cluster_begin[2] + 5,
                q.corrs.begin() + q.cluster_begin[3]);
    const Estimate a = net->solve(p), b = net->solve(q);
    ASSERT_TRUE(a.success && b.success) << a.message << b.message;
    EXPECT_LT((a.R - b.R).norm(), 1e-5);
    EXPECT_LT((a.t - b.t).norm(), 1e-5);
  }
}

// precision = "bf16": close to fp32 (bf16 keeps 8 significant bits of the activations and weights), the
// same cluster semantics, and bit-identical poses for any thread count.
TEST_F(Nets, Bf16PrecisionIsCloseToFp32AndKeepsTheClusterSemantics) {
  const auto fp32 = solver("net-grouped", grouped_->out), bf16 = solver("net-grouped", grouped_->out, "bf16");
  std::vector<Problem> set;
  for (uint64_t i = 0; i < 6; ++i) set.push_back(small_problem(4.0, i));
  std::vector<const Problem*> ptrs;
  for (const Problem& p : set) ptrs.push_back(&p);
  const std::vector<Estimate> a = fp32->solve_batch(ptrs, 1), b = bf16->solve_batch(ptrs, 1),
                              b2 = bf16->solve_batch(ptrs, 2), a2 = fp32->solve_batch(ptrs, 2);
  for (size_t i = 0; i < set.size(); ++i) {
    ASSERT_TRUE(a[i].success && b[i].success) << b[i].message;
    const double d = set[i].pose_distance(a[i].pose(), b[i].pose());
    const double err = pose_errors(set[i], a[i].pose()).err3d;
    // Measured: at most 3.2e-3 of the diameter between the two (this net is barely trained), against an
    // error of ~0.3 of the net.
    EXPECT_LT(d, 0.01) << i;
    EXPECT_LT(d, 0.05 * err) << i;
    EXPECT_EQ(b[i].R, b2[i].R);
    EXPECT_EQ(b[i].t, b2[i].t);
    EXPECT_EQ(a[i].R, a2[i].R) << "fp32";
    EXPECT_EQ(a[i].t, a2[i].t) << "fp32";
  }
  Problem q = set[0];
  for (int k = 0; k < q.num_keypoints(); ++k)
    std::reverse(q.corrs.begin() + q.cluster_begin[k], q.corrs.begin() + q.cluster_begin[k + 1]);
  const Estimate r = bf16->solve(q);
  EXPECT_EQ(r.R, b[0].R);  // each row is computed on its own: the max-pool sees the same values
  EXPECT_EQ(r.t, b[0].t);
  Problem swapped = set[0];
  std::swap_ranges(swapped.corrs.begin() + swapped.cluster_begin[0],
                   swapped.corrs.begin() + swapped.cluster_begin[1],
                   swapped.corrs.begin() + swapped.cluster_begin[1]);
  const Estimate s = bf16->solve(swapped);
  EXPECT_GT((s.R - b[0].R).norm() + (s.t - b[0].t).norm(), 1e-3);
  try {
    solver("net-grouped", grouped_->out, "fp16");
    ADD_FAILURE() << "precision fp16 accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("'precision' must be \"fp32\" or \"bf16\""), std::string::npos)
        << e.what();
  }
}

TEST_F(Nets, SwappingTwoClustersChangesThePose) {
  const auto net = solver("net-grouped", grouped_->out);
  const Problem p = small_problem(4.0, 0);
  Problem q = p;
  std::swap_ranges(q.corrs.begin() + q.cluster_begin[0], q.corrs.begin() + q.cluster_begin[1],
                   q.corrs.begin() + q.cluster_begin[1]);
  const Estimate a = net->solve(p), b = net->solve(q);
  ASSERT_TRUE(a.success && b.success);
  EXPECT_GT((a.R - b.R).norm() + (a.t - b.t).norm(), 1e-3);
}

TEST_F(Nets, UnequalClustersArePaddedInvisibly) {
  // A cluster padded with copies of its own candidates pools to the same feature: duplicating candidates
  // of a cluster (a problem with unequal cluster sizes) leaves the pose unchanged.
  const auto net = solver("net-grouped", grouped_->out);
  const Problem p = small_problem(4.0, 1);
  Problem q = p;
  q.corrs.insert(q.corrs.begin() + q.cluster_begin[4], q.corrs.begin() + q.cluster_begin[3],
                 q.corrs.begin() + q.cluster_begin[3] + 3);
  q.is_outlier.insert(q.is_outlier.begin(), 3, 0);
  for (int k = 4; k <= q.num_keypoints(); ++k) q.cluster_begin[k] += 3;
  ASSERT_EQ(q.validate(), "");
  const Estimate a = net->solve(p), b = net->solve(q);
  ASSERT_TRUE(a.success && b.success) << b.message;
  EXPECT_LT((a.R - b.R).norm(), 1e-5);
  EXPECT_LT((a.t - b.t).norm(), 1e-5);
}

TEST_F(Nets, SavedWeightsReproduceTheTrainedNetwork) {
  // The last log row's validation error was computed by the in-memory network; the saved file must give
  // the same number on the same validation problems.
  const auto rows = read_csv(grouped_->log);
  const double logged = std::stod(rows.back()[4]);
  const auto net = solver("net-grouped", grouped_->out);
  // The validation problems of the log's first level, drawn as the trainer draws them.
  std::vector<Problem> val;
  for (int i = 0; i < grouped_->val_samples; ++i) val.push_back(validation_problem(*grouped_, 0, i));
  std::vector<const Problem*> ptrs;
  for (const Problem& p : val) ptrs.push_back(&p);
  const std::vector<Estimate> est = net->solve_batch(ptrs, 1);
  double sum = 0;
  for (size_t i = 0; i < val.size(); ++i) {
    ASSERT_TRUE(est[i].success);
    sum += pose_errors(val[i], est[i].pose()).err3d;
  }
  EXPECT_NEAR(sum / val.size(), logged, 1e-6 * logged);
  // Two loads of one file give bit-identical poses.
  const auto again = solver("net-grouped", grouped_->out);
  const Estimate a = net->solve(val[0]), b = again->solve(val[0]);
  EXPECT_EQ(a.R, b.R);
  EXPECT_EQ(a.t, b.t);
}

TEST_F(Nets, WeightFilesRecordWhatTheyHold) {
  const NetFile f = read_net_file(grouped_->out);
  EXPECT_EQ(f.kind, "weights");
  EXPECT_EQ(f.get("arch"), "grouped");
  EXPECT_EQ(f.get("corr_type"), "point");
  EXPECT_EQ(f.get("preset"), "paper");
  EXPECT_EQ(f.get("normalisation"), kNormalisation);
  EXPECT_EQ(f.get("seed"), "5");
  EXPECT_EQ(f.get("samples_seen"), "2400");
  EXPECT_EQ(f.get("train_config"), grouped_->to_toml());
}

TEST_F(Nets, BadWeightFilesAreClearErrors) {
  const std::string bytes = file_contents(grouped_->out);
  const std::string truncated = tmp("truncated.pnw"), foreign = tmp("foreign.pnw"),
                    corrupt = tmp("corrupt.pnw");
  for (size_t cut : {size_t{5}, size_t{40}, bytes.size() / 2, bytes.size() - 1}) {
    write(truncated, bytes.substr(0, cut));
    expect_error([&] { solver("net-grouped", truncated); },
                 cut < 8 ? "not a pnpbench network file" : "truncated");
  }
  write(foreign, "name = \"not a network\"\n");
  expect_error([&] { solver("net-grouped", foreign); }, "not a pnpbench network file");
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x20;
  write(corrupt, flipped);
  expect_error([&] { solver("net-grouped", corrupt); }, "checksum");
  expect_error([&] { solver("net-grouped", tmp("missing.pnw")); }, "cannot open");
  // Right file, wrong solver; a checkpoint is not a weight file.
  expect_error([&] { solver("net-grouped", ungrouped_->out); }, "holds a ungrouped network");
  expect_error([&] { solver("net-ungrouped-wide", ungrouped_->out); }, "needs a ungrouped-wide one");
  expect_error([&] { solver("net-grouped", grouped_->checkpoint); }, "not network weights");
}

TEST_F(Nets, ProblemsThatDoNotFitTheWeightsFailWithTheReason) {
  const auto net = solver("net-grouped", grouped_->out);
  EXPECT_TRUE(net->accepts(CorrType::kPoint));
  EXPECT_FALSE(net->accepts(CorrType::kVector));
  Estimate e = net->solve(small_problem(1.0, 0, CorrType::kVector));
  EXPECT_FALSE(e.success);
  EXPECT_NE(e.message.find("no weights for vector"), std::string::npos) << e.message;
  Problem cube = make_problem(1.0, 0.1, 0, CorrType::kPoint, Preset::kReference, kM);
  e = net->solve(cube);
  EXPECT_FALSE(e.success);
  EXPECT_NE(e.message.find("trained on scene 'paper', the problem is of scene 'reference'"),
            std::string::npos)
      << e.message;
  Problem cam = small_problem(1.0, 0);
  cam.camera.fx = 500;
  e = net->solve(cam);
  EXPECT_FALSE(e.success);
  EXPECT_NE(e.message.find("the problem of scene 'paper' has another camera"), std::string::npos)
      << e.message;
  // A problem of no named scene (hand-built) is judged by its camera and keypoints alone.
  cube.scene.clear();
  e = net->solve(cube);
  EXPECT_FALSE(e.success);
  EXPECT_NE(e.message.find("the keypoints of the problem (of no named scene) are not those of scene 'paper'"),
            std::string::npos)
      << e.message;
  Problem unnamed = small_problem(1.0, 0);
  unnamed.scene.clear();
  EXPECT_TRUE(net->solve(unnamed).success);
}

// `p` without the candidates `drop` (indices into p.corrs), built by hand.
Problem without_candidates(const Problem& p, const std::vector<int>& drop) {
  Problem q = p;
  q.corrs.clear();
  q.is_outlier.clear();
  q.cluster_begin = {0};
  for (int k = 0; k < p.num_keypoints(); ++k) {
    for (int i = p.cluster_begin[k]; i < p.cluster_begin[k + 1]; ++i) {
      if (std::find(drop.begin(), drop.end(), i) != drop.end()) continue;
      q.corrs.push_back(p.corrs[i]);
      q.is_outlier.push_back(p.is_outlier[i]);
    }
    q.cluster_begin.push_back(static_cast<int>(q.corrs.size()));
  }
  return q;
}

// Issue 28, item 6: a learned solver reads only the candidates that carry evidence (net_format.h) and
// refuses a problem with a cluster of none instead of returning a pose.
void expect_evidence_rules(const Solver& net, const std::string& name) {
  const Problem p = small_problem(4.0, 2);
  ASSERT_TRUE(all_carry_evidence(p));
  Problem far = p;
  for (int i = far.cluster_begin[3]; i < far.cluster_begin[4]; ++i) far.corrs[i].dx = 1e7;
  Estimate e = net.solve(far);
  EXPECT_FALSE(e.success);
  EXPECT_EQ(e.message,
            name +
                ": cluster 3 carries no evidence: none of its 16 candidates has its cell within "
                "the image widened by its size and its predicted point within 10 focal lengths of the "
                "principal point");
  Problem off = p;
  for (int i = off.cluster_begin[0]; i < off.cluster_begin[1]; ++i) off.corrs[i].x = -1e6;
  EXPECT_NE(net.solve(off).message.find("cluster 0 carries no evidence"), std::string::npos);
  // Half of cluster 5 and one candidate of cluster 1 without evidence: the pose of the problem without them,
  // bit for bit, and not the pose of the problem as it was.
  Problem some = p;
  std::vector<int> drop = {p.cluster_begin[1] + 4};
  some.corrs[drop[0]].dy = -1e9;
  for (int i = p.cluster_begin[5]; i < p.cluster_begin[5] + 8; ++i) {
    some.corrs[i].dx = 3e6;
    drop.push_back(i);
  }
  EXPECT_FALSE(all_carry_evidence(some));
  const Problem kept = without_candidates(some, drop);
  ASSERT_EQ(kept.validate(), "");
  EXPECT_EQ(kept.cluster_size(5), 8);
  const Estimate a = net.solve(some), b = net.solve(kept), c = net.solve(p);
  ASSERT_TRUE(a.success && b.success && c.success) << a.message << b.message;
  EXPECT_EQ(a.R, b.R);
  EXPECT_EQ(a.t, b.t);
  EXPECT_NE(a.t, c.t);
}

TEST_F(Nets, AClusterWithoutEvidenceIsRefusedAndCandidatesWithoutEvidenceAreNotRead) {
  expect_evidence_rules(*solver("net-grouped", grouped_->out), "net-grouped");
}

TEST(NetEvidence, TheBoundsOfEvidenceAndEveryGeneratedCandidateWithinThem) {
  Camera cam;
  cam.width = 640;
  cam.height = 480;
  cam.fx = 800;
  cam.fy = 700;
  cam.cx = 320;
  cam.cy = 240;
  const auto point = [&](double x, double y, double dx, double dy) {
    return carries_evidence({x, y, dx, dy}, cam, CorrType::kPoint);
  };
  EXPECT_TRUE(point(-640, -480, 0, 0));
  EXPECT_TRUE(point(1280, 960, 0, 0));
  EXPECT_FALSE(point(-641, 0, 1, 0));
  EXPECT_FALSE(point(0, 961, 0, -1));
  // Predicted points within 10 focal lengths of the principal point: x in [-7680, 8320], y in [-6760, 7240].
  EXPECT_TRUE(point(0, 0, 8320, 7240));
  EXPECT_TRUE(point(0, 0, -7680, -6760));
  EXPECT_FALSE(point(0, 0, 8321, 0));
  EXPECT_FALSE(point(0, 0, 0, -6761));
  const auto vector = [&](double x, double y, double dx, double dy) {
    return carries_evidence({x, y, dx, dy}, cam, CorrType::kVector);
  };
  EXPECT_TRUE(vector(10, 10, 0, 0));  // a cell on its keypoint
  EXPECT_TRUE(vector(10, 10, 0.6, 0.8));
  EXPECT_TRUE(vector(10, 10, 1.5, 0));
  EXPECT_FALSE(vector(10, 10, 1.2, 1.2));
  EXPECT_FALSE(vector(10, 2000, 0, 1));
  // The generator's problems (every scene, both types, outliers and noise at the protocol's highest levels)
  // all carry evidence: the rule changes no pose of a generated problem.
  for (const Preset preset : {Preset::kPaper, Preset::kReference})
    for (const CorrType type : {CorrType::kPoint, CorrType::kVector})
      for (uint64_t i = 0; i < 20; ++i)
        EXPECT_TRUE(all_carry_evidence(make_problem(30.0, 0.5, i, type, preset, 64)))
            << to_string(preset) << " " << to_string(type) << " " << i;
  // So do the generic network's training family's (every shape, camera and law).
  const SceneFamily family;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    GeneratorOptions o = testing::problem_options(30.0, 0.5, seed % 2 ? CorrType::kVector : CorrType::kPoint);
    o.scene = family.draw(seed, family.draw_count(seed));
    o.cluster_size = 16;
    EXPECT_TRUE(all_carry_evidence(generate_problem(o, 7, 0, seed))) << seed;
  }
}

// Issue 24: a network knows its scene. net-grouped trained on the paper scene refuses a planar problem
// naming both scenes; one trained on the planar scene serves it, records the scene in its weight file, and
// refuses the paper scene's problems in turn.
TEST_F(Nets, NetGroupedOnASceneItWasNotTrainedOnRefusesNamingBothScenes) {
  GeneratorOptions opts;
  opts.scene = named_scene("planar");
  opts.cluster_size = kM;
  opts.noise_px = 1.0;
  const Problem planar = generate_problem(opts, 3, 0, 0);
  const Estimate e = solver("net-grouped", grouped_->out)->solve(planar);
  EXPECT_FALSE(e.success);
  EXPECT_NE(e.message.find("net-grouped: the network was trained on scene 'paper', the problem is of scene "
                           "'planar'"),
            std::string::npos)
      << e.message;
  // reproduce leaves it out of a planar sweep with that reason.
  SweepConfig sweep = parse_sweep_config(
      "seed = 1\nsamples = 4\npreset = \"planar\"\ncluster_size = 16\nsolvers = [\"net-grouped\"]\n"
      "[solver_options.net-grouped]\nweights = \"" +
          grouped_->out + "\"\n[sweep]\nvariable = \"noise_px\"\nvalues = [1]\noutlier_ratio = 0.1\n",
      "planar.toml");
  const std::string why = solver_unavailable_reason(sweep, "net-grouped");
  EXPECT_NE(why.find("the network was trained on scene 'paper', the problem is of scene 'planar'"),
            std::string::npos)
      << why;
  TrainConfig c = tiny_config("grouped_planar", NetArch::kGrouped, 10);
  c.scene = named_scene("planar");
  train(c, {false, 0, false});
  EXPECT_EQ(read_net_file(c.out).meta.at("scene"), named_scene("planar").to_toml());
  EXPECT_EQ(read_net_file(c.out).meta.at("preset"), "planar");
  const auto on_planar = solver("net-grouped", c.out);
  EXPECT_TRUE(on_planar->solve(planar).success) << on_planar->solve(planar).message;
  const Estimate back = on_planar->solve(small_problem(1.0, 0));
  EXPECT_FALSE(back.success);
  EXPECT_NE(back.message.find("trained on scene 'planar', the problem is of scene 'paper'"),
            std::string::npos)
      << back.message;
}

// A weight file of before scenes records only `preset` (paper or reference): it still loads, as that
// named scene.
TEST_F(Nets, WeightFilesOfBeforeScenesLoadAsTheirPresetsScene) {
  TrainConfig reference = tiny_config("grouped_reference_old", NetArch::kGrouped, 4);
  reference.scene = named_scene("reference");
  train(reference, {false, 0, false});
  NetFile file = read_net_file(reference.out);
  ASSERT_EQ(file.meta.erase("scene"), 1u);
  EXPECT_EQ(file.meta.at("preset"), "reference");
  const std::string old = tmp("old_reference.pnw");
  write_net_file(file, old);
  const auto net = solver("net-grouped", old);
  const Problem cube = make_problem(1.0, 0.1, 0, CorrType::kPoint, Preset::kReference, kM);
  EXPECT_TRUE(net->solve(cube).success) << net->solve(cube).message;
  const Estimate e = net->solve(small_problem(1.0, 0));
  EXPECT_NE(e.message.find("trained on scene 'reference', the problem is of scene 'paper'"),
            std::string::npos)
      << e.message;
  // Its cube problems without a scene name: judged as the reference scene's by their keypoints.
  Problem unnamed = cube;
  unnamed.scene.clear();
  EXPECT_TRUE(net->solve(unnamed).success);
}

TEST_F(Nets, ResumeEqualsAnUninterruptedRun) {
  const TrainConfig whole = tiny_config("whole", NetArch::kGrouped, 40);
  train(whole, {false, 0, false});
  TrainConfig parts = tiny_config("parts", NetArch::kGrouped, 40);
  parts.name = whole.name;  // same run, other files
  const TrainSummary first = train(parts, {false, 15, false});
  EXPECT_FALSE(first.finished);
  EXPECT_EQ(first.steps, 15);
  const TrainSummary rest = train(parts, {true, 0, false});
  EXPECT_TRUE(rest.finished);
  const auto a = read_csv(whole.log), b = read_csv(parts.log);
  ASSERT_EQ(a.size(), b.size());
  for (size_t r = 0; r < a.size(); ++r)
    for (size_t col = 0; col + 1 < a[r].size(); ++col)  // all but elapsed_s
      EXPECT_EQ(a[r][col], b[r][col]) << "row " << r << " column " << col;
  EXPECT_EQ(read_net_file(whole.out).payload, read_net_file(parts.out).payload);
  // A checkpoint of another config is refused.
  TrainConfig other = parts;
  other.lr = 5e-4;
  expect_error([&] { train(other, {true, 0, false}); }, "different training config");
  // ... and so is one whose schedule would have given a step already taken another rate (milestone 0.25 of
  // 40 steps = step 10 < 15).
  other = parts;
  other.lr_milestones = {0.25};
  TrainRunOptions again{false, 15, false};
  again.overwrite = true;
  ASSERT_EQ(train(parts, again).steps, 15);
  expect_error([&] { train(other, {true, 0, false}); }, "step 10 of the checkpoint ran at lr");
}

// Every architecture and correspondence type: a run in two pieces, the first on 2 threads and the rest on
// 1, equals an uninterrupted run on 2 threads bit for bit (the kernels' sums do not depend on the thread
// count, and the checkpoint carries Adam's state exactly).
TEST_F(Nets, ResumeOnAnotherThreadCountEqualsAnUninterruptedRun) {
  for (const NetArch arch :
       {NetArch::kGrouped, NetArch::kUngrouped, NetArch::kUngroupedWide, NetArch::kGeneric})
    for (const CorrType type : {CorrType::kPoint, CorrType::kVector}) {
      const std::string tag = to_string(arch) + "_" + to_string(type);
      TrainConfig whole = tiny_config("whole_" + tag, arch, 12);
      whole.corr_type = type;
      whole.threads = 2;
      whole.log_every = 4;
      whole.checkpoint_every = 4;
      ASSERT_TRUE(train(whole, {false, 0, false}).finished) << tag;
      TrainConfig parts = tiny_config("parts_" + tag, arch, 12);
      parts.name = whole.name;
      parts.corr_type = type;
      parts.threads = 2;
      parts.log_every = 4;
      parts.checkpoint_every = 4;
      ASSERT_EQ(train(parts, {false, 5, false}).steps, 5) << tag;
      parts.threads = 1;
      ASSERT_TRUE(train(parts, {true, 0, false}).finished) << tag;
      EXPECT_EQ(read_net_file(whole.out).payload, read_net_file(parts.out).payload) << tag;
      const auto a = read_csv(whole.log), b = read_csv(parts.log);
      ASSERT_EQ(a.size(), b.size()) << tag;
      for (size_t r = 0; r < a.size(); ++r)
        for (size_t col = 0; col + 1 < a[r].size(); ++col)  // all but elapsed_s
          EXPECT_EQ(a[r][col], b[r][col]) << tag << " row " << r << " column " << col;
    }
}

// A checkpoint without the kernels' Adam state (the LibTorch trainer of earlier builds) is refused with
// the reason.
TEST_F(Nets, ACheckpointOfTheLibTorchTrainerIsRefused) {
  TrainConfig c = tiny_config("old_ckpt", NetArch::kGrouped, 10);
  ASSERT_EQ(train(c, {false, 3, false}).steps, 3);
  NetFile file = read_net_file(c.checkpoint);
  file.meta.erase("adam_state");
  file.meta["optimizer"] = "LibTorch archive bytes";
  write_net_file(file, c.checkpoint);
  expect_error([&] { train(c, {true, 0, false}); }, "LibTorch trainer of an earlier build");
}

// A finished constant-rate run continued under a config with a later budget and a decay after the steps
// taken (the shipped networks' way to a schedule) equals that config run from the start.
TEST_F(Nets, ALateDecayContinuesAConstantRun) {
  TrainConfig decayed = tiny_config("decayed", NetArch::kGrouped, 40);
  decayed.lr_milestones = {0.75};  // step 30
  train(decayed, {false, 0, false});
  TrainConfig constant = tiny_config("constant", NetArch::kGrouped, 30);
  constant.name = decayed.name;
  constant.lr_milestones = {};
  ASSERT_TRUE(train(constant, {false, 0, false}).finished);
  TrainConfig continued = decayed;
  continued.out = constant.out;
  continued.log = constant.log;
  continued.checkpoint = constant.checkpoint;
  ASSERT_TRUE(train(continued, {true, 0, false}).finished);
  EXPECT_EQ(read_net_file(decayed.out).payload, read_net_file(continued.out).payload);
  const auto a = read_csv(decayed.log), b = read_csv(continued.log);
  ASSERT_FALSE(b.empty());
  EXPECT_EQ(a.back()[3], b.back()[3]);  // the last logged loss
}

// A run whose validation levels are invalid stops before it touches its log.
TEST(TrainRun, BadValuesStopARunBeforeItWritesAnything) {
  TrainConfig c = tiny_config("bad_val", NetArch::kGrouped, 4);
  write(c.log, "an earlier log\n");
  c.val_noise_px = {-5};
  expect_error([&] { train(c, {false, 0, false}); }, "val_noise_px must hold finite numbers >= 0");
  EXPECT_EQ(file_contents(c.log), "an earlier log\n");
}

// Issue 28: a run keeps what an earlier one left until it has trained. Without --resume an existing
// checkpoint is an error unless `overwrite`; with it, a config that fails on its first sample leaves the log
// and the checkpoint as they were, and one that trains replaces both.
TEST(TrainRun, AFreshRunKeepsTheEarlierLogAndCheckpointUntilItHasTrained) {
  TrainConfig c = tiny_config("keeps", NetArch::kGrouped, 4);
  c.log_every = 2;
  c.checkpoint_every = 2;
  ASSERT_TRUE(train(c, {false, 0, false}).finished);
  const std::string log = file_contents(c.log), ckpt = file_contents(c.checkpoint);
  expect_error(
      [&] {
        train(c, {false, 0, false});
      },
      "a checkpoint of an earlier run exists: continue it "
      "with --resume, or start over with --overwrite");
  EXPECT_EQ(file_contents(c.log), log);
  EXPECT_EQ(file_contents(c.checkpoint), ckpt);
  // A scene whose mask can never hold m cells (a sphere a few pixels wide): the first sample fails.
  TrainConfig unreachable = c;
  unreachable.scene.name = "speck";
  unreachable.scene.object.half_extents = {0.01, 0.01, 0.01};
  ASSERT_EQ(unreachable.check(), "");
  TrainRunOptions overwrite{false, 0, false};
  overwrite.overwrite = true;
  expect_error([&] { train(unreachable, overwrite); }, "mask cells");
  EXPECT_EQ(file_contents(c.log), log);
  EXPECT_EQ(file_contents(c.checkpoint), ckpt);
  // Over it with another seed: both files are this run's.
  TrainConfig other = c;
  other.seed = 6;
  ASSERT_TRUE(train(other, overwrite).finished);
  EXPECT_NE(file_contents(c.checkpoint), ckpt);
  EXPECT_NE(file_contents(c.log), log);
  EXPECT_EQ(read_csv(c.log).size(), 2u);  // its own rows only
  EXPECT_FALSE(std::filesystem::exists(c.checkpoint + ".lock"));
}

// One run per checkpoint: the lock file of a live process (this one) stops a second run, naming the process;
// a lock left by a process that no longer runs is replaced with a warning.
TEST(TrainRun, OneRunAtATimePerCheckpointAndAStaleLockIsReplaced) {
  TrainConfig c = tiny_config("locked", NetArch::kGrouped, 2);
  const std::string lock = c.checkpoint + ".lock";
  write(
      lock, std::to_string(getpid()) + " " + [] {
        char host[256] = {};
        gethostname(host, sizeof host - 1);
        return std::string(host);
      }() + "\n");
  expect_error([&] { train(c, {false, 0, false}); }, "is in use by process " + std::to_string(getpid()));
  EXPECT_FALSE(std::filesystem::exists(c.checkpoint));
  EXPECT_TRUE(std::filesystem::exists(lock));  // not this run's to remove
  // A child that has exited: its pid no longer runs.
  const pid_t child = fork();
  if (child == 0) _exit(0);
  ASSERT_GT(child, 0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  std::string text = file_contents(lock);
  write(lock, std::to_string(child) + text.substr(text.find(' ')));
  ::testing::internal::CaptureStderr();
  ASSERT_TRUE(train(c, {false, 0, false}).finished);
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("removing the stale lock of process " + std::to_string(child)), std::string::npos)
      << err;
  EXPECT_FALSE(std::filesystem::exists(lock));
  write(lock, "not a lock\n");
  TrainRunOptions resume{true, 0, false};
  expect_error([&] { train(c, resume); },
               "a lock file of the checkpoint " + c.checkpoint + " that is not pnpbench's");
  std::filesystem::remove(lock);
  // Issue 38: a run of another checkpoint but the same log (a live one's lock on it, this process's) stops
  // too, before it touches either file: the log kept only the later run's rows.
  TrainConfig other = c;
  other.checkpoint = c.checkpoint + ".other";
  std::filesystem::remove(other.checkpoint);
  const std::string log = file_contents(c.log);
  write(c.log + ".lock", text);
  expect_error([&] { train(other, {false, 0, false}); }, "the log " + c.log + " is in use by process");
  EXPECT_FALSE(std::filesystem::exists(other.checkpoint));
  EXPECT_FALSE(std::filesystem::exists(other.checkpoint + ".lock")) << "its own lock released";
  EXPECT_EQ(file_contents(c.log), log);
  std::filesystem::remove(c.log + ".lock");
}

// Without a `weights` option a learned solver loads every shipped file of its architecture and serves each
// problem with the network of its preset: the same poses as that file alone gives, and a problem of a
// preset with no network fails with the reason.
TEST_F(Nets, ShippedNetworksServeTheProblemsOfTheirPreset) {
  TrainConfig reference = tiny_config("grouped_reference", NetArch::kGrouped, 20);
  reference.scene = named_scene("reference");
  train(reference, {false, 0, false});
  const std::string dir = tmp("models");
  std::filesystem::create_directories(dir);
  std::filesystem::copy_file(grouped_->out, dir + "/net-grouped-point.pnw",
                             std::filesystem::copy_options::overwrite_existing);
  const Problem paper = small_problem(3.0, 1);
  const Problem cube = make_problem(3.0, 0.1, 1, CorrType::kPoint, Preset::kReference, kM);
  const auto set_models_dir = [](const std::string& d) {
    ASSERT_EQ(setenv("PNPBENCH_MODELS_DIR", d.c_str(), 1), 0);
  };
  set_models_dir(dir);
  {
    // The paper network alone: the cube's problem is refused, and says why.
    const auto only_paper = SolverRegistry::instance().make("net-grouped", SolverParams{});
    const Estimate e = only_paper->solve(cube);
    EXPECT_FALSE(e.success);
    EXPECT_NE(e.message.find("trained on scene 'paper', the problem is of scene 'reference'"),
              std::string::npos)
        << e.message;
  }
  std::filesystem::copy_file(reference.out, dir + "/net-grouped-reference-point.pnw",
                             std::filesystem::copy_options::overwrite_existing);
  const auto both = SolverRegistry::instance().make("net-grouped", SolverParams{});
  unsetenv("PNPBENCH_MODELS_DIR");
  const auto paper_alone = solver("net-grouped", grouped_->out);
  const auto cube_alone = solver("net-grouped", reference.out);
  const std::vector<Estimate> served = both->solve_batch({&paper, &cube}, 1);
  const Estimate a = paper_alone->solve(paper), b = cube_alone->solve(cube);
  ASSERT_TRUE(served[0].success && served[1].success && a.success && b.success) << served[1].message;
  EXPECT_EQ(served[0].R, a.R);
  EXPECT_EQ(served[0].t, a.t);
  EXPECT_EQ(served[1].R, b.R);
  EXPECT_EQ(served[1].t, b.t);
  // The paper network's pose of the cube's problem would be another one.
  EXPECT_NE(paper_alone->solve(cube).t, b.t);
}

// Issue 27: net-generic, one network for any object. A tiny one trained on the paper scene, shared by the
// tests of this suite.
class GenericNet : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    register_all_solvers();
    config_ = new TrainConfig(tiny_config("generic", NetArch::kGeneric, 20));
    train(*config_, {false, 0, false});
  }
  static void TearDownTestSuite() { delete config_; }
  static std::unique_ptr<Solver> solver(const std::string& weights) {
    SolverParams p;
    p.values["weights"] = weights;
    return SolverRegistry::instance().make("net-generic", p);
  }
  // The trained network's weight file with another keypoint-scale range.
  static std::string with_scale_range(const std::string& name, double lo, double hi) {
    NetFile f = read_net_file(config_->out);
    f.meta["keypoint_scale_min"] = toml_double(lo);
    f.meta["keypoint_scale_max"] = toml_double(hi);
    const std::string path = tmp(name);
    write_net_file(f, path);
    return path;
  }
  static TrainConfig* config_;
};
TrainConfig* GenericNet::config_ = nullptr;

void expect_invalid_argument(const std::function<void()>& f, const std::string& needle) {
  const std::string e = testing::error_of<std::invalid_argument>(f);
  EXPECT_NE(e.find(needle), std::string::npos) << "'" << e << "' lacks '" << needle << "'";
  EXPECT_FALSE(e.empty());
}

// `p` with its clusters in the order `order` (order[k]: the old index of new cluster k), each with its
// keypoint.
Problem permuted_clusters(const Problem& p, const std::vector<int>& order) {
  Problem q = p;
  q.corrs.clear();
  q.is_outlier.clear();
  q.keypoints_obj.clear();
  q.cluster_begin = {0};
  for (const int k : order) {
    q.keypoints_obj.push_back(p.keypoints_obj[k]);
    q.corrs.insert(q.corrs.end(), p.corrs.begin() + p.cluster_begin[k],
                   p.corrs.begin() + p.cluster_begin[k + 1]);
    q.is_outlier.insert(q.is_outlier.end(), p.is_outlier.begin() + p.cluster_begin[k],
                        p.is_outlier.begin() + p.cluster_begin[k + 1]);
    q.cluster_begin.push_back(static_cast<int>(q.corrs.size()));
  }
  return q;
}

std::vector<int> iota(int n) {
  std::vector<int> v(n);
  for (int k = 0; k < n; ++k) v[k] = k;
  return v;
}

TEST_F(GenericNet, PermutingTheClustersWithTheirKeypointsGivesThePoseBitForBit) {
  const auto net = solver(config_->out);
  std::mt19937 rng(27);
  for (uint64_t i = 0; i < 4; ++i) {
    const Problem p = small_problem(4.0, i);
    std::vector<int> order = iota(p.num_keypoints());
    std::shuffle(order.begin(), order.end(), rng);
    const Problem q = permuted_clusters(p, order);
    ASSERT_EQ(q.validate(), "");
    const Estimate a = net->solve(p), b = net->solve(q);
    ASSERT_TRUE(a.success && b.success) << a.message << b.message;
    EXPECT_EQ(a.R, b.R) << i;
    EXPECT_EQ(a.t, b.t) << i;
    // Not a constant: another problem's pose differs.
    EXPECT_NE(a.t, net->solve(small_problem(4.0, i + 10)).t);
  }
}

// Problems of 4 to 16 clusters in one batch (the file's scale range widened, so that the 5-cluster subset
// and the doubled set fit): each pose is the one its problem gets alone, and a permutation's, bit for bit.
TEST_F(GenericNet, AnyClusterCountFromFourToSixteenInOneBatch) {
  const auto net = solver(with_scale_range("generic_wide.pnw", 0.1, 100));
  const Problem p = small_problem(4.0, 3);
  std::vector<int> doubled = iota(8);
  doubled.insert(doubled.end(), doubled.begin(), doubled.end());
  Problem sixteen = permuted_clusters(p, doubled);
  for (int k = 8; k < 16; ++k) sixteen.keypoints_obj[k] += Eigen::Vector3d(3, 0, 0);
  const std::vector<Problem> set = {
      p, permuted_clusters(p, {0, 1, 2, 3}), permuted_clusters(p, {4, 2, 0, 6, 1}), sixteen,
      permuted_clusters(sixteen, {15, 3, 9, 0, 1, 2, 4, 5, 6, 7, 8, 10, 11, 12, 13, 14})};
  std::vector<const Problem*> ptrs;
  for (const Problem& q : set) ptrs.push_back(&q);
  const std::vector<Estimate> batch = net->solve_batch(ptrs, 2);
  for (size_t i = 0; i < set.size(); ++i) {
    const Estimate alone = net->solve(set[i]);
    ASSERT_TRUE(batch[i].success && alone.success) << i << ": " << batch[i].message;
    EXPECT_EQ(batch[i].R, alone.R) << i;
    EXPECT_EQ(batch[i].t, alone.t) << i;
  }
  EXPECT_EQ(batch[4].R, batch[3].R);
  EXPECT_EQ(batch[4].t, batch[3].t);
  EXPECT_NE(batch[1].t, batch[2].t);
}

TEST_F(GenericNet, RefusesClusterCountsOutsideFourToTwentyAndScalesOutsideItsTraining) {
  const auto net = solver(config_->out);
  const Problem p = small_problem(4.0, 0);
  std::vector<int> twenty_one = iota(8);
  for (int k = 0; k < 13; ++k) twenty_one.push_back(k % 8);
  // The encoding refuses both naming the range; the solver fails each problem with the reason (3 clusters:
  // the validity check of every solver's problems says it first).
  const std::vector<std::tuple<Problem, std::string, std::string>> bad = {
      {permuted_clusters(p, {0, 1, 2}),
       "net-generic serves problems of 4 to 20 keypoint clusters, the problem has 3",
       "a problem needs at least 4 keypoints, this one has 3"},
      {permuted_clusters(p, twenty_one),
       "net-generic serves problems of 4 to 20 keypoint clusters, the problem has 21",
       "net-generic serves problems of 4 to 20 keypoint clusters, the problem has 21"}};
  for (const auto& [q, message, solver_message] : bad) {
    const Estimate e = net->solve(q);
    EXPECT_FALSE(e.success);
    EXPECT_EQ(e.message, "net-generic: " + solver_message);
    expect_invalid_argument(
        [&] {
          std::vector<float> input(static_cast<size_t>(q.num_keypoints()) * kM * 7);
          encode_problem(q, NetArch::kGeneric, kM, input.data());
        },
        message);
  }
  // The paper scene's keypoints have one scale, the range of this network's training.
  const double scale = keypoint_frame(p.keypoints_obj).scale;
  const NetFile f = read_net_file(config_->out);
  EXPECT_EQ(f.get("keypoint_scale_min"), toml_double(scale));
  EXPECT_EQ(f.get("keypoint_scale_max"), toml_double(scale));
  Problem big = p;
  for (Eigen::Vector3d& k : big.keypoints_obj) k *= 2;
  big.scene.clear();
  Estimate e = net->solve(big);
  EXPECT_FALSE(e.success);
  EXPECT_NE(
      e.message.find("net-generic was trained on keypoint sets of scale (diameter) 3.4641016151377544 to "
                     "3.4641016151377544, the problem's keypoints have scale 6.928203230275509"),
      std::string::npos)
      << e.message;
  // In a range that holds it, the same problem is served.
  EXPECT_TRUE(solver(with_scale_range("generic_big.pnw", 1, 10))->solve(big).success);
  expect_error([&] { solver(with_scale_range("generic_bad_range.pnw", 2, 1)); },
               "keypoint_scale_min and keypoint_scale_max must satisfy 0 < min <= max");
}

// One set of weights for any scene: a problem of the reference scene (another object and camera) whose
// keypoints have the paper's scale is served; the scene names of the file do not restrict it.
TEST_F(GenericNet, ServesAnyCameraAndAnyObjectOfItsScaleRange) {
  const auto net = solver(with_scale_range("generic_any.pnw", 0.1, 100));
  const Problem cube = make_problem(3.0, 0.1, 1, CorrType::kPoint, Preset::kReference, kM);
  const Estimate e = net->solve(cube);
  EXPECT_TRUE(e.success) << e.message;
  Problem cam = small_problem(1.0, 0);
  cam.camera.fx = 500;
  EXPECT_TRUE(net->solve(cam).success);
  EXPECT_FALSE(net->solve(small_problem(1.0, 0, CorrType::kVector)).success);
}

// A network trained on a [family] (4 to 6 keypoints here) is saved with the family's largest count, loads,
// and serves a problem of a scene and a count of its own (the shipped net-generic's file, from a family of 4
// to 20, once failed to load: its num_keypoints was checked against the paper scene's 8).
TEST(GenericNetFamily, ANetworkTrainedOnAFamilyLoadsAndServesAnyCountOfIt) {
  register_all_solvers();
  TrainConfig c = tiny_config("generic_family", NetArch::kGeneric, 4);
  c.family = SceneFamily{};
  c.family->count_min = 4;
  c.family->count_max = 6;
  c.val_samples = 4;
  ASSERT_EQ(c.check(), "");
  train(c, {false, 0, false});
  const NetFile f = read_net_file(c.out);
  EXPECT_EQ(f.get("num_keypoints"), "6");
  SolverParams p;
  p.values["weights"] = c.out;
  const auto net = SolverRegistry::instance().make("net-generic", p);
  GeneratorOptions o = testing::problem_options(3.0, 0.1);
  o.cluster_size = kM;
  o.scene = c.family->draw(3, 5);
  const Estimate e = net->solve(generate_problem(o, 7, 0, 0));
  EXPECT_TRUE(e.success) << e.message;
  NetFile bad = f;
  bad.meta["num_keypoints"] = "21";
  write_net_file(bad, tmp("generic_family_21.pnw"));
  p.values["weights"] = tmp("generic_family_21.pnw");
  expect_error([&] { SolverRegistry::instance().make("net-generic", p); },
               "num_keypoints 21 is outside the 4 to 20 clusters a generic network serves");
}

TEST_F(GenericNet, AClusterWithoutEvidenceIsRefusedAndCandidatesWithoutEvidenceAreNotRead) {
  expect_evidence_rules(*solver(config_->out), "net-generic");
}

TEST_F(GenericNet, WeightFilesRecordTheArchitectureAndWithoutWeightsItRefuses) {
  const NetFile f = read_net_file(config_->out);
  EXPECT_EQ(f.get("arch"), "generic");
  EXPECT_EQ(f.get("normalisation"), kGenericNormalisation);
  SolverParams grouped;
  grouped.values["weights"] = config_->out;
  expect_error([&] { SolverRegistry::instance().make("net-grouped", grouped); }, "holds a generic network");
  const std::string dir = tmp("no_models");
  std::filesystem::create_directories(dir);
  ASSERT_EQ(setenv("PNPBENCH_MODELS_DIR", dir.c_str(), 1), 0);
  expect_invalid_argument([&] { SolverRegistry::instance().make("net-generic", SolverParams{}); },
                          "net-generic: no weights: option 'weights' is not set and no shipped "
                          "weight file exists");
  unsetenv("PNPBENCH_MODELS_DIR");
}

TEST(NetSolvers, DefaultWeightsNameTheFileAndTheCommand) {
  EXPECT_NE(default_weights_path(NetArch::kGrouped, CorrType::kPoint, "reference")
                .find("results/models/net-grouped-reference-point.pnw"),
            std::string::npos);
  EXPECT_EQ(default_weights_command(NetArch::kGrouped, CorrType::kPoint, "reference"),
            "pnpbench train --config experiments/train_grouped_reference_point.toml");
  EXPECT_EQ(default_weights_command(NetArch::kGrouped, CorrType::kPoint, "planar"),
            "pnpbench train --config experiments/train_grouped_planar_point.toml");
  EXPECT_NE(default_weights_path(NetArch::kGrouped, CorrType::kVector)
                .find("results/models/net-grouped-vector.pnw"),
            std::string::npos);
  EXPECT_EQ(default_weights_command(NetArch::kUngroupedWide, CorrType::kPoint),
            "pnpbench train --config experiments/train_ungrouped_wide_point.toml");
}

}  // namespace
}  // namespace pnpbench

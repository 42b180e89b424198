// The learned solvers through their public seams (train(), the registry, the weight-file container):
// cluster-order semantics, a short training run lowering the loss, save/load, bad weight files, resume.
// Budgets are tiny (m = 16, batch 8) so that the whole file runs in seconds.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "experiments/metrics.h"
#include "experiments/register_all.h"
#include "nets/local_mlp.h"
#include "nets/net_format.h"
#include "nets/net_solvers.h"
#include "nets/train.h"
#include "solvers/registry.h"
#include "tests/temp_path.h"
#include "tests/test_problems.h"

namespace pnpbench {
namespace {

using testing::make_problem;

constexpr int kM = 16;

// CTest runs each test in its own process, several at once, and each process trains the suite's tiny
// networks: the process id keeps their files apart.
std::string tmp(const std::string& name) { return pnpbench::testing::temp_path("nets_" + name); }

std::string read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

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
  GeneratorOptions o;
  o.cluster_size = kM;
  o.noise_px = 5.0;
  o.outlier_ratio = grouped_->val_outlier_ratio;
  std::vector<Problem> val;
  for (int i = 0; i < grouped_->val_samples; ++i)
    val.push_back(generate_problem(o, grouped_->val_seed, 0, i));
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

void expect_error(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no error; expected one containing '" << needle << "'";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST_F(Nets, BadWeightFilesAreClearErrors) {
  const std::string bytes = read(grouped_->out);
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
  EXPECT_NE(e.message.find("'paper' preset"), std::string::npos) << e.message;
  Problem cam = small_problem(1.0, 0);
  cam.camera.fx = 500;
  e = net->solve(cam);
  EXPECT_FALSE(e.success);
  EXPECT_NE(e.message.find("protocol camera"), std::string::npos) << e.message;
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
  ASSERT_EQ(train(parts, {false, 15, false}).steps, 15);
  expect_error([&] { train(other, {true, 0, false}); }, "step 10 of the checkpoint ran at lr");
}

// Every architecture and correspondence type: a run in two pieces, the first on 2 threads and the rest on
// 1, equals an uninterrupted run on 2 threads bit for bit (the kernels' sums do not depend on the thread
// count, and the checkpoint carries Adam's state exactly).
TEST_F(Nets, ResumeOnAnotherThreadCountEqualsAnUninterruptedRun) {
  for (const NetArch arch : {NetArch::kGrouped, NetArch::kUngrouped, NetArch::kUngroupedWide})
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

// The inference MLP kernels against a float64 evaluation of the same weights, and the AVX-512 kernels
// against the portable ones, on random weights of the network's shapes (grouped 4 -> 128 -> 128 -> 128,
// wide 7 -> 128 -> 128 -> 1024), groups of 200 rows (not a multiple of the 6-row tile).
TEST(LocalMlp, MatchesAFloat64EvaluationAndThePortableKernels) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-0.3f, 0.3f);
  const auto random = [&](size_t n) {
    std::vector<float> v(n);
    for (float& x : v) x = u(rng);
    return v;
  };
  for (const auto& [in, pooled] : {std::pair<int, int>{4, 128}, std::pair<int, int>{7, 1024}}) {
    const int width = 128, groups = 3, m = 200;
    const auto w1 = random(in * width), b1 = random(width), w2 = random(width * width), b2 = random(width),
               w3 = random(width * pooled), b3 = random(pooled), x = random(groups * m * in);
    // The float64 reference.
    std::vector<double> ref(groups * pooled, -1e300);
    for (int g = 0; g < groups; ++g)
      for (int r = 0; r < m; ++r) {
        const float* xr = x.data() + (g * m + r) * in;
        std::vector<double> h1(width), h2(width);
        for (int c = 0; c < width; ++c) {
          double s = b1[c];
          for (int k = 0; k < in; ++k) s += double{xr[k]} * w1[k * width + c];
          h1[c] = s > 0 ? s : 0.1 * s;
        }
        for (int c = 0; c < width; ++c) {
          double s = b2[c];
          for (int k = 0; k < width; ++k) s += h1[k] * w2[k * width + c];
          h2[c] = s > 0 ? s : 0.1 * s;
        }
        for (int c = 0; c < pooled; ++c) {
          double s = b3[c];
          for (int k = 0; k < width; ++k) s += h2[k] * w3[k * pooled + c];
          ref[g * pooled + c] = std::max(ref[g * pooled + c], s);
        }
      }
    for (const Precision precision : {Precision::kFp32, Precision::kBf16}) {
      const bool bf16 = precision == Precision::kBf16;
      LocalMlp mlp(precision, in, width, pooled, w1.data(), b1.data(), w2.data(), b2.data(), w3.data(),
                   b3.data(), 0.1f);
      std::vector<float> fast(groups * pooled), portable(groups * pooled);
      mlp.pool(x.data(), groups, m, fast.data());
      mlp.set_portable(true);
      mlp.pool(x.data(), groups, m, portable.data());
      double worst_ref = 0, worst_kernels = 0, scale = 0;
      for (int i = 0; i < groups * pooled; ++i) {
        scale = std::max(scale, std::fabs(ref[i]));
        worst_ref = std::max(worst_ref, std::fabs(fast[i] - ref[i]));
        worst_kernels = std::max(worst_kernels, double{std::fabs(fast[i] - portable[i])});
      }
      // Measured, outputs of magnitude ~2: bf16 5e-3 from float64 (it keeps 8 bits) and 3e-5 (4 inputs) or
      // 6e-4 (1024 wide) between its kernels, which sum in different orders; fp32 ~1e-6, kernels identical.
      EXPECT_LT(worst_ref, (bf16 ? 0.01 : 1e-5) * scale) << in << (bf16 ? " bf16" : " fp32");
      if (LocalMlp::native(precision) && bf16) {
        EXPECT_LT(worst_kernels, 2e-3 * scale) << in;
      } else if (LocalMlp::native(precision)) {
        EXPECT_EQ(worst_kernels, 0.0) << in;
      }
      if (bf16) {
        EXPECT_GT(worst_ref, 1e-4 * scale);  // the rounding is really there: not the fp32 path
      }
    }
  }
  EXPECT_EQ(to_bf16(1.0f), 0x3f80);
  EXPECT_EQ(from_bf16(to_bf16(1.00390625f)), 1.0f);  // halfway, rounds to even
  EXPECT_EQ(from_bf16(to_bf16(1.01171875f)), 1.015625f);
  EXPECT_TRUE(std::isnan(from_bf16(to_bf16(std::nanf("")))));
}

TEST(TrainConfig, ParsesAndRejectsBadFiles) {
  const std::string base =
      "name = \"x\"\narch = \"grouped\"\ncorr_type = \"point\"\nseed = 1\nsamples = 64\nout = \"a.pnw\"\n"
      "log = \"a.csv\"\n";
  const TrainConfig c = parse_train_config(base, "t.toml");
  EXPECT_EQ(c.batch_size, 32);
  EXPECT_EQ(c.checkpoint, "a.pnw.ckpt");
  EXPECT_EQ(parse_train_config(c.to_toml(), "round trip").to_toml(), c.to_toml());
  expect_error([&] { parse_train_config(base + "lr_typo = 1\n", "t.toml"); },
               "t.toml: unknown key 'lr_typo'");
  expect_error([&] { parse_train_config("arch = \"grouped\"\n", "t.toml"); }, "missing key");
  expect_error([&] { parse_train_config(base + "lr = \"fast\"\n", "t.toml"); }, "'lr' must be a number");
  expect_error([&] { parse_train_config(base + "lr_milestones = [0.9, 0.5]\n", "t.toml"); }, "increasing");
  expect_error([&] { parse_train_config(base + "noise_max_px = -1\n", "t.toml"); }, "noise_max_px");
  expect_error([&] { parse_train_config(base + "name = [\n", "t.toml"); }, "line");
  std::string deep = base;
  deep.replace(deep.find("grouped"), 7, "deep");
  expect_error([&] { parse_train_config(deep, "t.toml"); }, "unknown network");
}

// Issue 12: numbers out of range are errors naming the key, the line and the allowed range (never a wrap to
// another value), sizes beyond sense are refused before anything is written, and the three output files must
// differ.
TEST(TrainConfig, OutOfRangeValuesAreErrorsNamingKeyLineAndRange) {
  const std::string base =
      "name = \"x\"\narch = \"grouped\"\ncorr_type = \"point\"\nseed = 1\nsamples = 64\nout = \"a.pnw\"\n"
      "log = \"a.csv\"\n";
  // 4294967328 = 2^32 + 32 once trained with batch 32, 4294967297 = 2^32 + 1 with one thread.
  expect_error([&] { parse_train_config(base + "batch_size = 4294967328\n", "t.toml"); },
               "t.toml: line 8: key 'batch_size' = 4294967328 is out of range: allowed 1 to 4096");
  expect_error([&] { parse_train_config(base + "threads = 4294967297\n", "t.toml"); },
               "t.toml: line 8: key 'threads' = 4294967297 is out of range: allowed 1 to 256");
  expect_error([&] { parse_train_config(base + "cluster_size = 100000\n", "t.toml"); },
               "key 'cluster_size' = 100000 is out of range: allowed 1 to 4800");
  std::string huge = base;
  huge.replace(huge.find("samples = 64"), 12, "samples = 9223372036854775807");
  expect_error([&] { parse_train_config(huge, "t.toml"); },
               "key 'samples' = 9223372036854775807 is out of range: allowed 1 to 10000000000");
  expect_error(
      [&] { parse_train_config(base + "batch_size = 4096\ncluster_size = 4800\n", "t.toml"); },
      "batch_size x cluster_size too large: two batches of input would take 4800 MiB (at most 4096)");
  expect_error([&] { parse_train_config(base + "val_noise_px = [5, -5]\n", "t.toml"); },
               "t.toml: val_noise_px must hold finite numbers >= 0");
  expect_error([&] { parse_train_config(base + "lr = inf\n", "t.toml"); }, "lr must be a finite number > 0");
  expect_error([&] { parse_train_config(base + "checkpoint = \"a.csv\"\n", "t.toml"); },
               "out, log and checkpoint must be three different files");
  std::string same = base;
  same.replace(same.find("log = \"a.csv\""), 13, "log = \"./a.pnw\"");
  expect_error([&] { parse_train_config(same, "t.toml"); }, "three different files");
  // The largest sensible values are accepted.
  const TrainConfig c = parse_train_config(base + "batch_size = 4096\nthreads = 256\n", "t.toml");
  EXPECT_EQ(c.batch_size, 4096);
  EXPECT_EQ(c.threads, 256);
}

// A run whose validation levels are invalid stops before it touches its log.
TEST(TrainConfig, BadValuesStopARunBeforeItWritesAnything) {
  TrainConfig c = tiny_config("bad_val", NetArch::kGrouped, 4);
  write(c.log, "an earlier log\n");
  c.val_noise_px = {-5};
  expect_error([&] { train(c, {false, 0, false}); }, "val_noise_px must hold finite numbers >= 0");
  EXPECT_EQ(read(c.log), "an earlier log\n");
}

TEST(TrainConfig, MultiStepSchedule) {
  TrainConfig c;
  c.samples = 3200;  // 100 steps of 32
  c.lr = 1e-3;
  c.lr_milestones = {0.5, 0.8, 0.9};
  EXPECT_DOUBLE_EQ(c.lr_at(0), 1e-3);
  EXPECT_DOUBLE_EQ(c.lr_at(49), 1e-3);
  EXPECT_DOUBLE_EQ(c.lr_at(50), 1e-4);
  EXPECT_DOUBLE_EQ(c.lr_at(80), 1e-5);
  EXPECT_NEAR(c.lr_at(99), 1e-6, 1e-18);
}

TEST(NetFormat, DecodesTheProtocolTranslationBox) {
  const float out[7] = {1, 0, 0, 0, -0.5f, 0.5f, 0};
  const Pose p = decode_pose(out);
  EXPECT_LT((p.R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(p.t.x(), -2.0, 1e-6);
  EXPECT_NEAR(p.t.y(), 2.0, 1e-6);
  EXPECT_NEAR(p.t.z(), 6.0, 1e-6);
}

TEST(NetSolvers, DefaultWeightsNameTheFileAndTheCommand) {
  EXPECT_NE(default_weights_path(NetArch::kGrouped, CorrType::kVector)
                .find("results/models/net-grouped-vector.pnw"),
            std::string::npos);
  EXPECT_EQ(default_weights_command(NetArch::kUngroupedWide, CorrType::kPoint),
            "pnpbench train --config experiments/train_ungrouped_wide_point.toml");
}

}  // namespace
}  // namespace pnpbench

// The training config of nets/train.h (its checks, schedule, TOML reader and writer) without LibTorch, so
// that it is tested and fuzzed in every build.
#include "nets/train.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

#include "common/file_io.h"
#include "common/toml_config.h"
#include "synth/generator.h"
#include "synth/rng.h"
#include "synth/scene_toml.h"

namespace pnpbench {

using toml_config::fail;

namespace {

constexpr uint64_t kSceneTag = 0x7363656e65ULL, kCountTag = 0x636f756e74ULL;  // "scene", "count"

// A problem of a scene drawn from `family`: the scene of seed derive_seed(scene_seed, attempt) for the
// first attempt whose mask gives the problem its m cells within a few hundred poses.
Problem family_problem(const SceneFamily& family, int n, uint64_t scene_seed, GeneratorOptions opts,
                       uint64_t seed, uint64_t level, uint64_t index, Stream stream) {
  constexpr int kAttempts = 100;
  opts.max_redraws = 300;
  for (int attempt = 0; attempt < kAttempts; ++attempt) {
    opts.scene = family.draw(derive_seed(scene_seed, static_cast<uint64_t>(attempt)), n);
    try {
      return generate_problem(opts, seed, level, index, stream);
    } catch (const std::runtime_error&) {
      // Too few mask cells for m in this scene (an object far and small in a small image): the next one.
    }
  }
  throw std::runtime_error("family: no scene of " + std::to_string(kAttempts) +
                           " drawn gives cluster_size = " + std::to_string(opts.cluster_size) +
                           " mask cells");
}

}  // namespace

int batch_keypoints(const TrainConfig& config, int64_t step) {
  if (!config.family) return static_cast<int>(config.scene.keypoints.size());
  return config.family->draw_count(derive_seed(config.seed, kCountTag, static_cast<uint64_t>(step)));
}

Problem training_sample(const TrainConfig& config, int64_t g) {
  Rng rng(derive_seed(config.seed, 0x6e6f697365ULL, static_cast<uint64_t>(g)));
  GeneratorOptions opts;
  opts.scene = config.scene;
  opts.corr_type = config.corr_type;
  opts.cluster_size = config.cluster_size;
  opts.noise_px = rng.uniform(0.0, config.noise_max_px);
  opts.outlier_ratio = rng.uniform(0.0, config.outlier_max);
  if (config.family)
    return family_problem(*config.family, batch_keypoints(config, g / config.batch_size),
                          derive_seed(config.seed, kSceneTag, static_cast<uint64_t>(g)), opts, config.seed, 0,
                          static_cast<uint64_t>(g), Stream::kTraining);
  return generate_problem(opts, config.seed, 0, static_cast<uint64_t>(g), Stream::kTraining);
}

Problem validation_problem(const TrainConfig& config, int level, int64_t i) {
  GeneratorOptions opts;
  opts.scene = config.scene;
  opts.corr_type = config.corr_type;
  opts.cluster_size = config.cluster_size;
  opts.noise_px = config.val_noise_px.at(level);
  opts.outlier_ratio = config.val_outlier_ratio;
  if (config.family) {
    const int n =
        config.family->draw_count(derive_seed(config.val_seed, kCountTag, static_cast<uint64_t>(i)));
    return family_problem(
        *config.family, n, derive_seed(config.val_seed, kSceneTag, static_cast<uint64_t>(i)), opts,
        config.val_seed, static_cast<uint64_t>(level), static_cast<uint64_t>(i), Stream::kValidation);
  }
  return generate_problem(opts, config.val_seed, level, static_cast<uint64_t>(i), Stream::kValidation);
}

std::string toml_double(double v) { return toml_number(v); }

namespace {

// Sizes beyond which a run would need more memory or time than is sensible on one machine: refused up front.
constexpr int64_t kMaxClusterSize =
    4800;  // the paper scene's grid has 80 x 60 cells (a scene's own: check())
constexpr int64_t kMaxBatchSize = 4096;
constexpr int64_t kMaxSamples = 10'000'000'000;  // 10^10: about four months at 1000 samples/s
constexpr int64_t kMaxThreads = 256;
constexpr int64_t kMaxValSamples = 100'000;
constexpr int64_t kMaxEvery = 1'000'000'000;        // log_every, checkpoint_every, val_every
constexpr double kMaxBatchBytes = 4.0 * (1 << 30);  // two batches of network input in memory
constexpr double kMaxRunBytes = 8.0 * (1 << 30);    // the batches and the validation sets together
constexpr size_t kMaxValLevels = 64;

std::string range_error(const std::string& key, int64_t lo, int64_t hi) {
  return key + " must be an integer from " + std::to_string(lo) + " to " + std::to_string(hi);
}

}  // namespace

std::string TrainConfig::check() const {
  if (name.empty()) return "name must not be empty";
  if (cluster_size < 1 || cluster_size > kMaxClusterSize)
    return range_error("cluster_size", 1, kMaxClusterSize);
  if (samples < 1 || samples > kMaxSamples) return range_error("samples", 1, kMaxSamples);
  if (batch_size < 1 || batch_size > kMaxBatchSize) return range_error("batch_size", 1, kMaxBatchSize);
  if (family && arch != NetArch::kGeneric)
    return "a [family] of scenes trains a generic network only (arch = \"generic\"): the others know one "
           "scene's keypoints";
  if (family) {
    const std::string err = family->check();
    if (!err.empty()) return err;
  }
  // The largest keypoint count a batch can have.
  const int n = family ? family->count_max : static_cast<int>(scene.keypoints.size());
  const double batch_bytes =
      2.0 * batch_size * static_cast<double>(n) * cluster_size * net_input_dim(arch) * sizeof(float);
  if (batch_bytes > kMaxBatchBytes)
    return "batch_size x cluster_size too large: two batches of input would take " +
           std::to_string(static_cast<int64_t>(batch_bytes / (1 << 20))) + " MiB (at most " +
           std::to_string(static_cast<int64_t>(kMaxBatchBytes / (1 << 20))) + ")";
  const int n_min = family ? family->count_min : n;
  if (arch == NetArch::kGeneric && (n_min < kGenericMinClusters || n > kGenericMaxClusters))
    return "a generic network takes " + std::to_string(kGenericMinClusters) + " to " +
           std::to_string(kGenericMaxClusters) + " keypoints, the " +
           (family ? "family has " + std::to_string(n_min) + " to " + std::to_string(n)
                   : "scene has " + std::to_string(n));
  if (!(lr > 0) || !std::isfinite(lr)) return "lr must be a finite number > 0";
  if (!(lr_gamma > 0 && lr_gamma <= 1)) return "lr_gamma must be in (0, 1]";
  for (double m : lr_milestones)
    if (!(m > 0 && m < 1)) return "lr_milestones must be fractions of the budget in (0, 1)";
  if (!std::is_sorted(lr_milestones.begin(), lr_milestones.end())) return "lr_milestones must be increasing";
  if (!(noise_max_px >= 0) || !std::isfinite(noise_max_px))
    return "noise_max_px must be a finite number >= 0";
  if (!(outlier_max >= 0 && outlier_max < 1)) return "outlier_max must be in [0, 1)";
  if (threads < 1 || threads > kMaxThreads) return range_error("threads", 1, kMaxThreads);
  if (log_every < 1 || log_every > kMaxEvery) return range_error("log_every", 1, kMaxEvery);
  if (checkpoint_every < 1 || checkpoint_every > kMaxEvery)
    return range_error("checkpoint_every", 1, kMaxEvery);
  if (val_every < 0 || val_every > kMaxEvery) return range_error("val_every", 0, kMaxEvery);
  if (curve_start < 0 || curve_start > kMaxSamples) return range_error("curve_start", 0, kMaxSamples);
  if (val_samples < 1 || val_samples > kMaxValSamples) return range_error("val_samples", 1, kMaxValSamples);
  if (!(val_outlier_ratio >= 0 && val_outlier_ratio < 1)) return "val_outlier_ratio must be in [0, 1)";
  if (val_noise_px.empty()) return "val_noise_px must hold at least one level";
  if (val_noise_px.size() > kMaxValLevels)
    return "val_noise_px holds " + std::to_string(val_noise_px.size()) + " levels (at most " +
           std::to_string(kMaxValLevels) + ")";
  // The validation sets are held for the whole run: n x m correspondences (and their outlier flags) per
  // problem, val_samples problems per level.
  const double val_bytes = static_cast<double>(val_noise_px.size()) * val_samples * n * cluster_size *
                           (sizeof(Correspondence) + 1);
  if (batch_bytes + val_bytes > kMaxRunBytes)
    return "the run would hold about " +
           std::to_string(static_cast<int64_t>((batch_bytes + val_bytes) / (1 << 20))) +
           " MiB (two batches of input " + std::to_string(static_cast<int64_t>(batch_bytes / (1 << 20))) +
           " MiB, validation sets " + std::to_string(static_cast<int64_t>(val_bytes / (1 << 20))) +
           " MiB: " + std::to_string(val_noise_px.size()) + " levels x val_samples " +
           std::to_string(val_samples) + " x " + std::to_string(n) + " keypoints x cluster_size " +
           std::to_string(cluster_size) + " correspondences); at most " +
           std::to_string(static_cast<int64_t>(kMaxRunBytes / (1 << 20))) + " MiB";
  for (double v : val_noise_px)
    if (!(v >= 0) || !std::isfinite(v)) return "val_noise_px must hold finite numbers >= 0";
  if (out.empty() || log.empty() || checkpoint.empty()) return "out, log and checkpoint must name files";
  // Three different files by any spelling or link (same_file): the run writes all three, and one must never
  // replace another.
  if (same_file(out, log) || same_file(out, checkpoint) || same_file(log, checkpoint))
    return "out, log and checkpoint must be three different files (out = '" + out + "', log = '" + log +
           "', checkpoint = '" + checkpoint + "')";
  GeneratorOptions g;
  g.scene = scene;
  g.corr_type = corr_type;
  g.cluster_size = cluster_size;
  g.noise_px = noise_max_px;
  g.outlier_ratio = outlier_max;
  if (family) {
    // Every image of the family must hold m cells: its grid's with mask cells, its pixels otherwise.
    const bool mask = std::find(family->cell_laws.begin(), family->cell_laws.end(), CellLaw::kMask) !=
                      family->cell_laws.end();
    for (const auto& [w, h] : family->images) {
      const int64_t cells = mask ? grid_cell_count(w, h, family->stride) : static_cast<int64_t>(w) * h;
      if (cluster_size > cells)
        return "cluster_size (m = " + std::to_string(cluster_size) + ") exceeds the cells of the " +
               std::to_string(w) + " x " + std::to_string(h) + " image of family.images";
    }
  }
  return g.check();
}

double TrainConfig::lr_at(int64_t step) const {
  double rate = lr;
  const int64_t total = total_steps();
  for (double m : lr_milestones)
    if (step >= static_cast<int64_t>(std::llround(m * static_cast<double>(total)))) rate *= lr_gamma;
  return rate;
}

// The rate only changes at milestones, so those (and step 0) are the only steps to compare.
int64_t first_lr_difference(const TrainConfig& a, const TrainConfig& b, int64_t steps) {
  std::set<int64_t> changes = {0};
  for (const TrainConfig* c : {&a, &b})
    for (double m : c->lr_milestones)
      changes.insert(static_cast<int64_t>(std::llround(m * static_cast<double>(c->total_steps()))));
  for (int64_t s : changes)
    if (s < steps && a.lr_at(s) != b.lr_at(s)) return s;
  return -1;
}

namespace {

// `s` as a TOML basic string: quoted, with quotes, backslashes and control characters escaped (a name or a
// path holding one wrote a record that did not read back, so that the run could never be resumed).
std::string toml_string(const std::string& s) {
  std::string out = "\"";
  for (const char ch : s) {
    const unsigned char c = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else {
      out += ch;
    }
  }
  return out + '"';
}

}  // namespace

std::string TrainConfig::to_toml() const {
  std::ostringstream os;
  auto list = [](const std::vector<double>& v) {
    std::string s = "[";
    for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + toml_double(v[i]);
    return s + "]";
  };
  os << "name = " << toml_string(name) << "\narch = \"" << to_string(arch) << "\"\ncorr_type = \""
     << to_string(corr_type) << "\"\n";
  // A named scene as it is: its name, as every record before scenes; any other: its table, at the end.
  const std::string scene_id = scene.canonical();
  const bool named = scene_id == scene.name;
  if (named && !family) os << "preset = \"" << scene.name << "\"\n";
  os << "cluster_size = " << cluster_size << "\nseed = " << seed << "\nsamples = " << samples
     << "\nbatch_size = " << batch_size << "\nlr = " << toml_double(lr)
     << "\nlr_milestones = " << list(lr_milestones) << "\nlr_gamma = " << toml_double(lr_gamma)
     << "\nnoise_max_px = " << toml_double(noise_max_px) << "\noutlier_max = " << toml_double(outlier_max)
     << "\nthreads = " << threads << "\nlog_every = " << log_every
     << "\ncheckpoint_every = " << checkpoint_every << "\nval_every = " << val_every
     << "\ncurve_start = " << curve_start << "\nval_samples = " << val_samples << "\nval_seed = " << val_seed
     << "\nval_outlier_ratio = " << toml_double(val_outlier_ratio)
     << "\nval_noise_px = " << list(val_noise_px) << "\nout = " << toml_string(out)
     << "\nlog = " << toml_string(log) << "\ncheckpoint = " << toml_string(checkpoint) << "\n";
  if (family)
    os << family->to_toml();
  else if (!named)
    os << scene.to_toml();
  return os.str();
}

TrainConfig parse_train_config(const std::string& toml_text, const std::string& source) {
  const toml::table root = toml_config::parse(toml_text, source);
  const std::set<std::string> known = {"name",
                                       "arch",
                                       "corr_type",
                                       "preset",
                                       "cluster_size",
                                       "seed",
                                       "samples",
                                       "batch_size",
                                       "lr",
                                       "lr_milestones",
                                       "lr_gamma",
                                       "noise_max_px",
                                       "outlier_max",
                                       "threads",
                                       "log_every",
                                       "checkpoint_every",
                                       "val_every",
                                       "curve_start",
                                       "val_samples",
                                       "val_seed",
                                       "val_outlier_ratio",
                                       "val_noise_px",
                                       "out",
                                       "log",
                                       "checkpoint",
                                       "scene",
                                       "family"};
  toml_config::reject_unknown_keys(root, known, "", source);
  // Required: what the run is. Optional: everything with a protocol default.
  const std::set<std::string> required = {"name", "arch", "corr_type", "seed", "samples", "out", "log"};
  for (const std::string& key : required)
    if (!root.contains(key)) fail(source, "missing key '" + key + "'");

  auto str = [&](const char* key, std::string* dst) {
    *dst = toml_config::string_value(root, key, "", source, dst);
  };
  // An integer key in [lo, hi]; out of range (or of its type's range) is an error naming the key, the line
  // and the range, never a wrap.
  auto integer = [&](const char* key, int64_t lo, int64_t hi, auto* dst, const std::string& why = "") {
    using T = std::remove_pointer_t<decltype(dst)>;
    if (!root.get(key)) return;
    *dst = static_cast<T>(toml_config::integer_value(
        root, key, "", source, nullptr, lo, std::min<int64_t>(hi, std::numeric_limits<T>::max()), why));
  };
  auto real = [&](const char* key, double* dst) {
    if (const toml::node* n = root.get(key)) *dst = toml_config::number(*n, key, source);
  };
  auto reals = [&](const char* key, std::vector<double>* dst) {
    if (const toml::node* n = root.get(key)) *dst = toml_config::numbers(*n, key, source);
  };

  TrainConfig c;
  std::string s;
  try {
    str("name", &c.name);
    str("arch", &s);
    c.arch = parse_net_arch(s);
    str("corr_type", &s);
    c.corr_type = parse_corr_type(s);
  } catch (const std::invalid_argument& e) {
    fail(source, e.what());
  }
  if (const toml::node* family = root.get("family")) {
    if (root.get("preset") || root.get("scene"))
      fail(source, "a [family] of scenes replaces 'preset' and [scene]: give one of them");
    if (!family->is_table()) fail(source, "'family' must be a table");
    c.family = read_scene_family(*family->as_table(), source);
  } else {
    c.scene = read_config_scene(root, source);
  }
  integer("cluster_size", 1, kMaxClusterSize, &c.cluster_size);
  int64_t seed = 0;
  integer("seed", 0, std::numeric_limits<int64_t>::max(), &seed);
  c.seed = static_cast<uint64_t>(seed);
  integer("samples", 1, kMaxSamples, &c.samples, "more would take months of training");
  integer("batch_size", 1, kMaxBatchSize, &c.batch_size);
  real("lr", &c.lr);
  reals("lr_milestones", &c.lr_milestones);
  real("lr_gamma", &c.lr_gamma);
  real("noise_max_px", &c.noise_max_px);
  real("outlier_max", &c.outlier_max);
  integer("threads", 1, kMaxThreads, &c.threads);
  integer("log_every", 1, kMaxEvery, &c.log_every);
  integer("checkpoint_every", 1, kMaxEvery, &c.checkpoint_every);
  integer("val_every", 0, kMaxEvery, &c.val_every);
  integer("curve_start", 0, kMaxSamples, &c.curve_start);
  integer("val_samples", 1, kMaxValSamples, &c.val_samples);
  int64_t val_seed = static_cast<int64_t>(c.val_seed);
  integer("val_seed", 0, std::numeric_limits<int64_t>::max(), &val_seed);
  c.val_seed = static_cast<uint64_t>(val_seed);
  real("val_outlier_ratio", &c.val_outlier_ratio);
  reals("val_noise_px", &c.val_noise_px);
  str("out", &c.out);
  str("log", &c.log);
  c.checkpoint = c.out + ".ckpt";
  str("checkpoint", &c.checkpoint);
  const std::string err = c.check();
  if (!err.empty()) fail(source, err);
  return c;
}

TrainConfig load_train_config(const std::string& path) {
  return parse_train_config(read_file_text(path, "training config"), path);
}

}  // namespace pnpbench

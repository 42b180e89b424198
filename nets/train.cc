#include "nets/train.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <iomanip>
#include <iostream>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

#include "common/file_io.h"
#include "common/parse.h"
#include "nets/pose_net.h"
#include "nets/train_checkpoint.h"
#include "synth/generator.h"
#include "synth/rng.h"

namespace pnpbench {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct Batch {
  int n = 0;                     // keypoints (clusters) of every problem of the batch
  std::vector<float> input;      // [B, n, m, dim]
  std::vector<float> target;     // [B, n, 3]
  std::vector<float> keypoints;  // generic: [B, n, 3] (encode_generic_keypoints); else unused
};

torch::Tensor keypoints_tensor(const Scene& scene) {
  const std::vector<Eigen::Vector3d>& kps = scene.keypoints;
  torch::Tensor t = torch::empty({static_cast<int64_t>(kps.size()), 3}, torch::kFloat32);
  for (size_t k = 0; k < kps.size(); ++k)
    for (int i = 0; i < 3; ++i) t[k][i] = static_cast<float>(kps[k][i]);
  return t;
}

void ensure_parent(const std::string& path) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
}

class Trainer {
 public:
  explicit Trainer(const TrainConfig& config)
      : c_(config),
        n_(config.family ? config.family->count_max : static_cast<int>(config.scene.keypoints.size())),
        dim_(net_input_dim(config.arch)),
        keypoints_(keypoints_tensor(config.scene)) {
    set_torch_threads(c_.threads);
    torch::manual_seed(c_.seed);
    net_ = PoseNet(c_.arch, n_);
    optimizer_ = std::make_unique<torch::optim::Adam>(net_->parameters(), torch::optim::AdamOptions(c_.lr));
    contract_ = make_contract(c_.arch, c_.corr_type, c_.scene);
    if (c_.family) {  // generic only: it serves the family's keypoint scales
      contract_.keypoint_scale_min = c_.family->scale_min;
      contract_.keypoint_scale_max = c_.family->scale_max;
    }
    params_ = params_of(net_);
    grads_ = NetParams(c_.arch, n_);
    adam_ = make_adam_state(params_);
    ws_ = make_train_workspace();
    const torch::Tensor kp = keypoints_.contiguous();
    keypoints_flat_.assign(kp.data_ptr<float>(), kp.data_ptr<float>() + kp.numel());
  }

  // The reference path: LibTorch autograd and torch::optim::Adam on the module (for bench-nets; a run
  // must not switch paths midway).
  void use_libtorch() { libtorch_ = true; }

  void make_batch(int64_t step, Batch* batch) const {
    const int B = c_.batch_size, m = c_.cluster_size;
    batch->n = batch_keypoints(c_, step);
    const size_t per = static_cast<size_t>(batch->n) * m * dim_;
    batch->input.resize(per * B);
    const size_t per_target = static_cast<size_t>(batch->n) * 3;
    batch->target.resize(per_target * B);
    batch->keypoints.resize(generic() ? per_target * B : 0);
    for (int i = 0; i < B; ++i) {
      const Problem p = training_sample(c_, step * B + i);
      encode_problem(p, c_.arch, m, batch->input.data() + per * i);
      if (generic()) {
        encode_generic_target(p, batch->target.data() + per_target * i);
        encode_generic_keypoints(p, batch->keypoints.data() + per_target * i);
      } else {
        encode_target(p, batch->target.data() + per_target * i);
      }
    }
  }

  // One Adam step at the lr of `step`; returns the batch loss. The times: loss and gradients (fwd_s), the
  // update (bwd_s; LibTorch: the backward pass and the update).
  double train_step(int64_t step, Batch& batch, double* fwd_s = nullptr, double* bwd_s = nullptr) {
    if (!libtorch_) {
      const auto t0 = Clock::now();
      const double loss = loss_and_gradients(params_, batch.input.data(), batch.target.data(),
                                             generic() ? batch.keypoints.data() : keypoints_flat_.data(),
                                             BatchShape{c_.batch_size, c_.cluster_size, batch.n}, c_.threads,
                                             &grads_, ws_.get());
      const auto t1 = Clock::now();
      adam_step(&params_, grads_, c_.lr_at(step), &adam_, c_.threads);
      module_stale_ = true;
      if (fwd_s) *fwd_s += std::chrono::duration<double>(t1 - t0).count();
      if (bwd_s) *bwd_s += seconds_since(t1);
      return loss;
    }
    for (auto& group : optimizer_->param_groups())
      static_cast<torch::optim::AdamOptions&>(group.options()).lr(c_.lr_at(step));
    const int64_t B = c_.batch_size;
    const torch::Tensor x =
        torch::from_blob(batch.input.data(), {B, batch.n, c_.cluster_size, dim_}, torch::kFloat32);
    const torch::Tensor target = torch::from_blob(batch.target.data(), {B, batch.n, 3}, torch::kFloat32);
    const auto t0 = Clock::now();
    optimizer_->zero_grad();
    const torch::Tensor kp =
        generic() ? torch::from_blob(batch.keypoints.data(), {B, batch.n, 3}, torch::kFloat32) : keypoints_;
    torch::Tensor loss = reconstruction_loss(net_->forward(x), kp, target, c_.arch);
    const auto t1 = Clock::now();
    loss.backward();
    optimizer_->step();
    if (fwd_s) *fwd_s += std::chrono::duration<double>(t1 - t0).count();
    if (bwd_s) *bwd_s += seconds_since(t1);
    return loss.item<double>();
  }

  // Mean err3d (over the diameter) of the current network on `problems`.
  double validate(const std::vector<Problem>& problems) {
    sync_module();
    std::vector<float> out(problems.size() * kNetOutputs);
    std::vector<const Problem*> ptrs;
    for (const Problem& p : problems) ptrs.push_back(&p);
    // The solvers' inference path (fp32), so that a saved network gives the logged numbers exactly.
    const LocalMlp mlp = net_->local_mlp(Precision::kFp32);
    constexpr int kChunk = 256;
    for (size_t i = 0; i < ptrs.size(); i += kChunk) {
      const int count = static_cast<int>(std::min<size_t>(kChunk, ptrs.size() - i));
      infer(net_, contract_, ptrs.data() + i, count, out.data() + i * kNetOutputs, mlp);
    }
    double sum = 0;
    for (size_t i = 0; i < problems.size(); ++i) {
      const Problem& p = problems[i];
      const Pose est = decode_pose(c_.arch, out.data() + i * kNetOutputs, p);
      double e = 0;
      for (const Eigen::Vector3d& X : p.keypoints_obj) e += (est.apply(X) - p.cam_from_obj.apply(X)).norm();
      sum += e / p.num_keypoints() / p.diameter;
    }
    return sum / static_cast<double>(problems.size());
  }

  std::vector<std::vector<Problem>> validation_sets() const {
    std::vector<std::vector<Problem>> sets;
    for (size_t l = 0; l < c_.val_noise_px.size(); ++l) {
      std::vector<Problem> set;
      for (int i = 0; i < c_.val_samples; ++i) set.push_back(validation_problem(c_, static_cast<int>(l), i));
      sets.push_back(std::move(set));
    }
    return sets;
  }

  void save_checkpoint(int64_t step, double elapsed_s, double loss_sum, int64_t loss_count,
                       const std::string& path) {
    sync_module();
    TrainCheckpoint c;
    c.config_toml = c_.to_toml();
    c.step = step;
    c.elapsed_s = elapsed_s;
    c.loss_sum = loss_sum;
    c.loss_count = loss_count;
    c.adam_step = adam_.step;
    for (const NetParams* moments : {&adam_.exp_avg, &adam_.exp_avg_sq})
      for (const auto& t : moments->tensors())
        c.adam_state.append(reinterpret_cast<const char*>(t.second->data()),
                            t.second->size() * sizeof(float));
    c.payload = module_to_bytes(net_);
    ensure_parent(path);
    write_train_checkpoint(c, path);
  }

  // Returns the step the checkpoint was written at.
  int64_t load_checkpoint(const std::string& path, double* elapsed_s, double* loss_sum, int64_t* loss_count) {
    const TrainCheckpoint c = read_train_checkpoint(path);
    // Neither the data stream nor a step depends on the budget or the schedule except through each step's
    // learning rate: a run may continue under a config that differs only in `samples` and `lr_milestones`
    // if every step already taken had the learning rate this config gives it. Then the result is exactly
    // that of this config run from the start (a constant-rate run extended, or given a late decay).
    const TrainConfig& old = c.config;
    TrainConfig same = c_;
    same.samples = old.samples;
    same.lr_milestones = old.lr_milestones;
    same.threads = old.threads;  // the kernels compute the same bits for every thread count
    if (c.config_toml != same.to_toml())
      throw std::runtime_error(
          path +
          ": the checkpoint was written by a different training config (only samples, lr_milestones and "
          "threads may change):\n" +
          c.config_toml);
    const int64_t differs = first_lr_difference(old, c_, c.step);
    if (differs >= 0)
      throw std::runtime_error(path + ": step " + std::to_string(differs) + " of the checkpoint ran at lr " +
                               toml_double(old.lr_at(differs)) + ", this config gives it " +
                               toml_double(c_.lr_at(differs)) + ": it cannot continue this run");
    module_from_bytes(net_, c.payload, path);
    params_ = params_of(net_);
    module_stale_ = false;
    // read_train_checkpoint checked the size against the config's network, which this one is.
    if (c.adam_state.size() != 2 * params_.size() * sizeof(float))
      throw std::logic_error(path + ": adam_state does not fit the network");
    adam_ = make_adam_state(params_);
    adam_.step = c.adam_step;
    size_t at = 0;
    for (NetParams* moments : {&adam_.exp_avg, &adam_.exp_avg_sq})
      for (auto& t : moments->tensors()) {
        std::memcpy(t.second->data(), c.adam_state.data() + at, t.second->size() * sizeof(float));
        at += t.second->size() * sizeof(float);
      }
    *elapsed_s = c.elapsed_s;
    if (c.has_loss_window) {
      *loss_sum = c.loss_sum;
      *loss_count = c.loss_count;
    }
    return c.step;
  }

  void save_final(int64_t steps, const std::string& path) {
    sync_module();
    std::map<std::string, std::string> meta;
    meta["train_config"] = c_.to_toml();
    meta["seed"] = std::to_string(c_.seed);
    meta["samples_seen"] = std::to_string(steps * c_.batch_size);
    meta["steps"] = std::to_string(steps);
    meta["cluster_size"] = std::to_string(c_.cluster_size);
    meta["trainer"] = "pnpbench kernels (nets/train_kernels.h)";
    ensure_parent(path);
    save_weights(net_, contract_, meta, path);
  }

 private:
  TrainConfig c_;
  int n_, dim_;
  torch::Tensor keypoints_;
  PoseNet net_{nullptr};
  std::unique_ptr<torch::optim::Adam> optimizer_;
  NetContract contract_;
  // The kernel path's state: the parameters (the module holds a copy, refreshed before it is used), their
  // gradients, Adam's moments, buffers.
  NetParams params_, grads_;
  AdamState adam_;
  TrainWorkspacePtr ws_;
  std::vector<float> keypoints_flat_;
  bool libtorch_ = false, module_stale_ = false;

  bool generic() const { return c_.arch == NetArch::kGeneric; }

  void sync_module() {
    if (!libtorch_ && module_stale_) set_params(net_, params_);
    module_stale_ = false;
  }
};

std::string log_header(const TrainConfig& c) {
  std::string h = "step,samples,lr,loss";
  for (double s : c.val_noise_px) {
    std::ostringstream os;
    os << s;
    h += ",val_err3d_sigma" + os.str();
  }
  return h + ",elapsed_s";
}

// Keeps the log's rows up to `step` (those the checkpoint has seen); later rows belong to the lost tail.
void truncate_log(const std::string& path, const std::string& header, int64_t step) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {  // a log removed by hand: the checkpoint's run goes on without it
    write_file_atomically(path, header + '\n');
    return;
  }
  LineReader is(path, "training log");
  std::vector<std::string> kept;
  std::string line;
  int line_no = 0;
  while (is.next(&line)) {
    if (++line_no == 1) {
      if (line != header) throw std::runtime_error(path + ": not the training log of this config");
      continue;
    }
    if (line.empty()) continue;
    int64_t row_step = 0;
    try {
      row_step =
          parse_integer(line.substr(0, line.find(',')), "step", 0, std::numeric_limits<int64_t>::max());
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(path + ":" + std::to_string(line_no) + ": " + e.what());
    }
    if (row_step <= step) kept.push_back(line);
  }
  std::string text = header + '\n';
  for (const std::string& l : kept) text += l + '\n';
  write_file_atomically(path, text);
}

}  // namespace

TrainSummary train(const TrainConfig& config, const TrainRunOptions& options) {
  const std::string err = config.check();
  if (!err.empty()) throw std::invalid_argument("training config: " + err);
  // A lock on the log as well as on the checkpoint: two runs of different checkpoints would otherwise both
  // append to one log, which then kept only the later's rows.
  const LockFile lock(lock_path_of(config.checkpoint), "the checkpoint " + config.checkpoint);
  const LockFile log_lock(lock_path_of(config.log), "the log " + config.log);
  if (!options.resume && !options.overwrite && std::filesystem::exists(config.checkpoint))
    throw std::runtime_error(
        config.checkpoint +
        ": a checkpoint of an earlier run exists: continue it with --resume, or start over "
        "with --overwrite (which replaces it and the log " +
        config.log + ")");
  Trainer trainer(config);
  const int64_t total = config.total_steps();
  const std::string header = log_header(config);
  int64_t step = 0;
  double elapsed_before = 0;
  double resumed_loss_sum = 0;
  int64_t resumed_loss_count = 0;
  // Appended row by row (a run may stop at any step); a failed append (a full disk) ends the run. A fresh
  // run writes its log only with its first row (see train.h).
  std::ofstream log;
  const auto open_log = [&] {
    log.open(config.log, std::ios::app);
    if (!log) throw std::runtime_error(config.log + ": cannot open for appending");
  };
  if (options.resume) {
    step =
        trainer.load_checkpoint(config.checkpoint, &elapsed_before, &resumed_loss_sum, &resumed_loss_count);
    truncate_log(config.log, header, step);
    open_log();
    if (options.progress) std::cerr << config.name << ": resumed at step " << step << " of " << total << '\n';
  }
  // A fresh run's log, written whole with its first row or its first checkpoint, whichever comes first; the
  // earlier run's checkpoint goes with it.
  const auto start_log = [&](const std::string& rows) {
    ensure_parent(config.log);
    write_file_atomically(config.log, header + '\n' + rows);
    std::filesystem::remove(config.checkpoint);
    open_log();
  };
  auto log_row = [&](const std::string& row) {
    if (!log.is_open()) return start_log(row + '\n');
    log << row << '\n' << std::flush;
    if (!log) throw std::runtime_error(config.log + ": write failed (disk full or file too large?)");
  };
  const std::vector<std::vector<Problem>> val = trainer.validation_sets();

  // Curve points: the steps at which curve_start * 2^k samples have been seen.
  std::set<int64_t> curve_steps;
  if (config.curve_start > 0)
    for (int64_t s = config.curve_start; s <= total * config.batch_size; s *= 2)
      curve_steps.insert((s + config.batch_size - 1) / config.batch_size);

  const auto t0 = Clock::now();
  auto window_t = t0;
  int64_t window_steps = 0;
  double loss_sum = resumed_loss_sum;
  int64_t loss_count = resumed_loss_count;
  int64_t done_here = 0;
  Batch batch, next;
  std::future<void> pending;
  if (step < total) trainer.make_batch(step, &batch);
  TrainSummary summary;
  while (step < total) {
    // Generate the next batch while this one trains.
    if (step + 1 < total)
      pending = std::async(std::launch::async, [&, s = step + 1] { trainer.make_batch(s, &next); });
    const double loss = trainer.train_step(step, batch);
    if (pending.valid()) pending.get();
    std::swap(batch, next);
    if (!std::isfinite(loss))
      throw std::runtime_error(config.name + ": loss is not finite at step " + std::to_string(step));
    ++step;
    ++done_here;
    ++window_steps;
    loss_sum += loss;
    ++loss_count;
    summary.last_loss = loss;

    const bool at_curve = curve_steps.count(step) > 0;
    const bool at_val = at_curve || (config.val_every > 0 && step % config.val_every == 0) || step == total;
    if (step % config.log_every == 0 || at_val) {
      std::ostringstream row;
      row.precision(8);
      row << step << ',' << step * config.batch_size << ',' << config.lr_at(step - 1) << ','
          << loss_sum / static_cast<double>(loss_count);
      for (const std::vector<Problem>& set : val) {
        row << ',';
        if (at_val) row << trainer.validate(set);
      }
      row << ',' << std::fixed << std::setprecision(1) << elapsed_before + seconds_since(t0);
      log_row(row.str());
      loss_sum = 0;
      loss_count = 0;
      if (options.progress) {
        const double window_s = seconds_since(window_t);
        const double rate = window_steps * config.batch_size / std::max(window_s, 1e-9);
        std::fprintf(stderr, "%s: %lld/%lld samples  %.0f samples/s  loss %.4f  ETA %s\n",
                     config.name.c_str(), static_cast<long long>(step * config.batch_size),
                     static_cast<long long>(total * config.batch_size), rate, loss,
                     format_duration((total - step) * config.batch_size / std::max(rate, 1e-9)).c_str());
        window_t = Clock::now();
        window_steps = 0;
      }
    }
    const bool stopping = options.stop_after > 0 && done_here >= options.stop_after && step < total;
    if (step % config.checkpoint_every == 0 || stopping || step == total) {
      if (!log.is_open()) start_log("");
      trainer.save_checkpoint(step, elapsed_before + seconds_since(t0), loss_sum, loss_count,
                              config.checkpoint);
    }
    if (stopping) break;
  }
  if (step > total)
    throw std::runtime_error(config.checkpoint + ": the checkpoint is at step " + std::to_string(step) +
                             ", past this budget's " + std::to_string(total) + " steps");
  if (step == total && done_here == 0) {
    // A constant-lr run extended (or cut) to exactly the checkpoint's budget: validate and finish it here.
    std::ostringstream row;
    row.precision(8);
    row << step << ',' << step * config.batch_size << ',' << config.lr_at(step - 1) << ',';
    for (const std::vector<Problem>& set : val) row << ',' << trainer.validate(set);
    row << ',' << std::fixed << std::setprecision(1) << elapsed_before;
    log_row(row.str());
  }
  summary.steps = step;
  summary.samples = step * config.batch_size;
  if (step == total) {
    trainer.save_final(step, config.out);
    summary.finished = true;
    if (options.progress) std::cerr << config.name << ": wrote " << config.out << '\n';
  }
  return summary;
}

std::vector<double> bench_training(const TrainConfig& config, TrainPath path, int warmup, int steps,
                                   int repeats, std::string* report) {
  Trainer trainer(config);
  if (path == TrainPath::kLibTorch) trainer.use_libtorch();
  Batch batch, next;
  trainer.make_batch(0, &batch);
  int64_t step = 0;
  auto run = [&](int count, double* gen_s, double* fwd_s, double* bwd_s) {
    for (int i = 0; i < count; ++i, ++step) {
      std::future<void> pending = std::async(std::launch::async, [&, s = step + 1] {
        const auto t = Clock::now();
        trainer.make_batch(s, &next);
        if (gen_s) *gen_s += seconds_since(t);
      });
      trainer.train_step(step, batch, fwd_s, bwd_s);
      pending.get();
      std::swap(batch, next);
    }
  };
  run(warmup, nullptr, nullptr, nullptr);
  std::vector<double> rates;
  double gen_s = 0, fwd_s = 0, bwd_s = 0;
  for (int r = 0; r < repeats; ++r) {
    const auto t = Clock::now();
    run(steps, &gen_s, &fwd_s, &bwd_s);
    rates.push_back(static_cast<double>(steps) * config.batch_size / seconds_since(t));
  }
  if (report) {
    const double per = 1e3 / (static_cast<double>(steps) * repeats);
    std::ostringstream os;
    os.precision(3);
    if (path == TrainPath::kLibTorch)
      os << "per step (batch " << config.batch_size << "): forward+loss " << fwd_s * per
         << " ms, backward+Adam " << bwd_s * per << " ms";
    else
      os << "per step (batch " << config.batch_size << "): forward+loss+backward " << fwd_s * per
         << " ms, Adam " << bwd_s * per << " ms";
    os << ", data generation (overlapped, own thread) " << gen_s * per << " ms";
    *report = os.str();
  }
  return rates;
}

}  // namespace pnpbench

#include "experiments/sweep.h"

#include <omp.h>

#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>

#include "solvers/registry.h"
#include "synth/generator.h"
#include "synth/rng.h"

namespace pnpbench {
namespace {

using Clock = std::chrono::steady_clock;

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const long s = std::lround(seconds);
  char buf[32];
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%ldh%02ldm", s / 3600, (s / 60) % 60);
  else if (s >= 60)
    std::snprintf(buf, sizeof buf, "%ldm%02lds", s / 60, s % 60);
  else
    std::snprintf(buf, sizeof buf, "%lds", s);
  return buf;
}

// Writes at most one line every two seconds (or rewrites one line on a terminal).
class Progress {
 public:
  Progress(bool enabled, std::string name, int64_t total)
      : enabled_(enabled), name_(std::move(name)), total_(total), start_(Clock::now()), last_(start_) {
    tty_ = isatty(STDERR_FILENO);
  }
  void update(int level, int levels, const std::string& level_text, int64_t level_done, int64_t level_total,
              int64_t done, bool force) {
    if (!enabled_) return;
    const auto now = Clock::now();
    if (!force && std::chrono::duration<double>(now - last_).count() < 2.0) return;
    last_ = now;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double rate = elapsed > 0 ? done / elapsed : 0;
    const double eta = rate > 0 ? (total_ - done) / rate : NAN;
    char buf[320];
    std::snprintf(buf, sizeof buf, "[sweep %s] level %d/%d (%s): %lld/%lld problems, %.0f problems/s, ETA %s",
                  name_.c_str(), level + 1, levels, level_text.c_str(), static_cast<long long>(level_done),
                  static_cast<long long>(level_total), rate, format_duration(eta).c_str());
    if (tty_)
      std::cerr << '\r' << buf << "\033[K" << std::flush;
    else
      std::cerr << buf << '\n';
  }
  void finish() {
    if (!enabled_) return;
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    if (tty_) std::cerr << '\n';
    std::cerr << "[sweep " << name_ << "] done: " << total_ << " problems in " << format_duration(elapsed)
              << '\n';
  }

 private:
  bool enabled_, tty_ = false;
  std::string name_;
  int64_t total_;
  Clock::time_point start_, last_;
};

std::string fmt(double v, int digits = 9) {
  if (std::isnan(v)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

std::string exact(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream is(line);
  while (std::getline(is, cell, sep)) out.push_back(cell);
  if (!line.empty() && line.back() == sep) out.push_back("");
  return out;
}

constexpr const char* kPartMagic = "# pnpbench sweep part v1";
constexpr const char* kPartColumns =
    "solver_idx,level_idx,index,success,err3d,err2d_px,rot_deg,trans_pct,inliers,ms,spread";
constexpr uint64_t kTuningSalt = 0x74756e696e67ULL;  // tuning problems never coincide with test problems

// Repeatability: solve `repeats - 1` shuffled copies of every problem and set each result's spread.
void add_repeat_spreads(const Solver& solver, const std::vector<Problem>& problems,
                        const std::vector<Estimate>& first, int repeats, int threads,
                        std::vector<SampleResult>* results) {
  const size_t n = problems.size();
  std::vector<Problem> copies;
  copies.reserve(n * (repeats - 1));
  for (size_t i = 0; i < n; ++i)
    for (int r = 1; r < repeats; ++r)
      copies.push_back(shuffled_copy(problems[i], derive_seed(problems[i].seed, r)));
  std::vector<const Problem*> ptrs;
  for (const Problem& p : copies) ptrs.push_back(&p);
  const std::vector<Estimate> est = solver.solve_batch(ptrs, threads);
  for (size_t i = 0; i < n; ++i) {
    std::vector<Pose> poses;
    auto add = [&](const Estimate& e) {
      if (e.success) poses.push_back(e.pose());
    };
    add(first[i]);
    for (int r = 1; r < repeats; ++r) add(est[i * (repeats - 1) + (r - 1)]);
    if (poses.size() < 2) continue;
    double sum = 0;
    int pairs = 0;
    for (size_t a = 0; a < poses.size(); ++a)
      for (size_t b = a + 1; b < poses.size(); ++b, ++pairs)
        sum += problems[i].pose_distance(poses[a], poses[b]);
    (*results)[results->size() - n + i].spread = sum / pairs;
  }
}

}  // namespace

std::string SweepRunOptions::check() const {
  if (threads < 0) return "threads must be >= 0 (0: all cores)";
  if (shard_count < 1 || shard_index < 1 || shard_index > shard_count)
    return "shard must be K/N with 1 <= K <= N";
  if (chunk < 1) return "chunk must be >= 1";
  return "";
}

void parse_shard(const std::string& text, int* index, int* count) {
  const size_t slash = text.find('/');
  auto bad = [&]() {
    return std::invalid_argument("--shard must be K/N with 1 <= K <= N, got '" + text + "'");
  };
  if (slash == std::string::npos) throw bad();
  try {
    size_t used_k = 0, used_n = 0;
    const std::string k = text.substr(0, slash), n = text.substr(slash + 1);
    *index = std::stoi(k, &used_k);
    *count = std::stoi(n, &used_n);
    if (used_k != k.size() || used_n != n.size()) throw bad();
  } catch (const std::logic_error&) {
    throw bad();
  }
  if (*count < 1 || *index < 1 || *index > *count) throw bad();
}

bool in_shard(int64_t index, int shard_index, int shard_count) {
  return index % shard_count == shard_index - 1;
}

std::unique_ptr<Solver> make_sweep_solver(const SweepConfig& config, const std::string& name) {
  std::unique_ptr<Solver> solver = SolverRegistry::instance().make(name, config.solver_params(name));
  if (!solver->accepts(config.corr_type))
    throw std::invalid_argument("solver '" + name + "' does not accept " + to_string(config.corr_type) +
                                " correspondences");
  return solver;
}

SweepResults run_sweep(const SweepConfig& config, const SweepRunOptions& options) {
  const std::string err = options.check();
  if (!err.empty()) throw std::invalid_argument(err);
  const std::string cerr_ = config.check();
  if (!cerr_.empty()) throw std::invalid_argument(cerr_);
  const int threads = options.threads > 0 ? options.threads : omp_get_num_procs();

  std::vector<std::unique_ptr<Solver>> solvers;
  for (const std::string& name : config.solvers) solvers.push_back(make_sweep_solver(config, name));

  SweepResults out;
  out.config = config;
  out.shard_index = options.shard_index;
  out.shard_count = options.shard_count;
  out.results.assign(solvers.size(), std::vector<std::vector<SampleResult>>(config.num_levels()));
  out.notes.assign(solvers.size(), std::vector<std::string>(config.num_levels()));

  std::vector<int64_t> indices;
  for (int64_t i = 0; i < config.samples; ++i)
    if (in_shard(i, options.shard_index, options.shard_count)) indices.push_back(i);
  const int64_t per_level = static_cast<int64_t>(indices.size());
  Progress progress(options.progress, config.name.empty() ? "sweep" : config.name,
                    per_level * config.num_levels());

  int64_t done = 0;
  for (int level = 0; level < config.num_levels(); ++level) {
    const GeneratorOptions gen = config.level_options(level);
    for (size_t s = 0; s < solvers.size(); ++s) {
      solvers[s]->prepare_level(gen, derive_seed(config.seed ^ kTuningSalt, level), threads);
      out.notes[s][level] = solvers[s]->level_note();
    }
    const std::string level_text =
        "noise_px=" + fmt(gen.noise_px, 6) + ", outlier_ratio=" + fmt(gen.outlier_ratio, 6);
    for (int64_t begin = 0; begin < per_level; begin += options.chunk) {
      const int64_t end = std::min(per_level, begin + options.chunk);
      std::vector<Problem> problems(end - begin);
      std::string gen_error;
#pragma omp parallel for schedule(dynamic, 4) num_threads(threads)
      for (int64_t i = begin; i < end; ++i) {
        try {
          problems[i - begin] = generate_problem(gen, config.seed, level, indices[i]);
        } catch (const std::exception& e) {
#pragma omp critical
          if (gen_error.empty()) gen_error = e.what();
        }
      }
      if (!gen_error.empty()) throw std::runtime_error("generator: " + gen_error);
      std::vector<const Problem*> ptrs;
      for (const Problem& p : problems) ptrs.push_back(&p);
      for (size_t s = 0; s < solvers.size(); ++s) {
        const std::vector<Estimate> est = solvers[s]->solve_batch(ptrs, threads);
        if (est.size() != ptrs.size())
          throw std::logic_error("solver '" + config.solvers[s] + "' returned the wrong number of estimates");
        for (size_t i = 0; i < est.size(); ++i)
          out.results[s][level].push_back(
              score(problems[i], est[i], indices[begin + i], config.failure_policy));
        if (config.repeats > 1)
          add_repeat_spreads(*solvers[s], problems, est, config.repeats, threads, &out.results[s][level]);
      }
      done += end - begin;
      progress.update(level, config.num_levels(), level_text, end, per_level, done, end == per_level);
    }
  }
  progress.finish();
  return out;
}

std::string summary_csv_header() {
  return "solver,corr_type,preset,noise_px,outlier_ratio,samples,failures,failure_rate,err3d_mean,err3d_"
         "median,"
         "err3d_q25,err3d_q75,err2d_mean_px,err2d_median_px,rot_deg_median,trans_pct_median,add_01d,rep_5px,"
         "ms_per_solve,seed,repeat_spread,solver_note";
}

void write_summary_csv(const SweepResults& r, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  const SweepConfig& c = r.config;
  out << summary_csv_header() << '\n';
  for (size_t s = 0; s < c.solvers.size(); ++s) {
    for (int l = 0; l < c.num_levels(); ++l) {
      const LevelSummary m = summarize(r.results[s][l], c.failure_policy);
      const double failure_rate = m.samples > 0 ? static_cast<double>(m.failures) / m.samples : NAN;
      out << c.solvers[s] << ',' << to_string(c.corr_type) << ',' << to_string(c.preset) << ','
          << fmt(c.noise_px(l)) << ',' << fmt(c.outlier_ratio(l)) << ',' << m.samples << ',' << m.failures
          << ',' << fmt(failure_rate) << ',' << fmt(m.err3d_mean) << ',' << fmt(m.err3d_median) << ','
          << fmt(m.err3d_q25) << ',' << fmt(m.err3d_q75) << ',' << fmt(m.err2d_mean_px) << ','
          << fmt(m.err2d_median_px) << ',' << fmt(m.rot_deg_median) << ',' << fmt(m.trans_pct_median) << ','
          << fmt(m.add_01d) << ',' << fmt(m.rep_5px) << ',' << fmt(m.ms_per_solve, 4) << ',' << c.seed << ','
          << fmt(m.repeat_spread) << ',' << (r.notes.empty() ? "" : r.notes[s][l]) << '\n';
    }
  }
  if (!out) throw std::runtime_error(path + ": write failed");
}

void write_part_csv(const SweepResults& r, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  const SweepConfig& c = r.config;
  out << kPartMagic << '\n';
  out << "# fingerprint " << c.fingerprint() << '\n';
  out << "# shard " << r.shard_index << '/' << r.shard_count << '\n';
  out << "# name " << c.name << '\n';
  out << "# samples " << c.samples << '\n';
  out << "# seed " << c.seed << '\n';
  std::istringstream text(c.toml_text);
  for (std::string line; std::getline(text, line);) out << "#config " << line << '\n';
  for (size_t s = 0; s < r.notes.size(); ++s)
    for (size_t l = 0; l < r.notes[s].size(); ++l)
      if (!r.notes[s][l].empty()) out << "# note " << s << ' ' << l << ' ' << r.notes[s][l] << '\n';
  out << kPartColumns << '\n';
  for (size_t s = 0; s < r.results.size(); ++s)
    for (size_t l = 0; l < r.results[s].size(); ++l)
      for (const SampleResult& x : r.results[s][l])
        out << s << ',' << l << ',' << x.index << ',' << (x.success ? 1 : 0) << ',' << exact(x.errors.err3d)
            << ',' << exact(x.errors.err2d_px) << ',' << exact(x.errors.rot_deg) << ','
            << exact(x.errors.trans_pct) << ',' << x.inliers << ',' << exact(x.ms) << ',' << exact(x.spread)
            << '\n';
  if (!out) throw std::runtime_error(path + ": write failed");
}

SweepResults merge_parts(const std::vector<std::string>& paths) {
  if (paths.empty()) throw std::runtime_error("merge: no part files given");
  SweepResults merged;
  std::string fingerprint;
  std::set<int> shards_seen;
  int shard_count = 0;
  for (const std::string& path : paths) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error(path + ": cannot open part file");
    std::string line;
    int line_no = 0;
    auto fail = [&](const std::string& what) {
      return std::runtime_error(path + ":" + std::to_string(line_no) + ": " + what);
    };
    if (!std::getline(in, line) || line != kPartMagic) {
      line_no = 1;
      throw fail("not a pnpbench sweep part file (written by `pnpbench sweep --shard K/N`)");
    }
    ++line_no;
    std::map<std::string, std::string> header;
    std::vector<std::string> note_lines;
    std::string toml;
    while (std::getline(in, line)) {
      ++line_no;
      if (line.rfind("#config ", 0) == 0 || line == "#config") {
        toml += (line.size() > 8 ? line.substr(8) : "") + "\n";
      } else if (line.rfind("# note ", 0) == 0) {
        note_lines.push_back(line.substr(7));
      } else if (line.rfind("# ", 0) == 0) {
        const size_t sp = line.find(' ', 2);
        header[line.substr(2, sp == std::string::npos ? std::string::npos : sp - 2)] =
            sp == std::string::npos ? "" : line.substr(sp + 1);
      } else {
        break;
      }
    }
    if (line != kPartColumns) throw fail("expected the column header '" + std::string(kPartColumns) + "'");
    for (const char* key : {"fingerprint", "shard", "name", "samples", "seed"})
      if (!header.count(key)) throw fail(std::string("header line '# ") + key + "' missing");
    SweepConfig config;
    try {
      config = parse_sweep_config(toml, path + " (embedded config)");
      config.name = header["name"];
      config.samples = std::stoll(header["samples"]);
      config.seed = std::stoull(header["seed"]);
    } catch (const std::logic_error& e) {
      throw fail(std::string("bad header: ") + e.what());
    }
    if (config.fingerprint() != header["fingerprint"])
      throw fail("the embedded config does not match the fingerprint: the file was edited");
    int k = 0, n = 0;
    try {
      parse_shard(header["shard"], &k, &n);
    } catch (const std::invalid_argument& e) {
      throw fail(e.what());
    }
    if (fingerprint.empty()) {
      fingerprint = header["fingerprint"];
      shard_count = n;
      merged.config = config;
      merged.results.assign(config.solvers.size(),
                            std::vector<std::vector<SampleResult>>(config.num_levels()));
      merged.notes.assign(config.solvers.size(), std::vector<std::string>(config.num_levels()));
    } else if (header["fingerprint"] != fingerprint) {
      throw fail("part of a different sweep (fingerprint " + header["fingerprint"] + ", expected " +
                 fingerprint + ")");
    } else if (n != shard_count) {
      throw fail("shard " + header["shard"] + " does not match the other parts' shard count " +
                 std::to_string(shard_count));
    }
    if (!shards_seen.insert(k).second) throw fail("shard " + header["shard"] + " given twice");
    for (const std::string& note : note_lines) {
      std::istringstream ns(note);
      size_t s = 0, l = 0;
      std::string text;
      if (!(ns >> s >> l) || s >= merged.notes.size() || l >= merged.notes[s].size())
        throw fail("malformed note line '# note " + note + "'");
      std::getline(ns >> std::ws, text);
      // Every shard tunes on the same problems, so their notes agree; a disagreement means mixed builds.
      if (!merged.notes[s][l].empty() && merged.notes[s][l] != text)
        throw fail("solver note of solver " + std::to_string(s) + ", level " + std::to_string(l) +
                   " differs between parts");
      merged.notes[s][l] = text;
    }
    while (std::getline(in, line)) {
      ++line_no;
      if (line.empty()) continue;
      const std::vector<std::string> f = split(line, ',');
      if (f.size() != 11) throw fail("expected 11 fields, got " + std::to_string(f.size()));
      SampleResult x;
      size_t s = 0, l = 0;
      try {
        s = std::stoul(f[0]);
        l = std::stoul(f[1]);
        x.index = std::stoll(f[2]);
        x.success = f[3] == "1";
        x.errors.err3d = std::stod(f[4]);
        x.errors.err2d_px = std::stod(f[5]);
        x.errors.rot_deg = std::stod(f[6]);
        x.errors.trans_pct = std::stod(f[7]);
        x.inliers = std::stoi(f[8]);
        x.ms = std::stod(f[9]);
        x.spread = std::stod(f[10]);
      } catch (const std::logic_error&) {
        throw fail("malformed number in '" + line + "'");
      }
      if (s >= merged.results.size() || l >= merged.results[s].size())
        throw fail("solver or level index out of range");
      if (!in_shard(x.index, k, n) || x.index < 0 || x.index >= merged.config.samples)
        throw fail("problem " + std::to_string(x.index) + " does not belong to shard " + header["shard"]);
      merged.results[s][l].push_back(x);
    }
  }
  if (static_cast<int>(shards_seen.size()) != shard_count) {
    std::string missing;
    for (int k = 1; k <= shard_count; ++k)
      if (!shards_seen.count(k)) missing += (missing.empty() ? "" : ", ") + std::to_string(k);
    throw std::runtime_error("merge: missing shard(s) " + missing + " of " + std::to_string(shard_count));
  }
  for (auto& per_solver : merged.results)
    for (auto& v : per_solver) {
      std::sort(v.begin(), v.end(),
                [](const SampleResult& a, const SampleResult& b) { return a.index < b.index; });
      for (int64_t i = 0; i < static_cast<int64_t>(v.size()); ++i)
        if (v[i].index != i)
          throw std::runtime_error("merge: problem " + std::to_string(i) + " missing or doubled");
      if (static_cast<int64_t>(v.size()) != merged.config.samples)
        throw std::runtime_error("merge: a solver and level holds " + std::to_string(v.size()) +
                                 " problems, expected " + std::to_string(merged.config.samples));
    }
  return merged;
}

}  // namespace pnpbench

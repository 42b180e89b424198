#include "experiments/parts.h"

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "experiments/config.h"
#include "experiments/csv.h"

namespace pnpbench {
namespace {

constexpr const char* kPartMagic = "# pnpbench sweep part v1";
constexpr const char* kPartColumns =
    "solver_idx,level_idx,index,success,err3d,err2d_px,rot_deg,trans_pct,inliers,ms,spread";

}  // namespace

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

void write_part_csv(const SweepResults& r, const std::string& path) {
  std::ostringstream out;
  const SweepConfig& c = r.config;
  out << kPartMagic << '\n';
  out << "# fingerprint " << c.fingerprint() << '\n';
  out << "# shard " << r.shard_index << '/' << r.shard_count << '\n';
  out << "# name " << c.name << '\n';
  out << "# samples " << c.samples << '\n';
  out << "# seed " << c.seed << '\n';
  out << "# swept " << to_string(c.axis.variable) << '\n';
  std::istringstream text(c.toml_text);
  for (std::string line; std::getline(text, line);) out << "#config " << line << '\n';
  for (size_t s = 0; s < r.notes.size(); ++s)
    for (size_t l = 0; l < r.notes[s].size(); ++l)
      if (!r.notes[s][l].empty()) out << "# note " << s << ' ' << l << ' ' << r.notes[s][l] << '\n';
  out << kPartColumns << '\n';
  for (size_t s = 0; s < r.results.size(); ++s)
    for (size_t l = 0; l < r.results[s].size(); ++l)
      for (const SampleResult& x : r.results[s][l])
        out << s << ',' << l << ',' << x.index << ',' << (x.success ? 1 : 0) << ','
            << format_exact(x.errors.err3d) << ',' << format_exact(x.errors.err2d_px) << ','
            << format_exact(x.errors.rot_deg) << ',' << format_exact(x.errors.trans_pct) << ',' << x.inliers
            << ',' << format_exact(x.ms) << ',' << format_exact(x.spread) << '\n';
  write_file_atomically(path, out.str());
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
    // Parts from before the swept header line say it only in their config; where given, they agree.
    if (header.count("swept") && header["swept"] != to_string(config.axis.variable))
      throw fail("header line '# swept " + header["swept"] + "' does not match the embedded config");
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
      for (int level = 0; level < config.num_levels(); ++level) merged.levels.push_back(config.level(level));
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
      const std::vector<std::string> f = split_csv_line(line);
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

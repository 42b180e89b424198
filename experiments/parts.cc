#include "experiments/parts.h"

#include <algorithm>
#include <climits>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "common/file_io.h"
#include "common/parse.h"
#include "experiments/config.h"
#include "experiments/csv.h"
#include "synth/rng.h"

namespace pnpbench {
namespace {

// v2 added the checksum line; a v1 part (no checksum) is refused with a request to re-run its shard.
constexpr const char* kPartMagic = "# pnpbench sweep part v2";
constexpr const char* kPartMagicV1 = "# pnpbench sweep part v1";
constexpr const char* kChecksumPrefix = "# checksum fnv1a64 ";
// The rows' layouts, the newest first; a v2 part has any of them. Those of the older layouts read what they
// lack as unknown: trans, add_surf and adds_surf nan, gross -1, and flipped -1, also where they hold it, as
// it was decided by another rule (nearer the mirror pose than the truth, however far from both).
constexpr const char* kPartColumns =
    "solver_idx,level_idx,index,success,err3d,err2d_px,rot_deg,trans_pct,inliers,ms,spread,invalid,flipped,"
    "trans,add_surf,adds_surf,gross";
constexpr const char* kPartColumnsBeforeGross =
    "solver_idx,level_idx,index,success,err3d,err2d_px,rot_deg,trans_pct,inliers,ms,spread,invalid,flipped";
constexpr const char* kPartColumnsBeforeFlipped =
    "solver_idx,level_idx,index,success,err3d,err2d_px,rot_deg,trans_pct,inliers,ms,spread,invalid";
constexpr size_t kPartFields = 17;

// FNV-1a 64 of every line of a part but the checksum line, each with its '\n', in file order.
class LineChecksum {
 public:
  void add(const std::string& line) {
    for (unsigned char c : line) mix(c);
    mix('\n');
  }
  std::string hex() const {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h_));
    return buf;
  }

 private:
  void mix(unsigned char c) {
    h_ ^= c;
    h_ *= 1099511628211ULL;
  }
  uint64_t h_ = 1469598103934665603ULL;
};

// An error or distance of a part row: >= 0 (infinite where a raw pose projects to infinity) or nan (no
// value).
double error_field(const std::string& text, const std::string& name) {
  const double v = parse_real(text, name);
  if (v < 0)
    throw std::invalid_argument(name + " " + quoted_excerpt(text) + " is negative (allowed: >= 0 or nan)");
  return v;
}

// The fingerprint a part carries: the config's, and where a solver has a digest (weights, a plugin's build:
// SweepResults::digests) a digest of both, so that parts of two builds are parts of different sweeps.
std::string part_fingerprint(const SweepConfig& config, const std::vector<std::string>& digests) {
  std::string text = config.fingerprint();
  bool any = false;
  for (size_t s = 0; s < digests.size(); ++s) {
    if (digests[s].empty()) continue;
    any = true;
    text += "|" + std::to_string(s) + "=" + digests[s];
  }
  if (!any) return config.fingerprint();
  uint64_t h = 0x243f6a8885a308d3ULL;
  for (char c : text) h = mix64(h ^ static_cast<unsigned char>(c));
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

constexpr const char* kDigestPrefix = "# digest ";
// "# tags S L COUNT TAG": SweepResults::tags, summed over the parts (parts from before them have none).
constexpr const char* kTagsPrefix = "# tags ";
// "# params S L TEXT": SweepResults::params, the same in every part (parts from before them have none).
constexpr const char* kParamsPrefix = "# params ";

}  // namespace

void parse_shard(const std::string& text, int* index, int* count) {
  const size_t slash = text.find('/');
  auto bad = [&]() {
    return std::invalid_argument("--shard must be K/N with 1 <= K <= N <= " + std::to_string(INT_MAX) +
                                 ", got " + quoted_excerpt(text));
  };
  if (slash == std::string::npos) throw bad();
  try {
    *index = static_cast<int>(parse_integer(text.substr(0, slash), "K", 1, INT_MAX));
    *count = static_cast<int>(parse_integer(text.substr(slash + 1), "N", 1, INT_MAX));
  } catch (const std::invalid_argument&) {
    throw bad();
  }
  if (*index > *count) throw bad();
}

void write_part_csv(const SweepResults& r, const std::string& path) {
  std::ostringstream out;
  const SweepConfig& c = r.config;
  out << "# fingerprint " << part_fingerprint(c, r.digests) << '\n';
  out << "# shard " << r.shard_index << '/' << r.shard_count << '\n';
  out << "# name " << c.name << '\n';
  out << "# samples " << c.samples << '\n';
  out << "# seed " << c.seed << '\n';
  out << "# swept " << to_string(c.axis.variable) << '\n';
  // --pose-validity may override the embedded config's key.
  out << "# pose_validity " << to_string(c.pose_validity) << '\n';
  std::istringstream text(c.toml_text);
  for (std::string line; std::getline(text, line);) out << "#config " << line << '\n';
  for (size_t s = 0; s < r.digests.size(); ++s)
    if (!r.digests[s].empty()) out << kDigestPrefix << s << ' ' << r.digests[s] << '\n';
  for (size_t s = 0; s < r.notes.size(); ++s)
    for (size_t l = 0; l < r.notes[s].size(); ++l)
      if (!r.notes[s][l].empty()) out << "# note " << s << ' ' << l << ' ' << r.notes[s][l] << '\n';
  for (size_t s = 0; s < r.params.size(); ++s)
    for (size_t l = 0; l < r.params[s].size(); ++l)
      if (!r.params[s][l].empty()) out << kParamsPrefix << s << ' ' << l << ' ' << r.params[s][l] << '\n';
  for (size_t s = 0; s < r.tags.size(); ++s)
    for (size_t l = 0; l < r.tags[s].size(); ++l)
      for (const auto& [tag, count] : r.tags[s][l])
        out << kTagsPrefix << s << ' ' << l << ' ' << count << ' ' << tag << '\n';
  out << kPartColumns << '\n';
  for (size_t s = 0; s < r.results.size(); ++s)
    for (size_t l = 0; l < r.results[s].size(); ++l)
      for (const SampleResult& x : r.results[s][l])
        out << s << ',' << l << ',' << x.index << ',' << (x.success ? 1 : 0) << ','
            << format_exact(x.errors.err3d) << ',' << format_exact(x.errors.err2d_px) << ','
            << format_exact(x.errors.rot_deg) << ',' << format_exact(x.errors.trans_pct) << ',' << x.inliers
            << ',' << format_exact(x.ms) << ',' << format_exact(x.spread) << ',' << (x.invalid ? 1 : 0) << ','
            << x.flipped << ',' << format_exact(x.errors.trans) << ',' << format_exact(x.surface.add) << ','
            << format_exact(x.surface.adds) << ',' << x.gross << '\n';
  // The checksum covers every other line, so that merge refuses an edited row, note or header.
  LineChecksum sum;
  sum.add(kPartMagic);
  std::istringstream lines(out.str());
  for (std::string line; std::getline(lines, line);) sum.add(line);
  write_file_atomically(path,
                        std::string(kPartMagic) + "\n" + kChecksumPrefix + sum.hex() + "\n" + out.str());
}

SweepResults merge_parts(const std::vector<std::string>& paths) {
  if (paths.empty()) throw std::runtime_error("merge: no part files given");
  SweepResults merged;
  std::string fingerprint;
  std::set<int> shards_seen;
  int shard_count = 0;
  for (const std::string& path : paths) {
    LineReader in(path, "part file");
    std::string line;
    int line_no = 0;
    auto fail = [&](const std::string& what) {
      return std::runtime_error(path + ":" + std::to_string(line_no) + ": " + what);
    };
    line_no = 1;
    const bool first = in.next(&line);
    if (first && line == kPartMagicV1)
      throw fail(
          "a version 1 part file, from before parts carried a checksum of their rows: run its shard again "
          "(`pnpbench sweep --shard K/N`) with this build");
    if (!first || line != kPartMagic)
      throw fail("not a pnpbench sweep part file (written by `pnpbench sweep --shard K/N`)");
    LineChecksum sum;
    sum.add(line);
    ++line_no;
    if (!in.next(&line) || line.rfind(kChecksumPrefix, 0) != 0)
      throw fail("expected the line '" + std::string(kChecksumPrefix) + "HEX'");
    const std::string checksum = line.substr(std::string(kChecksumPrefix).size());
    std::map<std::string, std::string> header;
    std::vector<std::string> note_lines;
    std::vector<std::string> digest_lines;
    std::vector<std::string> tag_lines, params_lines;
    std::string toml;
    while (in.next(&line)) {
      ++line_no;
      sum.add(line);
      if (line.rfind("#config ", 0) == 0 || line == "#config") {
        toml += (line.size() > 8 ? line.substr(8) : "") + "\n";
      } else if (line.rfind("# note ", 0) == 0) {
        note_lines.push_back(line.substr(7));
      } else if (line.rfind(kTagsPrefix, 0) == 0) {
        tag_lines.push_back(line.substr(std::string(kTagsPrefix).size()));
      } else if (line.rfind(kParamsPrefix, 0) == 0) {
        params_lines.push_back(line.substr(std::string(kParamsPrefix).size()));
      } else if (line.rfind(kDigestPrefix, 0) == 0) {
        digest_lines.push_back(line.substr(std::string(kDigestPrefix).size()));
      } else if (line.rfind("# ", 0) == 0) {
        const size_t sp = line.find(' ', 2);
        header[line.substr(2, sp == std::string::npos ? std::string::npos : sp - 2)] =
            sp == std::string::npos ? "" : line.substr(sp + 1);
      } else {
        break;
      }
    }
    if (line != kPartColumns && line != kPartColumnsBeforeGross && line != kPartColumnsBeforeFlipped)
      throw fail("expected the column header '" + std::string(kPartColumns) + "'");
    const size_t columns = line == kPartColumns ? kPartFields : line == kPartColumnsBeforeGross ? 13 : 12;
    for (const char* key : {"fingerprint", "shard", "name", "samples", "seed", "pose_validity"})
      if (!header.count(key)) throw fail(std::string("header line '# ") + key + "' missing");
    SweepConfig config;
    try {
      config = parse_sweep_config(toml, path + " (embedded config)");
      config.name = header["name"];
      config.samples = parse_integer(header["samples"], "samples", 1, kMaxSweepSamples);
      config.seed = parse_unsigned(header["seed"], "seed");
      config.pose_validity = parse_pose_validity(header["pose_validity"]);
    } catch (const std::exception& e) {
      throw fail(std::string("bad header: ") + e.what());
    }
    std::vector<std::string> digests(config.solvers.size());
    for (const std::string& d : digest_lines) {
      std::istringstream ds(d);
      size_t s = 0;
      std::string digest, rest;
      if (!(ds >> s >> digest) || (ds >> rest) || s >= digests.size() || !digests[s].empty())
        throw fail("malformed digest line " + quoted_excerpt(kDigestPrefix + d));
      digests[s] = digest;
    }
    if (part_fingerprint(config, digests) != header["fingerprint"])
      throw fail("the embedded config does not match the fingerprint: the file was edited");
    // Parts from before the swept header line say it only in their config; where given, they agree.
    if (header.count("swept") && header["swept"] != to_string(config.axis.variable))
      throw fail("header line " + quoted_excerpt("# swept " + header["swept"]) +
                 " does not match the embedded config");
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
      merged.params.assign(config.solvers.size(), std::vector<std::string>(config.num_levels()));
      merged.tags.assign(config.solvers.size(),
                         std::vector<std::map<std::string, int64_t>>(config.num_levels()));
      merged.digests = digests;
      for (int level = 0; level < config.num_levels(); ++level) merged.levels.push_back(config.level(level));
    } else if (digests != merged.digests && config.fingerprint() == merged.config.fingerprint()) {
      // The same sweep, but a solver of another build: a plugin rebuilt or weights replaced between shards.
      size_t s = 0;
      while (digests[s] == merged.digests[s]) ++s;
      auto shown = [](const std::string& d) { return d.empty() ? std::string("none") : d; };
      throw fail("solver " + quoted_excerpt(config.solvers[s]) + " is of another build here (digest " +
                 shown(digests[s]) + ") than in the first part (digest " + shown(merged.digests[s]) +
                 "): a plugin rebuilt or weights replaced between shards; run every shard with one build");
    } else if (header["fingerprint"] != fingerprint) {
      throw fail("part of a different sweep (fingerprint " + quoted_excerpt(header["fingerprint"]) +
                 ", expected " + fingerprint + ")");
    } else if (n != shard_count) {
      throw fail("shard " + header["shard"] + " does not match the other parts' shard count " +
                 std::to_string(shard_count));
    } else if (config.name != merged.config.name) {
      // The name is no part of the fingerprint (it changes no number), but it names the merged curve: parts
      // of a config renamed between shards would carry the name of whichever part came first.
      throw fail("part of the sweep named " + quoted_excerpt(config.name) + ", the first part's is " +
                 quoted_excerpt(merged.config.name));
    }
    if (!shards_seen.insert(k).second) throw fail("shard " + header["shard"] + " given twice");
    // A note or params line, "S L TEXT", into table[S][L]: every part gives the same (each shard tunes on the
    // same problems and runs the same budget), so a disagreement means parts of mixed builds.
    const auto agree_into = [&](std::vector<std::vector<std::string>>& table, const std::string& line,
                                const std::string& prefix, const std::string& what, bool allow_empty) {
      const std::string kind = prefix.substr(2, prefix.size() - 3);  // "note", "params": the line's name
      std::istringstream ls(line);
      size_t s = 0, l = 0;
      std::string text;
      if (!(ls >> s >> l) || s >= table.size() || l >= table[s].size())
        throw fail("malformed " + kind + " line " + quoted_excerpt(prefix + line));
      std::getline(ls >> std::ws, text);
      if (text.empty() && !allow_empty)
        throw fail("malformed " + kind + " line " + quoted_excerpt(prefix + line));
      if (!table[s][l].empty() && table[s][l] != text)
        throw fail(what + " of solver " + std::to_string(s) + ", level " + std::to_string(l) +
                   " differs between parts");
      table[s][l] = text;
    };
    for (const std::string& note : note_lines) agree_into(merged.notes, note, "# note ", "solver note", true);
    for (const std::string& p : params_lines) agree_into(merged.params, p, kParamsPrefix, "params", false);
    for (const std::string& t : tag_lines) {
      std::istringstream ts(t);
      size_t s = 0, l = 0;
      int64_t count = 0;
      std::string tag;
      if (!(ts >> s >> l >> count) || s >= merged.tags.size() || l >= merged.tags[s].size() || count < 0 ||
          !std::getline(ts >> std::ws, tag) || tag.empty())
        throw fail("malformed tags line " + quoted_excerpt(kTagsPrefix + t));
      merged.tags[s][l][tag] += count;
    }
    // The rows, checked as they are hashed; a part whose checksum fails is refused as edited before any
    // complaint about what the edit left in it.
    const int64_t solvers = static_cast<int64_t>(merged.results.size());
    const int64_t levels = merged.config.num_levels();
    std::vector<std::pair<size_t, size_t>> where;  // (solver, level) of each row
    std::vector<SampleResult> rows;
    std::string row_error;
    while (in.next(&line)) {
      ++line_no;
      sum.add(line);
      if (!row_error.empty() || line.empty()) continue;
      const std::vector<std::string> f = split_csv_line(line);
      SampleResult x;
      size_t s = 0, l = 0;
      try {
        if (f.size() != columns)
          throw std::invalid_argument("expected " + std::to_string(columns) + " fields, got " +
                                      std::to_string(f.size()));
        s = static_cast<size_t>(parse_integer(f[0], "solver_idx", 0, solvers - 1));
        l = static_cast<size_t>(parse_integer(f[1], "level_idx", 0, levels - 1));
        x.index = parse_integer(f[2], "index", 0, merged.config.samples - 1);
        x.success = parse_integer(f[3], "success", 0, 1) == 1;
        x.errors.err3d = error_field(f[4], "err3d");
        x.errors.err2d_px = error_field(f[5], "err2d_px");
        x.errors.rot_deg = error_field(f[6], "rot_deg");
        x.errors.trans_pct = error_field(f[7], "trans_pct");
        x.inliers = static_cast<int>(parse_integer(f[8], "inliers", -1, INT_MAX));
        x.ms = parse_real(f[9], "ms", 0, std::numeric_limits<double>::max());
        x.spread = error_field(f[10], "spread");
        x.invalid = parse_integer(f[11], "invalid", 0, 1) == 1;
        x.errors.trans = std::numeric_limits<double>::quiet_NaN();
        if (columns == kPartFields) {
          x.flipped = static_cast<int>(parse_integer(f[12], "flipped", -1, 1));
          x.errors.trans = error_field(f[13], "trans");
          x.surface.add = error_field(f[14], "add_surf");
          x.surface.adds = error_field(f[15], "adds_surf");
          x.gross = static_cast<int>(parse_integer(f[16], "gross", -1, 1));
        } else if (columns == 13) {
          parse_integer(f[12], "flipped", -1, 1);  // checked, not kept
        }
        if (!in_shard(x.index, k, n))
          throw std::invalid_argument("problem " + std::to_string(x.index) + " does not belong to shard " +
                                      header["shard"]);
      } catch (const std::invalid_argument& e) {
        row_error = fail(e.what()).what();
        continue;
      }
      where.emplace_back(s, l);
      rows.push_back(x);
    }
    if (sum.hex() != checksum) {
      line_no = 2;
      throw fail(
          "the part's checksum does not match its contents: the file was edited or damaged (run shard " +
          quoted_excerpt(header["shard"]) + " again)");
    }
    if (!row_error.empty()) throw std::runtime_error(row_error);
    for (size_t i = 0; i < rows.size(); ++i)
      merged.results[where[i].first][where[i].second].push_back(rows[i]);
  }
  if (static_cast<int>(shards_seen.size()) != shard_count) {
    // The first few and the count: a part of shard 1/2147483647 misses two billion, too many to list.
    constexpr int kNamed = 5;
    const int64_t missing_count =
        static_cast<int64_t>(shard_count) - static_cast<int64_t>(shards_seen.size());
    std::string missing;
    int named = 0;
    for (int k = 1; k <= shard_count && named < kNamed; ++k)
      if (!shards_seen.count(k)) missing += (named++ == 0 ? "" : ", ") + std::to_string(k);
    if (missing_count > kNamed) missing += ", ... (" + std::to_string(missing_count) + " shards in all)";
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

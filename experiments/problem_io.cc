#include "experiments/problem_io.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

#include "common/file_io.h"
#include "common/parse.h"
#include "experiments/csv.h"
#include "experiments/metrics.h"
#include "synth/scene.h"

namespace pnpbench {
namespace {

// v2 files end with an `end,PROBLEMS` record, so that a file cut short is an error; v1 files (before it) read
// with a warning that they cannot be checked, files without the header line (made by hand) without one.
constexpr const char* kProblemsMagicV1 = "# pnpbench problems v1";
constexpr const char* kProblemsMagicV2 = "# pnpbench problems v2";

class LineParser {
 public:
  LineParser(const std::string& path, int line_no, std::vector<std::string> fields)
      : path_(path), line_no_(line_no), f_(std::move(fields)) {}
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(path_ + ":" + std::to_string(line_no_) + ": " + what);
  }
  void expect_fields(size_t n, const char* layout) const {
    if (f_.size() != n)
      fail(quoted_excerpt(f_[0]) + " record needs " + std::to_string(n) + " fields (" + layout + "), got " +
           std::to_string(f_.size()));
  }
  // NaN and infinity parse here; Problem::validate() rejects them with a message naming the value.
  double number(size_t i, const char* name) const {
    try {
      return parse_real(f_[i], name);
    } catch (const std::invalid_argument& e) {
      fail(e.what());
    }
  }
  double number(size_t i, const char* name, double min, double max) const {
    try {
      return parse_real(f_[i], name, min, max);
    } catch (const std::invalid_argument& e) {
      fail(e.what());
    }
  }
  int64_t integer(size_t i, const char* name, int64_t min, int64_t max) const {
    try {
      return parse_integer(f_[i], name, min, max);
    } catch (const std::invalid_argument& e) {
      fail(e.what());
    }
  }
  const std::string& field(size_t i) const { return f_[i]; }
  size_t size() const { return f_.size(); }

 private:
  const std::string& path_;
  int line_no_;
  std::vector<std::string> f_;
};

// The optional preset, swept and seed fields of a level record.
void read_sweep_of_level(const LineParser& f, ProblemRecord* r) {
  try {
    // The sweep's scene by name: a preset's (paper, reference, planar) or a [scene] table's own.
    const std::string err = scene_name_error(f.field(5));
    if (!err.empty()) throw std::invalid_argument(err);
    r->preset = f.field(5);
    r->swept = f.field(6);
    if (r->swept != "noise_px" && r->swept != "outlier_ratio")
      throw std::invalid_argument("swept must be 'noise_px' or 'outlier_ratio', got " +
                                  quoted_excerpt(r->swept));
    r->seed = parse_unsigned(f.field(7), "seed");
  } catch (const std::invalid_argument& e) {
    f.fail(e.what());
  }
}

std::string problem_record_text(const ProblemRecord& r) {
  std::ostringstream out;
  const Problem& p = r.problem;
  const Camera& c = p.camera;
  out << "camera," << r.id << ',' << format_exact(c.fx) << ',' << format_exact(c.fy) << ','
      << format_exact(c.cx) << ',' << format_exact(c.cy) << ',' << c.width << ',' << c.height << ','
      << to_string(p.corr_type) << ',' << format_exact(p.diameter) << '\n';
  if (r.level >= 0) {
    out << "level," << r.id << ',' << r.level << ',' << format_exact(r.noise_px) << ','
        << format_exact(r.outlier_ratio);
    if (!r.preset.empty()) out << ',' << r.preset << ',' << r.swept << ',' << r.seed;
    out << '\n';
  }
  if (p.has_ground_truth) {
    out << "pose," << r.id;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) out << ',' << format_exact(p.cam_from_obj.R(i, j));
    for (int i = 0; i < 3; ++i) out << ',' << format_exact(p.cam_from_obj.t[i]);
    out << '\n';
  }
  for (int k = 0; k < p.num_keypoints(); ++k) {
    const Eigen::Vector3d& X = p.keypoints_obj[k];
    out << "keypoint," << r.id << ',' << k << ',' << format_exact(X.x()) << ',' << format_exact(X.y()) << ','
        << format_exact(X.z()) << '\n';
  }
  for (int k = 0; k < p.num_keypoints(); ++k) {
    for (int j = 0; j < p.cluster_size(k); ++j) {
      const int i = p.cluster_begin[k] + j;
      const Correspondence& q = p.corrs[i];
      out << "corr," << r.id << ',' << k << ',' << format_exact(q.x) << ',' << format_exact(q.y) << ','
          << format_exact(q.dx) << ',' << format_exact(q.dy) << ',';
      if (!p.is_outlier.empty()) out << static_cast<int>(p.is_outlier[i]);
      out << '\n';
    }
  }
  return out.str();
}

}  // namespace

ProblemsWriter::ProblemsWriter(const std::string& path) : file_(path) {
  file_.write(std::string(kProblemsMagicV2) +
              " (record layouts: docs/reference.md, \"Problem files\")\n"
              "# camera,PROBLEM,fx,fy,cx,cy,width,height,corr_type,diameter\n"
              "# pose,PROBLEM,r00,r01,r02,r10,r11,r12,r20,r21,r22,t0,t1,t2\n"
              "# keypoint,PROBLEM,K,X,Y,Z\n"
              "# corr,PROBLEM,K,x,y,dx,dy,is_outlier\n"
              "# level,PROBLEM,LEVEL,noise_px,outlier_ratio[,preset,swept,seed]\n"
              "# end,PROBLEMS (the last line: a file without it was cut short)\n");
}

void ProblemsWriter::add(const ProblemRecord& record) {
  file_.write(problem_record_text(record));
  ++count_;
}

void ProblemsWriter::commit() {
  file_.write("end," + std::to_string(count_) + "\n");
  file_.commit();
}

void write_problems_csv(const std::vector<ProblemRecord>& problems, const std::string& path) {
  ProblemsWriter out(path);
  for (const ProblemRecord& r : problems) out.add(r);
  out.commit();
}

std::vector<ProblemRecord> read_problems_csv(const std::string& path) {
  LineReader in(path, "problems file");
  std::vector<ProblemRecord> out;
  std::map<long long, size_t> seen;
  // Per problem under construction: the cluster of each correspondence, to build the offsets.
  std::vector<int> clusters;
  bool have_pose = false, have_level = false, have_outlier_flags = false, missing_outlier_flags = false;

  auto finish = [&](const std::string& where) {
    if (out.empty()) return;
    Problem& p = out.back().problem;
    p.has_ground_truth = have_pose;
    const int n = p.num_keypoints();
    p.cluster_begin.assign(n + 1, 0);
    for (int k : clusters) {
      if (k >= n)
        throw std::runtime_error(path + ": problem " + std::to_string(out.back().id) +
                                 ": corr record names cluster " + std::to_string(k) +
                                 " but the problem has " + std::to_string(n) + " keypoints");
      ++p.cluster_begin[k + 1];
    }
    for (int k = 0; k < n; ++k) p.cluster_begin[k + 1] += p.cluster_begin[k];
    if (have_outlier_flags && missing_outlier_flags)
      throw std::runtime_error(path + ": problem " + std::to_string(out.back().id) +
                               ": is_outlier is given for some correspondences but not all");
    if (!have_outlier_flags) p.is_outlier.clear();
    std::string err = p.validate();
    if (err.empty() && have_pose) err = ground_truth_error(p, "the pose record");
    if (!err.empty())
      throw std::runtime_error(path + ": problem " + std::to_string(out.back().id) + ": " + err);
    (void)where;
  };
  enum class Version { kNone, kV1, kV2 } version = Version::kNone;
  long long end_count = -1;  // the end record's, once read

  std::string line;
  int line_no = 0;
  while (in.next(&line)) {
    ++line_no;
    if (line_no == 1 && line.rfind(kProblemsMagicV2, 0) == 0) version = Version::kV2;
    if (line_no == 1 && line.rfind(kProblemsMagicV1, 0) == 0) version = Version::kV1;
    if (line.empty() || line[0] == '#' || line == "\r") continue;
    LineParser f(path, line_no, split_csv_line(line));
    if (end_count >= 0) f.fail("a record after the end record");
    const std::string& kind = f.field(0);
    if (kind == "end") {
      f.expect_fields(2, "end,PROBLEMS");
      end_count = f.integer(1, "problem count", 0, std::numeric_limits<int64_t>::max());
      if (end_count != static_cast<long long>(out.size()))
        f.fail("the end record counts " + std::to_string(end_count) + " problems, the file holds " +
               std::to_string(out.size()));
      continue;
    }
    if (kind != "camera" && kind != "pose" && kind != "keypoint" && kind != "corr" && kind != "level")
      f.fail("unknown record " + quoted_excerpt(kind) +
             " (expected camera, pose, keypoint, corr, level or end)");
    if (split_csv_line(line).size() < 2) f.fail("record without a problem id");
    const long long id =
        f.integer(1, "problem id", std::numeric_limits<int64_t>::min(), std::numeric_limits<int64_t>::max());
    if (kind == "camera") {
      f.expect_fields(10, "camera,PROBLEM,fx,fy,cx,cy,width,height,corr_type,diameter");
      finish("");
      if (!seen.emplace(id, out.size()).second) f.fail("problem " + std::to_string(id) + " appears twice");
      ProblemRecord r;
      r.id = id;
      Camera& c = r.problem.camera;
      c.fx = f.number(2, "fx");
      c.fy = f.number(3, "fy");
      c.cx = f.number(4, "cx");
      c.cy = f.number(5, "cy");
      c.width = static_cast<int>(f.integer(6, "width", 1, INT_MAX));
      c.height = static_cast<int>(f.integer(7, "height", 1, INT_MAX));
      try {
        r.problem.corr_type = parse_corr_type(f.field(8));
      } catch (const std::invalid_argument& e) {
        f.fail(e.what());
      }
      r.problem.diameter = f.number(9, "diameter");
      r.problem.has_ground_truth = false;
      r.problem.seed = static_cast<uint64_t>(id);
      out.push_back(r);
      clusters.clear();
      have_pose = have_level = have_outlier_flags = missing_outlier_flags = false;
      continue;
    }
    if (out.empty() || out.back().id != id)
      f.fail("'" + kind + "' record for problem " + std::to_string(id) +
             " must follow that problem's camera record");
    Problem& p = out.back().problem;
    if (kind == "pose") {
      if (have_pose) f.fail("a second pose record for problem " + std::to_string(id));
      f.expect_fields(14, "pose,PROBLEM,r00..r22,t0,t1,t2");
      for (int i = 0; i < 9; ++i) p.cam_from_obj.R(i / 3, i % 3) = f.number(2 + i, "rotation entry");
      for (int i = 0; i < 3; ++i) p.cam_from_obj.t[i] = f.number(11 + i, "translation entry");
      have_pose = true;
    } else if (kind == "level") {
      if (f.size() != 8) f.expect_fields(5, "level,PROBLEM,LEVEL,noise_px,outlier_ratio[,preset,swept,seed]");
      if (have_level) f.fail("a second level record for problem " + std::to_string(id));
      have_level = true;
      out.back().level = static_cast<int>(f.integer(2, "level", 0, INT_MAX));
      out.back().noise_px = f.number(3, "noise_px", 0, std::numeric_limits<double>::max());
      out.back().outlier_ratio = f.number(4, "outlier_ratio", 0, 1);
      if (f.size() == 8) {
        read_sweep_of_level(f, &out.back());
        p.scene = out.back().preset;
      }
    } else if (kind == "keypoint") {
      f.expect_fields(6, "keypoint,PROBLEM,K,X,Y,Z");
      const long long k = f.integer(2, "keypoint index", 0, INT_MAX - 1);
      if (k != p.num_keypoints())
        f.fail("keypoint " + std::to_string(k) + " out of order (expected " +
               std::to_string(p.num_keypoints()) + ")");
      if (!clusters.empty()) f.fail("keypoint records must come before the problem's corr records");
      p.keypoints_obj.emplace_back(f.number(3, "X"), f.number(4, "Y"), f.number(5, "Z"));
    } else {
      f.expect_fields(8, "corr,PROBLEM,K,x,y,dx,dy,is_outlier");
      if (p.num_keypoints() == 0) f.fail("corr record before the problem's keypoint records");
      // In range here, so that no index wraps when the cluster offsets are built.
      const long long k = f.integer(2, "cluster index", 0, p.num_keypoints() - 1);
      if (p.corrs.size() >= static_cast<size_t>(INT_MAX))
        f.fail("more than " + std::to_string(INT_MAX) + " correspondences in one problem");
      if (!clusters.empty() && k < clusters.back())
        f.fail("corr records must be grouped by cluster in keypoint order");
      clusters.push_back(static_cast<int>(k));
      p.corrs.push_back({f.number(3, "x"), f.number(4, "y"), f.number(5, "dx"), f.number(6, "dy")});
      if (f.field(7).empty()) {
        missing_outlier_flags = true;
        p.is_outlier.push_back(0);
      } else {
        const long long o = f.integer(7, "is_outlier", 0, 1);
        have_outlier_flags = true;
        p.is_outlier.push_back(static_cast<uint8_t>(o));
      }
    }
  }
  finish("");
  if (out.empty()) throw std::runtime_error(path + ": no problems in the file (no camera record)");
  if (version == Version::kV2 && end_count < 0)
    throw std::runtime_error(path + ": the file ends without its end record: it was cut short (after " +
                             std::to_string(out.size()) + " problems, the last perhaps incomplete)");
  if (version == Version::kV1)
    std::cerr << "pnpbench: warning: " << path
              << ": a problems file of before end records (v1): whether it was cut short cannot be checked\n";
  return out;
}

void write_estimates_csv(const std::vector<ProblemRecord>& problems, const std::string& solver,
                         const std::vector<Estimate>& estimates, const std::string& path) {
  std::ostringstream out;
  out << "problem,solver,success,inliers,ms,r00,r01,r02,r10,r11,r12,r20,r21,r22,t0,t1,t2,err3d,err2d_px,"
         "rot_deg,trans_pct,invalid,message\n";
  for (size_t i = 0; i < problems.size(); ++i) {
    const Estimate& e = estimates[i];
    out << problems[i].id << ',' << solver << ',' << (e.success ? 1 : 0) << ',' << e.inliers << ','
        << format_exact(e.ms);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) out << ',' << (e.success ? format_exact(e.R(r, c)) : "");
    for (int r = 0; r < 3; ++r) out << ',' << (e.success ? format_exact(e.t[r]) : "");
    if (e.success && problems[i].problem.has_ground_truth) {
      const PoseErrors err = pose_errors(problems[i].problem, e.pose());
      out << ',' << format_exact(err.err3d) << ',' << format_exact(err.err2d_px) << ','
          << format_exact(err.rot_deg) << ',' << format_exact(err.trans_pct);
    } else {
      out << ",,,,";
    }
    std::string msg = e.message;
    for (char& c : msg)
      if (c == ',' || c == '\n' || c == '\r' || c == '"') c = ';';
    out << ',' << (e.invalid ? 1 : 0) << ',' << msg << '\n';
  }
  write_file_atomically(path, out.str());
}

std::vector<EstimateRecord> read_estimates_csv(const std::string& path) {
  LineReader in(path, "estimates file");
  static const std::vector<std::string> kPose = {"r00", "r01", "r02", "r10", "r11", "r12",
                                                 "r20", "r21", "r22", "t0",  "t1",  "t2"};
  static const std::vector<std::string> kErrors = {"err3d", "err2d_px", "rot_deg", "trans_pct"};
  // Every column, in the order write_estimates_csv writes them.
  std::vector<std::string> known = {"problem", "solver", "success", "inliers", "ms"};
  known.insert(known.end(), kPose.begin(), kPose.end());
  known.insert(known.end(), kErrors.begin(), kErrors.end());
  known.insert(known.end(), {"invalid", "message"});
  auto is_column = [&](const std::string& name) {
    return std::find(known.begin(), known.end(), name) != known.end();
  };

  std::vector<EstimateRecord> out;
  std::map<std::string, size_t> col;  // column name -> field index
  std::string line;
  int line_no = 0;
  auto fail = [&](const std::string& what) {
    throw std::runtime_error(path + ":" + std::to_string(line_no) + ": " + what);
  };
  constexpr double kMax = std::numeric_limits<double>::max();
  while (in.next(&line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    bool ok = true;
    const std::vector<std::string> f = split_csv_line(line, &ok);
    if (!ok) fail("unterminated quote");
    // A header: the first line, and any later line made of column names only (a row's success is 0 or 1),
    // so that the files of several solvers, each with its own header and columns, can be concatenated.
    if (col.empty() || std::all_of(f.begin(), f.end(), is_column)) {
      col.clear();
      for (size_t i = 0; i < f.size(); ++i) {
        if (!is_column(f[i])) {
          std::string all;
          for (const std::string& c : known) all += (all.empty() ? "" : ", ") + c;
          fail("unknown column " + quoted_excerpt(f[i]) + " in the header (an estimates CSV has " + all +
               ")");
        }
        if (!col.emplace(f[i], i).second) fail("column '" + f[i] + "' appears twice in the header");
      }
      std::vector<std::string> required = {"problem", "solver", "success"};
      required.insert(required.end(), kPose.begin(), kPose.end());
      for (const std::string& c : required)
        if (!col.count(c)) fail("not a pnpbench estimates CSV: column '" + c + "' missing from the header");
      continue;
    }
    if (f.size() != col.size())
      fail("expected " + std::to_string(col.size()) + " fields, got " + std::to_string(f.size()));
    auto cell = [&](const std::string& name) -> const std::string& { return f[col.at(name)]; };
    auto has = [&](const std::string& name) { return col.count(name) > 0 && !cell(name).empty(); };
    EstimateRecord r;
    r.line = line_no;
    try {
      r.problem = parse_integer(cell("problem"), "problem", std::numeric_limits<int64_t>::min(),
                                std::numeric_limits<int64_t>::max());
      r.solver = cell("solver");
      if (r.solver.empty()) fail("the solver name is empty");
      Estimate& e = r.estimate;
      e.success = parse_integer(cell("success"), "success", 0, 1) == 1;
      e.inliers = has("inliers") ? static_cast<int>(parse_integer(cell("inliers"), "inliers", -1,
                                                                  std::numeric_limits<int>::max()))
                                 : -1;
      e.ms = has("ms") ? parse_real(cell("ms"), "ms", 0, kMax) : std::numeric_limits<double>::quiet_NaN();
      for (size_t i = 0; i < kPose.size(); ++i) {
        if (!e.success) {
          if (!cell(kPose[i]).empty())
            fail(kPose[i] + " is given for a failure (success 0): a failed estimate has no pose");
          continue;
        }
        const double v = parse_real(cell(kPose[i]), kPose[i], -kMax, kMax);
        (i < 9 ? e.R(i / 3, i % 3) : e.t[i - 9]) = v;
      }
      for (const std::string& c : kErrors)
        if (has(c)) parse_real(cell(c), c, 0, std::numeric_limits<double>::infinity());
      if (has("invalid")) e.invalid = parse_integer(cell("invalid"), "invalid", 0, 1) == 1;
      if (col.count("message")) e.message = cell("message");
    } catch (const std::invalid_argument& e) {
      fail(e.what());
    }
    out.push_back(std::move(r));
  }
  if (col.empty()) throw std::runtime_error(path + ": empty file: expected an estimates CSV header");
  if (out.empty()) throw std::runtime_error(path + ": no estimates in the file (a header only)");
  return out;
}

}  // namespace pnpbench

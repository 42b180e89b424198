#include "experiments/problem_io.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include "experiments/csv.h"
#include "experiments/metrics.h"

namespace pnpbench {
namespace {

class LineParser {
 public:
  LineParser(const std::string& path, int line_no, std::vector<std::string> fields)
      : path_(path), line_no_(line_no), f_(std::move(fields)) {}
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(path_ + ":" + std::to_string(line_no_) + ": " + what);
  }
  void expect_fields(size_t n, const char* layout) const {
    if (f_.size() != n)
      fail("'" + f_[0] + "' record needs " + std::to_string(n) + " fields (" + layout + "), got " +
           std::to_string(f_.size()));
  }
  // NaN and infinity parse here; Problem::validate() rejects them with a message naming the value.
  double number(size_t i, const char* name) const {
    const std::string& s = f_[i];
    size_t used = 0;
    double v = 0;
    try {
      v = std::stod(s, &used);
    } catch (const std::out_of_range&) {
      fail(std::string(name) + " '" + s + "' is out of range");
    } catch (const std::invalid_argument&) {
      used = 0;
    }
    if (s.empty() || used != s.size()) fail(std::string(name) + " '" + s + "' is not a number");
    return v;
  }
  long long integer(size_t i, const char* name) const {
    const double v = number(i, name);
    if (!std::isfinite(v) || v != std::floor(v) || std::fabs(v) > 9e15)
      fail(std::string(name) + " '" + f_[i] + "' is not an integer");
    return static_cast<long long>(v);
  }
  const std::string& field(size_t i) const { return f_[i]; }

 private:
  const std::string& path_;
  int line_no_;
  std::vector<std::string> f_;
};

}  // namespace

void write_problems_csv(const std::vector<ProblemRecord>& problems, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  out << "# pnpbench problems v1 (record layouts: README, \"Problem files\")\n"
      << "# camera,PROBLEM,fx,fy,cx,cy,width,height,corr_type,diameter\n"
      << "# pose,PROBLEM,r00,r01,r02,r10,r11,r12,r20,r21,r22,t0,t1,t2\n"
      << "# keypoint,PROBLEM,K,X,Y,Z\n"
      << "# corr,PROBLEM,K,x,y,dx,dy,is_outlier\n"
      << "# level,PROBLEM,LEVEL,noise_px,outlier_ratio\n";
  for (const ProblemRecord& r : problems) {
    const Problem& p = r.problem;
    const Camera& c = p.camera;
    out << "camera," << r.id << ',' << format_exact(c.fx) << ',' << format_exact(c.fy) << ','
        << format_exact(c.cx) << ',' << format_exact(c.cy) << ',' << c.width << ',' << c.height << ','
        << to_string(p.corr_type) << ',' << format_exact(p.diameter) << '\n';
    if (r.level >= 0)
      out << "level," << r.id << ',' << r.level << ',' << format_exact(r.noise_px) << ','
          << format_exact(r.outlier_ratio) << '\n';
    if (p.has_ground_truth) {
      out << "pose," << r.id;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) out << ',' << format_exact(p.cam_from_obj.R(i, j));
      for (int i = 0; i < 3; ++i) out << ',' << format_exact(p.cam_from_obj.t[i]);
      out << '\n';
    }
    for (int k = 0; k < p.num_keypoints(); ++k) {
      const Eigen::Vector3d& X = p.keypoints_obj[k];
      out << "keypoint," << r.id << ',' << k << ',' << format_exact(X.x()) << ',' << format_exact(X.y())
          << ',' << format_exact(X.z()) << '\n';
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
  }
  if (!out) throw std::runtime_error(path + ": write failed");
}

std::vector<ProblemRecord> read_problems_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open problems file");
  std::vector<ProblemRecord> out;
  std::map<long long, size_t> seen;
  // Per problem under construction: the cluster of each correspondence, to build the offsets.
  std::vector<int> clusters;
  bool have_pose = false, have_outlier_flags = false, missing_outlier_flags = false;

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
    const std::string err = p.validate();
    if (!err.empty())
      throw std::runtime_error(path + ": problem " + std::to_string(out.back().id) + ": " + err);
    (void)where;
  };

  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#' || line == "\r") continue;
    LineParser f(path, line_no, split_csv_line(line));
    const std::string& kind = f.field(0);
    if (kind != "camera" && kind != "pose" && kind != "keypoint" && kind != "corr" && kind != "level")
      f.fail("unknown record '" + kind + "' (expected camera, pose, keypoint, corr or level)");
    if (split_csv_line(line).size() < 2) f.fail("record without a problem id");
    const long long id = f.integer(1, "problem id");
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
      c.width = static_cast<int>(f.integer(6, "width"));
      c.height = static_cast<int>(f.integer(7, "height"));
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
      have_pose = have_outlier_flags = missing_outlier_flags = false;
      continue;
    }
    if (out.empty() || out.back().id != id)
      f.fail("'" + kind + "' record for problem " + std::to_string(id) +
             " must follow that problem's camera record");
    Problem& p = out.back().problem;
    if (kind == "pose") {
      f.expect_fields(14, "pose,PROBLEM,r00..r22,t0,t1,t2");
      for (int i = 0; i < 9; ++i) p.cam_from_obj.R(i / 3, i % 3) = f.number(2 + i, "rotation entry");
      for (int i = 0; i < 3; ++i) p.cam_from_obj.t[i] = f.number(11 + i, "translation entry");
      have_pose = true;
    } else if (kind == "level") {
      f.expect_fields(5, "level,PROBLEM,LEVEL,noise_px,outlier_ratio");
      out.back().level = static_cast<int>(f.integer(2, "level"));
      out.back().noise_px = f.number(3, "noise_px");
      out.back().outlier_ratio = f.number(4, "outlier_ratio");
    } else if (kind == "keypoint") {
      f.expect_fields(6, "keypoint,PROBLEM,K,X,Y,Z");
      const long long k = f.integer(2, "keypoint index");
      if (k != p.num_keypoints())
        f.fail("keypoint " + std::to_string(k) + " out of order (expected " +
               std::to_string(p.num_keypoints()) + ")");
      if (!clusters.empty()) f.fail("keypoint records must come before the problem's corr records");
      p.keypoints_obj.emplace_back(f.number(3, "X"), f.number(4, "Y"), f.number(5, "Z"));
    } else {
      f.expect_fields(8, "corr,PROBLEM,K,x,y,dx,dy,is_outlier");
      const long long k = f.integer(2, "cluster index");
      if (k < 0) f.fail("negative cluster index");
      if (!clusters.empty() && k < clusters.back())
        f.fail("corr records must be grouped by cluster in keypoint order");
      clusters.push_back(static_cast<int>(k));
      p.corrs.push_back({f.number(3, "x"), f.number(4, "y"), f.number(5, "dx"), f.number(6, "dy")});
      if (f.field(7).empty()) {
        missing_outlier_flags = true;
        p.is_outlier.push_back(0);
      } else {
        const long long o = f.integer(7, "is_outlier");
        if (o != 0 && o != 1) f.fail("is_outlier must be 0, 1 or empty");
        have_outlier_flags = true;
        p.is_outlier.push_back(static_cast<uint8_t>(o));
      }
    }
  }
  finish("");
  if (out.empty()) throw std::runtime_error(path + ": no problems in the file (no camera record)");
  return out;
}

void write_estimates_csv(const std::vector<ProblemRecord>& problems, const std::string& solver,
                         const std::vector<Estimate>& estimates, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  out << "problem,solver,success,inliers,ms,r00,r01,r02,r10,r11,r12,r20,r21,r22,t0,t1,t2,err3d,err2d_px,rot_"
         "deg,"
         "trans_pct,message\n";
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
      if (c == ',' || c == '\n' || c == '"') c = ';';
    out << ',' << msg << '\n';
  }
  if (!out) throw std::runtime_error(path + ": write failed");
}

}  // namespace pnpbench

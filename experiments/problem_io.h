// The problems and estimates CSV files of `pnpbench generate` and `pnpbench solve`, so that correspondences
// from a user's own network can be scored with every solver. Format (docs/reference.md, "Problem files"): one
// record per line, its kind in the first field, '#' lines are comments:
//   camera,PROBLEM,fx,fy,cx,cy,width,height,corr_type,diameter
//   pose,PROBLEM,r00,r01,r02,r10,r11,r12,r20,r21,r22,t0,t1,t2      (ground truth cam_from_obj; optional)
//   keypoint,PROBLEM,K,X,Y,Z                                          (K = 0, 1, ..., in cluster order)
//   corr,PROBLEM,K,x,y,dx,dy,is_outlier                               (is_outlier: 0, 1 or empty)
//   level,PROBLEM,LEVEL,noise_px,outlier_ratio[,preset,swept,seed]    (optional, written by generate)
// A problem's records follow its camera record; PROBLEM ids are unique, any n >= 4 and any m are allowed.
#pragma once

#include <string>
#include <vector>

#include "common/file_io.h"
#include "solvers/solver.h"
#include "synth/problem.h"

namespace pnpbench {

struct ProblemRecord {
  long long id = 0;
  Problem problem;
  int level = -1;  // -1: none given
  double noise_px = 0, outlier_ratio = 0;
  // The sweep the level came from, where the level record names it (generate writes it, so that `score`
  // can rebuild the sweep's rows): its preset and swept variable (empty: not given) and seed.
  std::string preset, swept;
  uint64_t seed = 0;
};

// Writes a problems file problem by problem (generate never holds them all), through AtomicFile: the file
// appears complete at commit() or not at all.
class ProblemsWriter {
 public:
  explicit ProblemsWriter(const std::string& path);
  void add(const ProblemRecord& record);
  void commit();

 private:
  AtomicFile file_;
  int64_t count_ = 0;  // problems added, for the end record
};

void write_problems_csv(const std::vector<ProblemRecord>& problems, const std::string& path);
// Throws std::runtime_error "PATH:LINE: what is wrong" for a malformed file (a field that is not a number,
// an integer out of its range: width and height 1 to 2^31 - 1, a cluster index beyond the problem's
// keypoints), and "PATH: problem ID: ..." for a problem that fails Problem::validate().
std::vector<ProblemRecord> read_problems_csv(const std::string& path);

// problem,solver,success,inliers,ms,r00..r22,t0..t2 and, where the problem has ground truth,
// err3d,err2d_px,rot_deg,trans_pct (empty otherwise), then message.
void write_estimates_csv(const std::vector<ProblemRecord>& problems, const std::string& solver,
                         const std::vector<Estimate>& estimates, const std::string& path);

// One row of an estimates CSV: the pose a solver gave a problem (from `pnpbench solve`, or any solver of a
// user's that writes the format).
struct EstimateRecord {
  long long problem = 0;
  std::string solver;
  Estimate estimate;  // ms NaN and inliers -1 where the file leaves them empty
  int line = 0;       // in the file, for messages
};
// Columns by name from the header: problem, solver, success, r00..r22 and t0..t2 are required; inliers, ms,
// the four errors (recomputed by whoever scores, so only checked to be numbers >= 0) and message are
// optional. A failure (success 0) leaves the pose empty; a success gives twelve finite numbers. A later line
// of column names only is a header again, for the rows after it: files concatenated (cat a.csv b.csv), each
// with its own header and columns, read as one. Throws std::runtime_error "PATH:LINE: what is wrong".
std::vector<EstimateRecord> read_estimates_csv(const std::string& path);

}  // namespace pnpbench

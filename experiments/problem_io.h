// The problems and estimates CSV files of `pnpbench generate` and `pnpbench solve`, so that correspondences
// from a user's own network can be scored with every solver. Format (README, "Problem files"): one record
// per line, its kind in the first field, '#' lines are comments:
//   camera,PROBLEM,fx,fy,cx,cy,width,height,corr_type,diameter
//   pose,PROBLEM,r00,r01,r02,r10,r11,r12,r20,r21,r22,t0,t1,t2      (ground truth cam_from_obj; optional)
//   keypoint,PROBLEM,K,X,Y,Z                                          (K = 0, 1, ..., in cluster order)
//   corr,PROBLEM,K,x,y,dx,dy,is_outlier                               (is_outlier: 0, 1 or empty)
//   level,PROBLEM,LEVEL,noise_px,outlier_ratio                        (optional, written by generate)
// A problem's records follow its camera record; PROBLEM ids are unique, any n >= 4 and any m are allowed.
#pragma once

#include <string>
#include <vector>

#include "solvers/solver.h"
#include "synth/problem.h"

namespace pnpbench {

struct ProblemRecord {
  long long id = 0;
  Problem problem;
  int level = -1;  // -1: none given
  double noise_px = 0, outlier_ratio = 0;
};

void write_problems_csv(const std::vector<ProblemRecord>& problems, const std::string& path);
// Throws std::runtime_error "PATH:LINE: what is wrong" for a malformed file, and "PATH: problem ID: ..."
// for a problem that fails Problem::validate().
std::vector<ProblemRecord> read_problems_csv(const std::string& path);

// problem,solver,success,inliers,ms,r00..r22,t0..t2 and, where the problem has ground truth,
// err3d,err2d_px,rot_deg,trans_pct (empty otherwise), then message.
void write_estimates_csv(const std::vector<ProblemRecord>& problems, const std::string& solver,
                         const std::vector<Estimate>& estimates, const std::string& path);

}  // namespace pnpbench

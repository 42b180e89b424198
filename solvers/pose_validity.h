// The pose-validity rule (docs/reference.md, "Pose validity"), one for every solver: a pose counts as a
// solution only if it is a finite rotation and translation, puts every keypoint in front of the camera and is
// not absurdly far, and the problem it solves is not degenerate. Pure functions of the problem and the pose,
// so that applying the rule never makes a number depend on threads or shards.
#pragma once

#include <string>

#include "synth/problem.h"

namespace pnpbench {

// kChecked (the default): a pose that breaks the rule is a failure. kRaw: the reference implementation's
// treatment, every finite pose a solver returns is kept (and a pose that breaks the rule is still counted).
enum class PoseValidity { kChecked, kRaw };
// "checked" or "raw"; parse throws std::invalid_argument naming the accepted values.
PoseValidity parse_pose_validity(const std::string& s);
std::string to_string(PoseValidity validity);

// The rule's tolerances (docs/reference.md, "Pose validity"); kRotationTolerance (synth/problem.h), the
// largest |R^T R - I| entry of a rotation, is the ground truth's too.
// The object's least size in the image, f * diameter / depth (f = max(fx, fy), depth that of its farthest
// keypoint): an object less than a pixel across cannot be posed from its keypoints. (1e-3 px let through
// the poses that shrink the object onto one cluster, 0.002 to 0.4 px across, err3d 1e3 to 3e5, which RANSAC
// finds at 45 to 50 % outliers; legitimate poses of the protocol are 150 px and more.)
constexpr double kMinProjectedSizePx = 1.0;
// Degeneracy, relative to the data (issue 28: points 1e-5 px from a line passed an absolute 1e-9 x the image
// and gave "successful" poses 200 to 800 units away): points coincide when their RMS spread is at most
// kCoincidentRel x max(width, height) (the image) or x the diameter (the keypoints), and lie on one line when
// their RMS distance from the best-fitting line is at most kCollinearRel x their own RMS spread. Real spreads
// are far above both (a noiseless planar target tilted by 60 degrees has a ratio above 0.4; noise adds its
// own sigma).
constexpr double kCoincidentRel = 1e-6;
constexpr double kCollinearRel = 1e-6;

// Empty when the problem can determine a pose, else why not: its image evidence (point mode: the predicted
// points (x + dx, y + dy); vector mode: the cells, or the cells with every direction along their line)
// coincides or lies on one line, or its keypoints coincide or lie on one line. Expects a problem that
// passed Problem::validate().
std::string degenerate_problem_reason(const Problem& problem);

// Empty when `pose` may be reported for `problem`, else why not: it is not finite, R is not a rotation,
// a keypoint is at or behind the camera, or the object would be smaller than kMinProjectedSizePx.
std::string invalid_pose_reason(const Problem& problem, const Pose& pose);

}  // namespace pnpbench

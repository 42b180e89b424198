// What a learned solver's network sees and emits, with no LibTorch: the architectures, the input
// normalisation of docs/protocol.md, the pose decoding, and the weight-file container (magic, version,
// metadata, payload, checksum) that lets a loader say clearly what a file holds and why it cannot be used.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "synth/problem.h"
#include "synth/scene.h"

namespace pnpbench {

// kGrouped: the network g of Hu et al. (one max-pool per cluster, features concatenated in keypoint order).
// kUngrouped: the paper's ablation (3D keypoint appended to each correspondence, one max-pool over all).
// kUngroupedWide: the ablation with a 1024-wide pooled feature, as wide as the grouped concatenation.
// kGeneric: one set of weights for any object (a two-level PointNet): each correspondence, in the camera's
// normalised coordinates (K^-1), with its cluster's 3D keypoint (centred, unit diameter) through the shared
// MLP, a max-pool per cluster, a second shared MLP on [cluster feature, keypoint], a max-pool over the
// clusters and the FC layers. Invariant to the order of the clusters, for 4 to 20 of them.
enum class NetArch { kGrouped, kUngrouped, kUngroupedWide, kGeneric };

std::string to_string(NetArch arch);
NetArch parse_net_arch(const std::string& s);  // throws std::invalid_argument naming the accepted values
std::string solver_name(NetArch arch);         // "net-grouped", ...

constexpr int kNetOutputs = 7;     // quaternion (w, x, y, z) and normalised translation
constexpr int kLocalWidth = 128;   // widths of the shared per-correspondence MLP
constexpr int kWidePooled = 1024;  // pooled width of kUngroupedWide
constexpr float kLeakySlope = 0.1f;
constexpr int kClusterWidth = 128;  // kGeneric: hidden width of the MLP on [cluster feature, keypoint]
constexpr int kGlobalPooled = 256;  // kGeneric: its output width, max-pooled over the clusters
constexpr int kGenericMinClusters = 4, kGenericMaxClusters = 20;
// The normalisation the inputs are encoded with; stored in weight files and checked on load.
extern const char* const kNormalisation;
extern const char* const kGenericNormalisation;
const char* net_normalisation(NetArch arch);  // kGenericNormalisation for kGeneric, else kNormalisation

int net_input_dim(NetArch arch);  // 4, or 7 with the 3D keypoint
// Width of the last local layer (the pooled feature per cluster, or in total for ungrouped nets).
int net_pooled_dim(NetArch arch);

// The translation box of the protocol: t = (o + 0.5) * (t_max - t_min) + t_min.
Eigen::Vector3d translation_min();
Eigen::Vector3d translation_max();
// The box of `arch`'s translation output: the protocol's, or for kGeneric the box of the normalised
// translation (the keypoints' centre in the camera frame over their diameter).
Eigen::Vector3d translation_min(NetArch arch);
Eigen::Vector3d translation_max(NetArch arch);

// The frame kGeneric sees a keypoint set in: x_net = (x - centre) / scale, centre the midpoint of the
// keypoints' bounding box and scale their diameter (largest pairwise distance). Both are computed without
// a sum over the keypoints, so that they do not depend on the keypoints' order by a bit.
struct KeypointFrame {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double scale = 1.0;
};
KeypointFrame keypoint_frame(const std::vector<Eigen::Vector3d>& keypoints);

// Rotation of the unit quaternion (w, x, y, z) / |q|.
Eigen::Matrix3d rotation_from_quaternion(double w, double x, double y, double z);
// Pose of a raw network output of kNetOutputs values.
Pose decode_pose(const float* out);
// The same for a network of `arch` on `problem`: kGeneric's output is in the frame of the problem's
// keypoints, t = scale * t_net - R centre.
Pose decode_pose(NetArch arch, const float* out, const Problem& problem);

// What a network was trained for; a problem that does not fit it is refused with a message. The scene is
// the one its training config gave (the weight file's `scene` entry; a file of before scenes names a
// preset). A problem fits when its correspondence type is the network's, its scene (Problem::scene) is the
// network's scene by name, or it names none, and its camera and keypoints are the scene's. (The network's
// input normalisation and output translation box are the protocol's, kNormalisation, whatever the scene.)
// A kGeneric network fits any scene and camera: a problem fits when its type is the network's, it has 4 to
// 20 clusters and its keypoints' scale (KeypointFrame) lies in the range the network was trained on.
// A candidate carries evidence when its numbers lie where a network can have been trained: its cell (x, y)
// within the image widened by one image size on each side (x in [-width, 2 width], y in [-height, 2 height];
// every generated cell lies in the image), and in point mode the point it predicts, (x + dx, y + dy), within
// kMaxEvidenceRay focal lengths of the principal point in x and in y (a ray 84 degrees off the axis; the
// protocol's poses, the reference law's outliers and the generic family's cameras stay within 3); in vector
// mode a direction (dx, dy) of length at most kMaxEvidenceDirection (a unit direction, or (0, 0) for a cell
// on its keypoint). A learned solver reads only the candidates that carry evidence and refuses a problem with
// a cluster of none (NetContract::check); in vector mode also a cluster whose candidates' directions are all
// (0, 0) or all parallel (no two with the sine of their angle above kMinDirectionSine): its lines meet
// nowhere, so it is no evidence of a point.
constexpr double kMaxEvidenceRay = 10, kMaxEvidenceDirection = 1.5, kMinDirectionSine = 1e-6;
bool carries_evidence(const Correspondence& c, const Camera& camera, CorrType type);
// Whether every candidate of `problem` carries evidence; else the problem without those that do not (its
// cluster offsets, outlier flags and flat order kept consistent).
bool all_carry_evidence(const Problem& problem);
Problem evidence_only(const Problem& problem);

struct NetContract {
  NetArch arch = NetArch::kGrouped;
  CorrType corr_type = CorrType::kPoint;
  Scene scene = named_scene("paper");
  // kGeneric: the keypoint scales of its training (the weight file's keypoint_scale_min and _max).
  double keypoint_scale_min = 0, keypoint_scale_max = 0;
  // Empty when `problem` can be fed to the network, else why not (naming both scenes where they differ, or
  // the first cluster with no candidate that carries evidence).
  std::string check(const Problem& problem) const;
};
// The contract of a network of `arch` trained on `scene`: for kGeneric, the scene's keypoint scale is the
// training range.
NetContract make_contract(NetArch arch, CorrType type, const Scene& scene);

// The weight-file entries of a network's scene: `scene` (Scene::to_toml()), and `preset` for a named scene
// left as it is (what files of before scenes hold, and all that they hold). scene_of_entries reads them
// back; throws std::runtime_error naming the bad entry.
void put_scene_entries(const Scene& scene, std::map<std::string, std::string>* meta);
Scene scene_of_entries(const std::map<std::string, std::string>& meta);

// Writes the network input of `problem` as [n][m_pad][net_input_dim] floats into `dst`. Clusters with
// fewer than m_pad candidates are padded by repeating their own candidates, which no max-pool can see.
// Requires contract.check(problem) to be empty and every cluster to hold 1..m_pad candidates.
// kGeneric: per candidate its cluster's keypoint in the KeypointFrame, then (x - cx) / fx, (y - cy) / fy and
// the offset through K^-1 (vector: the unit direction * 0.5); throws std::invalid_argument for fewer than 4
// or more than 20 clusters.
void encode_problem(const Problem& problem, NetArch arch, int m_pad, float* dst);
// Keypoints in the camera frame under the ground truth, [n][3] floats (the regression target).
void encode_target(const Problem& problem, float* dst);
// kGeneric's target and keypoints, [n][3] floats each: the camera-frame keypoints over the scale, and the
// object keypoints in the KeypointFrame (its loss is the reconstruction loss over the scale).
void encode_generic_target(const Problem& problem, float* dst);
void encode_generic_keypoints(const Problem& problem, float* dst);

// The weight-file container. Layout (little endian): 8-byte magic, uint32 version, uint32 entry count,
// per entry (uint32 key length, key, uint64 value length, value), uint64 payload length, payload,
// uint64 FNV-1a checksum of everything before it.
struct NetFile {
  std::string kind;  // "weights" or "checkpoint"
  std::map<std::string, std::string> meta;
  std::string payload;                            // LibTorch archive bytes
  std::string get(const std::string& key) const;  // throws naming the missing key
};
constexpr uint32_t kNetFileVersion = 1;
// The longest network file read_net_file reads: pnpbench's networks and checkpoints take a few megabytes.
constexpr size_t kMaxNetFileBytes = size_t{256} << 20;
void write_net_file(const NetFile& file, const std::string& path);
// Throws std::runtime_error "PATH: ..." for a missing, foreign, truncated, corrupt or newer file, and for a
// file longer than kMaxNetFileBytes; the magic is checked before the rest of the file is read.
NetFile read_net_file(const std::string& path);

}  // namespace pnpbench

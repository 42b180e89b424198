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
enum class NetArch { kGrouped, kUngrouped, kUngroupedWide };

std::string to_string(NetArch arch);
NetArch parse_net_arch(const std::string& s);  // throws std::invalid_argument naming the accepted values
std::string solver_name(NetArch arch);         // "net-grouped", ...

constexpr int kNetOutputs = 7;     // quaternion (w, x, y, z) and normalised translation
constexpr int kLocalWidth = 128;   // widths of the shared per-correspondence MLP
constexpr int kWidePooled = 1024;  // pooled width of kUngroupedWide
constexpr float kLeakySlope = 0.1f;
// The normalisation the inputs are encoded with; stored in weight files and checked on load.
extern const char* const kNormalisation;

int net_input_dim(NetArch arch);  // 4, or 7 with the 3D keypoint
// Width of the last local layer (the pooled feature per cluster, or in total for ungrouped nets).
int net_pooled_dim(NetArch arch);

// The translation box of the protocol: t = (o + 0.5) * (t_max - t_min) + t_min.
Eigen::Vector3d translation_min();
Eigen::Vector3d translation_max();

// Rotation of the unit quaternion (w, x, y, z) / |q|.
Eigen::Matrix3d rotation_from_quaternion(double w, double x, double y, double z);
// Pose of a raw network output of kNetOutputs values.
Pose decode_pose(const float* out);

// What a network was trained for; a problem that does not fit it is refused with a message. The scene is
// the one its training config gave (the weight file's `scene` entry; a file of before scenes names a
// preset). A problem fits when its correspondence type is the network's, its scene (Problem::scene) is the
// network's scene by name, or it names none, and its camera and keypoints are the scene's. (The network's
// input normalisation and output translation box are the protocol's, kNormalisation, whatever the scene.)
struct NetContract {
  NetArch arch = NetArch::kGrouped;
  CorrType corr_type = CorrType::kPoint;
  Scene scene = named_scene("paper");
  // Empty when `problem` can be fed to the network, else why not (naming both scenes where they differ).
  std::string check(const Problem& problem) const;
};

// The weight-file entries of a network's scene: `scene` (Scene::to_toml()), and `preset` for a named scene
// left as it is (what files of before scenes hold, and all that they hold). scene_of_entries reads them
// back; throws std::runtime_error naming the bad entry.
void put_scene_entries(const Scene& scene, std::map<std::string, std::string>* meta);
Scene scene_of_entries(const std::map<std::string, std::string>& meta);

// Writes the network input of `problem` as [n][m_pad][net_input_dim] floats into `dst`. Clusters with
// fewer than m_pad candidates are padded by repeating their own candidates, which no max-pool can see.
// Requires contract.check(problem) to be empty and every cluster to hold 1..m_pad candidates.
void encode_problem(const Problem& problem, NetArch arch, int m_pad, float* dst);
// Keypoints in the camera frame under the ground truth, [n][3] floats (the regression target).
void encode_target(const Problem& problem, float* dst);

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
void write_net_file(const NetFile& file, const std::string& path);
// Throws std::runtime_error "PATH: ..." for a missing, foreign, truncated, corrupt or newer file.
NetFile read_net_file(const std::string& path);

}  // namespace pnpbench

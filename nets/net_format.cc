#include "nets/net_format.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "common/file_io.h"
#include "common/toml_config.h"
#include "synth/generator.h"
#include "synth/scene_toml.h"

namespace pnpbench {
namespace {

// A camera value as a person reads it: the shortest form that reads back (800, 320.5, 1e-20).
std::string format_double(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  for (int digits = 1; digits <= 17; ++digits) {
    char shorter[32];
    std::snprintf(shorter, sizeof shorter, "%.*g", digits, v);
    // 800, not 8e+02: an exponent only where the number needs one.
    if (std::strtod(shorter, nullptr) == v &&
        (std::strchr(shorter, 'e') == nullptr || std::abs(v) >= 1e15 || std::abs(v) < 1e-4))
      return shorter;
  }
  return buf;
}

}  // namespace

const char* const kNormalisation =
    "protocol-v1: x'=(x-320)/640 y'=(y-240)/480 dx'=dx/640 dy'=dy/480; vector: unit direction * 0.5; "
    "ungrouped: keypoint XYZ first";

const char* const kGenericNormalisation =
    "generic-v1: keypoint (X-c)/s first (c the keypoints' bounding-box centre, s their diameter); "
    "x'=(x-cx)/fx y'=(y-cy)/fy dx'=dx/fx dy'=dy/fy; vector: unit direction * 0.5; t=(o+0.5)*span+lo over s";

const char* net_normalisation(NetArch arch) {
  return arch == NetArch::kGeneric ? kGenericNormalisation : kNormalisation;
}

std::string to_string(NetArch arch) {
  switch (arch) {
    case NetArch::kGrouped:
      return "grouped";
    case NetArch::kUngrouped:
      return "ungrouped";
    case NetArch::kUngroupedWide:
      return "ungrouped-wide";
    case NetArch::kGeneric:
      return "generic";
  }
  return "?";
}

NetArch parse_net_arch(const std::string& s) {
  if (s == "grouped") return NetArch::kGrouped;
  if (s == "ungrouped") return NetArch::kUngrouped;
  if (s == "ungrouped-wide") return NetArch::kUngroupedWide;
  if (s == "generic") return NetArch::kGeneric;
  throw std::invalid_argument("unknown network architecture '" + s +
                              "' (known: grouped, ungrouped, ungrouped-wide, generic)");
}

std::string solver_name(NetArch arch) { return "net-" + to_string(arch); }

int net_input_dim(NetArch arch) { return arch == NetArch::kGrouped ? 4 : 7; }

int net_pooled_dim(NetArch arch) { return arch == NetArch::kUngroupedWide ? kWidePooled : kLocalWidth; }

Eigen::Vector3d translation_min() { return {-2.0, -2.0, 4.0}; }
Eigen::Vector3d translation_max() { return {2.0, 2.0, 8.0}; }

// kGeneric's normalised translation is the keypoints' centre over their diameter: the paper scene's lies in
// [-0.58, 0.58]^2 x [1.15, 2.31]; the box is wider, for other objects and cameras.
Eigen::Vector3d translation_min(NetArch arch) {
  return arch == NetArch::kGeneric ? Eigen::Vector3d(-1.0, -1.0, 0.5) : translation_min();
}
Eigen::Vector3d translation_max(NetArch arch) {
  return arch == NetArch::kGeneric ? Eigen::Vector3d(1.0, 1.0, 4.5) : translation_max();
}

KeypointFrame keypoint_frame(const std::vector<Eigen::Vector3d>& keypoints) {
  KeypointFrame f;
  if (keypoints.empty()) return f;
  Eigen::Vector3d lo = keypoints.front(), hi = keypoints.front();
  for (const Eigen::Vector3d& k : keypoints) {
    lo = lo.cwiseMin(k);
    hi = hi.cwiseMax(k);
  }
  f.centre = 0.5 * (lo + hi);
  // |a - b| and |b - a| are the same bits (the same squares summed in the same order): a maximum over
  // the pairs, whatever their order.
  f.scale = max_pairwise_distance(keypoints);
  return f;
}

Eigen::Matrix3d rotation_from_quaternion(double w, double x, double y, double z) {
  Eigen::Quaterniond q(w, x, y, z);
  const double norm = q.norm();
  if (!(norm > 1e-12)) return Eigen::Matrix3d::Identity();
  q.coeffs() /= norm;
  return q.toRotationMatrix();
}

namespace {

// The translation of a raw output in `arch`'s box.
Eigen::Vector3d decode_translation(NetArch arch, const float* out) {
  const Eigen::Vector3d lo = translation_min(arch), hi = translation_max(arch);
  Eigen::Vector3d t;
  for (int i = 0; i < 3; ++i) t[i] = (static_cast<double>(out[4 + i]) + 0.5) * (hi[i] - lo[i]) + lo[i];
  return t;
}

}  // namespace

Pose decode_pose(const float* out) {
  Pose pose;
  pose.R = rotation_from_quaternion(out[0], out[1], out[2], out[3]);
  pose.t = decode_translation(NetArch::kGrouped, out);
  return pose;
}

Pose decode_pose(NetArch arch, const float* out, const Problem& problem) {
  if (arch != NetArch::kGeneric) return decode_pose(out);
  Pose pose = decode_pose(out);
  const KeypointFrame f = keypoint_frame(problem.keypoints_obj);
  pose.t = f.scale * decode_translation(arch, out) - pose.R * f.centre;
  return pose;
}

namespace {

std::string generic_defect(const Problem& problem, double scale_min, double scale_max) {
  const int n = problem.num_keypoints();
  if (n < kGenericMinClusters || n > kGenericMaxClusters)
    return "net-generic serves problems of " + std::to_string(kGenericMinClusters) + " to " +
           std::to_string(kGenericMaxClusters) + " keypoint clusters, the problem has " + std::to_string(n);
  const double scale = keypoint_frame(problem.keypoints_obj).scale;
  if (!(scale > 0) || !std::isfinite(scale)) return "the problem's keypoints all coincide (scale 0)";
  if (!(scale >= scale_min && scale <= scale_max))
    return "net-generic was trained on keypoint sets of scale (diameter) " + format_double(scale_min) +
           " to " + format_double(scale_max) + ", the problem's keypoints have scale " + format_double(scale);
  return "";
}

}  // namespace

bool carries_evidence(const Correspondence& c, const Camera& camera, CorrType type) {
  const double w = camera.width, h = camera.height;
  if (!(c.x >= -w && c.x <= 2 * w && c.y >= -h && c.y <= 2 * h)) return false;
  if (type == CorrType::kVector) return std::hypot(c.dx, c.dy) <= kMaxEvidenceDirection;
  return std::abs(c.x + c.dx - camera.cx) <= kMaxEvidenceRay * camera.fx &&
         std::abs(c.y + c.dy - camera.cy) <= kMaxEvidenceRay * camera.fy;
}

bool all_carry_evidence(const Problem& problem) {
  for (const Correspondence& c : problem.corrs)
    if (!carries_evidence(c, problem.camera, problem.corr_type)) return false;
  return true;
}

Problem evidence_only(const Problem& problem) {
  Problem out = problem;
  out.corrs.clear();
  out.is_outlier.clear();
  out.flat_order.clear();
  std::vector<int> new_index(problem.corrs.size(), -1);
  for (int k = 0; k < problem.num_keypoints(); ++k) {
    out.cluster_begin[k] = static_cast<int>(out.corrs.size());
    for (int i = problem.cluster_begin[k]; i < problem.cluster_begin[k + 1]; ++i) {
      if (!carries_evidence(problem.corrs[i], problem.camera, problem.corr_type)) continue;
      new_index[i] = static_cast<int>(out.corrs.size());
      out.corrs.push_back(problem.corrs[i]);
      if (!problem.is_outlier.empty()) out.is_outlier.push_back(problem.is_outlier[i]);
    }
  }
  out.cluster_begin.back() = static_cast<int>(out.corrs.size());
  for (const int i : problem.flat_order)
    if (new_index[i] >= 0) out.flat_order.push_back(new_index[i]);
  return out;
}

namespace {

// Empty, or what is wrong with the problem's clusters as such: offsets that do not match its keypoints, or an
// empty cluster (the first).
std::string cluster_defect(const Problem& problem) {
  if (static_cast<int>(problem.cluster_begin.size()) != problem.num_keypoints() + 1)
    return "the problem's cluster offsets do not match its keypoints";
  for (int k = 0; k < problem.num_keypoints(); ++k)
    if (problem.cluster_size(k) < 1) return "cluster " + std::to_string(k) + " is empty";
  return "";
}

// Empty when two of the evidence-carrying candidates of vector cluster `k` have directions that cross (the
// sine of their angle above kMinDirectionSine), else why the cluster places its keypoint nowhere: its point
// is where the candidates' lines meet, and lines of no direction, or of one, meet nowhere.
std::string direction_defect(const Problem& problem, int k) {
  const Correspondence* first = nullptr;
  for (int i = problem.cluster_begin[k]; i < problem.cluster_begin[k + 1]; ++i) {
    const Correspondence& c = problem.corrs[i];
    if (!carries_evidence(c, problem.camera, problem.corr_type)) continue;
    const double length = std::hypot(c.dx, c.dy);
    if (!(length > 0)) continue;
    if (first == nullptr) {
      first = &c;
      continue;
    }
    const double sine =
        std::abs(first->dx * c.dy - first->dy * c.dx) / (std::hypot(first->dx, first->dy) * length);
    if (sine > kMinDirectionSine) return "";
  }
  return first == nullptr
             ? "every direction of its candidates is (0, 0)"
             : "the directions of its candidates are all parallel, and parallel lines do not meet";
}

// Empty, or the first cluster none of whose candidates carries evidence, or (vector correspondences) whose
// directions cross nowhere.
std::string evidence_defect(const Problem& problem) {
  for (int k = 0; k < problem.num_keypoints(); ++k) {
    bool any = false;
    for (int i = problem.cluster_begin[k]; i < problem.cluster_begin[k + 1] && !any; ++i)
      any = carries_evidence(problem.corrs[i], problem.camera, problem.corr_type);
    if (!any)
      return "cluster " + std::to_string(k) + " carries no evidence: none of its " +
             std::to_string(problem.cluster_size(k)) +
             " candidates has its cell within the image widened by its size and " +
             (problem.corr_type == CorrType::kPoint
                  ? "its predicted point within " + format_double(kMaxEvidenceRay) +
                        " focal lengths of the principal point"
                  : "a direction of length <= " + format_double(kMaxEvidenceDirection));
    if (problem.corr_type == CorrType::kVector) {
      const std::string why = direction_defect(problem, k);
      if (!why.empty()) return "cluster " + std::to_string(k) + " carries no evidence of a point: " + why;
    }
  }
  return "";
}

}  // namespace

NetContract make_contract(NetArch arch, CorrType type, const Scene& scene) {
  NetContract c{arch, type, scene};
  if (arch == NetArch::kGeneric)
    c.keypoint_scale_min = c.keypoint_scale_max = keypoint_frame(scene.keypoints).scale;
  return c;
}

std::string NetContract::check(const Problem& problem) const {
  if (problem.corr_type != corr_type)
    return "the network was trained on " + to_string(corr_type) + " correspondences, the problem has " +
           to_string(problem.corr_type);
  if (arch == NetArch::kGeneric) {
    std::string defect = cluster_defect(problem);
    if (defect.empty()) defect = generic_defect(problem, keypoint_scale_min, keypoint_scale_max);
    return defect.empty() ? evidence_defect(problem) : defect;
  }
  const std::string trained = "the network was trained on scene '" + scene.name + "'";
  if (!problem.scene.empty() && problem.scene != scene.name)
    return trained + ", the problem is of scene '" + problem.scene + "'";
  const std::string of = problem.scene.empty() ? "the problem (of no named scene)"
                                               : "the problem of scene '" + problem.scene + "'";
  const Camera& c = scene.camera;
  const Camera& p = problem.camera;
  if (p.fx != c.fx || p.fy != c.fy || p.cx != c.cx || p.cy != c.cy || p.width != c.width ||
      p.height != c.height)
    return trained + " and its camera (" + std::to_string(c.width) + " x " + std::to_string(c.height) +
           ", fx " + format_double(c.fx) + ", fy " + format_double(c.fy) + ", cx " + format_double(c.cx) +
           ", cy " + format_double(c.cy) + "); " + of + " has another camera";
  const std::vector<Eigen::Vector3d>& kps = scene.keypoints;
  if (problem.num_keypoints() != static_cast<int>(kps.size()))
    return trained + ": the network needs " + std::to_string(kps.size()) + " keypoint clusters, " + of +
           " has " + std::to_string(problem.num_keypoints());
  for (size_t k = 0; k < kps.size(); ++k)
    if ((problem.keypoints_obj[k] - kps[k]).norm() > 1e-9)
      return trained + ": the keypoints of " + of + " are not those of scene '" + scene.name + "'";
  const std::string defect = cluster_defect(problem);
  return defect.empty() ? evidence_defect(problem) : defect;
}

void put_scene_entries(const Scene& scene, std::map<std::string, std::string>* meta) {
  (*meta)["scene"] = scene.to_toml();
  if (scene.canonical() == scene.name) {
    (*meta)["preset"] = scene.name;
  } else {
    meta->erase("preset");
  }
}

Scene scene_of_entries(const std::map<std::string, std::string>& meta) {
  const auto scene = meta.find("scene");
  if (scene != meta.end()) {
    const toml::table root = toml_config::parse(scene->second, "the 'scene' entry");
    const toml::table* table = root["scene"].as_table();
    if (!table) throw std::runtime_error("the 'scene' entry holds no [scene] table");
    return read_scene_table(*table, "the 'scene' entry");
  }
  const auto preset = meta.find("preset");
  if (preset == meta.end()) throw std::runtime_error("network file has no 'scene' nor 'preset' entry");
  try {
    return named_scene(preset->second);  // a file of before scenes: paper or reference
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error("the 'preset' entry: " + std::string(e.what()));
  }
}

void encode_problem(const Problem& problem, NetArch arch, int m_pad, float* dst) {
  const int dim = net_input_dim(arch);
  const bool vector = problem.corr_type == CorrType::kVector;
  const bool generic = arch == NetArch::kGeneric;
  if (generic) {
    const std::string defect = generic_defect(problem, 0, std::numeric_limits<double>::infinity());
    if (!defect.empty()) throw std::invalid_argument(defect);
  }
  // The protocol's fixed scaling (640 x 480), or kGeneric's K^-1.
  const Camera& cam = problem.camera;
  const double cx = generic ? cam.cx : 320.0, cy = generic ? cam.cy : 240.0;
  const double sx = generic ? cam.fx : 640.0, sy = generic ? cam.fy : 480.0;
  const KeypointFrame frame = generic ? keypoint_frame(problem.keypoints_obj) : KeypointFrame{};
  for (int k = 0; k < problem.num_keypoints(); ++k) {
    const int m = problem.cluster_size(k);
    const Eigen::Vector3d X = (problem.keypoints_obj[k] - frame.centre) / frame.scale;
    for (int j = 0; j < m_pad; ++j) {
      const Correspondence& c = problem.corr(k, j % m);
      float* o = dst + (static_cast<size_t>(k) * m_pad + j) * dim;
      if (dim == 7) {
        *o++ = static_cast<float>(X.x());
        *o++ = static_cast<float>(X.y());
        *o++ = static_cast<float>(X.z());
      }
      o[0] = static_cast<float>((c.x - cx) / sx);
      o[1] = static_cast<float>((c.y - cy) / sy);
      if (vector) {
        const double norm = std::hypot(c.dx, c.dy);
        const double s = norm > 0 ? 0.5 / norm : 0.0;
        o[2] = static_cast<float>(c.dx * s);
        o[3] = static_cast<float>(c.dy * s);
      } else {
        o[2] = static_cast<float>(c.dx / sx);
        o[3] = static_cast<float>(c.dy / sy);
      }
    }
  }
}

void encode_target(const Problem& problem, float* dst) {
  for (int k = 0; k < problem.num_keypoints(); ++k) {
    const Eigen::Vector3d x = problem.cam_from_obj.apply(problem.keypoints_obj[k]);
    for (int i = 0; i < 3; ++i) dst[3 * k + i] = static_cast<float>(x[i]);
  }
}

void encode_generic_target(const Problem& problem, float* dst) {
  const double scale = keypoint_frame(problem.keypoints_obj).scale;
  for (int k = 0; k < problem.num_keypoints(); ++k) {
    const Eigen::Vector3d x = problem.cam_from_obj.apply(problem.keypoints_obj[k]) / scale;
    for (int i = 0; i < 3; ++i) dst[3 * k + i] = static_cast<float>(x[i]);
  }
}

void encode_generic_keypoints(const Problem& problem, float* dst) {
  const KeypointFrame f = keypoint_frame(problem.keypoints_obj);
  for (int k = 0; k < problem.num_keypoints(); ++k) {
    const Eigen::Vector3d x = (problem.keypoints_obj[k] - f.centre) / f.scale;
    for (int i = 0; i < 3; ++i) dst[3 * k + i] = static_cast<float>(x[i]);
  }
}

// ---------------------------------------------------------------------------------------------------------
// Container.

namespace {

constexpr char kMagic[8] = {'P', 'N', 'P', 'B', 'N', 'E', 'T', '\x1a'};

uint64_t fnv1a(const std::string& bytes) {
  uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return h;
}

template <typename T>
void put(std::string* out, T v) {
  char buf[sizeof(T)];
  for (size_t i = 0; i < sizeof(T); ++i)
    buf[i] = static_cast<char>((static_cast<uint64_t>(v) >> (8 * i)) & 0xff);
  out->append(buf, sizeof(T));
}

void put_string32(std::string* out, const std::string& s) {
  put<uint32_t>(out, static_cast<uint32_t>(s.size()));
  *out += s;
}

void put_string64(std::string* out, const std::string& s) {
  put<uint64_t>(out, s.size());
  *out += s;
}

class Reader {
 public:
  Reader(const std::string& bytes, const std::string& path) : bytes_(bytes), path_(path) {}
  template <typename T>
  T get(const char* what) {
    need(sizeof(T), what);
    uint64_t v = 0;
    for (size_t i = 0; i < sizeof(T); ++i)
      v |= static_cast<uint64_t>(static_cast<unsigned char>(bytes_[pos_ + i])) << (8 * i);
    pos_ += sizeof(T);
    return static_cast<T>(v);
  }
  std::string bytes(uint64_t n, const char* what) {
    need(n, what);
    std::string s = bytes_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  size_t pos() const { return pos_; }

 private:
  void need(uint64_t n, const char* what) const {
    if (n > bytes_.size() - pos_)
      throw std::runtime_error(path_ + ": truncated pnpbench network file (ends inside the " + what + "; " +
                               std::to_string(bytes_.size()) + " bytes)");
  }
  const std::string& bytes_;
  const std::string& path_;
  size_t pos_ = 0;
};

}  // namespace

std::string NetFile::get(const std::string& key) const {
  auto it = meta.find(key);
  if (it == meta.end()) throw std::runtime_error("network file has no '" + key + "' entry");
  return it->second;
}

void write_net_file(const NetFile& file, const std::string& path) {
  std::string out(kMagic, sizeof(kMagic));
  put<uint32_t>(&out, kNetFileVersion);
  std::map<std::string, std::string> meta = file.meta;
  meta["kind"] = file.kind;
  put<uint32_t>(&out, static_cast<uint32_t>(meta.size()));
  for (const auto& kv : meta) {
    put_string32(&out, kv.first);
    put_string64(&out, kv.second);
  }
  put_string64(&out, file.payload);
  put<uint64_t>(&out, fnv1a(out));
  // Through a temporary renamed into place, so that an interrupted or failed write never leaves a half
  // file under `path` nor destroys the previous one.
  write_file_atomically(path, out);
}

NetFile read_net_file(const std::string& path) {
  if (path.empty()) throw std::runtime_error("network file: the path is empty (weights = FILE names one)");
  // The magic and the size first: a file of another kind (2 GB of zeros, say) is refused before it is read.
  const std::string head = read_file_head(path, "network file", sizeof(kMagic));
  if (head.size() < sizeof(kMagic) || std::memcmp(head.data(), kMagic, sizeof(kMagic)) != 0)
    throw std::runtime_error(path +
                             ": not a pnpbench network file (bad magic; expected a file written by "
                             "`pnpbench train`)");
  const std::string bytes = read_file_text(path, "network file", kMaxNetFileBytes);
  if (bytes.size() < sizeof(kMagic) || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0)
    throw std::runtime_error(path + ": the network file changed while it was read");
  Reader r(bytes, path);
  r.bytes(sizeof(kMagic), "magic");
  const uint32_t version = r.get<uint32_t>("version");
  if (version != kNetFileVersion)
    throw std::runtime_error(path + ": network file version " + std::to_string(version) +
                             ", this build reads " + std::to_string(kNetFileVersion));
  NetFile file;
  const uint32_t count = r.get<uint32_t>("entry count");
  for (uint32_t i = 0; i < count; ++i) {
    const std::string key = r.bytes(r.get<uint32_t>("metadata"), "metadata");
    file.meta[key] = r.bytes(r.get<uint64_t>("metadata"), "metadata");
  }
  file.payload = r.bytes(r.get<uint64_t>("payload"), "payload");
  const size_t checked = r.pos();
  const uint64_t sum = r.get<uint64_t>("checksum");
  if (sum != fnv1a(bytes.substr(0, checked)))
    throw std::runtime_error(path + ": corrupt network file (checksum mismatch)");
  if (r.pos() != bytes.size())
    throw std::runtime_error(path + ": trailing bytes after the network file's checksum");
  auto it = file.meta.find("kind");
  if (it == file.meta.end()) throw std::runtime_error(path + ": network file has no 'kind' entry");
  file.kind = it->second;
  file.meta.erase(it);
  return file;
}

}  // namespace pnpbench

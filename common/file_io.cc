#include "common/file_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <climits>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "common/parse.h"

namespace pnpbench {
namespace {

namespace fs = std::filesystem;

std::atomic<unsigned> temp_counter{0};

// The temporaries being written, for the signal handler to remove (install_temporary_cleanup): fixed slots,
// claimed and released with atomics, so that the handler only reads memory and calls unlink(2), which is
// async-signal-safe. A writer that finds no free slot still writes; only its temporary would be left.
constexpr int kTempSlots = 64;
struct TempSlot {
  std::atomic<bool> used{false};
  std::atomic<bool> ready{false};
  char path[PATH_MAX] = {};
};
TempSlot temp_slots[kTempSlots];

int register_temporary(const std::string& path) {
  if (path.size() >= PATH_MAX) return -1;
  for (int i = 0; i < kTempSlots; ++i) {
    bool expected = false;
    if (!temp_slots[i].used.compare_exchange_strong(expected, true)) continue;
    std::memcpy(temp_slots[i].path, path.c_str(), path.size() + 1);
    temp_slots[i].ready.store(true);
    return i;
  }
  return -1;
}

void release_temporary(int slot) {
  if (slot < 0) return;
  temp_slots[slot].ready.store(false);
  temp_slots[slot].used.store(false);
}

extern "C" void remove_temporaries_and_reraise(int sig) {
  for (TempSlot& slot : temp_slots)
    if (slot.ready.load()) unlink(slot.path);
  signal(sig, SIG_DFL);
  raise(sig);
}

// A descriptor of this process named as a file (/dev/stdout, /dev/fd/1, /proc/self/fd/1): where a shell
// redirected it to a regular file, that file belongs to the descriptor, and renaming over it would cut the
// two apart.
bool names_a_descriptor(const std::string& path) {
  std::error_code ec;
  const fs::path p = fs::absolute(path, ec);
  if (ec) return false;
  const std::string parent = fs::weakly_canonical(p.parent_path(), ec).string();
  if (!ec && parent.rfind("/proc/", 0) == 0) return true;
  if (!fs::is_symlink(p, ec)) return false;
  const std::string target = fs::read_symlink(p, ec).string();
  return !ec && target.rfind("/proc/", 0) == 0;
}

// The descriptor of this process that `path` names (/dev/stdout, /dev/stderr, /dev/fd/N, /proc/self/fd/N),
// or -1. Written through a duplicate of it, the output shares the descriptor's offset: `> file 2>&1` then
// keeps both streams, where a fresh open would write over one with the other.
int descriptor_of(const std::string& path) {
  if (path == "/dev/stdout") return 1;
  if (path == "/dev/stderr") return 2;
  const std::string prefixes[] = {"/dev/fd/", "/proc/self/fd/", "/proc/" + std::to_string(getpid()) + "/fd/"};
  for (const std::string& prefix : prefixes) {
    if (path.rfind(prefix, 0) != 0) continue;
    try {
      return static_cast<int>(parse_integer(path.substr(prefix.size()), "descriptor", 0, INT_MAX));
    } catch (const std::invalid_argument&) {
      return -1;
    }
  }
  return -1;
}

}  // namespace

AtomicFile::AtomicFile(const std::string& path) : path_(path), target_(path) {
  if (path.empty()) throw std::runtime_error("output file: the path is empty");
  if (const int fd = descriptor_of(path); fd >= 0) {
    fd_ = fcntl(fd, F_DUPFD_CLOEXEC, 0);
    if (fd_ < 0) fail("cannot write to descriptor " + std::to_string(fd), errno);
    return;
  }
  struct stat st;
  const bool is_link = lstat(path.c_str(), &st) == 0 && S_ISLNK(st.st_mode);
  if (is_link) {
    // The link is kept; the file it names is the one replaced (a dangling link is replaced itself).
    if (char* real = realpath(path.c_str(), nullptr)) {
      target_ = real;
      std::free(real);
    }
  }
  const bool exists = stat(target_.c_str(), &st) == 0;
  if ((exists && !S_ISREG(st.st_mode)) || names_a_descriptor(path)) {
    fd_ = open(target_.c_str(), O_WRONLY | O_CLOEXEC | (exists && S_ISREG(st.st_mode) ? O_TRUNC : 0));
    if (fd_ < 0) fail("cannot open for writing", errno);
    return;
  }
  // The temporary is TARGET.tmp.PID.N beside the target, or .pnpbench.tmp.PID.N in its folder where the
  // target's name is too long for the suffix: a name the file system takes is written whatever its length.
  bool short_name = false;
  const fs::path dir = fs::path(target_).parent_path();
  for (int attempt = 0; fd_ < 0; ++attempt) {
    const std::string suffix = ".tmp." + std::to_string(getpid()) + "." + std::to_string(temp_counter++);
    tmp_ = short_name ? (dir / (".pnpbench" + suffix)).string() : target_ + suffix;
    fd_ = open(tmp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd_ < 0 && errno == ENAMETOOLONG && !short_name) {
      short_name = true;
      continue;
    }
    if (fd_ < 0 && (errno != EEXIST || attempt == 100)) {
      const int error = errno;
      tmp_.clear();
      fail("cannot create a temporary file beside it", error);
    }
  }
  slot_ = register_temporary(tmp_);
  // A file replaced keeps its permissions; a new one gets 0666 less the umask, as open() gave the temporary.
  if (exists && fchmod(fd_, st.st_mode & 07777) != 0) fail("cannot set the permissions", errno);
}

AtomicFile::~AtomicFile() {
  if (committed_) return;
  if (fd_ >= 0) close(fd_);
  if (!tmp_.empty()) unlink(tmp_.c_str());
  release_temporary(slot_);
}

void AtomicFile::fail(const std::string& what, int error) {
  if (fd_ >= 0) close(fd_);
  fd_ = -1;
  if (!tmp_.empty()) unlink(tmp_.c_str());
  tmp_.clear();
  release_temporary(slot_);
  slot_ = -1;
  committed_ = true;  // nothing left for the destructor
  throw std::runtime_error(path_ + ": " + what + ": " + std::strerror(error));
}

void AtomicFile::write(const std::string& bytes) {
  if (committed_) throw std::logic_error(path_ + ": AtomicFile::write after commit");
  const char* p = bytes.data();
  size_t left = bytes.size();
  while (left > 0) {
    const ssize_t n = ::write(fd_, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("write failed", errno);
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
}

void AtomicFile::commit() {
  if (committed_) throw std::logic_error(path_ + ": AtomicFile::commit twice");
  // A pipe, a terminal or a device may not support fsync (EINVAL, EROFS): what was written was accepted.
  if (fsync(fd_) != 0 && (!tmp_.empty() || (errno != EINVAL && errno != EROFS))) fail("fsync failed", errno);
  const int fd = fd_;
  fd_ = -1;
  if (close(fd) != 0) fail("close failed", errno);
  if (!tmp_.empty()) {
    if (std::rename(tmp_.c_str(), target_.c_str()) != 0) fail("cannot rename " + tmp_ + " into place", errno);
    release_temporary(slot_);
    slot_ = -1;
    // The rename itself reaches the disk with the folder's entry; a failure here changes nothing written.
    const std::string dir = fs::path(target_).parent_path().string();
    const int dfd = open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
      fsync(dfd);
      close(dfd);
    }
  }
  committed_ = true;
}

namespace {

std::string host_name() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "?";
  return buf;
}

}  // namespace

LockFile::LockFile(const std::string& path, const std::string& what) : path_(path) {
  const std::string me = std::to_string(getpid()) + " " + host_name() + "\n";
  for (int attempt = 0; attempt < 3; ++attempt) {
    const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd >= 0) {
      const bool ok = ::write(fd, me.data(), me.size()) == static_cast<ssize_t>(me.size());
      close(fd);
      if (!ok) {
        unlink(path.c_str());
        throw std::runtime_error(path + ": cannot write the lock file of " + what);
      }
      slot_ = register_temporary(path);
      return;
    }
    if (errno != EEXIST)
      throw std::runtime_error(path + ": cannot create the lock file of " + what + ": " +
                               std::strerror(errno));
    std::ifstream is(path);
    long long pid = 0;
    std::string host;
    if (!(is >> pid >> host) || pid <= 0)
      throw std::runtime_error(path + ": a lock file of " + what +
                               " that is not pnpbench's (no 'PID HOST' in it): remove it if no run uses " +
                               what);
    const bool here = host == host_name();
    if (!here || kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM)
      throw std::runtime_error(
          path + ": " + what + " is in use by process " + std::to_string(pid) + " on " + host +
          (here ? "" : " (another host: cannot tell whether it still runs)") +
          "; one run at a time (remove the lock file if that process is not a pnpbench run)");
    std::cerr << "warning: " << path << ": removing the stale lock of process " << pid
              << ", which no longer runs\n";
    unlink(path.c_str());
  }
  throw std::runtime_error(path + ": cannot take the lock file of " + what + " (it keeps reappearing)");
}

LockFile::~LockFile() {
  release_temporary(slot_);
  unlink(path_.c_str());
}

void install_temporary_cleanup() {
  for (const int sig : {SIGINT, SIGTERM, SIGHUP}) {
    struct sigaction action = {};
    action.sa_handler = remove_temporaries_and_reraise;
    sigemptyset(&action.sa_mask);
    sigaction(sig, &action, nullptr);
  }
}

std::string output_path_error(const std::string& path) {
  if (path.empty()) return "the path is empty";
  if (descriptor_of(path) >= 0 || names_a_descriptor(path)) return "";
  struct stat st;
  if (stat(path.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode)) return "is a directory";
    if (!S_ISREG(st.st_mode)) return "";  // a device or FIFO, written in place
  }
  // The nearest folder that exists must be one this process can write into (the ones below it are made).
  std::error_code ec;
  fs::path dir = fs::path(path).parent_path();
  while (!dir.empty() && !fs::exists(dir, ec)) dir = dir.parent_path();
  const std::string d = dir.empty() ? "." : dir.string();
  if (!fs::is_directory(d, ec)) return quoted_excerpt(d) + " is not a directory";
  if (access(d.c_str(), W_OK | X_OK) != 0)
    return "cannot write into the folder " + quoted_excerpt(d) + ": " + std::strerror(errno);
  const long name_max = pathconf(d.c_str(), _PC_NAME_MAX);
  const size_t limit = name_max > 0 ? static_cast<size_t>(name_max) : 255;
  for (const fs::path& part : fs::path(path))
    if (part.string().size() > limit)
      return "the name " + quoted_excerpt(part.string()) + " is longer than the file system's limit of " +
             std::to_string(limit) + " bytes";
  if (path.size() >= PATH_MAX)
    return "the path is " + std::to_string(path.size()) + " bytes long, more than " +
           std::to_string(PATH_MAX - 1);
  return "";
}

void check_output_path(const std::string& path, const std::string& what) {
  const std::string err = output_path_error(path);
  if (!err.empty()) throw std::invalid_argument(what + " " + quoted_excerpt(path) + ": " + err);
}

void write_file_atomically(const std::string& path, const std::string& text) {
  AtomicFile file(path);
  file.write(text);
  file.commit();
}

namespace {

// Where writing `path` would put the file: every symbolic link followed, a dangling one too (AtomicFile
// creates the file it names once another output has made its target exist), then made absolute with "." and
// ".." resolved. Bounded like the system's own resolution (ELOOP after 40 links).
fs::path resolved_output_path(const std::string& path) {
  std::error_code ec;
  fs::path p = fs::absolute(path, ec);
  for (int hops = 0; hops < 40 && fs::is_symlink(fs::symlink_status(p, ec)); ++hops) {
    const fs::path target = fs::read_symlink(p, ec);
    if (ec) break;
    p = target.is_absolute() ? target : p.parent_path() / target;
  }
  return fs::weakly_canonical(p, ec).lexically_normal();
}

}  // namespace

std::string lock_path_of(const std::string& path) {
  std::error_code ec;
  if (!fs::is_symlink(fs::symlink_status(path, ec))) return path + ".lock";
  return resolved_output_path(path).string() + ".lock";
}

bool same_file(const std::string& a, const std::string& b) {
  std::error_code ec;
  const bool a_exists = fs::exists(a, ec), b_exists = fs::exists(b, ec);
  if (a_exists != b_exists) return false;
  if (!a_exists) return resolved_output_path(a) == resolved_output_path(b);
  const bool same = fs::equivalent(a, b, ec);
  return !ec && same;
}

void refuse_shared_outputs(const std::vector<std::pair<std::string, std::string>>& outputs) {
  const auto written_in_place = [](const std::string& path) {
    struct stat st;
    return descriptor_of(path) >= 0 || names_a_descriptor(path) ||
           (stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode));
  };
  for (size_t j = 1; j < outputs.size(); ++j) {
    const auto& [what, path] = outputs[j];
    if (path.empty() || written_in_place(path)) continue;
    for (size_t i = 0; i < j; ++i)
      if (!outputs[i].second.empty() && same_file(outputs[i].second, path))
        throw std::invalid_argument(what + " " + quoted_excerpt(path) + " is the file " + outputs[i].first +
                                    " " + quoted_excerpt(outputs[i].second) +
                                    ": one output would replace the other");
  }
}

void refuse_output_over_input(const std::string& out, const std::string& out_what, const std::string& in,
                              const std::string& in_what) {
  if (same_file(out, in))
    throw std::invalid_argument(out_what + " " + quoted_excerpt(out) + " is the file " + in_what + " " +
                                quoted_excerpt(in) + ": writing it would destroy the input");
}

std::string file_name_error(const std::string& name) {
  if (name.empty()) return "is empty";
  if (name.find_first_of("/\\") != std::string::npos) return "holds a path separator";
  if (name == "." || name.find("..") != std::string::npos) return "is '.' or holds '..'";
  // The name is also one header line of a part file ("# name NAME"): a line break would end it there.
  return control_character_error(name, "a name");
}

namespace {

// A descriptor of `path` opened for reading, or -1 with *error saying why: O_NONBLOCK, so that a FIFO is
// refused at once instead of waiting for a writer; anything but a regular file is refused.
int open_input(const std::string& path, std::string* error) {
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    *error = std::strerror(errno);
    return -1;
  }
  struct stat st;
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    const bool dir = S_ISDIR(st.st_mode);
    close(fd);
    *error = dir ? "is a directory" : "is not a regular file (a FIFO, a device or a socket): give a file";
    return -1;
  }
  fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  return fd;
}

constexpr char kUtf8Bom[] = "\xEF\xBB\xBF";

}  // namespace

std::string input_file_error(const std::string& path) {
  std::string error;
  const int fd = open_input(path, &error);
  if (fd >= 0) close(fd);
  return error;
}

LineReader::LineReader(const std::string& path, const std::string& what) : path_(path), what_(what) {
  std::string error;
  fd_ = open_input(path, &error);
  if (fd_ < 0) throw std::runtime_error(path + ": cannot open " + what + ": " + error);
}

LineReader::~LineReader() {
  if (fd_ >= 0) close(fd_);
}

bool LineReader::next(std::string* line) {
  constexpr size_t kChunk = 1 << 16;
  for (;;) {
    const size_t newline = buf_.find('\n', begin_);
    const bool last = newline == std::string::npos && eof_ && begin_ < buf_.size();
    if (newline != std::string::npos || last) {
      const size_t end = last ? buf_.size() : newline;
      if (end - begin_ > kMaxLineBytes) break;
      line->assign(buf_, begin_, end - begin_);
      begin_ = last ? buf_.size() : newline + 1;
      if (++line_no_ == 1 && line->compare(0, 3, kUtf8Bom) == 0) line->erase(0, 3);
      return true;
    }
    if (eof_) return false;
    if (buf_.size() - begin_ > kMaxLineBytes) break;
    buf_.erase(0, begin_);
    begin_ = 0;
    const size_t have = buf_.size();
    buf_.resize(have + kChunk);
    ssize_t n;
    do {
      n = ::read(fd_, &buf_[have], kChunk);
    } while (n < 0 && errno == EINTR);
    if (n < 0) {
      const int error = errno;
      buf_.resize(have);
      throw std::runtime_error(path_ + ":" + std::to_string(line_no_ + 1) + ": read error: " +
                               std::strerror(error) + " (the " + what_ + " was not read to its end)");
    }
    buf_.resize(have + static_cast<size_t>(n));
    eof_ = n == 0;
  }
  throw std::runtime_error(path_ + ":" + std::to_string(line_no_ + 1) + ": a line longer than " +
                           std::to_string(kMaxLineBytes) + " bytes: no line of a " + what_ +
                           " is that long (is it one?)");
}

namespace {

// Up to `limit` bytes of `path` (the whole file when it is shorter); a file longer than `max_bytes` is
// refused before any of it is read.
std::string read_input(const std::string& path, const std::string& what, size_t limit, size_t max_bytes) {
  std::string error;
  const int fd = open_input(path, &error);
  if (fd < 0) throw std::runtime_error(path + ": cannot open " + what + ": " + error);
  struct stat st;
  if (fstat(fd, &st) == 0 && static_cast<uint64_t>(st.st_size) > max_bytes) {
    close(fd);
    throw std::runtime_error(path + ": " + std::to_string(st.st_size) + " bytes, more than the " +
                             std::to_string(max_bytes) + " a " + what + " may hold");
  }
  std::string out;
  char buf[1 << 16];
  while (out.size() < limit) {
    const ssize_t n = ::read(fd, buf, std::min(sizeof buf, limit - out.size()));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      close(fd);
      throw std::runtime_error(path + ": read error: " + std::strerror(e) + " (the " + what +
                               " was not read to its end)");
    }
    if (n == 0) break;
    out.append(buf, static_cast<size_t>(n));
  }
  close(fd);
  return out;
}

}  // namespace

std::string read_file_text(const std::string& path, const std::string& what, size_t max_bytes) {
  return read_input(path, what, SIZE_MAX, max_bytes);
}

std::string read_file_head(const std::string& path, const std::string& what, size_t n) {
  return read_input(path, what, n, SIZE_MAX);
}

}  // namespace pnpbench

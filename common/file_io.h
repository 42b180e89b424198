// Output files that are either written whole or not at all, and the checks on output paths that every
// command makes before it runs: an output never replaces an input, and a name from a config that becomes a
// file name stays a plain name.
#pragma once

#include <string>

namespace pnpbench {

// An output file written through a temporary beside it: write() appends, commit() flushes it to disk
// (fsync), closes it and renames it over `path`; destroyed without commit() (an exception, say), it removes
// the temporary and leaves `path` as it was. A target that exists and is not a regular file (/dev/full,
// a FIFO, a terminal) is written directly, never renamed over (as root, a rename would replace the device
// node); a descriptor named as a file (/dev/stdout, /dev/fd/N) is written through that descriptor, sharing
// its offset. A symbolic link is followed: the file it names is replaced, the link kept. Every failure (open,
// write, fsync, close, rename; ENOSPC, EFBIG under `ulimit -f`) throws std::runtime_error "PATH: what failed:
// the system's reason".
class AtomicFile {
 public:
  explicit AtomicFile(const std::string& path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  void write(const std::string& bytes);
  void commit();

 private:
  [[noreturn]] void fail(const std::string& what, int error);
  std::string path_;    // as given, for messages
  std::string target_;  // the file replaced: path_, or where its symbolic link points
  std::string tmp_;     // empty when writing to the target directly
  int fd_ = -1;
  int slot_ = -1;  // the temporary's slot in the list that install_temporary_cleanup's handler removes
  bool committed_ = false;
};

// One writer at a time for a file (a training run's checkpoint): a lock file `path` created exclusively,
// holding this process's pid and host name. A lock of a process that still runs on this host (or of another
// host, which cannot be checked) throws std::runtime_error "PATH: WHAT is in use by process PID on HOST ...";
// a lock of a process that no longer runs (a stale lock, left by a crash or SIGKILL) is replaced, with a
// warning on stderr. Removed by the destructor and, like AtomicFile's temporaries, on SIGINT, SIGTERM and
// SIGHUP.
class LockFile {
 public:
  LockFile(const std::string& path, const std::string& what);
  ~LockFile();
  LockFile(const LockFile&) = delete;
  LockFile& operator=(const LockFile&) = delete;

 private:
  std::string path_;
  int slot_ = -1;
};

// SIGINT, SIGTERM and SIGHUP remove the temporary of every AtomicFile being written, then end the process as
// the signal would (the shell's status 128 + the signal's number). For main() of a program that writes.
void install_temporary_cleanup();

// The whole file `path` as bytes; throws std::runtime_error "PATH: cannot open WHAT" when it cannot be read.
std::string read_file_text(const std::string& path, const std::string& what);

// The whole of `text` as the file `path`, through AtomicFile.
void write_file_atomically(const std::string& path, const std::string& text);

// Empty when an output could be written at `path` as far as can be told before the work: a descriptor, a
// device or a FIFO, or a regular file (or none yet) whose nearest existing folder this process can write into
// and whose every name fits the file system's limit; else what is wrong. check_output_path throws
// std::invalid_argument "WHAT 'PATH': what is wrong", for commands to call up front with their other checks.
std::string output_path_error(const std::string& path);
void check_output_path(const std::string& path, const std::string& what);

// True when both paths exist and are the same file (std::filesystem::equivalent: also through links and
// different spellings).
bool same_file(const std::string& a, const std::string& b);
// Throws std::invalid_argument "OUT_WHAT PATH is also IN_WHAT: ..." when `out` is the file `in`.
void refuse_output_over_input(const std::string& out, const std::string& out_what, const std::string& in,
                              const std::string& in_what);

// Throws std::invalid_argument "A_WHAT 'A' and B_WHAT 'B' are one file: ..." when writing both would write
// one file: the same file by any spelling or link, whether or not it exists yet (a link is followed, dangling
// or not, as AtomicFile follows it). Two outputs to one device, FIFO or descriptor (/dev/null, /dev/stdout)
// are allowed: each is written in place, neither replaces the other's file.
void refuse_two_outputs_one_file(const std::string& a, const std::string& a_what, const std::string& b,
                                 const std::string& b_what);

// Empty when `name` can be used as a file name's stem inside a folder, else what is wrong with it: empty,
// a path separator, "..", or a control character.
std::string file_name_error(const std::string& name);

}  // namespace pnpbench

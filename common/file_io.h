// Output files that are either written whole or not at all, and the checks on output paths that every
// command makes before it runs: an output never replaces an input, and a name from a config that becomes a
// file name stays a plain name.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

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

// The lock file of an output `path`: TARGET.lock beside the file that writing `path` replaces (`path` itself,
// or where its symbolic link leads), so that every spelling of one file and every link to it share one lock.
std::string lock_path_of(const std::string& path);

// SIGINT, SIGTERM and SIGHUP remove the temporary of every AtomicFile being written, then end the process as
// the signal would (the shell's status 128 + the signal's number). For main() of a program that writes.
void install_temporary_cleanup();

// The most bytes one line of a text input may hold (a problems, estimates, summary or part CSV, a training
// log): pnpbench writes lines of a few kilobytes at most, and a longer line is refused, never read whole.
constexpr size_t kMaxLineBytes = size_t{16} << 20;

// A text input read line by line, for every CSV reader: what is no regular file (a FIFO, a device, a
// directory) is refused when opened, without waiting for a writer; a line longer than kMaxLineBytes and a
// read error are errors, never the end of the file; a UTF-8 byte-order mark at the start of the file (as
// spreadsheet programs save CSV) is skipped. Errors are std::runtime_error "PATH: ..." or
// "PATH:LINE: ...", naming WHAT the file should be.
class LineReader {
 public:
  LineReader(const std::string& path, const std::string& what);
  ~LineReader();
  LineReader(const LineReader&) = delete;
  LineReader& operator=(const LineReader&) = delete;
  // The next line, without its '\n' (a '\r' before it is kept); false at the end of the file.
  bool next(std::string* line);
  int line_no() const { return line_no_; }

 private:
  std::string path_, what_;
  int fd_ = -1;
  std::string buf_;  // bytes read and not yet returned: buf_[begin_, end)
  size_t begin_ = 0;
  bool eof_ = false;
  int line_no_ = 0;
};

// Empty when `path` is a regular file that can be opened for reading, else why not: for the readers of whole
// files, which must not wait on a FIFO or read a device without end.
std::string input_file_error(const std::string& path);

// The whole file `path` as bytes; throws std::runtime_error "PATH: cannot open WHAT" when it cannot be read,
// "PATH: ... not a regular file" for a FIFO or a device (input_file_error), for a read error, and for a file
// longer than `max_bytes` (before reading any of it).
std::string read_file_text(const std::string& path, const std::string& what, size_t max_bytes = SIZE_MAX);
// The first `n` bytes of `path` (all of it when shorter), with the same checks: for a format that checks its
// magic before it reads the rest.
std::string read_file_head(const std::string& path, const std::string& what, size_t n);

// The whole of `text` as the file `path`, through AtomicFile.
void write_file_atomically(const std::string& path, const std::string& text);

// Empty when an output could be written at `path` as far as can be told before the work: a descriptor, a
// device or a FIFO, or a regular file (or none yet) whose nearest existing folder this process can write into
// and whose every name fits the file system's limit; else what is wrong. check_output_path throws
// std::invalid_argument "WHAT 'PATH': what is wrong", for commands to call up front with their other checks.
std::string output_path_error(const std::string& path);
void check_output_path(const std::string& path, const std::string& what);

// True when `a` and `b` name one file by any spelling or link: both exist and are the same file
// (std::filesystem::equivalent), or neither exists yet and both lead to the same path once every symbolic
// link is followed (dangling ones too) and "." and ".." are resolved, so that two outputs yet to be written
// are compared as well as an output and an input.
bool same_file(const std::string& a, const std::string& b);
// Throws std::invalid_argument "OUT_WHAT PATH is also IN_WHAT: ..." when `out` is the file `in`.
void refuse_output_over_input(const std::string& out, const std::string& out_what, const std::string& in,
                              const std::string& in_what);
// One command's outputs, each (WHAT, PATH): throws std::invalid_argument "WHAT2 'B' is the file WHAT1 'A':
// one output would replace the other" when two are the same file (same_file), whether it exists yet or not.
// Paths that are written in place rather than replaced (a descriptor, a device, a FIFO: AtomicFile) may be
// shared, as `--out /dev/null --errors /dev/null` is: the outputs follow one another there.
void refuse_shared_outputs(const std::vector<std::pair<std::string, std::string>>& outputs);

// Empty when `name` can be used as a file name's stem inside a folder, else what is wrong with it: empty,
// a path separator, "..", or a control character.
std::string file_name_error(const std::string& name);

}  // namespace pnpbench

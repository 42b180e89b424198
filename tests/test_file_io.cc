// common/file_io.h: outputs written whole or not at all, devices written in place, the output-path checks.
#include "common/file_io.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>

#include "tests/expect_error.h"
#include "tests/temp_path.h"

namespace pnpbench {
namespace {

namespace fs = std::filesystem;

std::string fresh_dir(const std::string& name) {
  const fs::path dir = fs::path(testing::temp_path("file_io_" + name));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

using pnpbench::testing::file_contents;

int entries(const std::string& dir) {
  int n = 0;
  for (auto it = fs::directory_iterator(dir); it != fs::directory_iterator(); ++it) ++n;
  return n;
}

using testing::error_of;

TEST(AtomicFile, ReplacesTheFileWholeAndLeavesNoTemporary) {
  const std::string dir = fresh_dir("replace");
  const std::string path = dir + "/out.csv";
  write_file_atomically(path, "first\n");
  write_file_atomically(path, "second\n");
  EXPECT_EQ(file_contents(path), "second\n");
  EXPECT_EQ(entries(dir), 1);
}

TEST(AtomicFile, AFailureBeforeCommitLeavesTheOldFile) {
  const std::string dir = fresh_dir("abort");
  const std::string path = dir + "/out.csv";
  write_file_atomically(path, "good\n");
  {
    AtomicFile file(path);
    file.write("half a fi");
    // Destroyed without commit(), as when an exception passes.
  }
  EXPECT_EQ(file_contents(path), "good\n");
  EXPECT_EQ(entries(dir), 1) << "the temporary is removed";
}

TEST(AtomicFile, KeepsPermissionsAndSymbolicLinks) {
  const std::string dir = fresh_dir("links");
  const std::string target = dir + "/target.csv", link = dir + "/link.csv";
  write_file_atomically(target, "old\n");
  ASSERT_EQ(chmod(target.c_str(), 0640), 0);
  fs::create_symlink("target.csv", link);
  write_file_atomically(link, "new\n");
  EXPECT_TRUE(fs::is_symlink(link)) << "the link is kept";
  EXPECT_EQ(file_contents(target), "new\n");
  struct stat st;
  ASSERT_EQ(stat(target.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0640u);
}

// As root a rename over /dev/full would replace the device node; the device is written in place and its
// error reported.
TEST(AtomicFile, ADeviceIsWrittenInPlaceAndItsErrorReported) {
  EXPECT_EQ(error_of([] { write_file_atomically("/dev/full", "x\n"); }),
            "/dev/full: write failed: No space left on device");
  struct stat st;
  ASSERT_EQ(stat("/dev/full", &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode)) << "/dev/full is still a character device";
  EXPECT_NO_THROW(write_file_atomically("/dev/null", "x\n"));
  ASSERT_EQ(stat("/dev/null", &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));
}

TEST(AtomicFile, UnwritablePlacesAreNamed) {
  const std::string dir = fresh_dir("unwritable");
  EXPECT_EQ(error_of([&] { write_file_atomically(dir, "x"); }),
            dir + ": cannot open for writing: Is a directory");
  EXPECT_NE(error_of([&] {
              write_file_atomically(dir + "/no/such/dir/x.csv", "x");
            }).find("cannot create a temporary file beside it: No such file or directory"),
            std::string::npos);
  EXPECT_EQ(error_of([] { write_file_atomically("", "x"); }), "output file: the path is empty");
}

// Issue 28: a name the file system takes is written whatever its length (the temporary's suffix once made a
// name near the limit fail with a message about the temporary), and output_path_error says before any work
// what would fail after it.
TEST(AtomicFile, NamesUpToTheLimitAreWrittenAndLongerOnesRefusedUpFront) {
  const std::string dir = fresh_dir("long");
  const std::string longest = dir + "/" + std::string(255 - 4, 'n') + ".csv";
  EXPECT_EQ(output_path_error(longest), "");
  write_file_atomically(longest, "x\n");
  EXPECT_EQ(file_contents(longest), "x\n");
  write_file_atomically(longest, "y\n");  // over an existing file too
  EXPECT_EQ(file_contents(longest), "y\n");
  EXPECT_EQ(entries(dir), 1) << "no temporary left";
  const std::string too_long = dir + "/" + std::string(256, 'n');
  EXPECT_EQ(output_path_error(too_long),
            "the name '" + std::string(64, 'n') +
                "...' (256 characters) is longer than the file system's limit of 255 bytes");
  EXPECT_NE(error_of<std::invalid_argument>([&] { check_output_path(too_long, "--out"); }).find("--out '"),
            std::string::npos);
  write_file_atomically(dir + "/file", "x");
  EXPECT_EQ(output_path_error(dir + "/file/sub/x.csv"), "'" + dir + "/file' is not a directory");
  EXPECT_EQ(output_path_error(dir), "is a directory");
  EXPECT_EQ(output_path_error(""), "the path is empty");
  EXPECT_EQ(output_path_error(dir + "/new/folders/x.csv"), "") << "folders below an existing one are made";
  EXPECT_EQ(output_path_error("/dev/null"), "");
  EXPECT_EQ(output_path_error("/dev/stdout"), "");
}

TEST(SameFile, SeesThroughSpellingsAndLinks) {
  const std::string dir = fresh_dir("same");
  write_file_atomically(dir + "/a.csv", "a");
  write_file_atomically(dir + "/b.csv", "b");
  fs::create_symlink("a.csv", dir + "/l.csv");
  EXPECT_TRUE(same_file(dir + "/a.csv", dir + "/./a.csv"));
  EXPECT_TRUE(same_file(dir + "/l.csv", dir + "/a.csv"));
  EXPECT_FALSE(same_file(dir + "/a.csv", dir + "/b.csv"));
  EXPECT_FALSE(same_file(dir + "/a.csv", dir + "/missing.csv"));
  EXPECT_NE(error_of([&] {
              refuse_output_over_input(dir + "/./a.csv", "--out", dir + "/l.csv", "--in");
            }).find("is the file --in"),
            std::string::npos);
  EXPECT_NO_THROW(refuse_output_over_input(dir + "/new.csv", "--out", dir + "/a.csv", "--in"));
  // Files yet to be written: one by its spelling, and by a dangling link that leads to it.
  fs::create_symlink("new.csv", dir + "/dangling.csv");
  EXPECT_TRUE(same_file(dir + "/new.csv", dir + "/sub/../new.csv"));
  EXPECT_TRUE(same_file(dir + "/dangling.csv", dir + "/new.csv"));
  EXPECT_FALSE(same_file(dir + "/new.csv", dir + "/other.csv"));
  EXPECT_NE(error_of([&] {
              refuse_shared_outputs({{"--out", dir + "/new.csv"}, {"--errors", dir + "/dangling.csv"}});
            }).find("--errors '" + dir + "/dangling.csv' is the file --out"),
            std::string::npos);
  EXPECT_NO_THROW(refuse_shared_outputs({{"--out", dir + "/new.csv"}, {"--errors", dir + "/other.csv"}}));
  EXPECT_NO_THROW(refuse_shared_outputs({{"--out", "/dev/null"}, {"--errors", "/dev/null"}}));
  EXPECT_EQ(lock_path_of(dir + "/dangling.csv"), (fs::weakly_canonical(dir) / "new.csv.lock").string());
  EXPECT_EQ(lock_path_of(dir + "/a.csv"), dir + "/a.csv.lock");
}

// Issue 38: a read that failed ended the file (a 2.2 GB line in the middle of a problems file solved half
// of it with exit 0), a FIFO named as an input waited for a writer, a byte-order mark was a field's first
// bytes. Every reader of text goes through LineReader.
TEST(LineReader, ReadsLinesAndRefusesWhatIsNoFileOfLines) {
  const std::string dir = fresh_dir("lines");
  write_file_atomically(dir + "/bom.csv",
                        "\xEF\xBB\xBF"
                        "camera,0\r\nlast");
  LineReader in(dir + "/bom.csv", "problems file");
  std::string line;
  ASSERT_TRUE(in.next(&line));
  EXPECT_EQ(line, "camera,0\r") << "the mark skipped, the carriage return kept";
  ASSERT_TRUE(in.next(&line));
  EXPECT_EQ(line, "last");
  EXPECT_EQ(in.line_no(), 2);
  EXPECT_FALSE(in.next(&line));
  // A mark that is not at the start of the file is the line's.
  write_file_atomically(dir + "/late.csv", "a\n\xEF\xBB\xBF\n");
  LineReader late(dir + "/late.csv", "x");
  ASSERT_TRUE(late.next(&line) && late.next(&line));
  EXPECT_EQ(line, "\xEF\xBB\xBF");
  // One line longer than the limit, between two short ones: an error at its line, never the end.
  write_file_atomically(dir + "/long.csv", "a\n" + std::string(kMaxLineBytes + 1, 'x') + "\nb\n");
  LineReader long_line(dir + "/long.csv", "problems file");
  ASSERT_TRUE(long_line.next(&line));
  EXPECT_EQ(error_of([&] { long_line.next(&line); }),
            dir + "/long.csv:2: a line longer than " + std::to_string(kMaxLineBytes) +
                " bytes: no line of a problems file is that long (is it one?)");
  write_file_atomically(dir + "/limit.csv", std::string(kMaxLineBytes, 'y') + "\n");
  LineReader at_limit(dir + "/limit.csv", "x");
  ASSERT_TRUE(at_limit.next(&line));
  EXPECT_EQ(line.size(), kMaxLineBytes);
  // A FIFO (no writer: opened without waiting), a device, a folder.
  ASSERT_EQ(mkfifo((dir + "/fifo").c_str(), 0600), 0);
  for (const std::string& path : {dir + "/fifo", std::string("/dev/zero")})
    EXPECT_EQ(
        error_of([&] { LineReader r(path, "summary CSV"); }),
        path +
            ": cannot open summary CSV: is not a regular file (a FIFO, a device or a socket): give a file");
  EXPECT_EQ(error_of([&] { read_file_text(dir + "/fifo", "config file"); }),
            dir +
                "/fifo: cannot open config file: is not a regular file (a FIFO, a device or a socket): give "
                "a file");
  EXPECT_EQ(error_of([&] { LineReader r(dir, "summary CSV"); }),
            dir + ": cannot open summary CSV: is a directory");
  EXPECT_EQ(error_of([&] { LineReader r(dir + "/missing", "summary CSV"); }),
            dir + "/missing: cannot open summary CSV: No such file or directory");
  // A read that fails (/proc/self/mem is a regular file whose first page is never mapped: EIO) is an error
  // naming the line it stopped at, not the end of the file.
  LineReader unreadable("/proc/self/mem", "problems file");
  EXPECT_EQ(error_of([&] { unreadable.next(&line); }),
            "/proc/self/mem:1: read error: Input/output error (the problems file was not read to its end)");
  EXPECT_EQ(error_of([&] { read_file_text("/proc/self/mem", "config file"); }),
            "/proc/self/mem: read error: Input/output error (the config file was not read to its end)");
  // Whole files: a length limit said before any byte is read, and the head alone.
  EXPECT_EQ(read_file_head(dir + "/long.csv", "x", 3), "a\nx");
  EXPECT_EQ(read_file_head(dir + "/late.csv", "x", 100), "a\n\xEF\xBB\xBF\n");
  EXPECT_EQ(error_of([&] { read_file_text(dir + "/late.csv", "network file", 5); }),
            dir + "/late.csv: 6 bytes, more than the 5 a network file may hold");
  EXPECT_EQ(read_file_text(dir + "/late.csv", "x", 6), "a\n\xEF\xBB\xBF\n");
}

TEST(TwoOutputs, OneFileByAnySpellingOrLinkIsRefusedWhetherOrNotItExists) {
  const std::string dir = fresh_dir("two_outputs");
  write_file_atomically(dir + "/a.csv", "a");
  fs::create_symlink("a.csv", dir + "/l.csv");
  fs::create_symlink("new.csv", dir + "/dangling.csv");
  fs::create_directory(dir + "/sub");
  const auto refused = [](const std::string& a, const std::string& b) {
    return error_of([&] { refuse_shared_outputs({{"part", a}, {"errors", b}}); });
  };
  EXPECT_EQ(refused(dir + "/a.csv", dir + "/./a.csv"), "errors '" + dir + "/./a.csv' is the file part '" +
                                                           dir +
                                                           "/a.csv': one output would replace the other");
  EXPECT_NE(refused(dir + "/l.csv", dir + "/a.csv"), "");
  EXPECT_NE(refused(dir + "/new.csv", dir + "/sub/../new.csv"), "") << "neither exists yet";
  EXPECT_NE(refused(dir + "/dangling.csv", dir + "/new.csv"), "") << "a dangling link's target";
  EXPECT_NE(refused(dir + "/no/such/x.csv", dir + "/no/such/./x.csv"), "");
  EXPECT_EQ(refused(dir + "/a.csv", dir + "/b.csv"), "");
  EXPECT_EQ(refused(dir + "/new.csv", dir + "/sub/new.csv"), "");
  EXPECT_EQ(refused("/dev/null", "/dev/null"), "") << "a device is written in place";
  EXPECT_EQ(refused("/dev/stdout", "/dev/stdout"), "") << "a descriptor is written at its offset";
}

TEST(FileName, PlainNamesOnly) {
  EXPECT_EQ(file_name_error("noise_sweep"), "");
  EXPECT_EQ(file_name_error("fig-3a.v2"), "");
  EXPECT_EQ(file_name_error(""), "is empty");
  EXPECT_EQ(file_name_error("../victim"), "holds a path separator");
  EXPECT_EQ(file_name_error("a\\b"), "holds a path separator");
  EXPECT_EQ(file_name_error(".."), "is '.' or holds '..'");
  EXPECT_EQ(file_name_error("."), "is '.' or holds '..'");
  EXPECT_EQ(file_name_error("a\nb"),
            "holds a control character ('\\n'): a name is one line of printable characters");
  EXPECT_EQ(file_name_error("a\rb"),
            "holds a control character ('\\r'): a name is one line of printable characters");
  EXPECT_EQ(file_name_error(std::string("a\x7f")),
            "holds a control character ('\\x7f'): a name is one line of printable characters");
}

}  // namespace
}  // namespace pnpbench

// Runs the pnpbench executable the way a user does, for the tests of the command line.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <string>

namespace pnpbench::testing {

struct CliResult {
  int rc;           // the exit status, -1 when the process did not exit normally
  std::string out;  // stdout and stderr
};

// `shell_prefix` runs before the executable in the same shell, e.g. "ulimit -f 100;".
inline CliResult run_cli(const std::string& args, const std::string& shell_prefix = "") {
  const std::string cmd = shell_prefix + " " + std::string(PNPBENCH_EXE) + " " + args + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return {-1, "popen failed"};
  std::string out;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) out.append(buf, n);
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

// The run failed (non-zero exit) with a message holding `needle`, and not by an uncaught exception.
inline void expect_error(const CliResult& r, const std::string& needle) {
  EXPECT_NE(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find(needle), std::string::npos) << "expected '" << needle << "' in: " << r.out;
  EXPECT_EQ(r.out.find("terminate called"), std::string::npos) << r.out;
}

inline void write_text(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

}  // namespace pnpbench::testing

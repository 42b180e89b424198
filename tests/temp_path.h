// A path in GoogleTest's temporary folder that no other test process can be using: CTest runs each test in
// its own process, several at once, so a fixed name would be written by one test while another reads it.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <sstream>
#include <string>

namespace pnpbench::testing {

inline std::string temp_path(const std::string& name) {
  return std::string(::testing::TempDir()) + "/pnpbench_" + std::to_string(getpid()) + "_" + name;
}

// The whole file as bytes; empty when it cannot be read (a test then fails on the content it expected).
inline std::string file_contents(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace pnpbench::testing

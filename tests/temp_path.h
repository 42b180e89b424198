// A path in GoogleTest's temporary folder that no other test process can be using: CTest runs each test in
// its own process, several at once, so a fixed name would be written by one test while another reads it.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <string>

namespace pnpbench::testing {

inline std::string temp_path(const std::string& name) {
  return std::string(::testing::TempDir()) + "/pnpbench_" + std::to_string(getpid()) + "_" + name;
}

}  // namespace pnpbench::testing

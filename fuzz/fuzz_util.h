// What every fuzz target of fuzz/ shares: the readers take paths, so an input is written to a file of this
// process first; a target splits its input at form feeds where a reader takes several files; a property
// that fails is reported as a finding (abort, which libFuzzer records with the input).
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace pnpbench::fuzz {

// A file of this process (libFuzzer's -jobs/-fork run several at once), rewritten for every input.
inline std::string temp_file(const std::string& name) {
  const char* dir = std::getenv("TMPDIR");
  return std::string(dir && *dir ? dir : "/tmp") + "/pnpbench_fuzz_" + std::to_string(getpid()) + "_" + name;
}

inline std::string write_temp(const std::string& name, const std::string& bytes) {
  const std::string path = temp_file(name);
  std::ofstream os(path, std::ios::binary | std::ios::trunc);
  os.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  os.close();
  if (!os) {
    std::fprintf(stderr, "fuzz harness: cannot write %s\n", path.c_str());
    std::abort();
  }
  return path;
}

inline std::string read_file(const std::string& path) {
  std::ifstream is(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(is), std::istreambuf_iterator<char>());
}

// The input's pieces between form feeds ('\f' never occurs in a well-formed file of pnpbench's), at most
// `max_pieces` (the rest stays in the last one).
inline std::vector<std::string> split_pieces(const uint8_t* data, size_t size, size_t max_pieces) {
  std::vector<std::string> pieces(1);
  for (size_t i = 0; i < size; ++i) {
    if (data[i] == '\f' && pieces.size() < max_pieces)
      pieces.emplace_back();
    else
      pieces.back() += static_cast<char>(data[i]);
  }
  return pieces;
}

// The checksum of a network file (FNV-1a, nets/net_format.h) as the 8 little-endian bytes that end one.
inline std::string fnv1a_le(const std::string& bytes) {
  uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : bytes) h = (h ^ c) * 1099511628211ULL;
  std::string out(8, '\0');
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>(h >> (8 * i));
  return out;
}

[[noreturn]] inline void finding(const std::string& what) {
  std::fprintf(stderr, "fuzz property failed: %s\n", what.c_str());
  std::abort();
}

}  // namespace pnpbench::fuzz

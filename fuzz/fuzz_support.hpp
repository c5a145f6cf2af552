#pragma once
// Shared by the fuzz targets: what counts as a finding, and the scenarios the targets
// start from.
//
// A target reports a finding by aborting (libFuzzer saves the input as crash-*); the
// sanitizers (address, undefined, leak) and libFuzzer's timeout and memory limits report
// the rest. Every finding is kept as a file in fuzz/regressions/<target>/ and replayed by
// ctest from then on (fuzz/README.md).
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>

namespace dmpc::fuzz {

// A contract broken by the code under test (not by the input): the input is a finding.
[[noreturn]] inline void finding(std::string_view target, std::string_view what) {
  std::fprintf(stderr, "fuzz %.*s: FINDING: %.*s\n", static_cast<int>(target.size()), target.data(),
               static_cast<int>(what.size()), what.data());
  std::abort();
}

inline std::string read_source_file(const std::string& rel) {
  const std::string path = std::string(DMPC_SOURCE_DIR) + "/" + rel;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "fuzz: cannot open %s\n", path.c_str());
    std::exit(1);
  }
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Little-endian reads from the fuzz input (0 past the end), for the binary targets.
class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) : p_(data), end_(data + size) {}
  bool empty() const { return p_ == end_; }
  std::size_t left() const { return static_cast<std::size_t>(end_ - p_); }
  std::uint8_t u8() { return p_ == end_ ? 0 : *p_++; }
  std::uint16_t u16() { return static_cast<std::uint16_t>(u8() | (u8() << 8)); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(u16() | (static_cast<std::uint32_t>(u16()) << 16)); }
  std::string_view bytes(std::size_t n) {
    n = std::min(n, left());
    std::string_view v(reinterpret_cast<const char*>(p_), n);
    p_ += n;
    return v;
  }

 private:
  const std::uint8_t* p_;
  const std::uint8_t* end_;
};

}  // namespace dmpc::fuzz

// The fuzz targets without libFuzzer (gcc, or any build without -DDMPC_FUZZ=ON): runs
// LLVMFuzzerTestOneInput once on every file of the directories (and files) given, in name
// order, so that the seed corpus and every past finding (fuzz/regressions/) are a ctest
// test of every build, sanitizer builds included. Fails if a path given does not exist or
// no input was found: a test that replays nothing proves nothing.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);
extern "C" __attribute__((weak)) int LLVMFuzzerInitialize(int* argc, char*** argv);

int main(int argc, char** argv) {
  if (LLVMFuzzerInitialize) LLVMFuzzerInitialize(&argc, &argv);
  std::vector<std::filesystem::path> files;
  for (int i = 1; i < argc; ++i) {
    const std::filesystem::path p = argv[i];
    if (std::filesystem::is_directory(p)) {
      for (const auto& e : std::filesystem::directory_iterator(p))
        if (e.is_regular_file() && e.path().filename().string()[0] != '.' && e.path().filename() != "README.md")
          files.push_back(e.path());
    } else if (std::filesystem::is_regular_file(p)) {
      files.push_back(p);
    } else {
      // A corpus or regressions directory that is gone (renamed, a typo in CMake) would
      // silently shrink the test to nothing: refuse it.
      std::fprintf(stderr, "%s: no such file or directory\n", p.c_str());
      return 1;
    }
  }
  std::sort(files.begin(), files.end());
  // DMPC_FUZZ_REPEAT=N runs each input N times (to time a target without libFuzzer).
  const char* rep = std::getenv("DMPC_FUZZ_REPEAT");
  const long repeat = rep ? std::max(1L, std::atol(rep)) : 1;
  if (files.empty()) {
    std::fprintf(stderr, "no inputs found\n");
    return 1;
  }
  for (const auto& f : files) {
    std::ifstream in(f, std::ios::binary);
    const std::vector<char> bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    std::printf("%s (%zu bytes)\n", f.c_str(), bytes.size());
    std::fflush(stdout);
    for (long k = 0; k < repeat; ++k)
      LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  }
  std::printf("%zu inputs ran without a finding\n", files.size());
  return 0;
}

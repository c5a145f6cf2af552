// Golden scenario tests: every scenario in scenarios/ is run and its event stream compared
// with the checked-in fingerprints in scenarios/golden/<name>.golden.
//
// A golden file holds the final fingerprint, the record count, and the rolling fingerprint
// after every 64th record. On divergence the test names the first window of 64 records
// whose fingerprint differs and prints the re-run's records in it (the first divergent
// event is among them). Regenerate only deliberately:
//   build/tests/golden_test --update        (all)   ... --gtest_filter='*paper_crash*' --update
// What the fingerprint covers: docs/DETERMINISM.md.
#include <gtest/gtest.h>

#include <deque>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "dmpc/app/runner.hpp"
#include "dmpc/core/rng.hpp"

using namespace dmpc;

namespace {

bool g_update = false;
constexpr std::uint64_t kWindow = 64;

class CheckpointSink final : public TraceSink {
 public:
  std::vector<std::string> checkpoints;
  const std::vector<std::string>* golden = nullptr;  // compare on the fly if set
  std::int64_t first_bad_window = -1;
  std::vector<std::string> bad_records;

 private:
  void do_record(const TraceRecord& r) override {
    fp_.record(r);
    std::ostringstream line;
    line << "#" << fp_.records() - 1 << " t=" << r.t.ns() << "ns " << r.kind << " node=" << r.node << " peer=" << r.peer
         << " a=" << r.a << " b=" << r.b << " c=" << r.c << " d=" << r.d << " cause=" << r.cause;
    for (int i = 0; i < r.nv; ++i) line << " v" << i << "=" << r.v[static_cast<std::size_t>(i)];
    window_.push_back(line.str());
    if (fp_.records() % kWindow == 0) {
      const std::size_t k = checkpoints.size();
      checkpoints.push_back(fp_.hex());
      if (golden && first_bad_window < 0 && (k >= golden->size() || (*golden)[k] != checkpoints.back())) {
        first_bad_window = static_cast<std::int64_t>(k);
        bad_records.assign(window_.begin(), window_.end());
      }
      window_.clear();
    }
  }
  FingerprintSink fp_;
  std::vector<std::string> window_;
};

struct Golden {
  std::string fingerprint;
  std::uint64_t records = 0;
  std::vector<std::string> checkpoints;
};

std::string golden_path(const std::string& name) { return std::string(DMPC_SOURCE_DIR) + "/scenarios/golden/" + name + ".golden"; }

bool read_golden(const std::string& path, Golden& g) {
  std::ifstream in(path);
  if (!in) return false;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "fingerprint") ls >> g.fingerprint;
    else if (key == "records") ls >> g.records;
    else if (key == "window") continue;
    else {
      std::string h;
      ls >> h;
      g.checkpoints.push_back(h);
    }
  }
  return true;
}

class GoldenScenario : public ::testing::TestWithParam<std::string> {};

TEST_P(GoldenScenario, EventStreamMatchesTheCheckedInFingerprint) {
  const std::string name = GetParam();
  const std::string path = golden_path(name);
  Golden g;
  const bool have = read_golden(path, g);
  CheckpointSink sink;
  if (have && !g_update) sink.golden = &g.checkpoints;
  app::RunOptions opt;
  opt.extra_sink = &sink;
  const app::RunResult r =
      app::run_scenario(app::load_scenario(std::string(DMPC_SOURCE_DIR) + "/scenarios/" + name + ".textproto"), opt);
  if (g_update) {
    std::ostringstream o;
    o << "# golden fingerprints of scenarios/" << name << ".textproto; regenerate only with: build/tests/golden_test --update\n"
      << "fingerprint " << r.fingerprint << "\nrecords " << r.trace_records << "\nwindow " << kWindow << "\n";
    for (std::size_t k = 0; k < sink.checkpoints.size(); ++k) o << (k + 1) * kWindow << " " << sink.checkpoints[k] << "\n";
    std::filesystem::create_directories(std::filesystem::path(path).parent_path());
    app::write_file_atomic(path, o.str());
    std::printf("updated %s: %s, %llu records\n", path.c_str(), r.fingerprint.c_str(), static_cast<unsigned long long>(r.trace_records));
    return;
  }
  ASSERT_TRUE(have) << path << " is missing; create it with: build/tests/golden_test --update";
  if (r.fingerprint == g.fingerprint && r.trace_records == g.records) return;
  std::ostringstream msg;
  msg << name << ": fingerprint " << r.fingerprint << " (" << r.trace_records << " records), golden " << g.fingerprint << " ("
      << g.records << " records)\n";
  if (sink.first_bad_window >= 0) {
    msg << "first divergent event: among records [" << sink.first_bad_window * static_cast<std::int64_t>(kWindow) << ", "
        << (sink.first_bad_window + 1) * static_cast<std::int64_t>(kWindow) << "); the re-run's records there:\n";
    for (const auto& l : sink.bad_records) msg << "  " << l << "\n";
  } else {
    msg << "every full window matches; the divergence is in the last " << r.trace_records % kWindow
        << " records or the record count\n";
  }
  msg << "If the change is intended: build/tests/golden_test --gtest_filter='*" << name << "*' --update";
  FAIL() << msg.str();
}

std::vector<std::string> scenario_names() {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(std::string(DMPC_SOURCE_DIR) + "/scenarios"))
    if (e.path().extension() == ".textproto" && e.path().stem().string().rfind("sweep", 0) != 0)
      out.push_back(e.path().stem().string());
  std::sort(out.begin(), out.end());
  return out;
}

INSTANTIATE_TEST_SUITE_P(Scenarios, GoldenScenario, ::testing::ValuesIn(scenario_names()),
                         [](const auto& info) { return info.param; });

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]) == "--update") g_update = true;
  return RUN_ALL_TESTS();
}

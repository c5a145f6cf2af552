// Golden scenario tests: every scenario in scenarios/ is run and its event stream compared
// with the checked-in fingerprints in scenarios/golden/<name>.golden.
//
// A golden file holds the final fingerprint, the record count, the rolling fingerprint
// after every 64th record and a 12-bit digest of every record (two base-64 characters).
// On divergence the test finds the first window of 64 records whose rolling fingerprint
// differs, then the first record in it whose digest differs, and prints that record as the
// re-run produced it, with the records before it in the window (which agree). A digest
// collision (1 in 4096) would point one record late; the test says when no digest in the
// window differs and prints the whole window. Regenerate only deliberately:
//   build/tests/golden_test --update        (all)   ... --gtest_filter='*paper_crash*' --update
// What the fingerprint covers: docs/DETERMINISM.md.
#include <gtest/gtest.h>

#include <deque>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "dmpc/run/runner.hpp"
#include "dmpc/core/rng.hpp"

using namespace dmpc;

namespace {

bool g_update = false;
constexpr std::uint64_t kWindow = 64;

constexpr char kDigitChars[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

// Two characters naming 12 bits of the record's own hash (the fingerprint of it alone).
std::string record_digest(const TraceRecord& r) {
  FingerprintSink one;
  one.record(r);
  const std::uint64_t h = one.value() ^ (one.value() >> 29);
  return {kDigitChars[h & 63], kDigitChars[(h >> 6) & 63]};
}

class CheckpointSink final : public TraceSink {
 public:
  std::vector<std::string> checkpoints;
  std::vector<std::string> digests;                   // per window: 2 characters per record
  const std::vector<std::string>* golden = nullptr;  // compare on the fly if set
  std::int64_t first_bad_window = -1;
  std::vector<std::string> bad_records;               // the re-run's records in that window
  std::string bad_digests;                            // and their digests

  // The digests of the records after the last full window.
  std::string tail() const { return window_digests_; }
  const std::vector<std::string>& tail_records() const { return window_; }

 private:
  void do_record(const TraceRecord& r) override {
    fp_.record(r);
    window_digests_ += record_digest(r);
    std::ostringstream line;
    line << "#" << fp_.records() - 1 << " t=" << r.t.ns() << "ns " << r.kind << " node=" << r.node << " peer=" << r.peer
         << " a=" << r.a << " b=" << r.b << " c=" << r.c << " d=" << r.d << " cause=" << r.cause;
    for (int i = 0; i < r.nv; ++i) line << " v" << i << "=" << r.v[static_cast<std::size_t>(i)];
    window_.push_back(line.str());
    if (fp_.records() % kWindow == 0) {
      const std::size_t k = checkpoints.size();
      checkpoints.push_back(fp_.hex());
      digests.push_back(window_digests_);
      if (golden && first_bad_window < 0 && (k >= golden->size() || (*golden)[k] != checkpoints.back())) {
        first_bad_window = static_cast<std::int64_t>(k);
        bad_records.assign(window_.begin(), window_.end());
        bad_digests = window_digests_;
      }
      window_.clear();
      window_digests_.clear();
    }
  }
  FingerprintSink fp_;
  std::vector<std::string> window_;
  std::string window_digests_;
};

struct Golden {
  std::string fingerprint;
  std::uint64_t records = 0;
  std::vector<std::string> checkpoints;
  std::vector<std::string> digests;  // per window
  std::string tail;                  // digests after the last full window
};

// Prints the first record whose digest differs from the golden one, with the agreeing
// records before it; or the whole window if every digest agrees (a collision).
void describe_divergence(std::ostream& msg, std::uint64_t first_index, const std::vector<std::string>& records,
                         const std::string& now, const std::string& then) {
  std::size_t bad = records.size();
  for (std::size_t i = 0; i < records.size(); ++i)
    if (2 * i + 2 > then.size() || now.compare(2 * i, 2, then, 2 * i, 2) != 0) {
      bad = i;
      break;
    }
  if (bad == records.size()) {
    msg << "first divergent event: among records [" << first_index << ", " << first_index + records.size()
        << ") (no record digest differs: a digest collision); the re-run's records there:\n";
    for (const auto& l : records) msg << "  " << l << "\n";
    return;
  }
  msg << "first divergent event: record #" << first_index + bad << "; the re-run has\n  " << records[bad] << "\n";
  const std::size_t from = bad >= 5 ? bad - 5 : 0;
  if (bad > 0) msg << "preceded by these records, which match the golden digests:\n";
  for (std::size_t i = from; i < bad; ++i) msg << "  " << records[i] << "\n";
}

std::string golden_path(const std::string& name) { return std::string(DMPC_SOURCE_DIR) + "/scenarios/golden/" + name + ".golden"; }

Golden parse_golden(std::istream& in) {
  Golden g;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "fingerprint") ls >> g.fingerprint;
    else if (key == "records") ls >> g.records;
    else if (key == "window") continue;
    else if (key == "tail") ls >> g.tail;
    else {
      std::string h, d;
      ls >> h >> d;
      g.checkpoints.push_back(h);
      g.digests.push_back(d);
    }
  }
  return g;
}

bool read_golden(const std::string& path, Golden& g) {
  std::ifstream in(path);
  if (!in) return false;
  g = parse_golden(in);
  return true;
}

// Runs the scenario; its golden text (format above) and its comparison with `g` (empty if
// it matches, else the report).
struct Outcome {
  study::RunResult result;
  std::string golden_text;
  std::string report;
};

Outcome run_against(const study::RunConfig& rc, const Golden* g, const std::string& name, unsigned threads = 1) {
  CheckpointSink sink;
  if (g) sink.golden = &g->checkpoints;
  study::RunOptions opt;
  opt.extra_sink = &sink;
  opt.threads = threads;
  Outcome out;
  out.result = study::run_scenario(rc, opt);
  const study::RunResult& r = out.result;
  std::ostringstream o;
  o << "# golden fingerprints of scenarios/" << name << ".textproto; regenerate only with: build/tests/golden_test --update\n"
    << "fingerprint " << r.fingerprint << "\nrecords " << r.trace_records << "\nwindow " << kWindow << "\n";
  for (std::size_t k = 0; k < sink.checkpoints.size(); ++k)
    o << (k + 1) * kWindow << " " << sink.checkpoints[k] << " " << sink.digests[k] << "\n";
  o << "tail " << sink.tail() << "\n";
  out.golden_text = o.str();
  if (!g || (r.fingerprint == g->fingerprint && r.trace_records == g->records)) return out;
  std::ostringstream msg;
  msg << name << ": fingerprint " << r.fingerprint << " (" << r.trace_records << " records), golden " << g->fingerprint << " ("
      << g->records << " records)\n";
  if (sink.first_bad_window >= 0) {
    const auto w = static_cast<std::size_t>(sink.first_bad_window);
    describe_divergence(msg, w * kWindow, sink.bad_records, sink.bad_digests, w < g->digests.size() ? g->digests[w] : g->tail);
  } else {
    const std::size_t w = sink.checkpoints.size();
    const std::string then = w < g->digests.size() ? g->digests[w] : g->tail;
    if (then.size() > sink.tail().size() && then.compare(0, sink.tail().size(), sink.tail()) == 0)
      msg << "the re-run ends early: after record #" << r.trace_records - 1 << " the golden run goes on\n";
    else
      describe_divergence(msg, w * kWindow, sink.tail_records(), sink.tail(), then);
  }
  msg << "If the change is intended: build/tests/golden_test --gtest_filter='*" << name << "*' --update";
  out.report = msg.str();
  return out;
}


class GoldenScenario : public ::testing::TestWithParam<std::string> {};

TEST_P(GoldenScenario, EventStreamMatchesTheCheckedInFingerprint) {
  const std::string name = GetParam();
  const std::string path = golden_path(name);
  Golden g;
  const bool have = read_golden(path, g);
  const study::RunConfig rc = study::load_scenario(std::string(DMPC_SOURCE_DIR) + "/scenarios/" + name + ".textproto");
  if (g_update) {
    const Outcome o = run_against(rc, nullptr, name);
    std::filesystem::create_directories(std::filesystem::path(path).parent_path());
    study::write_file_atomic(path, o.golden_text);
    std::printf("updated %s: %s, %llu records\n", path.c_str(), o.result.fingerprint.c_str(),
                static_cast<unsigned long long>(o.result.trace_records));
    return;
  }
  ASSERT_TRUE(have) << path << " is missing; create it with: build/tests/golden_test --update";
  const Outcome o = run_against(rc, &g, name);
  EXPECT_TRUE(o.report.empty()) << o.report;
}

// --threads N gives the stream of --threads 1, which the golden file holds: every record's
// digest, every window's rolling fingerprint (docs/DETERMINISM.md, "Multi-core runs").
TEST_P(GoldenScenario, TwoAndThreeThreadsGiveTheGoldenStreamOfOneThread) {
  const std::string name = GetParam();
  Golden g;
  if (g_update || !read_golden(golden_path(name), g)) GTEST_SKIP() << "no golden file to compare with";
  const study::RunConfig rc = study::load_scenario(std::string(DMPC_SOURCE_DIR) + "/scenarios/" + name + ".textproto");
  for (unsigned threads : {2u, 3u}) {
    const Outcome o = run_against(rc, &g, name, threads);
    EXPECT_TRUE(o.report.empty()) << "--threads " << threads << ": " << o.report;
  }
}

// The report names exactly the first record that differs. Reference: the two runs' record
// streams side by side (MemorySink), first index whose single-record fingerprint differs.
std::size_t first_difference(const study::RunConfig& a, const study::RunConfig& b) {
  auto records = [](const study::RunConfig& rc) {
    struct Hashes final : TraceSink {
      std::vector<std::uint64_t> h;
      void do_record(const TraceRecord& r) override {
        FingerprintSink one;
        one.record(r);
        h.push_back(one.value());
      }
    } s;
    study::RunOptions opt;
    opt.extra_sink = &s;
    study::run_scenario(rc, opt);
    return s.h;
  };
  const auto x = records(a), y = records(b);
  std::size_t i = 0;
  while (i < x.size() && i < y.size() && x[i] == y[i]) ++i;
  return i;
}

TEST(GoldenReport, NamesTheFirstDivergentRecord) {
  const std::string file = std::string(DMPC_SOURCE_DIR) + "/scenarios/paper_crash.textproto";
  const study::RunConfig base = study::load_scenario(file, {{"duration_s", "2"}, {"faults[0].t_s", "1.5"}});
  std::istringstream text(run_against(base, nullptr, "t").golden_text);
  const Golden g = parse_golden(text);
  EXPECT_TRUE(run_against(base, &g, "t").report.empty()) << "a run matches its own golden";
  // Robot 3 crashes at 1.23 s instead of 1.5 s: the streams agree until then.
  const study::RunConfig other = study::load_scenario(file, {{"duration_s", "2"}, {"faults[0].t_s", "1.23"}});
  const std::size_t n = first_difference(base, other);
  ASSERT_GT(n, 64u) << "the divergence is past the first window (the test wants a mid-stream one)";
  const std::string report = run_against(other, &g, "t").report;
  EXPECT_NE(report.find("first divergent event: record #" + std::to_string(n) + ";"), std::string::npos) << report;
  EXPECT_NE(report.find("#" + std::to_string(n) + " t="), std::string::npos) << "it prints the record itself";
  // A run cut short: every record it has agrees.
  const study::RunConfig shorter = study::load_scenario(file, {{"duration_s", "1.6"}, {"faults[0].t_s", "1.5"}});
  const std::string cut = run_against(shorter, &g, "t").report;
  EXPECT_NE(cut.find("the re-run ends early"), std::string::npos) << cut;
}

std::vector<std::string> scenario_names() {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(std::string(DMPC_SOURCE_DIR) + "/scenarios"))
    // Sweep files are not scenarios; the swarms are too large for a golden test
    // (threads_test.cpp runs swarm_100 short).
    if (e.path().extension() == ".textproto" && e.path().stem().string().rfind("sweep", 0) != 0 &&
        e.path().stem().string().rfind("swarm", 0) != 0)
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

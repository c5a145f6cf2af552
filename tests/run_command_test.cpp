// dmpcsim run (and replay --network-from-log) as a user runs it: what the summary records
// about the run (issue #29, items 3 to 5), through the built binary.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "dmpc/run/summary.hpp"

namespace fs = std::filesystem;
namespace study = dmpc::study;

namespace {

std::string read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string paper() { return std::string(DMPC_SOURCE_DIR) + "/scenarios/paper.textproto"; }

std::string fresh_dir(const std::string& name) {
  const std::string d = testing::TempDir() + "/run_command_" + name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Runs `sh -c SCRIPT` (DMPCSIM is the binary); stdout and stderr to files of `dir`.
int sh(const std::string& dir, const std::string& script, std::string* out = nullptr, std::string* err = nullptr) {
  const std::string o = dir + "/stdout.txt", e = dir + "/stderr.txt";
  const std::string cmd = "DMPCSIM='" + std::string(DMPCSIM_BIN) + "'; " + script;
  std::ofstream(dir + "/script.sh") << cmd << "\n";
  const int st = std::system(("sh " + dir + "/script.sh >" + o + " 2>" + e).c_str());
  if (out) *out = read(o);
  if (err) *err = read(e);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

}  // namespace

TEST(RunSummary, RecordsTheOverridesTheEffectiveScenarioAndTheBuild) {
  // `run paper --set admm.n_max=1` gave "scenario": "paper" and nothing else: a summary
  // read alone could not say that n_max was 1. Now: the overrides in order, the effective
  // text (which has n_max 1) with its hash, and the version and revision --version names.
  const std::string d = fresh_dir("provenance");
  std::string out, err;
  ASSERT_EQ(sh(d, "$DMPCSIM run " + paper() + " --set admm.n_max=1 --set duration_s=1 --quiet --summary " + d + "/s.json", &out, &err), 0) << err;
  const dmpc::summary::Summary s = study::parse_summary_json(read(d + "/s.json"), "s.json");
  ASSERT_EQ(s.provenance().overrides_size(), 2);
  EXPECT_EQ(s.provenance().overrides(0), "admm.n_max=1");
  EXPECT_EQ(s.provenance().overrides(1), "duration_s=1");
  const std::string& text = s.provenance().scenario_text();
  EXPECT_NE(text.find("n_max: 1"), std::string::npos) << text;
  EXPECT_NE(text.find("duration_s: 1"), std::string::npos) << text;
  EXPECT_EQ(s.provenance().scenario_fnv1a(), study::fnv1a_hex(text));
  EXPECT_EQ(s.provenance().origin(), "run");
  ASSERT_EQ(sh(d, "$DMPCSIM --version", &out, &err), 0) << err;
  ASSERT_FALSE(s.provenance().dmpcsim_version().empty());
  ASSERT_FALSE(s.provenance().git_revision().empty());
  EXPECT_EQ(out.rfind("dmpcsim " + s.provenance().dmpcsim_version() + " (git " + s.provenance().git_revision() + ",", 0), 0u) << out;
  // Another override, another effective scenario: another hash.
  ASSERT_EQ(sh(d, "$DMPCSIM run " + paper() + " --set admm.n_max=2 --set duration_s=1 --quiet --summary " + d + "/t.json", &out, &err), 0) << err;
  EXPECT_NE(study::parse_summary_json(read(d + "/t.json"), "t.json").provenance().scenario_fnv1a(), s.provenance().scenario_fnv1a());
}

TEST(RunSummary, ReplayNetworkFromLogRecordsItsOverridesAndOrigin) {
  const std::string d = fresh_dir("replay_provenance");
  std::string err;
  ASSERT_EQ(sh(d, "$DMPCSIM run " + paper() + " --set duration_s=1 --quiet --db " + d + "/run.sqlite", nullptr, &err), 0) << err;
  ASSERT_EQ(sh(d, "$DMPCSIM replay " + d + "/run.sqlite --network-from-log --set admm.n_max=1 --quiet --summary " + d + "/r.json", nullptr, &err), 0)
      << err;
  const dmpc::summary::Summary s = study::parse_summary_json(read(d + "/r.json"), "r.json");
  ASSERT_EQ(s.provenance().overrides_size(), 1);
  EXPECT_EQ(s.provenance().overrides(0), "admm.n_max=1");
  EXPECT_EQ(s.provenance().origin(), "network-from-log");
  EXPECT_NE(s.provenance().scenario_text().find("n_max: 1"), std::string::npos) << s.provenance().scenario_text();
}

TEST(RunSummary, SimTimeIsTheDurationAndTheDrainOfMessagesInFlightIsApart) {
  // duration 2 s and a latency of 0.35 s: the last beacons are delivered 0.35 s after
  // the last cycle began, so the clock ends 0.25 s after the end (as 20.25 for 20 s).
  const std::string d = fresh_dir("drain");
  std::string err;
  ASSERT_EQ(sh(d, "$DMPCSIM run " + paper() + " --set duration_s=2 --set 'network.latency={base_s: 0.35}' --quiet --summary " + d + "/s.json",
               nullptr, &err),
            0)
      << err;
  const dmpc::summary::Summary s = study::parse_summary_json(read(d + "/s.json"), "s.json");
  EXPECT_EQ(s.sim_time_s(), 2.0);
  EXPECT_GT(s.drain_s(), 0.0);
  EXPECT_LE(s.drain_s(), 0.35);
  EXPECT_FALSE(s.interrupted());
}

TEST(RunSummary, AnInterruptedRunWritesItsPartialSummaryMarkedInterrupted) {
  // SIGINT mid-run: exit status 130, and --summary holds the run up to then, marked.
  const std::string d = fresh_dir("interrupt");
  std::string out, err;
  const int st = sh(d, "$DMPCSIM run " + paper() + " --set duration_s=3000 --quiet --summary " + d +
                           "/s.json & pid=$!; sleep 2; kill -INT $pid; wait $pid; echo status $?",
                    &out, &err);
  ASSERT_EQ(st, 0) << err;
  EXPECT_NE(out.find("status 130"), std::string::npos) << out << err;
  EXPECT_NE(err.find("\"interrupted\": true"), std::string::npos) << err;
  ASSERT_TRUE(fs::exists(d + "/s.json")) << err;
  const dmpc::summary::Summary s = study::parse_summary_json(read(d + "/s.json"), "s.json");
  EXPECT_TRUE(s.interrupted());
  EXPECT_GT(s.sim_time_s(), 0.0);
  EXPECT_LT(s.sim_time_s(), 3000.0);
  EXPECT_EQ(s.provenance().overrides(0), "duration_s=3000");
}

TEST(RunSummary, MeasuredComputeTimeIsWarnedOnStderrAndInTheSummary) {
  const std::string d = fresh_dir("measured");
  std::string err;
  ASSERT_EQ(sh(d, "$DMPCSIM run " + paper() + " --set duration_s=1 --set timing.compute_time=measured --quiet --summary " + d + "/s.json",
               nullptr, &err),
            0)
      << err;
  EXPECT_NE(err.find("dmpcsim run: warning: timing.compute_time: \"measured\""), std::string::npos) << err;
  const dmpc::summary::Summary s = study::parse_summary_json(read(d + "/s.json"), "s.json");
  // Exactly one warning says so. (Measured solve times on a loaded machine can overrun
  // cycles, and the run may then warn about its consensus too: that one is not counted.)
  int measured = 0;
  for (const auto& w : s.warnings())
    if (w.rfind("timing.compute_time: \"measured\"", 0) == 0) {
      ++measured;
      EXPECT_NE(w.find("not reproducible"), std::string::npos) << w;
    }
  EXPECT_EQ(measured, 1);
}

TEST(RunCommand, DashReadsTheScenarioFromStandardInput) {
  const std::string d = fresh_dir("stdin");
  std::string out, err;
  ASSERT_EQ(sh(d, "$DMPCSIM run - --set duration_s=1 --quiet --summary - < " + paper(), &out, &err), 0) << err;
  const dmpc::summary::Summary s = study::parse_summary_json(out, "stdout");
  EXPECT_EQ(s.scenario(), "paper");
  EXPECT_EQ(s.sim_time_s(), 1.0);
  // Errors name <stdin>:LINE:COL; exit status 2.
  EXPECT_EQ(sh(d, "printf 'name: \"t\"\\nrobots {\\n' | $DMPCSIM run - --quiet", &out, &err), 2);
  EXPECT_EQ(err, "dmpcsim run: error: <stdin>:2:8: robots: '{' is never closed: the input ends before its '}'\n");
  EXPECT_EQ(sh(d, "printf 'duration_s: -1\\n' | $DMPCSIM run - --quiet", &out, &err), 2);
  EXPECT_EQ(err.rfind("dmpcsim run: error: <stdin>:1:1: duration_s:", 0), 0u) << err;
}

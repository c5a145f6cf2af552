// --threads N: the event stream of --threads 1 at any N (docs/DETERMINISM.md, "Multi-core
// runs"). The golden scenarios are checked record by record in golden_test.cpp; here the
// 100-robot swarm, where every batch holds many solves, and the command line.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "dmpc/run/runner.hpp"

using namespace dmpc;

namespace {

std::string scenario_file(const std::string& name) { return std::string(DMPC_SOURCE_DIR) + "/scenarios/" + name; }

study::RunResult run_with(const study::RunConfig& rc, unsigned threads) {
  study::RunOptions opt;
  opt.threads = threads;
  return study::run_scenario(rc, opt);
}

int exit_status(const std::string& cmd) {
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

std::string read_all(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST(Threads, TheHundredRobotSwarmGivesTheSameFingerprintOnOneTwoAndThreeThreads) {
  const study::RunConfig rc = study::load_scenario(scenario_file("swarm_100.textproto"), {{"duration_s", "1.5"}});
  const study::RunResult one = run_with(rc, 1);
  ASSERT_GT(one.solves, 100u * 10u) << "every robot solves in every cycle";
  for (unsigned threads : {2u, 3u}) {
    const study::RunResult r = run_with(rc, threads);
    EXPECT_EQ(r.fingerprint, one.fingerprint) << threads << " threads";
    EXPECT_EQ(r.trace_records, one.trace_records);
    EXPECT_EQ(r.events, one.events);
    EXPECT_EQ(r.solves, one.solves);
    EXPECT_EQ(r.metrics.min_distance, one.metrics.min_distance);
  }
}

TEST(Threads, TheRunCommandTakesThreadsAndPrintsTheFingerprintOfOneThread) {
  const auto dir = std::filesystem::temp_directory_path() / ("dmpc-threads-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string base = std::string(DMPCSIM_BIN) + " run " + scenario_file("paper_loss10.textproto") + " --set duration_s=2 --quiet";
  ASSERT_EQ(exit_status(base + " --summary " + (dir / "one.json").string()), 0);
  ASSERT_EQ(exit_status(base + " --threads 2 --summary " + (dir / "two.json").string()), 0);
  const auto fingerprint = [](const std::string& json) {
    const auto at = json.find("\"fingerprint\"");
    return at == std::string::npos ? std::string() : json.substr(at, 40);
  };
  const std::string one = fingerprint(read_all((dir / "one.json").string()));
  ASSERT_FALSE(one.empty());
  EXPECT_EQ(fingerprint(read_all((dir / "two.json").string())), one);
  EXPECT_EQ(exit_status(base + " --threads 0 2>/dev/null"), 2) << "at least one thread";
  std::filesystem::remove_all(dir);
}

TEST(Threads, ReplayOfOneRobotRefusesThreadsInsteadOfIgnoringThem) {
  const auto dir = std::filesystem::temp_directory_path() / ("dmpc-threads-robot-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string db = (dir / "run.sqlite").string();
  ASSERT_EQ(exit_status(std::string(DMPCSIM_BIN) + " run " + scenario_file("paper.textproto") + " --set duration_s=1 --quiet --db " + db), 0);
  const std::string replay = std::string(DMPCSIM_BIN) + " replay " + db + " --robot 0";
  EXPECT_EQ(exit_status(replay + " > /dev/null"), 0);
  EXPECT_EQ(exit_status(replay + " --threads 2 > /dev/null 2>&1"), 2);
  std::filesystem::remove_all(dir);
}

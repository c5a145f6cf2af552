// Log levels (dmpcsim run --db-level full|states|summary; docs/EVENTLOG.md, "Log levels"),
// through the command line: what each level keeps, that it matches the full log, and that
// what a level cannot serve is refused with the level it needs named.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "dmpc/eventlog/sqlite.hpp"

using dmpc::eventlog::Database;
using dmpc::eventlog::Statement;

namespace {

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("dmpc-level-" + std::to_string(::getpid()) + "-" + name)).string();
}

struct Output {
  int status;
  std::string text;  // stdout and stderr
};

Output dmpcsim(const std::string& args) {
  const std::string cmd = std::string(DMPCSIM_BIN) + " " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  Output o{-1, ""};
  char buf[4096];
  while (std::size_t n = std::fread(buf, 1, sizeof buf, p)) o.text.append(buf, n);
  const int st = ::pclose(p);
  o.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return o;
}

std::int64_t count(Database& db, const std::string& sql) {
  Statement q(db, sql);
  EXPECT_TRUE(q.step()) << sql;
  return q.get_int(0);
}

std::string text(Database& db, const std::string& sql) {
  Statement q(db, sql);
  EXPECT_TRUE(q.step()) << sql;
  return q.is_null(0) ? "NULL" : q.get_text(0);
}

// The summary without its measured wall-clock fields (wall_s, solves.*_s).
const std::string kSummary = "json_remove(summary_json, '$.wall_s', '$.solves.mean_s', '$.solves.p99_s', '$.solves.max_s')";

// One run of paper_loss10 (losses, so that every fate table has more than deliveries) at
// each level, logged once for the whole suite.
class LogLevels : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    for (const char* level : {"default", "full", "states", "summary"}) {
      const std::string path = log(level);
      const std::string opt = std::string(level) == "default" ? "" : std::string(" --db-level ") + level;
      const Output o = dmpcsim("run " + std::string(DMPC_SOURCE_DIR) + "/scenarios/paper_loss10.textproto --set duration_s=4 --quiet --db " +
                               path + opt);
      ASSERT_EQ(o.status, 0) << o.text;
    }
  }
  static void TearDownTestSuite() {
    for (const char* level : {"default", "full", "states", "summary"}) {
      std::error_code ec;
      for (const char* s : {"", "-wal", "-shm"}) std::filesystem::remove(log(level) + s, ec);
    }
  }
  static std::string log(const std::string& level) { return temp_path(level + ".sqlite"); }
  // `sql` returns the same rows on the full log (main) and on the log of `level` (attached as l).
  static std::int64_t differing_rows(const std::string& level, const std::string& main_sql, const std::string& level_sql) {
    Database db(log("full"), Database::Mode::read_only);
    db.exec("ATTACH '" + log(level) + "' AS l");
    return count(db, "SELECT count(*) FROM (" + main_sql + " EXCEPT " + level_sql + ")") +
           count(db, "SELECT count(*) FROM (" + level_sql + " EXCEPT " + main_sql + ")");
  }
};

TEST_F(LogLevels, TheDefaultLevelIsFullAndWritesTheSameTablesAsAnExplicitFull) {
  Database d(log("default"), Database::Mode::read_only);
  EXPECT_EQ(text(d, "SELECT db_level FROM run"), "full");
  for (const std::string t : {"records", "broadcasts", "arrivals", "states", "field_grid", "robots", "message_counts"})
    EXPECT_EQ(differing_rows("default", "SELECT * FROM " + t, "SELECT * FROM l." + t), 0) << t;
  EXPECT_EQ(differing_rows("default", "SELECT cycle, iteration, robot, event_seq, primal_residual_m_s, cost FROM admm",
                           "SELECT cycle, iteration, robot, event_seq, primal_residual_m_s, cost FROM l.admm"), 0);
  EXPECT_EQ(differing_rows("default", "SELECT fingerprint, events, db_level FROM run", "SELECT fingerprint, events, db_level FROM l.run"), 0);
  EXPECT_EQ(count(d, "SELECT count(*) FROM message_counts"), 0);
  EXPECT_GT(count(d, "SELECT count(*) FROM broadcasts"), 0);
}

TEST_F(LogLevels, StatesKeepsEveryRecordButMessagesUnderTheSameSequenceNumbers) {
  Database s(log("states"), Database::Mode::read_only);
  EXPECT_EQ(text(s, "SELECT db_level FROM run"), "states");
  EXPECT_EQ(count(s, "SELECT count(*) FROM broadcasts") + count(s, "SELECT count(*) FROM arrivals"), 0);
  EXPECT_GT(count(s, "SELECT count(*) FROM states"), 0);
  for (const std::string t : {"records", "states", "field_grid", "robots", "topology"})
    EXPECT_EQ(differing_rows("states", "SELECT * FROM " + t, "SELECT * FROM l." + t), 0) << t;
  EXPECT_EQ(differing_rows("states", "SELECT cycle, iteration, robot, event_seq, t_ns, primal_residual_m_s, dual_residual_m_s, cost, status FROM admm",
                           "SELECT cycle, iteration, robot, event_seq, t_ns, primal_residual_m_s, dual_residual_m_s, cost, status FROM l.admm"), 0);
  EXPECT_EQ(differing_rows("states", "SELECT fingerprint, events, " + kSummary + " FROM run",
                           "SELECT fingerprint, events, " + kSummary + " FROM l.run"), 0);
}

TEST_F(LogLevels, StatesCountsEveryBroadcastAndDecisionPerCycleKindEdgeAndFate) {
  // Decisions per (cycle, kind, src, dst, fate), out_of_range per sender only; broadcasts per (cycle, kind, src).
  EXPECT_EQ(differing_rows("states",
                           "SELECT b.cycle, b.kind, b.src, CASE WHEN f.name = 'out_of_range' THEN NULL ELSE r.dst END, r.fate, "
                           "count(*), sum(b.size_bytes) FROM receptions r JOIN broadcasts b ON b.event_seq = r.tx_seq "
                           "JOIN fates f ON f.fate = r.fate GROUP BY 1, 2, 3, 4, 5",
                           "SELECT cycle, kind, src, dst, fate, sum(messages), sum(bytes) FROM l.message_counts "
                           "WHERE fate IS NOT NULL GROUP BY 1, 2, 3, 4, 5"), 0);
  EXPECT_EQ(differing_rows("states", "SELECT cycle, kind, src, count(*), sum(size_bytes) FROM broadcasts GROUP BY 1, 2, 3",
                           "SELECT cycle, kind, src, sum(messages), sum(bytes) FROM l.message_counts WHERE fate IS NULL GROUP BY 1, 2, 3"),
            0);
  Database s(log("states"), Database::Mode::read_only);
  EXPECT_GT(count(s, "SELECT count(*) FROM message_counts m JOIN fates f ON f.fate = m.fate WHERE f.name = 'random_loss'"), 0);
}

TEST_F(LogLevels, StatesStoresARowPerCycleEdgeAndFateWithTheRecordsAndBytesOfEachKind) {
  // edge_counts itself (not only the view message_counts): one row per (cycle, src, dst, fate),
  // out_of_range per sender, the broadcasts with dst and fate NULL; per kind (beacon 1, update
  // 2, consensus 3) the records and their bytes. No latency spans two cycles in this scenario,
  // so that each key has one row.
  const std::string per_kind =
      "sum(b.kind = 1), sum((b.kind = 1) * b.size_bytes), sum(b.kind = 2), sum((b.kind = 2) * b.size_bytes), "
      "sum(b.kind = 3), sum((b.kind = 3) * b.size_bytes)";
  EXPECT_EQ(differing_rows("states",
                           "SELECT * FROM (SELECT b.cycle, b.src, CASE WHEN f.name = 'out_of_range' THEN NULL ELSE r.dst END, r.fate, " +
                               per_kind +
                               " FROM receptions r JOIN broadcasts b ON b.event_seq = r.tx_seq JOIN fates f ON f.fate = r.fate "
                               "GROUP BY 1, 2, 3, 4 UNION ALL SELECT b.cycle, b.src, NULL, NULL, " + per_kind +
                               " FROM broadcasts b GROUP BY 1, 2)",
                           "SELECT cycle, src, dst, fate, beacons, beacon_bytes, updates, update_bytes, consensus, consensus_bytes "
                           "FROM l.edge_counts"),
            0);
  Database s(log("states"), Database::Mode::read_only);
  EXPECT_EQ(count(s, "SELECT count(*) FROM edge_counts"),
            count(s, "SELECT count(*) FROM (SELECT DISTINCT cycle, src, dst, fate FROM edge_counts)"));
  // A third of the rows of one per kind: the view has a row per kind with records.
  EXPECT_GT(count(s, "SELECT count(*) FROM message_counts"), 2 * count(s, "SELECT count(*) FROM edge_counts"));
}

TEST_F(LogLevels, RobotCyclesIsTheSameFromTheCountsOfStatesAsFromTheMessagesOfFull) {
  EXPECT_EQ(differing_rows("states", "SELECT * FROM robot_cycles", "SELECT * FROM l.robot_cycles"), 0);
  Database s(log("states"), Database::Mode::read_only);
  EXPECT_GT(count(s, "SELECT sum(updates_expected - updates_received) FROM robot_cycles"), 0);
}

TEST_F(LogLevels, SummaryKeepsTheRunRowRobotsAndPerRobotResultsOnly) {
  Database m(log("summary"), Database::Mode::read_only);
  EXPECT_EQ(text(m, "SELECT db_level FROM run"), "summary");
  EXPECT_EQ(text(m, "SELECT status FROM run"), "finished");
  for (const std::string t : {"records", "broadcasts", "arrivals", "states", "admm", "message_counts", "field_grid"})
    EXPECT_EQ(count(m, "SELECT count(*) FROM " + t), 0) << t;
  EXPECT_EQ(count(m, "SELECT count(*) FROM robots"), 8);
  EXPECT_EQ(count(m, "SELECT count(*) FROM robot_convergence"), 8);
  EXPECT_EQ(differing_rows("summary", "SELECT fingerprint, events, scenario_text, " + kSummary + " FROM run",
                           "SELECT fingerprint, events, scenario_text, " + kSummary + " FROM l.run"), 0);
}

TEST_F(LogLevels, ReplayAndExportRefuseALowerLevelNamingTheLevelNeeded) {
  const std::string out = temp_path("refused.sqlite"), dir = temp_path("refused-csv");
  for (const std::string level : {"states", "summary"}) {
    for (const std::string args : {"replay " + log(level) + " --verify", "replay " + log(level) + " --robot 1",
                                   "replay " + log(level) + " --network-from-log --quiet --db " + out,
                                   "export " + log(level) + " --csv " + dir}) {
      const Output o = dmpcsim(args);
      EXPECT_EQ(o.status, 2) << args << "\n" << o.text;
      EXPECT_NE(o.text.find("needs a log of level 'full'"), std::string::npos) << o.text;
      EXPECT_NE(o.text.find("this log is of level '" + level + "'"), std::string::npos) << o.text;
    }
    EXPECT_FALSE(std::filesystem::exists(out));  // nothing written
    EXPECT_FALSE(std::filesystem::exists(dir));
  }
  EXPECT_EQ(dmpcsim("replay " + log("full") + " --verify").status, 0);
}

TEST_F(LogLevels, ExportKeptOnlyWritesTheTablesALevelKeeps) {
  const std::string dir = temp_path("kept-csv");
  const Output o = dmpcsim("export " + log("states") + " --csv " + dir + " --kept-only");
  ASSERT_EQ(o.status, 0) << o.text;
  for (const char* f : {"trajectories.csv", "residuals.csv", "run.csv", "robots.csv", "topology.csv", "message_counts.csv"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
  EXPECT_FALSE(std::filesystem::exists(dir + "/message_fates.csv"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/events.csv"));
  std::filesystem::remove_all(dir);
}

TEST_F(LogLevels, AnUnknownLevelOrALevelWithoutDbIsAUsageError) {
  const std::string sc = std::string(DMPC_SOURCE_DIR) + "/scenarios/paper.textproto --set duration_s=1 --quiet";
  const Output unknown = dmpcsim("run " + sc + " --db " + temp_path("x.sqlite") + " --db-level messages");
  EXPECT_EQ(unknown.status, 2);
  EXPECT_NE(unknown.text.find("--db-level"), std::string::npos) << unknown.text;
  EXPECT_FALSE(std::filesystem::exists(temp_path("x.sqlite")));
  const Output alone = dmpcsim("run " + sc + " --db-level states");
  EXPECT_EQ(alone.status, 2);
  EXPECT_NE(alone.text.find("--db-level states needs --db"), std::string::npos) << alone.text;
}

}  // namespace

// The shared radio channel's rows (docs/EVENTLOG.md): one air.frame per frame at level
// full, in agreement with the messages and with the per-cycle channel.sample rows, which
// both full and states keep, the same.
TEST(ChannelRows, FramesAgreeWithTheMessagesAndTheCycleRowsAndStatesKeepsOnlyTheCycleRows) {
  const std::string full = temp_path("wifi-full.sqlite"), states = temp_path("wifi-states.sqlite");
  for (const auto& [path, level] : {std::pair{full, "full"}, std::pair{states, "states"}}) {
    const Output o = dmpcsim("run " + std::string(DMPC_SOURCE_DIR) + "/scenarios/paper_wifi.textproto --set duration_s=3 --quiet --db " +
                             path + " --db-level " + level);
    ASSERT_EQ(o.status, 0) << o.text;
  }
  {
    Database db(full, Database::Mode::read_only);
    // Every broadcast went on the air once (no sender was down, no queue was full).
    EXPECT_EQ(count(db, "SELECT count(*) FROM air_frames"), count(db, "SELECT count(*) FROM broadcasts"));
    EXPECT_EQ(count(db, "SELECT count(*) FROM air_frames a JOIN broadcasts b ON b.id = a.id "
                        "WHERE b.src <> a.src OR b.cycle <> a.cycle OR b.kind <> a.kind OR a.t_start_ns < b.t_ns"), 0);
    EXPECT_EQ(count(db, "SELECT count(*) FROM air_frames WHERE bytes_on_air <> (SELECT size_bytes FROM broadcasts b WHERE b.id = air_frames.id) + 36"), 0);
    EXPECT_EQ(count(db, "SELECT count(*) FROM air_frames WHERE backoff_slots NOT BETWEEN 0 AND 15 OR t_end_ns <= t_start_ns"), 0);
    EXPECT_GT(count(db, "SELECT count(*) FROM air_frames WHERE backoff_slots > 0"), 0);
    // The frames' neighbours lost to the traffic are the decisions collision and preamble_missed.
    EXPECT_EQ(count(db, "SELECT sum(lost_to_traffic) FROM air_frames"),
              count(db, "SELECT count(*) FROM receptions r JOIN fates f ON f.fate = r.fate WHERE f.name IN ('collision', 'preamble_missed')"));
    EXPECT_GT(count(db, "SELECT sum(lost_to_traffic) FROM air_frames"), 0);
    // A cycle row counts the frames that went on the air in its cycle, and those of them lost.
    EXPECT_EQ(count(db, "SELECT count(*) FROM (SELECT t_start_ns / 100000000 AS c, src, count(*) AS n FROM air_frames GROUP BY 1, 2) a "
                        "LEFT JOIN channel_cycles k ON k.cycle = a.c AND k.robot = a.src WHERE k.frames_sent IS NOT a.n"), 0);
    EXPECT_EQ(count(db, "SELECT sum(frames_sent) FROM channel_cycles"), count(db, "SELECT count(*) FROM air_frames"));
    EXPECT_EQ(count(db, "SELECT sum(frames_collided) FROM channel_cycles"), count(db, "SELECT count(*) FROM air_frames WHERE lost_to_traffic > 0"));
    EXPECT_EQ(count(db, "SELECT count(*) FROM channel_cycles"), 30 * 8);
    EXPECT_EQ(count(db, "SELECT count(*) FROM channel_cycles WHERE busy_fraction <= 0 OR busy_fraction > 1 OR busy_ns <> CAST(round(busy_fraction * 1e8) AS INTEGER)"), 0);
  }
  Database s(states, Database::Mode::read_only);
  EXPECT_EQ(count(s, "SELECT count(*) FROM air_frames"), 0);
  Database db(full, Database::Mode::read_only);
  db.exec("ATTACH '" + states + "' AS l");
  EXPECT_EQ(count(db, "SELECT count(*) FROM (SELECT * FROM channel_cycles EXCEPT SELECT * FROM l.channel_cycles)"), 0);
  EXPECT_EQ(count(db, "SELECT count(*) FROM l.channel_cycles"), 30 * 8);
  std::error_code ec;
  for (const auto& p : {full, states})
    for (const char* x : {"", "-wal", "-shm"}) std::filesystem::remove(p + x, ec);
}

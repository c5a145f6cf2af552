// Tests of the SQLite event log: schema round trip, transactions, crash safety,
// verification by re-execution, export.
#include <algorithm>
#include <cmath>
#include <set>
#include <tuple>
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <filesystem>
#include <sstream>
#include <thread>

#include "dmpc/replay/replay.hpp"
#include "dmpc/core/trace_kinds.hpp"
#include "dmpc/eventlog/writer.hpp"

using namespace dmpc;
using namespace dmpc::eventlog;

namespace {
std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("dmpc-test-" + std::to_string(::getpid()) + "-" + name)).string();
}
std::string scenario_file(const std::string& name) { return std::string(DMPC_SOURCE_DIR) + "/scenarios/" + name; }

std::int64_t count(Database& db, const std::string& sql) {
  Statement q(db, sql);
  EXPECT_TRUE(q.step());
  return q.get_int(0);
}

// Runs dmpcsim in a child process and sends `sig` after `delay`.
int run_and_signal(const std::vector<std::string>& args, int sig, std::chrono::milliseconds delay) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> argv;
    std::string bin = DMPCSIM_BIN;
    argv.push_back(bin.data());
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(bin.c_str(), argv.data());
    _exit(127);
  }
  std::this_thread::sleep_for(delay);
  kill(pid, sig);
  int status = 0;
  waitpid(pid, &status, 0);
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 128 + WTERMSIG(status);
}
}  // namespace

namespace {
// Runs `rc` with its events logged to `path` (and recorded fates imposed, if given).
study::RunResult run_logged(const study::RunConfig& rc, const std::string& path, const netsim::FateOracle* oracle = nullptr,
                          EventLogWriter::Mode mode = EventLogWriter::Mode::background, std::size_t batch_rows = 50000) {
  EventLogWriter w(path, study::run_info(rc), batch_rows, mode);
  study::RunOptions o;
  o.extra_sink = &w;
  o.oracle = oracle;
  study::RunResult r = study::run_scenario(rc, o);
  w.finish("finished", "", r.fingerprint, r.events);
  return r;
}
}  // namespace

namespace {
std::set<std::string> columns_of(Database& db, const std::string& table) {
  std::set<std::string> out;
  Statement q(db, "PRAGMA table_info(" + table + ")");
  while (q.step()) out.insert(q.get_text(1));
  return out;
}
}  // namespace

TEST(EventLog, TheTypedTablesHaveTheColumnsTheTraceKindsDeclare) {
  // core/trace_kinds.hpp names each field's column: states and admm hold exactly
  // event_seq, t_ns and the declared columns; the message kinds' columns are those of the
  // view messages, and topology's those of the table topology.
  const std::string path = temp_path("columns.sqlite");
  { EventLogWriter w(path, RunInfo{}, 50000, EventLogWriter::Mode::inline_); }
  Database db(path, Database::Mode::read_only);
  const auto table_of = [](trace::LogTable t) -> std::string {
    switch (t) {
      case trace::LogTable::states: return "states";
      case trace::LogTable::admm: return "admm";
      case trace::LogTable::broadcasts:
      case trace::LogTable::receptions: return "messages";
      case trace::LogTable::topology: return "topology";
      default: return "";
    }
  };
  int checked = 0;
  trace::for_each_kind([&]<class K>(std::type_identity<K>) {
    const std::string table = table_of(K::kTable == trace::LogTable::records ? K::kAlso : K::kTable);
    if (table.empty()) return;
    const std::set<std::string> have = columns_of(db, table);
    std::set<std::string> declared{"event_seq", "t_ns"};
    for (const auto& f : K::kFields) {
      std::string_view cols = f.column;
      while (!cols.empty()) {  // "kind, cycle, iteration"
        const std::size_t comma = cols.find(", ");
        const std::string col(cols.substr(0, comma));
        declared.insert(col);
        EXPECT_TRUE(have.count(col)) << K::kName << "." << f.name << ": " << table << " has no column " << col;
        ++checked;
        cols = comma == std::string_view::npos ? std::string_view{} : cols.substr(comma + 2);
      }
    }
    if (table == "states" || table == "admm") EXPECT_EQ(have, declared) << table;
  });
  EXPECT_GE(checked, 30);
  std::filesystem::remove(path);
}

TEST(EventLog, DocsListEveryTraceKindWithEveryFieldAndUnit) {
  // docs/EVENTLOG.md, "events (a view) by kind": one row per kind (robot.crash and
  // robot.restart share one) naming each declared field as `name` [unit].
  std::ifstream in(std::string(DMPC_SOURCE_DIR) + "/docs/EVENTLOG.md");
  std::vector<std::string> rows;
  bool section = false;
  for (std::string line; std::getline(in, line);) {
    if (line.starts_with("#")) section = line == "### `events` (a view) by kind";
    if (section && line.starts_with("| `")) rows.push_back(line);
  }
  trace::for_each_kind([&]<class K>(std::type_identity<K>) {
    const std::string name = "`" + std::string(K::kName) + "`";
    const auto row = std::find_if(rows.begin(), rows.end(), [&](const std::string& r) {
      return r.find(name) != std::string::npos && r.find(name) < r.find(" | ", 2);
    });
    ASSERT_NE(row, rows.end()) << K::kName << " is not documented";
    for (const auto& f : K::kFields) {
      std::string doc = "`" + std::string(f.name) + "`";
      if (!f.unit.empty()) doc += " [" + std::string(f.unit) + "]";
      EXPECT_NE(row->find(doc), std::string::npos) << K::kName << ": docs do not list " << doc;
    }
  });
}

namespace {
// Records that their typed tables cannot hold exactly: each is kept whole in records.
void append_unfit_records(std::vector<TraceRecord>& out, const TraceRecord& rx, const TraceRecord& lost,
                          const TraceRecord& st, const TraceRecord& ad) {
  const auto keep = [&out](const TraceRecord& r) { out.push_back(r); };
  TraceRecord odd = rx;  // a delivery with a second value
  odd.t = Time::from_ns(17);
  odd.v[1] = 2.5;
  odd.nv = 2;
  keep(odd);
  TraceRecord unknown = lost;  // a decision on a message that was never broadcast
  unknown.a = 8;
  keep(unknown);
  TraceRecord strange = rx;  // a cause that is not a known fate
  strange.nv = 0;
  strange.cause = "eaten_by_grue";
  keep(strange);
  TraceRecord late = rx;  // sent-time disagrees with the broadcast
  late.d = 6;
  late.v[0] = 9e-9;
  keep(late);
  TraceRecord short_admm = ad;  // fewer values than an ADMM row holds
  short_admm.nv = 3;
  keep(short_admm);
  TraceRecord odd_state = st;  // a plant step with a peer
  odd_state.peer = 1;
  keep(odd_state);
  TraceRecord nan_state = st;  // SQLite would store NaN as NULL
  nan_state.v[2] = std::nan("");
  nan_state.nv = 5;
  keep(nan_state);
}

// One record of every kind and every way of storing it: the typed tables, the decisions
// stored with their broadcast, arrivals, and records that their typed table cannot hold.
std::vector<TraceRecord> round_trip_records() {
  std::vector<TraceRecord> out;
  const auto keep = [&out](const TraceRecord& r) { out.push_back(r); };
  const TraceRecord tx = trace::to_record(trace::MsgTx{.src = 0, .id = 7, .label = {1, 9, 2}, .size_bytes = 4,
                                                       .payload = std::string_view("\x01\x00\x02\x03", 4)},
                                          Time::from_ns(5));
  keep(tx);
  const TraceRecord rx = trace::to_record(trace::MsgRx{.src = 0, .dst = 3, .id = 7, .label = {1, 9, 2}, .size_bytes = 4,
                                                       .t_sent = Time::from_ns(5), .fate = "delivered", .delay_s = 1e-8},
                                          Time::from_ns(15));
  keep(rx);
  const TraceRecord st = trace::to_record(
      trace::PlantStep{.robot = 2, .x = 0.1, .y = -0.2, .theta1 = 0.5, .theta2 = 0.25, .phi = 1.0 / 3.0}, Time::from_ns(100));
  keep(st);
  const TraceRecord ad = trace::to_record(trace::AdmmIter{.robot = 2, .cycle = 9, .iteration = 4, .solver_iterations = 3,
                                                          .primal_residual = 1e-3, .dual_residual = 2e-3, .cost = 6.5,
                                                          .status = 0, .solve_time_s = 1.5e-5},
                                          Time::from_ns(101));
  keep(ad);
  // The variations below change slots on purpose (records that fit, and records that
  // do not), so they name slots.
  TraceRecord tx2 = tx;  // high message kind, cycle and iteration (label < 0)
  tx2.t = Time::from_ns(6);
  tx2.a = 9;
  tx2.b = MessageLabel{200, 4000000000u, 65535}.packed();
  keep(tx2);
  TraceRecord lost = rx;  // a receiver decision without delivery
  lost.t = Time::from_ns(16);
  lost.a = 9;
  lost.b = tx2.b;
  lost.d = 6;
  lost.cause = "random_loss";
  lost.nv = 0;
  keep(lost);
  // Decisions right after their broadcast, at its instant: stored with it (JSON); one
  // later, after a delay: in arrivals.
  TraceRecord tx3 = tx;
  tx3.t = Time::from_ns(20);
  tx3.a = 10;
  keep(tx3);
  TraceRecord now1 = rx;
  now1.t = tx3.t;
  now1.a = 10;
  now1.d = 20;
  now1.v[0] = 0.0;
  keep(now1);
  TraceRecord now2 = now1;
  now2.peer = 4;
  now2.cause = "out_of_range";
  now2.nv = 0;
  keep(now2);
  TraceRecord later = now1;
  later.t = Time::from_ns(25);
  later.peer = 5;
  later.v[0] = 5e-9;
  keep(later);
  append_unfit_records(out, rx, lost, st, ad);
  return out;
}

// Writes the records to a fresh log (small batches: several commits) and opens it.
std::vector<TraceRecord> write_round_trip(const std::string& path) {
  const RunInfo info{"t", "name: \"t\"", 42, {{1.0, 2.0}}, 0.3, {{1, "beacon"}}, {"delivered", "out_of_range", "random_loss"}};
  std::vector<TraceRecord> written = round_trip_records();
  EventLogWriter w(path, info, 3);
  for (const TraceRecord& r : written) w.record(r);
  w.finish("finished", "", "abc", 17);
  return written;
}
}  // namespace

TEST(EventLog, SchemaRoundTripStoresEachRecordInTheTableOfItsKind) {
  const std::string path = temp_path("roundtrip-tables.sqlite");
  write_round_trip(path);
  Database db(path, Database::Mode::read_only);
  EXPECT_EQ(count(db, "SELECT count(*) FROM events"), 17);
  EXPECT_EQ(count(db, "SELECT count(*) FROM broadcasts"), 3);
  EXPECT_EQ(count(db, "SELECT count(*) FROM arrivals"), 3);
  EXPECT_EQ(count(db, "SELECT count(*) FROM receptions"), 5);
  {
    Statement d(db, "SELECT decisions FROM broadcasts WHERE id = 10");
    ASSERT_TRUE(d.step());
    EXPECT_EQ(d.get_text(0), "[[3,0],[4,1]]") << "the two decisions right after the broadcast";
  }
  EXPECT_EQ(count(db, "SELECT count(*) FROM broadcasts WHERE decisions IS NULL"), 2);
  EXPECT_EQ(count(db, "SELECT count(*) FROM states"), 1);
  EXPECT_EQ(count(db, "SELECT count(*) FROM admm"), 1);
  EXPECT_EQ(count(db, "SELECT count(*) FROM messages"), 8);
  EXPECT_EQ(count(db, "SELECT count(*) FROM records WHERE kind = 'msg.rx'"), 4) << "the odd message records";
  EXPECT_EQ(count(db, "SELECT count(*) FROM records WHERE kind IN ('admm.iter', 'plant.step')"), 3);
}

TEST(EventLog, StatesLevelCountsTheThreeMessageKindsAndKeepsARecordOfAnotherKindWhole) {
  const std::string path = temp_path("states-kinds.sqlite");
  RunInfo info{"t", "name: \"t\"", 42, {{1.0, 2.0}, {2.0, 2.0}}, 0.3, {{1, "beacon"}, {2, "update"}, {3, "consensus"}},
               {"delivered", "out_of_range", "random_loss"}};
  info.level = Level::states;
  {
    EventLogWriter w(path, info, 3);
    std::int64_t id = 0;
    for (const std::uint32_t kind : {1u, 2u, 2u, 3u, 0u, 7u}) {  // 0 (unspecified) and 7 are not counted kinds
      // Incremented apart: the message and its time are two arguments of to_record, which
      // are indeterminately sequenced (clang: -Wunsequenced), so each could see another id.
      ++id;
      const TraceRecord tx = trace::to_record(
          trace::MsgTx{.src = 0, .id = id, .label = {kind, 4, kind == 2 ? static_cast<std::uint32_t>(id) : 0u}, .size_bytes = 10 * kind,
                       .payload = {}},
          Time::from_ns(id));
      w.record(tx);
      w.record(trace::to_record(trace::MsgRx{.src = 0, .dst = 1, .id = id, .label = MessageLabel::unpack(tx.b), .size_bytes = 10 * kind,
                                             .t_sent = Time::from_ns(id), .fate = "delivered", .delay_s = 0.0},
                                Time::from_ns(id)));
    }
    w.finish("finished", "", "abc", 12);
  }
  Database db(path, Database::Mode::read_only);
  EXPECT_EQ(count(db, "SELECT count(*) FROM edge_counts"), 2);  // the broadcasts, and the deliveries to 1
  EXPECT_EQ(count(db, "SELECT count(*) FROM edge_counts WHERE cycle = 4 AND src = 0 AND dst IS NULL AND fate IS NULL AND beacons = 1 "
                      "AND beacon_bytes = 10 AND updates = 2 AND update_bytes = 40 AND consensus = 1 AND consensus_bytes = 30"),
            1);
  EXPECT_EQ(count(db, "SELECT count(*) FROM edge_counts WHERE dst = 1 AND fate = 0 AND beacons = 1 AND updates = 2 AND consensus = 1"), 1);
  EXPECT_EQ(count(db, "SELECT count(*) FROM message_counts"), 6);  // the view: a row per kind and key
  EXPECT_EQ(count(db, "SELECT sum(messages) FROM message_counts WHERE kind = 2"), 4);
  // Kinds 0 and 7 are stored whole, under the sequence numbers of the full log.
  EXPECT_EQ(count(db, "SELECT count(*) FROM records WHERE kind IN ('msg.tx', 'msg.rx')"), 4);
  EXPECT_EQ(count(db, "SELECT min(seq) FROM records WHERE kind = 'msg.tx'"), 8);
}

TEST(EventLog, SchemaRoundTripKeepsEveryFieldOfEveryRecordKind) {
  const std::string path = temp_path("roundtrip.sqlite");
  const std::vector<TraceRecord> written = write_round_trip(path);
  Database db(path, Database::Mode::read_only);
  // The events view gives back every field of every record, in order.
  Statement ev(db, "SELECT seq, t_ns, kind, coalesce(robot, -1), coalesce(peer, -1), a, b, c, d, coalesce(detail, ''), "
                   "v0, v1, v2, v3, v4, v5 FROM events");
  for (std::size_t i = 0; i < written.size(); ++i) {
    const TraceRecord& w = written[i];
    ASSERT_TRUE(ev.step()) << i;
    EXPECT_EQ(ev.get_int(0), static_cast<std::int64_t>(i));
    EXPECT_EQ(ev.get_int(1), w.t.ns()) << i;
    EXPECT_EQ(ev.get_text(2), w.kind) << i;
    EXPECT_EQ(ev.get_int(3), w.node) << i;
    EXPECT_EQ(ev.get_int(4), w.peer) << i;
    EXPECT_EQ(ev.get_int(5), w.a) << i;
    EXPECT_EQ(ev.get_int(6), w.b) << i;
    EXPECT_EQ(ev.get_int(7), w.c) << i;
    EXPECT_EQ(ev.get_int(8), w.d) << i;
    EXPECT_EQ(ev.get_text(9), w.cause) << i;
    for (int k = 0; k < 6; ++k) {
      if (k < w.nv && !std::isnan(w.v[static_cast<std::size_t>(k)])) EXPECT_EQ(ev.get_double(10 + k), w.v[static_cast<std::size_t>(k)]) << i << " v" << k;
      else EXPECT_TRUE(ev.is_null(10 + k)) << i << " v" << k;  // NaN is stored as NULL
    }
  }
  EXPECT_FALSE(ev.step());
}

TEST(EventLog, SchemaRoundTripRebuildsEveryBroadcastAndDecisionInMessages) {
  const std::string path = temp_path("roundtrip-messages.sqlite");
  write_round_trip(path);
  Database db(path, Database::Mode::read_only);
  Statement m(db, "SELECT id, kind, src, dst, cycle, iteration, t_sent_ns, t_recv_ns, size_bytes, fate, hex(payload) FROM messages ORDER BY event_seq");
  ASSERT_TRUE(m.step());
  EXPECT_EQ(m.get_int(0), 7);
  EXPECT_EQ(m.get_int(1), 1);
  EXPECT_TRUE(m.is_null(3)) << "the broadcast row has no destination";
  EXPECT_EQ(m.get_int(4), 9);
  EXPECT_EQ(m.get_int(5), 2);
  EXPECT_EQ(m.get_text(9), "sent");
  EXPECT_EQ(m.get_text(10), "01000203");
  ASSERT_TRUE(m.step());
  EXPECT_EQ(m.get_int(3), 3);
  EXPECT_EQ(m.get_int(6), 5);
  EXPECT_EQ(m.get_int(7), 15);
  EXPECT_EQ(m.get_text(9), "delivered");
  ASSERT_TRUE(m.step());
  EXPECT_EQ(m.get_int(0), 9);
  EXPECT_EQ(m.get_int(1), 200);
  EXPECT_EQ(m.get_int(4), 4000000000LL);
  EXPECT_EQ(m.get_int(5), 65535);
  ASSERT_TRUE(m.step());
  EXPECT_EQ(m.get_int(0), 9);
  EXPECT_EQ(m.get_int(3), 3);
  EXPECT_EQ(m.get_int(6), 6);
  EXPECT_TRUE(m.is_null(7)) << "no receive time: not delivered";
  EXPECT_EQ(m.get_text(9), "random_loss");
  ASSERT_TRUE(m.step());
  EXPECT_EQ(m.get_int(0), 10);
  EXPECT_EQ(m.get_text(9), "sent");
  for (const auto& [dst, fate, recv] : {std::tuple{3, "delivered", 20}, std::tuple{4, "out_of_range", -1}, std::tuple{5, "delivered", 25}}) {
    ASSERT_TRUE(m.step()) << dst;
    EXPECT_EQ(m.get_int(0), 10) << dst;
    EXPECT_EQ(m.get_int(3), dst);
    EXPECT_EQ(m.get_int(6), 20) << dst;
    if (recv < 0) EXPECT_TRUE(m.is_null(7)) << dst; else EXPECT_EQ(m.get_int(7), recv) << dst;
    EXPECT_EQ(m.get_text(9), fate) << dst;
  }
  EXPECT_FALSE(m.step()) << "the odd message records are not in messages (they are in events)";
}

TEST(EventLog, SchemaRoundTripKeepsStatesResidualsAndTheRunRow) {
  const std::string path = temp_path("roundtrip-run.sqlite");
  write_round_trip(path);
  Database db(path, Database::Mode::read_only);
  Statement s(db, "SELECT t_s, robot, x_m, y_m, theta1_m_s, theta2_m_s, phi FROM trajectories");
  ASSERT_TRUE(s.step());
  EXPECT_DOUBLE_EQ(s.get_double(0), 100e-9);
  EXPECT_EQ(s.get_double(6), 1.0 / 3.0) << "doubles round-trip exactly";
  Statement r(db, "SELECT primal_residual_m_s, solver_iterations, solve_time_s FROM residuals");
  ASSERT_TRUE(r.step());
  EXPECT_EQ(r.get_double(0), 1e-3);
  EXPECT_EQ(r.get_int(1), 3);
  EXPECT_EQ(r.get_double(2), 1.5e-5);
  EXPECT_EQ(count(db, "SELECT count(*) FROM run WHERE status = 'finished' AND seed = 42 AND fingerprint = 'abc'"), 1);
  EXPECT_EQ(count(db, "SELECT count(*) FROM sqlite_master WHERE type = 'index' AND name = 'states_robot'"), 1) << "indexes built at the end";
}

TEST(EventLog, RecordsPastTheCodecsLabelTableStillGoToTheTablesOfTheirKindsAndFates) {
  // The codec numbers the first 250 label texts (by address) and the router looks tables
  // and fates up per number; later texts travel inline and are looked up by text. Here a
  // broadcast and its two decisions come after 260 other kinds, with their kind and fate
  // texts at addresses of their own. Expectation: they are stored as any other (in
  // broadcasts, with their fates by name), and every record comes back in events.
  const std::string path = temp_path("many-labels.sqlite");
  const RunInfo info{"t", "name: \"t\"", 42, {{1.0, 2.0}}, 0.3, {{1, "beacon"}}, {"delivered", "out_of_range", "random_loss"}};
  std::vector<std::string> kinds;  // the texts live until the log is finished, as labels must
  for (int i = 0; i < 260; ++i) kinds.push_back("custom." + std::to_string(i));
  const std::string tx_kind(trace::MsgTx::kName), rx_kind(trace::MsgRx::kName), delivered("delivered"), lost("random_loss");
  std::vector<TraceRecord> written;
  for (std::size_t i = 0; i < kinds.size(); ++i)
    written.push_back(TraceRecord{.t = Time::from_ns(static_cast<std::int64_t>(i)), .kind = kinds[i], .node = 1, .a = static_cast<std::int64_t>(i)});
  const Time t = Time::from_ns(1000);
  TraceRecord tx = trace::to_record(trace::MsgTx{.src = 0, .id = 7, .label = {1, 9, 2}, .size_bytes = 2, .payload = "\x01\x02"}, t);
  tx.kind = tx_kind;
  TraceRecord rx = trace::to_record(
      trace::MsgRx{.src = 0, .dst = 3, .id = 7, .label = {1, 9, 2}, .size_bytes = 2, .t_sent = t, .fate = delivered, .delay_s = 0.0}, t);
  rx.kind = rx_kind;
  TraceRecord rx_lost = trace::to_record(
      trace::MsgRx{.src = 0, .dst = 4, .id = 7, .label = {1, 9, 2}, .size_bytes = 2, .t_sent = t, .fate = lost}, t);
  rx_lost.kind = rx_kind;
  for (const TraceRecord& r : {tx, rx, rx_lost}) written.push_back(r);
  {
    EventLogWriter w(path, info, 50);
    for (const TraceRecord& r : written) w.record(r);
    w.finish("finished", "", "abc", written.size());
  }
  Database db(path, Database::Mode::read_only);
  EXPECT_EQ(count(db, "SELECT count(*) FROM events"), 263);
  EXPECT_EQ(count(db, "SELECT count(*) FROM events WHERE kind = 'custom.' || a AND robot = 1"), 260);
  EXPECT_EQ(count(db, "SELECT count(*) FROM records WHERE kind LIKE 'msg.%'"), 0) << "the message records are in their own tables";
  Statement d(db, "SELECT decisions FROM broadcasts WHERE id = 7");
  ASSERT_TRUE(d.step());
  EXPECT_EQ(d.get_text(0), "[[3,0],[4,2]]");
  EXPECT_EQ(count(db, "SELECT count(*) FROM message_fates WHERE (dst, fate) IN (VALUES (3, 'delivered'), (4, 'random_loss'))"), 2);
}

TEST(EventLog, PayloadsLargerThanAChunkRoundTrip) {
  // A record's bytes may exceed the 64 KiB chunk: the chunk grows for it.
  const std::string path = temp_path("big.sqlite");
  std::string big(300 * 1024, '\0');
  for (std::size_t i = 0; i < big.size(); ++i) big[i] = static_cast<char>(i * 7 + i / 251);
  {
    RunInfo info;
    info.fates = {"delivered"};
    EventLogWriter w(path, info);
    for (int k = 0; k < 3; ++k) {
      TraceRecord tx;
      tx.t = Time::from_ns(k);
      tx.kind = "msg.tx";
      tx.node = 0;
      tx.a = k;
      tx.c = static_cast<std::int64_t>(big.size());
      tx.blob = k == 1 ? std::string_view(big) : std::string_view("ab");
      w.record(tx);
    }
    w.finish("finished");
  }
  Database db(path, Database::Mode::read_only);
  Statement q(db, "SELECT id, payload FROM broadcasts ORDER BY event_seq");
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(q.step());
    EXPECT_EQ(q.get_int(0), k);
    EXPECT_EQ(q.get_text(1), k == 1 ? big : std::string("ab")) << k;
  }
  EXPECT_FALSE(q.step());
}

TEST(EventLog, StagedRecordsAndRecordsWrittenInPlaceKeepTheirOrderAndBytes) {
  // The codec stages small records and moves them into the chunk in whole cache lines once
  // 4 KiB wait, the last partial line staying staged; a record whose encoding may exceed
  // 4 KiB (a blob of more than 3952 bytes) goes to the chunk directly, after all that is
  // staged. Runs of small records long enough to be moved in lines, blobs on both sides of
  // that bound, and enough records to fill several chunks must come back in order, byte
  // for byte, from the writer thread and from an inline writer.
  for (const auto mode : {EventLogWriter::Mode::background, EventLogWriter::Mode::inline_}) {
    const std::string path = temp_path(mode == EventLogWriter::Mode::inline_ ? "staged-inline.sqlite" : "staged.sqlite");
    const auto payload = [](int k) {
      const std::size_t n = k % 89 == 3 ? 3900 + static_cast<std::size_t>(k % 5) * 60 : static_cast<std::size_t>(1 + k % 97);
      std::string b(n, '\0');
      for (std::size_t i = 0; i < n; ++i) b[i] = static_cast<char>(k * 31 + static_cast<int>(i) * 7);
      return b;
    };
    constexpr int kRecords = 3000;
    {
      RunInfo info;
      info.fates = {"delivered"};
      EventLogWriter w(path, info, 50000, mode);  // the default batch
      std::vector<std::string> blobs;
      for (int k = 0; k < kRecords; ++k) blobs.push_back(payload(k));
      for (int k = 0; k < kRecords; ++k) {
        TraceRecord tx;
        tx.t = Time::from_ns(k);
        tx.kind = "msg.tx";
        tx.node = k % 5;
        tx.a = k + 1;
        tx.c = static_cast<std::int64_t>(blobs[static_cast<std::size_t>(k)].size());
        tx.blob = blobs[static_cast<std::size_t>(k)];
        w.record(tx);
        if (k % 1000 == 999) w.flush();
      }
      w.finish("finished");
    }
    Database db(path, Database::Mode::read_only);
    Statement q(db, "SELECT id, src, payload FROM broadcasts ORDER BY event_seq");
    for (int k = 0; k < kRecords; ++k) {
      ASSERT_TRUE(q.step()) << k;
      EXPECT_EQ(q.get_int(0), k + 1);
      EXPECT_EQ(q.get_int(1), k % 5);
      ASSERT_EQ(q.get_text(2), payload(k)) << k;
    }
    EXPECT_FALSE(q.step());
  }
}

TEST(EventLog, TheWriterThreadWritesExactlyWhatAnInlineWriterWrites) {
  // Same run, written by the background thread (small batches, so many commits cross the
  // thread boundary) and inline; every table must be equal row for row, order included.
  const study::RunConfig rc = study::load_scenario(scenario_file("paper_loss10.textproto"), {{"duration_s", "2"}});
  const std::string pa = temp_path("bg.sqlite"), pb = temp_path("inline.sqlite");
  run_logged(rc, pa, nullptr, EventLogWriter::Mode::background, 777);
  run_logged(rc, pb, nullptr, EventLogWriter::Mode::inline_);
  Database db(pa, Database::Mode::read_write);
  db.exec("ATTACH DATABASE '" + pb + "' AS b");
  for (const std::string t : {"records", "broadcasts", "receptions", "states", "admm", "topology", "robots", "fates"}) {
    // admm.solve_time_s is measured wall time: every other column is compared. admm is
    // clustered by its key (no rowid): its rows are matched by event_seq.
    const bool admm = t == "admm";
    const std::string key = admm ? "event_seq" : "rowid";
    const std::string cols = admm ? "cycle, iteration, robot, event_seq, t_ns, primal_residual_m_s, dual_residual_m_s, cost, "
                                    "status, solver_iterations"
                                  : "rowid, *";
    const std::int64_t n = count(db, "SELECT count(*) FROM " + t);
    EXPECT_EQ(n, count(db, "SELECT count(*) FROM b." + t)) << t;
    EXPECT_EQ(count(db, "SELECT count(*) FROM (SELECT " + cols + " FROM " + t + " EXCEPT SELECT " + cols + " FROM b." + t + ")"),
              0) << t;
    EXPECT_EQ(count(db, "SELECT count(*) FROM " + t + " x JOIN b." + t + " y ON x." + key + " = y." + key), n) << t;
  }
  EXPECT_GT(count(db, "SELECT count(*) FROM events"), 5000);
  EXPECT_EQ(count(db, "SELECT count(*) FROM run x, b.run y WHERE x.fingerprint = y.fingerprint AND x.status = 'finished'"), 1);
}

TEST(EventLog, TransactionRollsBackInItsDestructorUnlessCommitted) {
  const std::string path = temp_path("tx.sqlite");
  Database db(path, Database::Mode::create);
  db.exec("CREATE TABLE t (x INTEGER)");
  {
    Transaction t(db);
    db.exec("INSERT INTO t VALUES (1)");
    t.commit();
  }
  try {
    Transaction t(db);
    db.exec("INSERT INTO t VALUES (2)");
    db.exec("INSERT INTO no_such_table VALUES (3)");  // throws; t is destroyed uncommitted
    t.commit();
  } catch (const SqliteError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << "the error names the file";
  }
  EXPECT_EQ(count(db, "SELECT count(*) FROM t"), 1);
  EXPECT_EQ(count(db, "SELECT sum(x) FROM t"), 1);
}

TEST(EventLog, UnwritableOrLockedDatabaseGivesAClearError) {
  try {
    EventLogWriter w("/nonexistent-dir/run.sqlite", RunInfo{});
    FAIL();
  } catch (const SqliteError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/run.sqlite"), std::string::npos);
  }
  const std::string path = temp_path("locked.sqlite");
  { EventLogWriter w(path, RunInfo{}); }
  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &other), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(other, "BEGIN EXCLUSIVE", nullptr, nullptr, nullptr), SQLITE_OK);
  try {
    EventLogWriter w(path, RunInfo{});
    FAIL() << "a locked log must not be replaced";
  } catch (const SqliteError& e) {
    EXPECT_NE(std::string(e.what()).find("locked"), std::string::npos) << e.what();
  }
  sqlite3_exec(other, "ROLLBACK", nullptr, nullptr, nullptr);
  sqlite3_close(other);
}

TEST(EventLog, VerifyPassesOnTheLogAndFailsOnATamperedRowShowingTheFirstDivergence) {
  const std::string path = temp_path("verify.sqlite");
  run_logged(study::load_scenario(scenario_file("paper_loss10.textproto"), {{"duration_s", "2"}}), path);
  std::ostringstream out;
  EXPECT_EQ(study::verify_log(path, out), 0) << out.str();
  EXPECT_NE(out.str().find("identical"), std::string::npos);
  {
    Database db(path, Database::Mode::read_write);
    db.exec("UPDATE states SET x_m = x_m + 1e-12 WHERE event_seq = (SELECT event_seq FROM states ORDER BY event_seq "
            "LIMIT 1 OFFSET 99)");
  }
  const std::int64_t seq = [&] {
    Database db(path, Database::Mode::read_only);
    return count(db, "SELECT event_seq FROM states ORDER BY event_seq LIMIT 1 OFFSET 99");
  }();
  std::ostringstream bad;
  EXPECT_EQ(study::verify_log(path, bad), 1);
  // The events view is compared first: the plant step's x (v0) is the first difference.
  EXPECT_NE(bad.str().find("first divergence in events at row " + std::to_string(seq) + ", column v0"), std::string::npos)
      << bad.str();
  EXPECT_NE(bad.str().find("kind='plant.step'"), std::string::npos) << bad.str();
  EXPECT_NE(bad.str().find("logged:"), std::string::npos);
  EXPECT_NE(bad.str().find("re-executed:"), std::string::npos);
}

TEST(EventLog, SigintDuringARunLeavesAnInterruptedRunWithItsEvents) {
  // A long run (6000 s simulated, about a minute with logging), SIGINT after 3 s. Expectation: exit status 130; the file
  // opens; the run row says 'interrupted'; it holds events; verify accepts it as a prefix.
  const std::string path = temp_path("sigint.sqlite");
  const int rc = run_and_signal({"run", scenario_file("paper.textproto"), "--set", "duration_s=6000", "--db", path, "--quiet"}, SIGINT,
                                std::chrono::milliseconds(3000));
  EXPECT_EQ(rc, 130);
  Database db(path, Database::Mode::read_only);
  EXPECT_LT(count(db, "SELECT max(t_ns) FROM events"), 5'900'000'000'000LL) << "it stopped before the 6000 s end";
  EXPECT_EQ(count(db, "SELECT count(*) FROM run WHERE status = 'interrupted'"), 1);
  EXPECT_GT(count(db, "SELECT count(*) FROM events"), 1000);
  EXPECT_EQ(count(db, "SELECT count(*) FROM states s LEFT JOIN events e ON e.seq = s.event_seq WHERE e.seq IS NULL"), 0);
}

TEST(EventLog, KillDashNineLeavesAFileThatOpensWithEveryCommittedBatch) {
  const std::string path = temp_path("kill9.sqlite");
  const int rc = run_and_signal({"run", scenario_file("paper.textproto"), "--set", "duration_s=6000", "--db", path, "--quiet"}, SIGKILL,
                                std::chrono::milliseconds(3000));
  EXPECT_EQ(rc, 128 + SIGKILL);
  Database db(path, Database::Mode::read_only);
  Statement ic(db, "PRAGMA integrity_check");
  ASSERT_TRUE(ic.step());
  EXPECT_EQ(ic.get_text(0), "ok");
  EXPECT_EQ(count(db, "SELECT count(*) FROM run WHERE status = 'running'"), 1) << "it never got to say otherwise";
  const std::int64_t events = count(db, "SELECT count(*) FROM events");
  EXPECT_GT(events, 1000) << "batches are committed every simulated second";
  // Committed batches are whole: events are numbered 0..n-1 without gaps, and every typed
  // row points at an event that exists.
  EXPECT_EQ(count(db, "SELECT max(seq) + 1 FROM events"), events);
  EXPECT_EQ(count(db, "SELECT count(*) FROM states s LEFT JOIN events e ON e.seq = s.event_seq WHERE e.seq IS NULL"), 0);
  EXPECT_EQ(count(db, "SELECT count(*) FROM admm s LEFT JOIN events e ON e.seq = s.event_seq WHERE e.seq IS NULL"), 0);
  EXPECT_EQ(count(db, "SELECT count(*) FROM receptions r LEFT JOIN broadcasts b ON b.event_seq = r.tx_seq WHERE b.id IS NULL"), 0)
      << "every committed reception has its broadcast";
}

TEST(EventLog, AnEndedLogIsOneFileOutOfWalModeAndAReaderLeavesNothingBesideIt) {
  const std::string path = temp_path("ended.sqlite");
  run_logged(study::load_scenario(scenario_file("paper.textproto"), {{"duration_s", "1"}}), path);
  std::ifstream f(path, std::ios::binary);
  char h[20] = {};
  f.read(h, sizeof h);
  EXPECT_EQ(h[18], 1) << "file format write version: 1 is a rollback journal, 2 WAL";
  EXPECT_EQ(h[19], 1) << "read version";
  {
    eventlog::Database db(path, eventlog::Database::Mode::read_only);
    eventlog::Statement q(db, "SELECT count(*) FROM states");
    ASSERT_TRUE(q.step());
    EXPECT_GT(q.get_int(0), 0);
  }
  EXPECT_FALSE(std::filesystem::exists(path + "-wal"));
  EXPECT_FALSE(std::filesystem::exists(path + "-shm"));
}

TEST(EventLog, AStoppedExportLeavesItsDirectoryAsItWas) {
  // SIGINT during `export` (should_stop): the CSVs are staged and renamed only at the end,
  // so a stop after some tables leaves an existing directory byte for byte, and a new one
  // not created at all.
  const std::string path = temp_path("export-stop.sqlite");
  run_logged(study::load_scenario(scenario_file("paper.textproto"), {{"duration_s", "1"}}), path);
  const std::string dir = temp_path("csv-stop"), fresh = temp_path("csv-stop-new");
  std::filesystem::remove_all(dir);
  std::filesystem::remove_all(fresh);
  std::filesystem::create_directory(dir);
  std::ofstream(dir + "/trajectories.csv") << "old\n";
  std::ostringstream out;
  int polls = 0;
  const auto after_some = [&polls] { return ++polls > 6; };  // past the first table or two
  EXPECT_FALSE(study::export_csv(path, dir, out, false, after_some));
  EXPECT_GT(polls, 6);
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir)) names.push_back(e.path().filename().string());
  EXPECT_EQ(names, std::vector<std::string>{"trajectories.csv"}) << "no staged or finished CSV is left";
  std::ifstream t(dir + "/trajectories.csv");
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(t), {}), "old\n");
  polls = 0;
  EXPECT_FALSE(study::export_csv(path, fresh, out, false, after_some));
  EXPECT_FALSE(std::filesystem::exists(fresh));
  EXPECT_EQ(out.str(), "") << "nothing is said to be written";
  EXPECT_TRUE(study::export_csv(path, fresh, out));  // and without a stop, it is
  EXPECT_TRUE(std::filesystem::exists(fresh + "/trajectories.csv"));
}

TEST(EventLog, ExportWritesTidyCsvFilesWithUnitsInTheColumnNames) {
  const std::string path = temp_path("export.sqlite");
  run_logged(study::load_scenario(scenario_file("paper.textproto"), {{"duration_s", "1"}}), path);
  const std::string dir = temp_path("csv");
  std::ostringstream out;
  study::export_csv(path, dir, out);
  std::ifstream t(dir + "/trajectories.csv");
  std::string header;
  std::getline(t, header);
  EXPECT_EQ(header, "t_s,robot,x_m,y_m,theta1_m_s,theta2_m_s,phi");
  int rows = 0;
  for (std::string line; std::getline(t, line);) ++rows;
  EXPECT_EQ(rows, 8 * 11) << "1 s at dt = 0.1 s: the samples at t = 0, 0.1, ..., 1.0 of 8 robots";
  std::ifstream m(dir + "/message_fates.csv");
  std::getline(m, header);
  EXPECT_EQ(header, "message_id,kind,src,dst,cycle,iteration,t_sent_s,t_recv_s,delay_s,size_bytes,fate");
  std::string first;
  std::getline(m, first);
  EXPECT_NE(first.find("beacon"), std::string::npos) << "kinds are named: " << first;
}


// replay --network-from-log: tests/network_from_log_test.cpp.

TEST(ReplayRobot, EveryRobotReDrivenFromItsLoggedInboxMatchesTheLog) {
  // A lossy run and a run with latency (3 s each): each robot alone, fed its logged
  // deliveries in their logged order, must reproduce its every record, broadcasts byte
  // for byte.
  for (const char* s : {"paper_loss10.textproto", "paper_latency.textproto"}) {
    const std::string path = temp_path(std::string("robot-") + s + ".sqlite");
    run_logged(study::load_scenario(scenario_file(s), {{"duration_s", "3"}}), path);
    for (int r = 0; r < 8; ++r) {
      std::ostringstream out;
      EXPECT_EQ(study::replay_robot(path, r, out), 0) << s << " robot " << r << ": " << out.str();
    }
  }
}

TEST(ReplayRobot, AMissingDeliveryShowsUpAsTheFirstMismatch) {
  // Deleting the beacon robot 3 received in cycle 12 removes a neighbour from its problem:
  // the re-drive must report the cycle.begin of cycle 12 (neighbour count) as the first
  // mismatch, logged against re-driven.
  const std::string path = temp_path("robot-tampered.sqlite");
  run_logged(study::load_scenario(scenario_file("paper_loss10.textproto"), {{"duration_s", "3"}}), path);
  {
    Database db(path, Database::Mode::read_write);
    const std::int64_t before = count(db, "SELECT count(*) FROM events");
    // The decision is a row of arrivals, or an element of its broadcast's decisions.
    const std::int64_t seq = count(db, "SELECT seq FROM events WHERE kind = 'msg.rx' AND peer = 3 AND detail = 'delivered' "
                                       "AND (b >> 56) = 1 AND ((b >> 16) & 4294967295) = 12 ORDER BY seq LIMIT 1");
    db.exec("DELETE FROM arrivals WHERE event_seq = " + std::to_string(seq));
    db.exec("UPDATE broadcasts SET decisions = json_remove(decisions, '$[' || (" + std::to_string(seq) +
            " - event_seq - 1) || ']') WHERE event_seq = (SELECT tx_seq FROM receptions WHERE event_seq = " + std::to_string(seq) +
            ") AND " + std::to_string(seq) + " - event_seq - 1 < json_array_length(decisions)");
    ASSERT_EQ(count(db, "SELECT count(*) FROM events"), before - 1) << "a beacon to robot 3 in cycle 12 exists";
  }
  std::ostringstream out;
  EXPECT_EQ(study::replay_robot(path, 3, out), 1);
  EXPECT_NE(out.str().find("first mismatch"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("cycle.begin a=12"), std::string::npos) << out.str();
  std::ostringstream other;
  EXPECT_EQ(study::replay_robot(path, 5, other), 0) << "other robots are unaffected: " << other.str();
}

TEST(EventLog, FullDiskGivesAClearErrorAndKeepsTheCommittedBatches) {
  // A 2 MB tmpfs (needs root, as CI runs): the paper run's log (~45 MB) cannot fit.
  // Expectation: dmpcsim exits with status 1 naming the file and "full"; the file opens;
  // the batches committed before the disk filled are intact.
  const std::string dir = temp_path("tiny");
  std::filesystem::create_directories(dir);
  if (::geteuid() != 0 || std::system(("mount -t tmpfs -o size=2m tmpfs " + dir + " 2>/dev/null").c_str()) != 0)
    GTEST_SKIP() << "cannot mount a small tmpfs here (needs root)";
  const std::string path = dir + "/run.sqlite";
  const std::string err = temp_path("tiny.err");
  const int rc = std::system((std::string(DMPCSIM_BIN) + " run " + scenario_file("paper.textproto") + " --quiet --db " + path +
                              " 2> " + err).c_str());
  std::ifstream e(err);
  const std::string msg((std::istreambuf_iterator<char>(e)), std::istreambuf_iterator<char>());
  {
    Database db(path, Database::Mode::read_only);
    EXPECT_GT(count(db, "SELECT count(*) FROM events"), 1000);
    EXPECT_EQ(count(db, "SELECT max(seq) + 1 FROM events"), count(db, "SELECT count(*) FROM events"));
  }
  std::system(("umount " + dir).c_str());
  EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 1) << rc;
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("full"), std::string::npos) << msg;
  EXPECT_EQ(msg.find("process '"), std::string::npos) << "reported by the run, not from inside a robot: " << msg;
}

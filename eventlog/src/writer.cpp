#include "dmpc/eventlog/writer.hpp"

#include <chrono>
#include <ctime>

namespace dmpc::eventlog {

namespace {
#include "schema_sql.inc"  // const char kSchemaSql[] (generated from eventlog/schema.sql)

std::string utc_now() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return b;
}
const std::string_view kSchema(kSchemaSql);
const std::size_t kIndexesAt = kSchema.find("\n-- @indexes\n");  // the marker on a line of its own
}  // namespace

std::string_view schema_tables() { return kSchema.substr(0, kIndexesAt); }
std::string_view schema_indexes() { return kSchema.substr(kIndexesAt); }

EventLogWriter::EventLogWriter(const std::string& path, const RunInfo& info, std::size_t batch_rows)
    : db_(path, Database::Mode::create), batch_rows_(batch_rows) {
  db_.exec("PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL; PRAGMA foreign_keys=OFF;");
  {
    Transaction t(db_);
    db_.exec(schema_tables());
    Statement run(db_,
                  "INSERT INTO run (id, schema_version, scenario_name, scenario_text, seed, dmpcsim_version, git_revision, "
                  "build_type, compiler, started_at, status, time_unit) VALUES (1, ?, ?, ?, ?, ?, ?, ?, ?, ?, 'running', 'ns')");
    run.bind(1, static_cast<std::int64_t>(kSchemaVersion))
        .bind(2, info.scenario_name)
        .bind(3, info.scenario_text)
        .bind(4, static_cast<std::int64_t>(info.seed))
        .bind(5, std::string_view(DMPC_VERSION))
        .bind(6, std::string_view(DMPC_GIT_REVISION))
        .bind(7, std::string_view(DMPC_BUILD_TYPE))
        .bind(8, std::string_view(DMPC_COMPILER))
        .bind(9, utc_now())
        .run();
    Statement robot(db_, "INSERT INTO robots (robot, x0_m, y0_m) VALUES (?, ?, ?)");
    for (std::size_t i = 0; i < info.robots.size(); ++i)
      robot.bind(1, static_cast<std::int64_t>(i)).bind(2, info.robots[i].first).bind(3, info.robots[i].second).run();
    Statement kind(db_, "INSERT INTO message_kinds (kind, name) VALUES (?, ?)");
    for (const auto& [k, n] : info.message_kinds) kind.bind(1, static_cast<std::int64_t>(k)).bind(2, n).run();
    t.commit();
  }
  ins_event_ = std::make_unique<Statement>(
      db_, "INSERT INTO events (seq, t_ns, kind, robot, peer, a, b, c, d, detail, v0, v1, v2, v3, v4, v5) "
           "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  ins_msg_ = std::make_unique<Statement>(
      db_, "INSERT INTO messages (id, kind, src, dst, cycle, iteration, t_sent_ns, t_recv_ns, size_bytes, fate, payload, "
           "event_seq) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  ins_state_ = std::make_unique<Statement>(
      db_, "INSERT INTO states (t_ns, robot, x_m, y_m, theta1, theta2, phi, event_seq) VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
  ins_admm_ = std::make_unique<Statement>(
      db_, "INSERT INTO admm (cycle, iteration, robot, t_ns, primal_residual, dual_residual, cost, status, "
           "solver_iterations, solve_time_s, event_seq) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  ins_topo_ = std::make_unique<Statement>(db_, "INSERT INTO topology (t_ns, kind, a, b, event_seq) VALUES (?, ?, ?, ?, ?)");
}

EventLogWriter::~EventLogWriter() {
  if (!finished_) {
    try {
      finish("failed", "the run ended without finishing its log");
    } catch (...) {  // never throw from a destructor
    }
  }
}

void EventLogWriter::begin_batch() {
  if (!tx_) tx_ = std::make_unique<Transaction>(db_);
}

void EventLogWriter::flush() {
  if (tx_) {
    tx_->commit();
    tx_.reset();
  }
  pending_ = 0;
}

void EventLogWriter::do_record(const TraceRecord& r) {
  if (broken_ || finished_) return;
  try {
    begin_batch();
    const auto seq = static_cast<std::int64_t>(seq_++);
    const std::int64_t t = r.t.ns();
    Statement& e = *ins_event_;
    e.bind(1, seq).bind(2, t).bind(3, r.kind);
    if (r.node >= 0) e.bind(4, static_cast<std::int64_t>(r.node)); else e.bind_null(4);
    if (r.peer >= 0) e.bind(5, static_cast<std::int64_t>(r.peer)); else e.bind_null(5);
    e.bind(6, r.a).bind(7, r.b).bind(8, r.c).bind(9, r.d);
    if (r.cause.empty()) e.bind_null(10); else e.bind(10, r.cause);
    for (int i = 0; i < 6; ++i) {
      if (i < r.nv) e.bind(11 + i, r.v[static_cast<std::size_t>(i)]);
      else e.bind_null(11 + i);
    }
    e.run();
    ++rows_;
    if (r.kind == "msg.tx" || r.kind == "msg.rx") {
      const MessageLabel m = MessageLabel::unpack(r.b);
      Statement& s = *ins_msg_;
      s.bind(1, r.a).bind(2, static_cast<std::int64_t>(m.kind)).bind(3, static_cast<std::int64_t>(r.node));
      if (r.kind == "msg.tx") {
        s.bind_null(4).bind(5, static_cast<std::int64_t>(m.cycle)).bind(6, static_cast<std::int64_t>(m.iteration));
        s.bind(7, t).bind_null(8).bind(9, r.c).bind(10, std::string_view("sent")).bind_blob(11, r.blob);
      } else {
        s.bind(4, static_cast<std::int64_t>(r.peer)).bind(5, static_cast<std::int64_t>(m.cycle));
        s.bind(6, static_cast<std::int64_t>(m.iteration)).bind(7, r.d);
        if (r.cause == "delivered") s.bind(8, t); else s.bind_null(8);
        s.bind(9, r.c).bind(10, r.cause).bind_null(11);
      }
      s.bind(12, seq).run();
      ++rows_;
    } else if (r.kind == "plant.step" && r.nv >= 5) {
      ins_state_->bind(1, t).bind(2, static_cast<std::int64_t>(r.node)).bind(3, r.v[0]).bind(4, r.v[1]).bind(5, r.v[2])
          .bind(6, r.v[3]).bind(7, r.v[4]).bind(8, seq).run();
      ++rows_;
    } else if (r.kind == "admm.iter" && r.nv >= 4) {
      Statement& s = *ins_admm_;
      s.bind(1, r.a).bind(2, r.b).bind(3, static_cast<std::int64_t>(r.node)).bind(4, t).bind(5, r.v[0]).bind(6, r.v[1]);
      s.bind(7, r.v[2]).bind(8, static_cast<std::int64_t>(r.v[3])).bind(9, r.c);
      if (r.wall >= 0) s.bind(10, r.wall); else s.bind_null(10);
      s.bind(11, seq).run();
      ++rows_;
    } else if (r.kind == "topology") {
      Statement& s = *ins_topo_;
      s.bind(1, t).bind(2, r.cause);
      if (r.node >= 0) s.bind(3, static_cast<std::int64_t>(r.node)); else s.bind_null(3);
      if (r.peer >= 0) s.bind(4, static_cast<std::int64_t>(r.peer)); else s.bind_null(4);
      s.bind(5, seq).run();
      ++rows_;
    }
    if (++pending_ >= batch_rows_) flush();
  } catch (...) {
    broken_ = true;
    tx_.reset();  // rolls back the partial batch
    throw;
  }
}

void EventLogWriter::finish(const std::string& status, const std::string& error, const std::string& fingerprint,
                            std::uint64_t events) {
  if (finished_) return;
  finished_ = true;
  if (!broken_) flush();
  tx_.reset();
  Transaction t(db_);
  Statement up(db_, "UPDATE run SET status = ?, error = ?, ended_at = ?, fingerprint = ?, events = ? WHERE id = 1");
  up.bind(1, status);
  if (error.empty()) up.bind_null(2); else up.bind(2, error);
  up.bind(3, utc_now());
  if (fingerprint.empty()) up.bind_null(4); else up.bind(4, fingerprint);
  up.bind(5, static_cast<std::int64_t>(events)).run();
  t.commit();
  if (!broken_) db_.exec(schema_indexes());
  ins_event_.reset();
  ins_msg_.reset();
  ins_state_.reset();
  ins_admm_.reset();
  ins_topo_.reset();
  db_.exec("PRAGMA wal_checkpoint(TRUNCATE)");
}

}  // namespace dmpc::eventlog

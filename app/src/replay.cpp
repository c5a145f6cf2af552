#include "dmpc/app/replay.hpp"

#include <filesystem>
#include <map>
#include <ostream>
#include <sstream>
#include <unistd.h>

#include "dmpc/agents/robot.hpp"
#include "wire.pb.h"

namespace dmpc::app {

using eventlog::Database;
using eventlog::Statement;

eventlog::EventLogWriter::FieldGrid field_grid(const RunConfig& rc, const RunResult& r, int n) {
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  for (const auto& s : r.states) {
    xmin = std::min(xmin, s.x.x());
    xmax = std::max(xmax, s.x.x());
    ymin = std::min(ymin, s.x.y());
    ymax = std::max(ymax, s.x.y());
  }
  for (const auto& p : rc.start) {
    xmin = std::min(xmin, p.x());
    xmax = std::max(xmax, p.x());
    ymin = std::min(ymin, p.y());
    ymax = std::max(ymax, p.y());
  }
  if (xmin > xmax) xmin = ymin = -1, xmax = ymax = 1;
  const double margin = std::max(0.5, 0.15 * std::max(xmax - xmin, ymax - ymin));
  xmin -= margin, xmax += margin, ymin -= margin, ymax += margin;
  eventlog::EventLogWriter::FieldGrid g;
  g.nx = g.ny = n;
  g.x0 = xmin;
  g.y0 = ymin;
  g.dx = (xmax - xmin) / (n - 1);
  g.dy = (ymax - ymin) / (n - 1);
  const auto curve = agents::CurveRegistry::instance().make(rc.curve_name, rc.curve_params);
  g.values.reserve(static_cast<std::size_t>(n * n));
  for (int iy = 0; iy < n; ++iy)
    for (int ix = 0; ix < n; ++ix) g.values.push_back(curve->phi(agents::Vec2(g.x0 + ix * g.dx, g.y0 + iy * g.dy)));
  return g;
}

eventlog::RunInfo run_info(const RunConfig& rc) {
  eventlog::RunInfo info;
  info.scenario_name = rc.name;
  info.scenario_text = rc.scenario_text;
  info.seed = rc.seed;
  for (const auto& p : rc.start) info.robots.emplace_back(p.x(), p.y());
  info.robot_radius = rc.robot_radius;
  const auto* d = wire::Envelope::Kind_descriptor();
  for (int i = 0; i < d->value_count(); ++i) {
    std::string n = d->value(i)->name();
    for (auto& ch : n) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    info.message_kinds.emplace_back(d->value(i)->number(), n);
  }
  for (const auto f : netsim::kFateNames) info.fates.emplace_back(f);
  return info;
}

namespace {

struct Stored {
  std::string text, status;
  std::uint64_t seed = 0;
};
Stored read_run(Database& db) {
  {
    Statement v(db, "SELECT schema_version FROM run WHERE id = 1");
    if (v.step() && v.get_int(0) != eventlog::kSchemaVersion)
      throw eventlog::SqliteError(db.path() + ": event-log schema version " + std::to_string(v.get_int(0)) +
                                  ", this dmpcsim reads version " + std::to_string(eventlog::kSchemaVersion));
  }
  Statement q(db, "SELECT scenario_text, seed, status FROM run WHERE id = 1");
  if (!q.step()) throw eventlog::SqliteError(db.path() + ": no run row (not a dmpcsim event log?)");
  return {q.get_text(0), q.get_text(2), static_cast<std::uint64_t>(q.get_int(1))};
}

// Columns compared per table (measured wall-clock columns are not reproducible).
const std::vector<std::pair<std::string, std::string>> kCompared{
    {"events", "seq, t_ns, kind, robot, peer, a, b, c, d, detail, v0, v1, v2, v3, v4, v5"},  // the view: every record, in order
    {"messages", "event_seq, t_ns, id, kind, src, dst, cycle, iteration, t_sent_ns, t_recv_ns, size_bytes, fate, delay_s, payload"},
    {"states", "t_ns, robot, x_m, y_m, theta1, theta2, phi, event_seq"},
    {"admm", "cycle, iteration, robot, t_ns, primal_residual, dual_residual, cost, status, solver_iterations, event_seq"},
};

std::string row_text(const Statement& s) {
  std::string o;
  for (int i = 0; i < s.columns(); ++i) o += (i ? ", " : "") + s.column_name(i) + "=" + s.describe(i);
  return o;
}

}  // namespace

RecordedNetwork::RecordedNetwork(const std::string& db_path) {
  if (!std::filesystem::exists(db_path)) throw eventlog::SqliteError(db_path + ": no such file");
  Database db(db_path, Database::Mode::read_only);
  const Stored st = read_run(db);
  // The recorded run's own transmitter settings separate each recorded delay into its
  // transmission part (queueing + serialisation, re-derived by replaying the senders'
  // transmitters over the logged broadcasts) and the latency draw, which is imposed.
  const netsim::MediumConfig recorded = load_scenario_text(st.text, db_path + " (stored scenario)", {}, &st.seed).medium;
  std::map<std::int64_t, netsim::Transmitter> tx;  // by sender
  std::map<std::int64_t, Time> tx_end;             // by message id
  Statement q(db, "SELECT id, src, dst, kind, cycle, iteration, fate, t_ns, t_sent_ns, t_recv_ns, size_bytes FROM messages "
                  "ORDER BY event_seq");
  while (q.step()) {
    const std::int64_t id = q.get_int(0), src = q.get_int(1);
    if (q.is_null(2)) {  // the broadcast itself
      tx_end[id] = tx[src].offer(Time::from_ns(q.get_int(7)), static_cast<std::size_t>(q.get_int(10)),
                                 recorded.bandwidth_bps, recorded.queue_limit).end;
      continue;
    }
    const std::string fate = q.get_text(6);
    std::optional<netsim::Fate> f;
    for (std::size_t i = 0; i < netsim::kFateCount; ++i)
      if (netsim::kFateNames[i] == fate) f = static_cast<netsim::Fate>(i);
    if (!f) throw eventlog::SqliteError(db_path + ": messages.fate '" + fate + "' is not a known fate");
    netsim::RecordedFate rf;
    switch (*f) {
      case netsim::Fate::delivered: {
        rf.loss = netsim::Fate::delivered;
        const auto end = tx_end.find(id);
        if (end == tx_end.end()) throw eventlog::SqliteError(db_path + ": message " + std::to_string(id) + " delivered but never broadcast");
        rf.latency = Time::from_ns(q.get_int(9)) - end->second;
        break;
      }
      case netsim::Fate::random_loss:
      case netsim::Fate::burst_loss: rf.loss = *f; break;
      case netsim::Fate::decode_error: continue;  // decided by the receiver; the 'delivered' row stands
      default: break;  // decided by a deterministic stage: nothing random to impose
    }
    fates_[{static_cast<int>(src), static_cast<int>(q.get_int(2)), static_cast<std::uint32_t>(q.get_int(3)),
            static_cast<std::uint32_t>(q.get_int(4)), static_cast<std::uint32_t>(q.get_int(5))}] = rf;
  }
}

std::optional<netsim::RecordedFate> RecordedNetwork::do_lookup(netsim::NodeId src, netsim::NodeId dst,
                                                               netsim::MessageMeta m) const {
  auto it = fates_.find({src, dst, m.kind, m.cycle, m.iteration});
  if (it == fates_.end()) return std::nullopt;
  return it->second;
}

RunConfig stored_scenario(const std::string& db_path, const std::vector<Override>& overrides) {
  if (!std::filesystem::exists(db_path)) throw eventlog::SqliteError(db_path + ": no such file");
  Database db(db_path, Database::Mode::read_only);
  const Stored st = read_run(db);
  return load_scenario_text(st.text, db_path + " (stored scenario)", overrides, &st.seed);
}

namespace {

// One item of a robot's logged history, in log (seq) order.
struct LogItem {
  enum class Type { own, delivery, fault };
  Type type = Type::own;
  std::int64_t seq = 0, t_ns = 0;
  std::string kind, detail, payload;
  std::int64_t peer = -1, a = 0, b = 0, c = 0, d = 0;
  int nv = 0;
  std::array<double, 6> v{};
  int src = -1;  // delivery: sender
};

std::string describe(const LogItem& it) {
  std::ostringstream o;
  o << "seq=" << it.seq << " t_ns=" << it.t_ns << " " << it.kind;
  if (it.type == LogItem::Type::delivery) o << " from " << it.src << " (message " << it.a << ")";
  else o << " a=" << it.a << " b=" << it.b << " c=" << it.c << " d=" << it.d << (it.detail.empty() ? "" : " cause=" + it.detail);
  for (int i = 0; i < it.nv; ++i) o << " v" << i << "=" << it.v[static_cast<std::size_t>(i)];
  if (!it.payload.empty() && it.type == LogItem::Type::own) o << " payload=" << it.payload.size() << " bytes";
  return o.str();
}

LogItem from_record(const TraceRecord& r) {
  LogItem it;
  it.t_ns = r.t.ns();
  it.kind = std::string(r.kind);
  it.detail = std::string(r.cause);
  it.peer = r.peer;
  it.a = r.a;
  it.b = r.b;
  it.c = r.c;
  it.d = r.d;
  it.nv = r.nv;
  it.v = r.v;
  it.payload = std::string(r.blob);
  return it;
}

// Equal as the log would store them; message ids of broadcasts are global counters of the
// whole run and are not compared (the robot runs alone here).
bool same(const LogItem& logged, const LogItem& now) {
  if (logged.kind != now.kind || logged.t_ns != now.t_ns || logged.detail != now.detail || logged.nv != now.nv) return false;
  if (logged.kind != "msg.tx" && logged.a != now.a) return false;
  if (logged.b != now.b || logged.c != now.c || logged.d != now.d) return false;
  if (logged.kind == "msg.tx" && logged.payload != now.payload) return false;
  for (int i = 0; i < logged.nv; ++i)
    if (logged.v[static_cast<std::size_t>(i)] != now.v[static_cast<std::size_t>(i)]) return false;
  return true;
}

std::vector<LogItem> robot_history(Database& db, int robot) {
  std::vector<LogItem> items;
  Statement own(db,
                "SELECT e.seq, e.t_ns, e.kind, coalesce(e.peer, -1), e.a, e.b, e.c, e.d, coalesce(e.detail, ''), e.v0, e.v1, e.v2, e.v3, "
                "e.v4, e.v5, CASE WHEN e.kind = 'msg.tx' THEN (SELECT b.payload FROM broadcasts b WHERE b.event_seq = e.seq) END "
                "FROM events e WHERE e.robot = ? AND e.kind NOT IN ('msg.rx', 'topology') ORDER BY e.seq");
  own.bind(1, static_cast<std::int64_t>(robot));
  while (own.step()) {
    LogItem it;
    it.seq = own.get_int(0);
    it.t_ns = own.get_int(1);
    it.kind = own.get_text(2);
    it.peer = own.get_int(3);
    it.a = own.get_int(4);
    it.b = own.get_int(5);
    it.c = own.get_int(6);
    it.d = own.get_int(7);
    it.detail = own.get_text(8);
    for (int i = 0; i < 6 && !own.is_null(9 + i); ++i) it.v[static_cast<std::size_t>(it.nv++)] = own.get_double(9 + i);
    it.payload = own.get_text(15);
    items.push_back(std::move(it));
  }
  // The payloads of the broadcasts, by message id.
  std::map<std::int64_t, std::string> payloads;
  {
    Statement p(db, "SELECT id, payload FROM broadcasts");
    while (p.step()) payloads.emplace(p.get_int(0), p.get_text(1));
  }
  Statement del(db,
                "SELECT e.seq, e.t_ns, e.robot, e.a, e.b, e.d "
                "FROM events e WHERE e.kind = 'msg.rx' AND e.peer = ? AND e.detail = 'delivered' ORDER BY e.seq");
  del.bind(1, static_cast<std::int64_t>(robot));
  while (del.step()) {
    LogItem it;
    it.type = LogItem::Type::delivery;
    it.kind = "delivery";
    it.seq = del.get_int(0);
    it.t_ns = del.get_int(1);
    it.src = static_cast<int>(del.get_int(2));
    it.a = del.get_int(3);
    it.b = del.get_int(4);
    it.d = del.get_int(5);
    if (const auto p = payloads.find(it.a); p != payloads.end()) it.payload = p->second;
    items.push_back(std::move(it));
  }
  Statement flt(db, "SELECT seq, t_ns, detail FROM events WHERE kind = 'topology' AND robot = ? AND detail IN ('node_crash', 'node_restart')");
  flt.bind(1, static_cast<std::int64_t>(robot));
  while (flt.step()) {
    LogItem it;
    it.type = LogItem::Type::fault;
    it.seq = flt.get_int(0);
    it.t_ns = flt.get_int(1);
    it.kind = flt.get_text(2);
    items.push_back(std::move(it));
  }
  std::sort(items.begin(), items.end(), [](const LogItem& x, const LogItem& y) { return x.seq < y.seq; });
  return items;
}

// Compares the robot's records with the log as they are produced, and injects the logged
// deliveries that come right after each record at the same instant.
class Redrive final : public TraceSink {
 public:
  Redrive(int robot, std::vector<LogItem> items) : robot_(robot), items_(std::move(items)) {}
  agents::Robot* r = nullptr;
  std::size_t ptr = 0;
  bool diverged = false;
  std::string report;
  std::uint64_t own = 0, injected = 0;

  // Injects consecutive non-own items at time t_ns.
  void inject_at(std::int64_t t_ns) {
    while (!diverged && ptr < items_.size() && items_[ptr].type != LogItem::Type::own && items_[ptr].t_ns == t_ns) {
      const LogItem& it = items_[ptr++];
      ++injected;
      if (it.type == LogItem::Type::fault) {
        if (it.kind == "node_crash") r->crash();
        else r->restart();
      } else {
        r->on_receive(netsim::Delivery{it.src, robot_, static_cast<std::uint64_t>(it.a), netsim::MessageMeta::unpack(it.b),
                                       it.payload, Time::from_ns(it.d)});
      }
    }
  }
  const std::vector<LogItem>& items() const { return items_; }

 private:
  void do_record(const TraceRecord& rec) override {
    if (diverged || rec.node != robot_ || rec.kind == "msg.rx" || rec.kind == "topology") return;
    LogItem now = from_record(rec);
    if (ptr >= items_.size() || items_[ptr].type != LogItem::Type::own || !same(items_[ptr], now)) {
      diverged = true;
      std::ostringstream o;
      o << "robot " << robot_ << ": first mismatch after " << own << " matching records and " << injected << " injected deliveries:\n"
        << "  logged:      " << (ptr < items_.size() ? describe(items_[ptr]) : std::string("(the log has nothing more)")) << "\n"
        << "  re-driven:   " << describe(now) << "\n";
      report = o.str();
      return;
    }
    ++ptr;
    ++own;
    inject_at(rec.t.ns());
  }
  int robot_;
  std::vector<LogItem> items_;
};

}  // namespace

int replay_robot(const std::string& db_path, int robot, std::ostream& out) {
  if (!std::filesystem::exists(db_path)) throw eventlog::SqliteError(db_path + ": no such file");
  Database db(db_path, Database::Mode::read_only);
  const Stored st = read_run(db);
  const RunConfig rc = load_scenario_text(st.text, db_path + " (stored scenario)", {}, &st.seed);
  if (robot < 0 || robot >= static_cast<int>(rc.start.size()))
    throw std::invalid_argument("--robot " + std::to_string(robot) + ": the run has robots 0.." + std::to_string(rc.start.size() - 1));
  Redrive drive(robot, robot_history(db, robot));

  auto curve = agents::CurveRegistry::instance().make(rc.curve_name, rc.curve_params);
  Simulation sim;
  netsim::Medium medium(sim, rc.medium, drive);
  // The other robots are absent: placeholders far away keep robot ids equal to node ids.
  struct Nobody final : netsim::Receiver {
    void on_receive(const netsim::Delivery&) override {}
  } nobody;
  for (int k = 0; k < robot; ++k) medium.add_node({1e9 + 10.0 * k, 1e9}, nobody);
  const std::string solver = rc.solver;
  const agents::SolverOptions so = rc.solver_options;
  agents::Robot r(sim, medium, drive, robot, *curve, rc.controller, [solver, so] { return agents::make_solver(solver, so); },
                  rc.timing, rc.start[static_cast<std::size_t>(robot)]);
  drive.r = &r;
  sim.spawn(r.run(), "robot " + std::to_string(robot));
  const auto& items = drive.items();
  while (!drive.diverged && drive.ptr < items.size()) {
    const LogItem& next = items[drive.ptr];
    if (next.type != LogItem::Type::own) {
      const Time t = Time::from_ns(next.t_ns);
      if (sim.now() < t) sim.run_before(t);  // the robot's own records up to t are checked meanwhile
      if (!drive.diverged && drive.ptr < items.size() && items[drive.ptr].type != LogItem::Type::own &&
          items[drive.ptr].t_ns == sim.now().ns())
        drive.inject_at(sim.now().ns());
      continue;
    }
    if (!sim.step()) {
      out << "robot " << robot << ": the re-driven robot stopped, but the log goes on:\n  logged:      " << describe(next) << "\n";
      return 1;
    }
  }
  if (!drive.diverged) sim.run();  // nothing may follow the last logged record
  if (drive.diverged) {
    out << drive.report;
    return 1;
  }
  out << "robot " << robot << ": " << drive.own << " records re-driven from " << drive.injected
      << " logged deliveries and faults match the log\n";
  return 0;
}

int verify_log(const std::string& db_path, std::ostream& out) {
  if (!std::filesystem::exists(db_path)) throw eventlog::SqliteError(db_path + ": no such file");
  Database logged(db_path, Database::Mode::read_only);
  const Stored st = read_run(logged);
  const RunConfig rc = load_scenario_text(st.text, db_path + " (stored scenario)", {}, &st.seed);
  const bool prefix = st.status != "finished";

  const std::string tmp = (std::filesystem::temp_directory_path() / ("dmpcsim-verify-" + std::to_string(::getpid()) + ".sqlite")).string();
  struct Cleanup {
    std::string p;
    ~Cleanup() {
      std::error_code ec;
      for (const char* s : {"", "-wal", "-shm"}) std::filesystem::remove(p + s, ec);
    }
  } cleanup{tmp};
  {
    eventlog::EventLogWriter w(tmp, run_info(rc));
    RunOptions opt;
    opt.extra_sink = &w;
    const RunResult r = run_scenario(rc, opt);
    w.finish("finished", "", r.fingerprint, r.events);
  }
  Database fresh(tmp, Database::Mode::read_only);
  std::uint64_t compared = 0;
  for (const auto& [table, cols] : kCompared) {
    const std::string order = table == "events" ? " ORDER BY seq" : " ORDER BY event_seq";
    Statement a(logged, "SELECT " + cols + " FROM " + table + order);
    Statement b(fresh, "SELECT " + cols + " FROM " + table + order);
    for (std::uint64_t row = 0;; ++row) {
      const bool ha = a.step();
      const bool hb = ha || !prefix ? b.step() : false;
      if (!ha && !hb) break;
      if (!ha) {
        if (prefix) break;  // an interrupted run's log is a prefix of the re-execution
        out << "first divergence in " << table << " at row " << row << ": the log ends here, the re-execution goes on:\n"
            << "  re-executed: " << row_text(b) << "\n";
        return 1;
      }
      if (!hb) {
        out << "first divergence in " << table << " at row " << row << ": the re-execution ends here, the log goes on:\n"
            << "  logged:      " << row_text(a) << "\n";
        return 1;
      }
      for (int i = 0; i < a.columns(); ++i)
        if (!a.same_column(i, b, i)) {
          out << "first divergence in " << table << " at row " << row << ", column " << a.column_name(i) << ":\n"
              << "  logged:      " << row_text(a) << "\n"
              << "  re-executed: " << row_text(b) << "\n";
          return 1;
        }
      ++compared;
    }
  }
  out << "verified: " << compared << " rows of events, messages, states and admm are identical to a re-execution"
      << (prefix ? " (the log is of a run that did not finish: compared as a prefix)" : "") << "\n";
  return 0;
}

namespace {
std::string csv_field(const Statement& s, int i) {
  if (s.is_null(i)) return "";
  std::string v = s.describe(i);
  if (v.size() >= 2 && v.front() == '\'' && v.back() == '\'') v = s.get_text(i);
  if (v.find_first_of(",\"\n") != std::string::npos) {
    std::string q = "\"";
    for (char c : v) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
  }
  return v;
}
}  // namespace

void export_csv(const std::string& db_path, const std::string& dir, std::ostream& out) {
  if (!std::filesystem::exists(db_path)) throw eventlog::SqliteError(db_path + ": no such file");
  Database db(db_path, Database::Mode::read_only);
  (void)read_run(db);
  std::filesystem::create_directories(dir);
  for (const char* what : {"trajectories", "message_fates", "residuals", "run", "robots", "topology", "events"}) {
    const std::string w = what;
    const std::string order = w == "run" ? "" : w == "events" ? " ORDER BY seq" : w == "topology" ? " ORDER BY rowid" : "";
    Statement q(db, "SELECT * FROM " + w + order);
    std::ostringstream csv;
    for (int i = 0; i < q.columns(); ++i) csv << (i ? "," : "") << q.column_name(i);
    csv << "\n";
    std::uint64_t n = 0;
    while (q.step()) {
      for (int i = 0; i < q.columns(); ++i) csv << (i ? "," : "") << csv_field(q, i);
      csv << "\n";
      ++n;
    }
    const std::string path = (std::filesystem::path(dir) / (std::string(what) + ".csv")).string();
    write_file_atomic(path, csv.str());
    out << path << ": " << n << " rows\n";
  }
}

}  // namespace dmpc::app

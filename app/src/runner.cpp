#include "dmpc/app/runner.hpp"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <unistd.h>

namespace dmpc::app {

namespace {

RunResult::Stat stats_of(std::vector<double> v) {
  RunResult::Stat s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  s.max = v.back();
  // p99 by the nearest-rank method.
  const auto rank = static_cast<std::size_t>(std::ceil(0.99 * static_cast<double>(v.size())));
  s.p99 = v[std::max<std::size_t>(rank, 1) - 1];
  return s;
}

}  // namespace

RunResult run_scenario(const RunConfig& rc, const RunOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  auto curve = agents::CurveRegistry::instance().make(rc.curve_name, rc.curve_params);
  Simulation sim;
  FingerprintSink fp;
  TeeSink tee;
  tee.add(fp);
  if (opt.extra_sink) tee.add(*opt.extra_sink);
  netsim::Medium medium(sim, rc.medium, tee);
  medium.set_oracle(opt.oracle);
  const auto make_solver = solver_factory(rc);
  std::vector<std::unique_ptr<agents::Robot>> robots;
  for (std::size_t i = 0; i < rc.start.size(); ++i)
    robots.push_back(std::make_unique<agents::Robot>(sim, medium, tee, static_cast<int>(i), *curve, rc.controller, make_solver,
                                                     rc.timing, rc.start[i]));
  // Faults first, so that a fault at t runs before the robots' events at t.
  for (const auto& f : rc.faults) {
    sim.schedule_at(Time{} + f.t, [&medium, &robots, &tee, &sim, f] {
      TraceRecord r;
      r.t = sim.now();
      r.kind = "topology";
      r.cause = to_string(f.kind);  // a string literal, as TraceRecord requires
      r.node = f.a;
      r.peer = f.b;
      tee.record(r);
      switch (f.kind) {
        case FaultKind::link_down:
        case FaultKind::link_up:
          medium.set_link_up(f.a, f.b, f.kind == FaultKind::link_up);
          if (!f.one_way) medium.set_link_up(f.b, f.a, f.kind == FaultKind::link_up);
          break;
        case FaultKind::node_crash: robots[static_cast<std::size_t>(f.a)]->crash(); break;
        case FaultKind::node_restart: robots[static_cast<std::size_t>(f.a)]->restart(); break;
        case FaultKind::partition: medium.set_partition(f.group); break;
        case FaultKind::heal: medium.set_partition({}); break;
      }
    });
  }
  for (auto& r : robots) sim.spawn(r->run(), "robot " + std::to_string(r->id()));

  const double T = rc.timing.cycles * rc.timing.dt_s;
  const Time end = Time{} + rc.timing.dt * rc.timing.cycles;
  bool stopped = false;
  for (int s = 1;; ++s) {
    const Time chunk = std::min(end, Time{} + Duration::from_seconds(static_cast<double>(s)));
    sim.run_until(chunk);
    if (opt.progress) opt.progress(sim.now().seconds(), T);
    if (chunk >= end) break;
    if (opt.should_stop && opt.should_stop()) {
      stopped = true;
      break;
    }
  }
  if (!stopped) sim.run();  // the robots' final plant step at exactly `end`

  RunResult res;
  res.scenario = rc.name;
  res.seed = rc.seed;
  res.robots = static_cast<int>(robots.size());
  res.sim_time_s = sim.now().seconds();
  // States: robot i's k-th record is at time k dt for every robot, so interleave by k.
  const std::size_t steps = robots.empty() ? 0 : robots[0]->states().size();
  for (std::size_t k = 0; k < steps; ++k)
    for (auto& r : robots)
      if (k < r->states().size()) res.states.push_back(r->states()[k]);
  const bool complete = std::all_of(robots.begin(), robots.end(), [&](auto& r) { return r->states().size() == steps; });
  if (complete) res.metrics = agents::compute_metrics(res.states, res.robots, rc.robot_radius);
  res.messages = medium.stats();
  std::vector<double> pr, du, solve;
  double iters = 0;
  std::size_t cycles = 0;
  for (auto& r : robots) {
    for (const auto& x : r->stats().final_residuals) {
      pr.push_back(x.primal);
      du.push_back(x.dual);
    }
    for (int n : r->stats().iterations_completed) {
      iters += n;
      ++cycles;
    }
    solve.insert(solve.end(), r->stats().solve_wall_s.begin(), r->stats().solve_wall_s.end());
    res.solve_failures += static_cast<std::uint64_t>(r->stats().solve_failures);
    res.stale_messages += r->stats().stale_messages;
  }
  res.primal = stats_of(pr);
  res.dual = stats_of(du);
  res.iterations_mean = cycles ? iters / static_cast<double>(cycles) : 0;
  res.solves = solve.size();
  res.solve_s = stats_of(solve);
  res.events = sim.events_executed();
  res.trace_records = fp.records();
  res.imposed_fates = medium.imposed();
  res.fingerprint = fp.hex();
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return res;
}

namespace {
// Shortest round-trip decimal for doubles; JSON has no NaN/inf, so those become null.
std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}
std::string str(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    switch (c) {
      case '"': o += "\\\""; break;
      case '\\': o += "\\\\"; break;
      case '\n': o += "\\n"; break;
      case '\t': o += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char b[8];
          std::snprintf(b, sizeof b, "\\u%04x", c);
          o += b;
        } else {
          o += c;
        }
    }
  }
  return o + "\"";
}
std::string stat(const RunResult::Stat& s) {
  return "{\"mean\": " + num(s.mean) + ", \"p99\": " + num(s.p99) + ", \"max\": " + num(s.max) + "}";
}
}  // namespace

std::string summary_json(const RunResult& r) {
  std::ostringstream o;
  const auto& m = r.metrics;
  o << "{\n";
  o << "  \"scenario\": " << str(r.scenario) << ",\n";
  o << "  \"seed\": " << r.seed << ",\n";
  o << "  \"robots\": " << r.robots << ",\n";
  o << "  \"sim_time_s\": " << num(r.sim_time_s) << ",\n";
  o << "  \"wall_s\": " << num(r.wall_s) << ",\n";
  o << "  \"min_distance_m\": " << num(m.min_distance) << ",\n";
  o << "  \"collisions\": " << m.collisions << ",\n";
  o << "  \"first_collision_t\": " << (m.first_collision_t < 0 ? "null" : num(m.first_collision_t)) << ",\n";
  o << "  \"final_max_abs_phi\": " << num(m.final_max_abs_phi) << ",\n";
  o << "  \"convergence_time_s\": " << (m.convergence_time < 0 ? "null" : num(m.convergence_time)) << ",\n";
  o << "  \"angular_speed\": [";
  for (std::size_t i = 0; i < m.angular_speed.size(); ++i) o << (i ? ", " : "") << num(m.angular_speed[i]);
  o << "],\n";
  o << "  \"messages\": {\"sent\": " << r.messages.sent << ", \"offered\": " << r.messages.offered
    << ", \"delivered\": " << r.messages.fate[0] << ", \"dropped\": {";
  for (std::size_t f = 1; f < netsim::kFateCount; ++f)
    o << (f > 1 ? ", " : "") << "\"" << netsim::kFateNames[f] << "\": " << r.messages.fate[f];
  o << "}, \"stale\": " << r.stale_messages << "},\n";
  o << "  \"bytes\": " << r.messages.bytes_sent << ",\n";
  o << "  \"admm\": {\"primal_residual\": " << stat(r.primal) << ", \"dual_residual\": " << stat(r.dual)
    << ", \"iterations_per_cycle_mean\": " << num(r.iterations_mean) << "},\n";
  o << "  \"solves\": {\"count\": " << r.solves << ", \"mean_s\": " << num(r.solve_s.mean) << ", \"p99_s\": "
    << num(r.solve_s.p99) << ", \"max_s\": " << num(r.solve_s.max) << ", \"failures\": " << r.solve_failures << "},\n";
  o << "  \"events\": " << r.events << ",\n";
  o << "  \"trace_records\": " << r.trace_records << ",\n";
  o << "  \"fingerprint\": " << str(r.fingerprint) << "\n";
  o << "}\n";
  return o.str();
}

std::string summary_text(const RunResult& r) {
  const auto& m = r.metrics;
  char b[4096];
  std::uint64_t dropped = 0;
  for (std::size_t f = 1; f < netsim::kFateCount; ++f) dropped += r.messages.fate[f];
  std::string causes;
  for (std::size_t f = 1; f < netsim::kFateCount; ++f)
    if (r.messages.fate[f]) causes += " " + std::string(netsim::kFateNames[f]) + "=" + std::to_string(r.messages.fate[f]);
  double wmin = 1e9, wmax = -1e9;
  for (double w : m.angular_speed) {
    wmin = std::min(wmin, w);
    wmax = std::max(wmax, w);
  }
  const bool same_dir = !m.angular_speed.empty() && (wmin > 0 || wmax < 0);
  std::snprintf(b, sizeof b,
                "scenario %s  seed %llu  robots %d  simulated %.1f s in %.2f s wall\n"
                "  safety        min distance %.3f m (a collision is below 2r), %d colliding pair(s)%s\n"
                "  convergence   final max|phi| %.2e, converged (max|phi| < 0.05 for good) %s\n"
                "  circulation   angular speed %.3f .. %.3f rad/s over the last 10 s, %s\n"
                "  network       %llu broadcasts, %llu delivered, %llu dropped%s%s, %llu bytes sent\n"
                "  admm          %.2f iterations/cycle, final primal residual mean %.2e max %.2e\n"
                "  solves        %llu, mean %.1f us, p99 %.1f us, max %.1f us, %llu failed\n"
                "  events        %llu, fingerprint %s\n",
                r.scenario.c_str(), static_cast<unsigned long long>(r.seed), r.robots, r.sim_time_s, r.wall_s,
                m.min_distance, m.collisions,
                m.first_collision_t >= 0 ? (" (first at t = " + std::to_string(m.first_collision_t) + " s)").c_str() : "",
                m.final_max_abs_phi,
                m.convergence_time >= 0 ? ("at t = " + std::to_string(m.convergence_time).substr(0, 5) + " s").c_str() : "never",
                wmin, wmax, same_dir ? (wmin > 0 ? "all counter-clockwise" : "all clockwise") : "directions differ",
                static_cast<unsigned long long>(r.messages.sent), static_cast<unsigned long long>(r.messages.fate[0]),
                static_cast<unsigned long long>(dropped), causes.empty() ? "" : " (", causes.empty() ? "" : (causes.substr(1) + ")").c_str(),
                static_cast<unsigned long long>(r.messages.bytes_sent), r.iterations_mean, r.primal.mean, r.primal.max,
                static_cast<unsigned long long>(r.solves), r.solve_s.mean * 1e6, r.solve_s.p99 * 1e6, r.solve_s.max * 1e6,
                static_cast<unsigned long long>(r.solve_failures), static_cast<unsigned long long>(r.events),
                r.fingerprint.c_str());
  return b;
}

void write_file_atomic(const std::string& path, const std::string& content) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(path + ": cannot write (" + std::string(std::strerror(errno)) + ")");
    out << content;
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      throw std::runtime_error(path + ": write failed (" + std::string(std::strerror(errno)) + ")");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string err = std::strerror(errno);
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": cannot replace (" + err + ")");
  }
}

}  // namespace dmpc::app

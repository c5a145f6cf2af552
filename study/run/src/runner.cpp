#include "dmpc/run/runner.hpp"

#include "dmpc/core/trace_kinds.hpp"

#include "dmpc/run/wiring.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

namespace dmpc::study {

namespace {

// Runs to the end one simulated second at a time, reporting progress and polling for a
// stop between seconds. Returns false if stopped early.
bool run_in_seconds(Simulation& sim, const RunConfig& rc, const RunOptions& opt) {
  const double T = rc.timing.cycles * rc.timing.dt_s;
  const Time end = Time{} + rc.timing.dt * rc.timing.cycles;
  for (int s = 1;; ++s) {
    const Time chunk = std::min(end, Time{} + Duration::from_seconds(static_cast<double>(s)));
    sim.run_until(chunk);
    if (opt.progress) opt.progress(sim.now().seconds(), T);
    if (chunk >= end) break;
    if (opt.should_stop && opt.should_stop()) return false;
  }
  // run_until(end) ran the robots' final plant step at `end`; what is still queued (messages
  // in flight, whose delivery the latency model puts after the end) runs now, so that
  // their fates are in the log and the counts. The live runtime does the same.
  sim.run();
  return true;
}

// Mean (summed in ascending order), nearest-rank p99 and max.
template <class T>
RunResult::Stat stat_of(std::vector<T> v) {
  RunResult::Stat s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  double sum = 0;
  for (const T x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  s.max = v.back();
  // p99 by the nearest-rank method.
  const auto rank = static_cast<std::size_t>(std::ceil(0.99 * static_cast<double>(v.size())));
  s.p99 = v[std::max<std::size_t>(rank, 1) - 1];
  return s;
}

}  // namespace

RunResult::Stat stats_of(std::vector<double> v) { return stat_of(std::move(v)); }

// The states of all robots (if kept), their extent and, if every robot has all of them,
// the run metrics (computed from each robot's states: no interleaved copy is needed).
void gather_states(RunResult& res, const std::vector<const std::vector<agents::StateRecord>*>& per_robot, const RunConfig& rc,
                   bool keep_states) {
  for (const auto* r : per_robot)
    for (const auto& s : *r) {
      res.extent.x0 = std::min(res.extent.x0, s.x.x());
      res.extent.x1 = std::max(res.extent.x1, s.x.x());
      res.extent.y0 = std::min(res.extent.y0, s.x.y());
      res.extent.y1 = std::max(res.extent.y1, s.x.y());
    }
  if (keep_states) {  // robot i's k-th record is at time k dt for every robot, so interleave by k
    const std::size_t steps = per_robot.empty() ? 0 : per_robot[0]->size();
    std::size_t total = 0;
    for (const auto* r : per_robot) total += r->size();
    res.states.reserve(total);
    for (std::size_t k = 0; k < steps; ++k)
      for (const auto* r : per_robot)
        if (k < r->size()) res.states.push_back((*r)[k]);
  }
  if (static_cast<int>(per_robot.size()) == res.robots) res.metrics = agents::compute_metrics(per_robot, rc.robot_radius);
}

void gather_states(RunResult& res, const Robots& robots, const RunConfig& rc, bool keep_states) {
  std::vector<const std::vector<agents::StateRecord>*> per_robot;
  for (const auto& r : robots) per_robot.push_back(&r->states());
  gather_states(res, per_robot, rc, keep_states);
}

// Residuals, iterations, solves and stale messages over robots and cycles.
void gather_robot_stats(RunResult& res, const std::vector<const agents::RobotStats*>& stats) {
  std::vector<double> pr, du;
  std::vector<float> solve;
  double iters = 0;
  std::size_t cycles = 0;
  for (const auto* st : stats) {
    for (const auto& x : st->final_residuals) {
      pr.push_back(x.primal);
      du.push_back(x.dual);
      res.final_primal.push_back(x.primal);
    }
    for (int n : st->iterations_completed) {
      iters += n;
      ++cycles;
    }
    solve.insert(solve.end(), st->solve_wall_s.begin(), st->solve_wall_s.end());
    res.solve_failures += static_cast<std::uint64_t>(st->solve_failures);
    res.stale_messages += st->stale_messages;
    res.future_messages += st->future_messages;
    res.robot_cycle_ends.push_back({st->cycles_n_max, st->solve_overruns, st->windows_exhausted, st->cycles_crashed, st->cycles_converged});
    res.cycle_ends.converged += st->cycles_converged;
    res.iterations_skipped += st->iterations_skipped;
    res.cycle_ends.n_max += st->cycles_n_max;
    res.cycle_ends.solve_overrun += st->solve_overruns;
    res.cycle_ends.window_exhausted += st->windows_exhausted;
    res.cycle_ends.crashed += st->cycles_crashed;
  }
  res.primal = stat_of(std::move(pr));
  res.dual = stat_of(std::move(du));
  res.iterations_mean = cycles ? iters / static_cast<double>(cycles) : 0;
  res.solves = solve.size();
  res.solve_s = stat_of(std::move(solve));
}

void gather_robot_stats(RunResult& res, const Robots& robots) {
  std::vector<const agents::RobotStats*> stats;
  for (const auto& r : robots) stats.push_back(&r->stats());
  gather_robot_stats(res, stats);
}

RunResult run_scenario(const RunConfig& rc, const RunOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  auto curve = make_curve(rc);
  Simulation sim;
  sim.set_threads(opt.threads);
  FingerprintSink fp;
  TeeSink tee;
  tee.add(fp);
  if (opt.extra_sink) tee.add(*opt.extra_sink);
  netsim::Medium medium(sim, rc.medium, tee);
  medium.set_oracle(opt.oracle);
  std::vector<std::unique_ptr<agents::Robot>> robots;
  for (std::size_t i = 0; i < rc.start.size(); ++i) robots.push_back(make_robot(sim, medium, tee, *curve, rc, static_cast<int>(i)));
  // Faults first, so that a fault at t runs before the robots' events at t.
  for (const auto& f : rc.faults) {
    sim.schedule_at(Time{} + f.t, [&medium, &robots, &tee, &sim, f] {
      // to_string gives a string literal, as a record's labels require.
      tee.record(trace::to_record(trace::Topology{.change = to_string(f.kind), .a = f.a, .b = f.b}, sim.now()));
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
  const bool completed = run_in_seconds(sim, rc, opt);

  RunResult res;
  res.interrupted = !completed;
  res.messages = medium.stats();
  res.imposed_fates = medium.imposed();
  res.channel = channel_figures(medium);
  gather_run(res, sim, fp, robots, rc, wall0, opt.keep_states);
  return res;
}

void gather_run(RunResult& res, const Simulation& sim, const FingerprintSink& fp, const Robots& robots, const RunConfig& rc,
                std::chrono::steady_clock::time_point wall0, bool keep_states) {
  res.scenario = rc.name;
  res.seed = rc.seed;
  res.robots = static_cast<int>(robots.size());
  // The duration apart from the drain of the messages still in flight at its end, which
  // the summary reports on its own (sim_time_s is then the scenario's duration_s).
  const Time end = Time{} + rc.timing.dt * rc.timing.cycles;
  res.sim_time_s = std::min(sim.now(), end).seconds();
  res.drain_s = sim.now() > end ? (sim.now() - end).seconds() : 0.0;
  gather_states(res, robots, rc, keep_states);
  gather_robot_stats(res, robots);
  res.events = sim.events_executed();
  res.trace_records = fp.records();
  res.warnings = rc.warnings;
  res.fingerprint = fp.hex();
  res.n_max = rc.controller.n_max;
  res.stopping = rc.controller.stop.enabled();
  res.diagnostics = consensus_diagnostics(res, rc);
  res.warnings.insert(res.warnings.end(), res.diagnostics.begin(), res.diagnostics.end());
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
}

void create_output_dir(const std::string& dir, const std::string& what) {
  std::error_code ec;
  const auto st = std::filesystem::status(dir, ec);
  if (std::filesystem::exists(st) && !std::filesystem::is_directory(st))
    throw std::invalid_argument(what + " " + dir + ": exists and is not a directory");
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::invalid_argument(what + " " + dir + ": cannot create the directory (" + ec.message() + ")");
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

}  // namespace dmpc::study

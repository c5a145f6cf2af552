#include "dmpc/live/runtime.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/address_v4.hpp>

#include "dmpc/agents/metrics.hpp"
#include "dmpc/app/wiring.hpp"
#include "dmpc/core/trace_kinds.hpp"

namespace dmpc::live {

namespace {

// The pacing quantum: the longest the loop sleeps when no datagram comes. The core does
// not expose the next event's time, so the loop wakes at least this often (wall time).
constexpr auto kQuantum = std::chrono::microseconds(200);

double quantile_s(std::vector<std::int64_t> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
  return static_cast<double>(v[std::max<std::size_t>(rank, 1) - 1]) * 1e-9;
}

// Counts the decode errors as they are traced.
class DecodeErrorCounter final : public TraceSink {
 public:
  std::uint64_t n = 0;

 private:
  void do_record(const TraceRecord& r) override {
    if (r.kind == trace::MsgRx::kName && r.cause == netsim::to_string(netsim::Fate::decode_error)) ++n;
  }
};

}  // namespace

LiveResult run_live(const app::RunConfig& rc, const app::LiveSection& section, const LiveOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  auto curve = app::make_curve(rc);
  boost::asio::io_context io;
  Simulation sim;
  FingerprintSink fp;
  DecodeErrorCounter decode_errors;
  TeeSink tee;
  tee.add(fp);
  tee.add(decode_errors);
  if (opt.extra_sink) tee.add(*opt.extra_sink);
  RealtimeClock clock(opt.time_scale);
  UdpConfig ucfg;
  ucfg.address = boost::asio::ip::make_address_v4(section.address);
  ucfg.base_port = section.base_port;
  ucfg.max_datagram_bytes = section.max_datagram_bytes;
  ucfg.max_cycles_ahead = section.max_cycles_ahead;
  ucfg.dt = rc.timing.dt;
  UdpTransport net(io, sim, rc.medium, ucfg, tee, clock);
  std::vector<std::unique_ptr<agents::Robot>> robots;
  for (std::size_t i = 0; i < rc.start.size(); ++i)
    robots.push_back(app::make_robot(sim, net, tee, *curve, rc, static_cast<int>(i)));  // the robot that `run` builds
  // Faults: crash and restart act on the robot; the scripted network (links, partitions)
  // is not emulated live, and the command refuses it before we get here.
  for (const auto& f : rc.faults) {
    if (f.kind != app::FaultKind::node_crash && f.kind != app::FaultKind::node_restart) continue;
    sim.schedule_at(Time{} + f.t, [&robots, &tee, &sim, f] {
      tee.record(trace::to_record(trace::Topology{.change = app::to_string(f.kind), .a = f.a, .b = f.b}, sim.now()));
      if (f.kind == app::FaultKind::node_crash) robots[static_cast<std::size_t>(f.a)]->crash();
      else robots[static_cast<std::size_t>(f.a)]->restart();
    });
  }
  for (auto& r : robots) sim.spawn(r->run(), "robot " + std::to_string(r->id()));
  net.start();

  // The paced loop: run what is due, then wait for a datagram or the quantum.
  const Time end = Time{} + rc.timing.dt * rc.timing.cycles;
  const double T = rc.timing.cycles * rc.timing.dt_s;
  LiveFigures fig;
  fig.time_scale = opt.time_scale;
  clock.restart();
  int next_second = 1;
  bool stopped = false;
  for (;;) {
    const Time target = std::min(end, std::max(sim.now(), clock.now()));
    sim.run_until(target);
    fig.max_lag_s = std::max(fig.max_lag_s, (clock.now() - target).seconds());
    if (target >= end) break;
    if (sim.now().seconds() >= next_second) {
      ++next_second;
      if (opt.each_second) opt.each_second(sim.now().seconds(), T, net);
    }
    if (opt.should_stop && opt.should_stop()) {
      stopped = true;
      break;
    }
    // Wait for the first datagram (or the quantum), then read every one that is ready:
    // a loop that lags behind must not read one datagram per pass.
    if (io.run_one_for(kQuantum) > 0) io.poll();
  }
  // run_until(end) ran the robots' final plant step at `end`. What the emulation holds for
  // later (deliveries after the end) is not run: the run ends at `end`, as a simulated one.
  (void)stopped;
  // The team's last datagrams are still on their way: read them for the real-loss count.
  net.stop_events();
  io.restart();
  io.run_for(std::chrono::milliseconds(20));
  net.close();
  io.restart();
  io.poll();

  app::RunResult res;
  res.scenario = rc.name;
  res.seed = rc.seed;
  res.robots = static_cast<int>(robots.size());
  res.sim_time_s = sim.now().seconds();
  app::gather_states(res, robots, rc);
  app::gather_robot_stats(res, robots);
  for (auto& r : robots)
    for (int n : r->stats().iterations_completed) {
      ++fig.cycles;
      if (n < rc.controller.n_max) ++fig.overruns;
    }
  res.messages = net.medium_stats();
  res.events = sim.events_executed();
  res.trace_records = fp.records();
  res.warnings = rc.warnings;
  res.fingerprint = fp.hex();
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

  fig.net = net.stats();
  for (std::size_t i = 0; i < net.size(); ++i) fig.ports.push_back(net.port(static_cast<netsim::NodeId>(i)));
  fig.decode_errors = decode_errors.n;
  fig.latency_p50_s = quantile_s(fig.net.latency_ns, 0.50);
  fig.latency_p99_s = quantile_s(fig.net.latency_ns, 0.99);
  fig.real_lost = fig.net.datagrams_sent > fig.net.team_datagrams_read ? fig.net.datagrams_sent - fig.net.team_datagrams_read : 0;
  return LiveResult{std::move(res), std::move(fig)};
}

std::string live_text(const LiveFigures& f) {
  char b[512];
  std::snprintf(b, sizeof b,
                "  live          time scale %g, %zu UDP sockets; %llu datagrams sent, %llu read, %llu lost for real, %llu send errors\n"
                "  real latency  p50 %.1f us, p99 %.1f us (wall clock, send to read)\n"
                "  deadlines     %llu of %llu robot-cycles ended before n_max iterations; event loop lag max %.2f ms (virtual)\n"
                "  decode errors %llu\n",
                f.time_scale, f.ports.size(),
                static_cast<unsigned long long>(f.net.datagrams_sent), static_cast<unsigned long long>(f.net.team_datagrams_read),
                static_cast<unsigned long long>(f.real_lost), static_cast<unsigned long long>(f.net.send_errors),
                f.latency_p50_s * 1e6, f.latency_p99_s * 1e6, static_cast<unsigned long long>(f.overruns),
                static_cast<unsigned long long>(f.cycles), f.max_lag_s * 1e3, static_cast<unsigned long long>(f.decode_errors));
  return b;
}

}  // namespace dmpc::live

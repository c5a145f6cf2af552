#pragma once
// The live runtime: one scenario, every robot in this process on its own UDP socket, in
// real time. The shape of ns-3's RealtimeSimulatorImpl and OMNeT++'s cSocketRTScheduler:
// the very same dmpc::Simulation event queue, paced by the wall clock (virtual time =
// wall time since start x time_scale), and every datagram read becomes an event at the
// current virtual time (UdpTransport). Asio's io_context does the waiting: it sleeps
// until a datagram arrives or the pacing quantum passes, whichever is first.
//
// The robots are agents::Robot, built exactly as `run` builds them; they see a
// netsim::Transport and do not know that it is live.
#include <chrono>
#include <functional>
#include <string>
#include <vector>

#include "dmpc/run/runner.hpp"
#include "dmpc/scenario/scenario_live.hpp"
#include "dmpc/live/udp_transport.hpp"

namespace dmpc::live {

struct LiveOptions {
  double time_scale = 1;
  TraceSink* extra_sink = nullptr;  // also receives every trace record (the event log)
  // Called about every simulated second with (sim time, duration, the transport), from the
  // runtime's own thread between events: progress, log commits, tests injecting datagrams.
  std::function<void(double, double, UdpTransport&)> each_second;
  std::function<bool()> should_stop;  // polled between events; true ends the run early
  // One process per robot: only robot `robot` runs here, on its own socket; the others are
  // peers at live.address:base_port + j. -1: every robot in this process.
  int robot = -1;
  // The steady-clock reading (RealtimeClock::wall_ns) at which virtual time 0 is, the same
  // for every process of a team; 0: when the loop starts.
  std::int64_t start_at_ns = 0;
  // Called after every pass of the loop (run what is due, then wait), on its thread: tests
  // stall the loop with it, to provoke lag by construction rather than by racing the machine.
  std::function<void()> after_pass;
};

// When a live run warns, and when it fails (docs/LIVE.md, "Limits and warnings"). The lag of
// a cycle is the largest lag of the event loop while the cycle was due: how late, in virtual
// time, the loop ran an event of that cycle at most.
inline constexpr double kLagWarnShare = 0.1;   // warn when a cycle's lag exceeds this share of dt
// A run in which a quarter of the cycles ran more than a whole period late did not run in
// real time; below that, a loaded machine's stalls are warned of, not failed on.
inline constexpr double kLagFailShare = 1.0;   // fail when the lag exceeds this share of dt ...
inline constexpr double kLagFailCycles = 0.25; // ... in more than this share of the cycles
inline constexpr double kMaxTimeScale = 100;   // the largest --time-scale

// What only a live run measures.
struct LiveFigures {
  double time_scale = 1;
  std::vector<std::uint16_t> ports;
  LiveStats net;
  std::uint64_t decode_errors = 0;     // msg.rx with fate decode_error
  std::uint64_t cycles = 0;            // robot-cycles
  std::uint64_t overruns = 0;          // robot-cycles that ended before n_max iterations (the deadline cut them)
  double latency_p50_s = 0, latency_p99_s = 0;  // real send-to-read latency, wall-clock seconds
  double max_lag_s = 0;                // largest lag of the event loop behind the wall clock, virtual seconds
  std::uint64_t real_lost = 0;         // datagrams sent by the team and never read (real_lost())
  std::uint64_t processes = 1;         // processes of the team
  std::chrono::system_clock::time_point clock_zero;  // wall-clock (UTC) time of virtual time 0
  std::vector<double> cycle_lag_s;     // per cycle, the loop's largest lag while it was due (virtual seconds)
  std::uint64_t late_cycles = 0;       // robot-cycles whose window closed after the cycle's end in real time
  // assess(): what the run says about this machine.
  double sustainable_scale = 0;        // the time scale at which the loop's lag would stay below kLagWarnShare dt
  std::vector<std::string> warnings;   // also in the summary's warnings and on stderr
  std::string failure;                 // non-empty: the lag was sustained beyond the limit (exit 1)
};

// Fills f.sustainable_scale, f.warnings and f.failure from the figures (after
// finish_figures) and the scenario as the live run ran it. Deterministic in the figures.
void assess(LiveFigures& f, const study::RunConfig& rc);

struct LiveResult {
  study::RunResult run;
  LiveFigures live;
  // What the robots of this process measured, for a merge of one process per robot.
  std::vector<agents::RobotStats> robot_stats;
};

// The figures that follow from the counts and samples in f.net (quantiles, real loss).
void finish_figures(LiveFigures& f);

LiveResult run_live(const study::RunConfig& rc, const study::LiveSection& section, const LiveOptions& opt);

// A base port at which `n` consecutive UDP ports of `address` are free now (a team of
// processes needs fixed ports; another program may still take one before they bind).
// Throws std::runtime_error if none is found in [20000, 60000).
std::uint16_t free_port_block(const std::string& address, std::size_t n);

// The live figures as text lines for the terminal summary.
std::string live_text(const LiveFigures& f);

}  // namespace dmpc::live

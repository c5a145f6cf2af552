#pragma once
// Robot: one robot as a coroutine on the simulation, running Algorithm 1 with every
// exchange a protobuf Envelope broadcast over a netsim::Transport (the simulated Medium,
// or the live runtime's UDP sockets: the robot does not know which).
//
// Per MPC cycle c (t0 = c dt, t_end = t0 + dt):
//   plant advanced to t0 (event "plant.step"); beacon (x_i(t0), theta_ii) broadcast;
//   beacons collected until t0 + beacon_window;
//   for k < n_max, while time remains before t_end:
//     solve (simulated compute time: zero, fixed, or measured wall time x factor);
//     broadcast the update (theta_ij, y_ij); wait for the neighbours' updates (cycle c,
//     iteration k) until all arrived or update_window passed;
//     compute z_i, broadcast it; wait for the neighbours' z likewise (z_window);
//     update the duals;
//   apply theta (ApplyRule) at once; the plant integrates the old theta until then.
// A robot never waits past t_end: on overrun it applies what it has (the next cycle must
// start on time). This is what makes n_max against delay a study.
//
// Missing-message policy (docs/MODEL.md):
//   * Xi_i(c) = robots whose beacon for cycle c arrived in the beacon window; with
//     neighbor_hold_cycles = h > 0 a robot last heard up to h cycles ago stays a neighbour,
//     its position predicted from its last beacon under its last theta;
//   * contributions to z_i: from every robot whose latest update of this cycle (any
//     iteration <= k) has an entry for i, including one-sided links;
//   * a missing z_j keeps its last value; messages of past cycles are dropped ("msg.stale").
// Bounded inbox (docs/ROBUSTNESS.md): a message is kept only for the cycles from the
// robot's own up to kInboxWindowCycles beyond the clock's cycle, and while the queue holds
// fewer than inbox_capacity() messages; others are dropped and counted ("msg.future").
// A message that an honest robot never sends (non-finite numbers, an iteration >= n_max,
// an update naming a robot outside the team or one robot twice) is a decode_error.
// A state or applied theta that becomes NaN or infinite fails the run (robot, time, cause).
// A crashed robot is silent and stands still (theta = 0); on restart it starts afresh.
//
// The implementation, one concept a file: the robot coroutine and its receive path
// (robot.cpp), the cycle phases of Algorithm 1 (cycle_phases.cpp), the plant (plant.cpp),
// the wire codec (wire_codec.{hpp,cpp}: protobuf stays out of this header).
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "dmpc/agents/controller.hpp"
#include "dmpc/agents/inbox.hpp"
#include "dmpc/agents/team.hpp"
#include "dmpc/core/mailbox.hpp"
#include "dmpc/core/trace.hpp"
#include "dmpc/netsim/transport.hpp"

namespace dmpc::agents {

inline constexpr std::uint32_t kSchemaVersion = 1;
// Inbox state is kept for cycles c with cycle_ <= c <= clock cycle + kInboxWindowCycles.
inline constexpr std::uint64_t kInboxWindowCycles = 2;

enum class ComputeTime { zero, fixed, measured };

struct RobotTiming {
  Duration dt = Duration::from_seconds(0.1);
  double dt_s = 0.1;  // the same period in seconds, as the plant integrator takes it
  Duration beacon_window{}, update_window{}, z_window{};
  ComputeTime compute = ComputeTime::zero;
  Duration compute_fixed{};
  double compute_factor = 1.0;
  Integrator plant_integrator = Integrator::rk4;
  int plant_substeps = 4;
  int cycles = 600;
  unsigned neighbor_hold_cycles = 0;
  std::size_t team = 0;  // robots in the team, for the receive path's bounds (0: the medium's nodes)
};

// What a robot measured, for the run summary.
struct RobotStats {
  std::vector<float> solve_wall_s;  // single precision: 4 bytes a solve (12 000 a robot-minute)
  int solve_failures = 0;
  std::vector<Residuals> final_residuals;  // after the last completed iteration of each cycle
  std::vector<int> iterations_completed;   // per cycle that began (cycle.begin), a crashed one too
  std::uint64_t stale_messages = 0;
  std::uint64_t decode_errors = 0;
  std::uint64_t future_messages = 0;  // dropped: beyond the inbox window, or the queue full
  // How its cycles' iterations ended (the cycle.end reasons): n_max, a solve overran the
  // cycle, a waiting window (beacon, update or z) reached the cycle's end, it crashed.
  std::uint64_t cycles_n_max = 0, solve_overruns = 0, windows_exhausted = 0, cycles_crashed = 0;
  // Stopping on residuals (docs/ADMM.md): cycles that ended converged before n_max, and
  // the iterations they did not run (n_max minus those completed).
  std::uint64_t cycles_converged = 0, iterations_skipped = 0;
  // Live only (set_real_clock): cycles in which a waiting window closed when the real
  // clock had passed the cycle's end, counted in windows_exhausted too. In virtual time
  // such a cycle may reach n_max, but the loop ran it late: the messages that arrived in
  // real time in its windows were not read when the windows closed.
  std::uint64_t cycles_late = 0;
};

// wire_codec.hpp, private to agents/.
class WireEncoder;
struct Encoded;

class Robot final : public netsim::Receiver {
 public:
  using SolverFactory = std::function<std::unique_ptr<Solver>()>;
  Robot(Simulation& sim, netsim::Transport& medium, TraceSink& trace, int id, const Curve& curve,
        const ControllerConfig& cfg, SolverFactory solver, const RobotTiming& timing, Vec2 start);
  ~Robot() override;

  Task<void> run();
  void on_receive(const netsim::Delivery& d) override;
  void crash();
  void restart();
  // The live runtime's clock (virtual time of the wall clock): a cycle whose window closes
  // after its end by this clock counts as a window exhausted (RobotStats::cycles_late).
  // Read only, never acted on; unset in simulated runs, whose streams it cannot change.
  void set_real_clock(std::function<Time()> now) { real_now_ = std::move(now); }

  int id() const { return id_; }
  netsim::NodeId node() const { return node_; }
  const std::vector<StateRecord>& states() const { return states_; }
  const RobotStats& stats() const { return stats_; }
  // Entries the robot keeps for messages (queued messages, and per cycle its beacons,
  // updates and consensus values: inbox.hpp): bounded, whatever arrives.
  std::size_t inbox_size() const;

 private:
  struct Heard {
    int cycle;
    NeighbourInfo info;
  };

  // The plant (plant.cpp).
  void advance_plant(Time t);
  void trace_plant();
  void record_state(Time t);
  [[noreturn]] void fail_non_finite(Time t, const char* what, const std::string& detail) const;
  // Sending and receiving (robot.cpp; the bytes: wire_codec.cpp).
  void transmit(Encoded e);
  void absorb(const InboxMessage& m);
  std::uint64_t clock_cycle() const;
  std::size_t inbox_capacity() const;
  std::size_t team_size() const;
  template <class Pred>
  Task<void> collect_until(Time deadline, Pred done);
  std::vector<NeighbourInfo> neighbour_set(int c);
  Duration compute_delay(double wall_s) const;
  // The phases of a cycle (see the class comment).
  struct CycleOutcome {
    int iterations = 0;  // ADMM iterations completed
    Residuals residuals{};  // after the last of them
  };
  Task<void> beacon_phase(Time t0, Time t_end);
  void begin_cycle(int c);
  Task<CycleOutcome> iterate(int c, Time t_end);
  Task<void> exchange_updates(std::uint32_t k, Time t_end, Encoded update);
  Task<void> exchange_z(std::uint32_t k, Time t_end, bool last);
  const std::vector<Contribution>& contributions(std::uint32_t k);
  void apply(int c, const CycleOutcome& out);
  // After a window of the phase `reason` closed: notes the cycle late if the real clock is past t_end.
  void note_if_late(std::string_view reason, Time t_end);
  template <class Kind>
  void emit(const Kind& k);  // a trace record of a kind of core/trace_kinds.hpp, at now() (robot_trace.hpp)

  Simulation& sim_;
  netsim::Transport& medium_;
  TraceSink& trace_;
  int id_;
  const Curve& curve_;
  ControllerConfig cfg_;
  SolverFactory make_solver_;
  RobotTiming timing_;
  std::unique_ptr<RobotController> ctl_;
  netsim::NodeId node_;
  Mailbox<InboxMessage> inbox_;
  Inbox cycles_;                                // by cycle; past cycles are dropped
  std::map<int, Heard> heard_;                  // last beacon per robot (hold policy)
  std::unique_ptr<WireEncoder> tx_;             // the messages being sent, reused (wire_codec.hpp)
  std::vector<Contribution> contrib_;           // contributions()' result, reused
  std::vector<int> xi_;                         // neighbours of the current cycle
  std::uint32_t cycle_ = 0;
  Vec2 x_, applied_;
  double phi_ = 0;  // phi(x_), kept with x_
  Time plant_t_{};
  bool crashed_ = false;
  bool cycle_live_ = false;  // the current cycle runs: set as it starts, cleared by a crash
  std::function<Time()> real_now_;  // set_real_clock
  std::string_view late_;           // the first window of this cycle that closed late by real_now_, or empty
  std::vector<StateRecord> states_;
  RobotStats stats_;
};

}  // namespace dmpc::agents

// Fuzz target: wire bytes into a robot's receive path (Robot::on_receive, then the ADMM
// rounds that absorb them), the bytes a live-mode robot would take from anyone on its
// socket. A team of two robots on the paper curve runs two MPC cycles with a stand-in
// solver (a projection, no NLP) over a stand-in wire (every broadcast reaches the other
// robot at the same instant, through the event queue, as the ideal medium would deliver
// it): the target is the message handling, not the optimiser nor netsim's stages (which
// move opaque bytes and have their own tests), and must run thousands of times a second.
// The input is a list of messages delivered on top of the team's own traffic:
//
//   repeated { u8 route; u8 when; u16 length (LE); length bytes }
//
// route % 2 is the receiving robot, the other one the sender (the medium never delivers
// a robot its own broadcast; with more robots, (route / n) % (n - 1) picks among the
// others); the message arrives at
// (when % 32) * dt / 16, i.e. anywhere in the two cycles. At most 16 messages.
// Contract: the robots absorb or drop anything (decode errors, stale or hostile
// messages) and the run completes; an exception out of the simulation is a finding (a
// message must never stop a robot), as are the sanitizers' reports.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <google/protobuf/stubs/logging.h>

#include "dmpc/agents/robot.hpp"
#include "dmpc/scenario/scenario.hpp"
#include "fuzz_support.hpp"

namespace {

using namespace dmpc;

// theta projected on the box: a fixed point of the solver's contract, at no cost.
class StandInSolver final : public agents::Solver {
 public:
  std::string_view name() const override { return "stand-in"; }
  void setup(const agents::Problem&) override {}
  agents::SolveResult solve(const agents::Problem& p, Eigen::Ref<Eigen::VectorXd> theta) override {
    theta = theta.cwiseMax(-p.theta_max).cwiseMin(p.theta_max);
    agents::SolveResult r;
    r.status = agents::SolveStatus::optimal;
    r.iterations = 1;
    return r;
  }
  void reset() override {}
};

// The ideal medium without its stages (range, loss, latency, bandwidth, traces): each
// broadcast is delivered to every other node that is up, at the same instant, through the
// queue (never inline, as the medium does). Node ids are 0, 1, ... in add order.
class StandInWire final : public netsim::Transport {
 public:
  explicit StandInWire(Simulation& sim) : sim_(sim) {}
  std::uint64_t decode_errors = 0;

 private:
  struct Node {
    netsim::Receiver* rx;
    bool up = true;
  };
  netsim::NodeId do_add_node(netsim::Point, netsim::Receiver& rx) override {
    nodes_.push_back({&rx});
    return static_cast<netsim::NodeId>(nodes_.size() - 1);
  }
  std::size_t do_nodes() const override { return nodes_.size(); }
  void do_set_position(netsim::NodeId, netsim::Point) override {}
  std::uint64_t do_broadcast(netsim::NodeId src, netsim::Bytes bytes, netsim::MessageMeta meta) override {
    const std::uint64_t id = next_id_++;
    if (!nodes_[static_cast<std::size_t>(src)].up) return id;
    const Time now = sim_.now();
    sim_.schedule_at(now, [this, src, bytes = std::move(bytes), meta, id, now] {
      for (std::size_t dst = 0; dst < nodes_.size(); ++dst)
        if (static_cast<netsim::NodeId>(dst) != src && nodes_[dst].up)
          nodes_[dst].rx->on_receive(netsim::Delivery{src, static_cast<netsim::NodeId>(dst), id, meta, *bytes, now});
    });
    return id;
  }
  void do_set_node_up(netsim::NodeId n, bool up) override { nodes_[static_cast<std::size_t>(n)].up = up; }
  void do_report(netsim::NodeId, netsim::NodeId, std::uint64_t, netsim::MessageMeta, std::size_t, netsim::Fate,
                 Time) override {
    ++decode_errors;
  }

  Simulation& sim_;
  std::vector<Node> nodes_;
  std::uint64_t next_id_ = 0;
};

constexpr const char* kTeam = R"(
name: "wire-fuzz"
seed: 1
duration_s: 0.2
curve { name: "quartic" params { key: "a" value: 0.0625 } params { key: "b" value: -0.4 } params { key: "c" value: 1 } }
robots { count: 2 line_from { x: 4.0 y: -0.35 } line_step { x: 0 y: 0.7 } radius_m: 0.3 }
controller { eta1: 1 eta2: 5 eta3: 5 zeta: 10 eps: 0.36 theta_d1: 0.5 theta_d2: 0.5 theta_max: 1 rho: 4
             horizon_s: 0.1 prediction_step_s: 0.1 }
admm { n_max: 2 }
timing { dt_s: 0.1 plant_integrator: "euler" plant_substeps: 1 }
network { range_m: 1.0 }
)";

struct Team {
  study::RunConfig rc;
  std::unique_ptr<agents::Curve> curve;
};
const Team& team() {
  static const Team t = [] {
    google::protobuf::SetLogHandler(nullptr);
    Team x;
    x.rc = study::load_scenario_text(kTeam, "wire-fuzz");
    x.curve = agents::CurveRegistry::instance().make(x.rc.curve_name, x.rc.curve_params);
    return x;
  }();
  return t;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const Team& t = team();
  const study::RunConfig& rc = t.rc;
  Simulation sim;
  NullSink sink;
  StandInWire medium(sim);
  std::vector<std::unique_ptr<agents::Robot>> robots;
  for (std::size_t i = 0; i < rc.start.size(); ++i)
    robots.push_back(std::make_unique<agents::Robot>(sim, medium, sink, static_cast<int>(i), *t.curve, rc.controller,
                                                     [] { return std::make_unique<StandInSolver>(); }, rc.timing,
                                                     rc.start[i]));
  const int n = static_cast<int>(robots.size());
  std::vector<std::string> messages;  // owned here: a Delivery refers to its bytes
  messages.reserve(16);
  fuzz::Reader in(data, size);
  std::uint64_t id = std::uint64_t{1} << 40;  // far from the medium's own message ids
  while (!in.empty() && messages.size() < 16) {
    const std::uint8_t route = in.u8();
    const std::uint8_t when = in.u8();
    const std::uint16_t length = in.u16();
    messages.emplace_back(in.bytes(length));
    const int dst = route % n;
    const int src = (dst + 1 + (route / n) % (n - 1)) % n;
    const Time at = Time{} + Duration::nanoseconds(rc.timing.dt.ns() / 16 * (when % 32));
    const std::string* bytes = &messages.back();
    agents::Robot* r = robots[static_cast<std::size_t>(dst)].get();
    sim.schedule_at(at, [r, src, dst, bytes, at, mid = id++] {
      r->on_receive(netsim::Delivery{src, dst, mid, netsim::MessageMeta{}, *bytes, at});
    });
  }
  for (auto& r : robots) sim.spawn(r->run(), "robot " + std::to_string(r->id()));
  try {
    sim.run();
  } catch (const std::exception& e) {
    fuzz::finding("wire_receive", std::string("the run stopped: ") + e.what());
  }
  for (auto& r : robots)
    if (r->states().size() != static_cast<std::size_t>(rc.timing.cycles) + 1)
      fuzz::finding("wire_receive", "robot " + std::to_string(r->id()) + " did not finish its cycles");
  return 0;
}

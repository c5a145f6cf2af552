#pragma once
// Medium: a broadcast channel over virtual time. A broadcast is offered to every node
// within the trace radius of the sender, and each receiver gets its own decision, taken by
// the Path (path.hpp) that the live transport uses too, in this order (the first stage that
// stops the message names its fate):
//
//   out_of_range (range gate) -> node_down (sender or receiver)
//   -> link_down (scripted link or partition) -> queue_full (sender's transmit queue)
//   -> random_loss / burst_loss (loss model) -> latency -> delivered
//
// Range comes first: a receiver out of range is not a neighbour whatever else holds, so
// that every fate after it is a loss of a message that a neighbour was sent (until
// 2026-12-15 node and link down came first, and a crash "lost" messages to non-neighbours).
//
// Bandwidth: a broadcast occupies the sender's transmitter for bytes * 8 / bandwidth
// seconds; broadcasts queue FIFO behind it, and with a queue limit a broadcast that finds
// `queue_limit` others waiting is dropped (queue_full at every receiver in range).
// Arrival = end of transmission + latency(link). A receiver that is down at arrival time
// gets node_down then. With zero total delay the message is delivered within the
// sender's event (the receiver's wake-up still goes through the queue).
//
// Every decision is traced: "msg.tx" once per broadcast (node = src, a = message id,
// b = MessageMeta::packed(), c = bytes), "msg.rx" per receiver (node = src, peer = dst,
// same a/b/c, d = send time in ns, cause = fate, v[0] = delay in s when delivered; t =
// decision time: arrival for delivered, send time otherwise). Nodes beyond the trace
// radius are not receivers.
//
// Positions are whatever the owner last set; the medium samples them at send time.
// Receivers are found with a uniform grid of cell = trace radius; candidates are sorted
// by id, so the outcome never depends on grid or hash order.
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "dmpc/core/simulation.hpp"
#include "dmpc/core/spatial_hash.hpp"
#include "dmpc/core/trace.hpp"
#include "dmpc/netsim/models.hpp"
#include "dmpc/netsim/path.hpp"
#include "dmpc/netsim/radio.hpp"
#include "dmpc/netsim/transmitter.hpp"
#include "dmpc/netsim/transport.hpp"

namespace dmpc::netsim {

// Bytes, Delivery and Receiver: transport.hpp.

// FateOracle, RecordedFate (a recorded network imposed on a run): path.hpp.

struct MediumConfig {
  RangeConfig range;
  LossConfig loss;
  LatencyConfig latency;
  double bandwidth_bps = 0;   // 0: unlimited
  std::uint32_t queue_limit = 0;  // 0: unlimited
  double trace_radius = 0;    // 0: 2 * range
  std::uint64_t seed = 0;
  // A shared wireless channel (radio.hpp) when radio.mac is dcf or tdma: frames then take
  // airtime, contend and interfere, and the loss, latency and bandwidth stages above are
  // not used (the scenario loader refuses them); the range gate stays the logical one
  // that decides who is a neighbour (docs/CHANNEL.md).
  RadioConfig radio;
};

struct MediumStats {
  std::uint64_t sent = 0;             // broadcasts
  std::uint64_t offered = 0;          // receiver decisions
  std::uint64_t bytes_sent = 0;
  std::uint64_t bytes_delivered = 0;
  std::array<std::uint64_t, kFateCount> fate{};
};

// The simulated Transport. Its own methods are non-virtual (callers that hold a Medium
// call them directly); the Transport hooks forward to them.
class Medium final : public Transport, public RadioChannel::Sink {
 public:
  Medium(Simulation& sim, const MediumConfig& cfg, TraceSink& trace);
  Medium(const Medium&) = delete;
  Medium& operator=(const Medium&) = delete;
  ~Medium() override;

  NodeId add_node(Point p, Receiver& rx);
  void set_position(NodeId n, Point p);
  Point position(NodeId n) const { return nodes_[static_cast<std::size_t>(n)].pos; }
  std::size_t size() const { return nodes_.size(); }

  // Returns the message id.
  std::uint64_t broadcast(NodeId src, Bytes bytes, MessageMeta meta);

  // Scripted topology.
  void set_link_up(NodeId from, NodeId to, bool up);
  void set_node_up(NodeId n, bool up);
  bool node_up(NodeId n) const { return nodes_[static_cast<std::size_t>(n)].up; }
  // group[n] = partition group of node n; nodes in different groups cannot hear each other.
  // An empty vector heals the partition.
  void set_partition(std::vector<int> group);

  // Imposes recorded loss decisions and latency draws (nullptr: none). The oracle must
  // outlive the medium's use. imposed() counts the loss decisions taken from it.
  void set_oracle(const FateOracle* o) { path_.set_oracle(o); }
  std::uint64_t imposed() const { return imposed_; }

  // Records a receiver-side decision (decode_error) on a message sent at t_sent, so that
  // it is counted and traced.
  void report(NodeId src, NodeId dst, std::uint64_t message_id, MessageMeta meta, std::size_t bytes, Fate f, Time t_sent);

  const MediumStats& stats() const { return stats_; }
  // The shared wireless channel, or nullptr on the ideal channel.
  const RadioChannel* radio() const { return radio_.get(); }
  const MediumConfig& config() const { return cfg_; }

 private:
  NodeId do_add_node(Point p, Receiver& rx) override { return add_node(p, rx); }
  std::size_t do_nodes() const override { return size(); }
  void do_set_position(NodeId n, Point p) override { set_position(n, p); }
  std::uint64_t do_broadcast(NodeId src, Bytes bytes, MessageMeta meta) override { return broadcast(src, std::move(bytes), meta); }
  void do_set_node_up(NodeId n, bool up) override { set_node_up(n, up); }
  void do_report(NodeId src, NodeId dst, std::uint64_t id, MessageMeta meta, std::size_t bytes, Fate f, Time t_sent) override {
    report(src, dst, id, meta, bytes, f, t_sent);
  }

  struct Node {
    Point pos;
    Receiver* rx;
    bool up = true;
    std::uint64_t seq = 0;     // messages sent, the key of its draws
    SpatialHash<NodeId>::Cell cell;
    Transmitter tx;
    // The nodes within the trace radius, in id order, with their distances: computed at a
    // broadcast, reused by the next ones until a node moves (positions_epoch_ changes).
    struct Near {
      NodeId id;
      double distance;
    };
    std::vector<Near> near;
    std::uint64_t near_epoch = 0;
  };
  struct Pool;
  struct Pending {
    Medium* m;  // only dereferenced when the arrival runs (the medium is alive then)
    Pool* pool;
    NodeId src, dst;
    std::uint64_t id;
    MessageMeta meta;
    Bytes bytes;
    Time t_sent;
    Duration delay;
    std::uint32_t slot;
  };
  // In-flight messages. Owned jointly with the Simulation (keep_alive), so that queued
  // arrivals never point into freed memory even if the Medium dies first.
  struct Pool {
    std::deque<Pending> slots;  // stable addresses; slots reused through `free`
    std::vector<std::uint32_t> free;
  };
  static void arrive(void* p, bool run);
  void trace_rx(Time t, NodeId src, NodeId dst, std::uint64_t id, MessageMeta meta, std::size_t bytes, Fate f, double delay,
                Time t_sent);
  void deliver(NodeId src, NodeId dst, std::uint64_t id, MessageMeta meta, const Bytes& b, Time t_sent, double delay);
  bool link_up(NodeId a, NodeId b) const;
  // RadioChannel::Sink
  void radio_fate(NodeId src, NodeId dst, std::uint64_t id, MessageMeta meta, const Bytes& bytes, Time t_sent, Fate f) override;
  bool radio_node_up(NodeId n) const override { return node_up(n); }
  bool radio_link_up(NodeId from, NodeId to) const override { return link_up(from, to); }
  void radio_trace(const TraceRecord& r) override { trace_.record(r); }
  const std::vector<Node::Near>& near(NodeId src);

  Simulation& sim_;
  MediumConfig cfg_;
  TraceSink& trace_;
  Path path_;
  std::unique_ptr<RadioChannel> radio_;
  std::vector<Node> nodes_;
  SpatialHash<NodeId> grid_{1.0};  // cells of the trace radius (set by the constructor)
  std::unordered_map<std::uint64_t, bool> link_down_;            // lookup only; never iterated
  std::vector<int> partition_;
  std::shared_ptr<Pool> pool_;
  std::uint64_t positions_epoch_ = 1;  // advanced whenever a node is added or moves
  std::uint64_t next_id_ = 1;
  MediumStats stats_;
  std::uint64_t imposed_ = 0;
};

}  // namespace dmpc::netsim

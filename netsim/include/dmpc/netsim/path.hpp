#pragma once
// Path: the per-receiver decision chain of one broadcast, the one place where a message's
// fate is decided for both runtimes: the simulated Medium (medium.hpp) and the live UDP
// transport (live/udp_transport.hpp) call the same decide(), so the two cannot drift.
// The stages, in order; the first that stops a message names its fate:
//
//   range      (range gate; a keyed draw for the linear ramp)          -> out_of_range
//   node       (sender or receiver down)                               -> node_down
//   link       (a scripted link fault or partition)                    -> link_down
//   queue      (the sender's transmit queue refused the message)       -> queue_full
//   loss       (the loss model, or a recorded decision: FateOracle)    -> random_loss, burst_loss
//   latency    (the latency model, or a recorded draw)                 -> delivered after `latency`
//
// Range comes first: a receiver out of range is not a neighbour whatever else holds, so that
// every fate after it is the loss of a message that a neighbour was sent.
// What only the runtime knows (which nodes are up, the link, the sender's queue) comes in
// with the query; every random decision is a keyed draw (LinkDraw: seed, src, dst, the
// sender's message counter), so it never depends on traffic elsewhere.
#include <cstdint>
#include <memory>
#include <optional>

#include "dmpc/core/time.hpp"
#include "dmpc/netsim/models.hpp"
#include "dmpc/netsim/types.hpp"

namespace dmpc::netsim {

// Imposes the randomness of a recorded network realisation (dmpcsim replay
// --network-from-log) on a run whose controller may differ. Only what was random is
// imposed, for the message with the same key (src, dst, kind, cycle, iteration):
//   - `loss`: the loss model's decision (delivered, random_loss or burst_loss), present
//     when the recorded message reached the loss stage;
//   - `latency`: the latency draw (arrival minus end of transmission), present when the
//     recorded message was delivered.
// Node state, links, partitions, range, the transmit queue and bandwidth are evaluated
// against the new run, at the new positions. A message that passes them but has no
// recorded loss decision is decided by the scenario's models, keyed as usual. An imposed
// decision does not advance a stateful loss model (Gilbert-Elliott): see docs/EVENTLOG.md.
struct RecordedFate {
  std::optional<Fate> loss;
  std::optional<Duration> latency;
};
class FateOracle {
 public:
  virtual ~FateOracle() = default;
  std::optional<RecordedFate> lookup(NodeId src, NodeId dst, MessageMeta m) const { return do_lookup(src, dst, m); }
  // The recorded broadcast's key on a shared radio channel (its sender's message counter
  // then): the re-run's broadcast with the same (src, kind, cycle, iteration) draws its
  // send jitter, backoffs, fading and reception uniforms with it, so that they are the
  // recorded ones (radio.hpp). nullopt: no such recorded broadcast.
  std::optional<std::uint64_t> recorded_key(NodeId src, MessageMeta m) const { return do_recorded_key(src, m); }

 private:
  virtual std::optional<RecordedFate> do_lookup(NodeId src, NodeId dst, MessageMeta m) const = 0;
  virtual std::optional<std::uint64_t> do_recorded_key(NodeId, MessageMeta) const { return std::nullopt; }
};

// One receiver of one broadcast, with what the runtime knows of it.
struct PathQuery {
  NodeId src = 0, dst = 0;
  double distance = 0;
  LinkDraw key{};  // seed, src, dst, the sender's message counter
  MessageMeta meta{};
  bool src_up = true, dst_up = true;
  bool link_up = true;
  bool queue_full = false;
};

struct PathDecision {
  Fate fate = Fate::delivered;
  Duration latency{};    // delivered: arrival = end of transmission + latency
  bool imposed = false;  // the loss decision was taken from the recorded network
};

class Path {
 public:
  Path(const RangeConfig& range, const LossConfig& loss, const LatencyConfig& latency);
  Path(Path&&) noexcept;
  Path& operator=(Path&&) noexcept;
  ~Path();

  PathDecision decide(const PathQuery& q);

  // Recorded loss decisions and latency draws to impose (nullptr: none); the oracle must
  // outlive the path's use.
  void set_oracle(const FateOracle* o) { oracle_ = o; }
  const FateOracle* oracle() const { return oracle_; }
  double range() const { return range_->range(); }

 private:
  std::unique_ptr<RangeGate> range_;
  std::unique_ptr<LossModel> loss_;
  std::unique_ptr<LatencyModel> latency_;
  const FateOracle* oracle_ = nullptr;
};

}  // namespace dmpc::netsim

#include "dmpc/netsim/medium.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "dmpc/core/trace_kinds.hpp"

namespace dmpc::netsim {

namespace {
std::uint64_t link_key(NodeId a, NodeId b) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) | static_cast<std::uint32_t>(b);
}
}  // namespace

Medium::Medium(Simulation& sim, const MediumConfig& cfg, TraceSink& trace)
    : sim_(sim), cfg_(cfg), trace_(trace), path_(cfg.range, cfg.loss, cfg.latency) {
  if (cfg_.trace_radius <= 0) cfg_.trace_radius = 2 * cfg_.range.range;
  // Contract checks only: the scenario loader refuses these with the field's location.
  if (!(cfg_.trace_radius >= cfg_.range.range) || !std::isfinite(cfg_.trace_radius))
    throw std::invalid_argument("trace_radius_m must be finite and >= range_m");
  if (!(cfg_.bandwidth_bps >= 0) || !std::isfinite(cfg_.bandwidth_bps)) throw std::invalid_argument("bandwidth_bps must be finite and >= 0");
  grid_ = SpatialHash<NodeId>(cfg_.trace_radius);
  if (cfg_.radio.mac != MacKind::ideal) radio_ = std::make_unique<RadioChannel>(sim_, cfg_.radio, cfg_.seed, *this);
  pool_ = std::make_shared<Pool>();
  sim_.keep_alive(pool_);
}

Medium::~Medium() = default;

NodeId Medium::add_node(Point p, Receiver& rx) {
  const auto id = static_cast<NodeId>(nodes_.size());
  if (radio_) radio_->add_node(p);  // first: it may refuse the node (a late TDMA node), and then nothing is added
  Node n;
  n.pos = p;
  n.rx = &rx;
  n.cell = grid_.cell_of(p.x, p.y);
  nodes_.push_back(n);
  grid_.insert(n.cell, id);
  ++positions_epoch_;
  return id;
}

void Medium::set_position(NodeId id, Point p) {
  Node& n = nodes_[static_cast<std::size_t>(id)];
  if (p.x == n.pos.x && p.y == n.pos.y) return;
  ++positions_epoch_;
  n.pos = p;
  const auto c = grid_.cell_of(p.x, p.y);
  grid_.move(n.cell, c, id);
  n.cell = c;
  if (radio_) radio_->moved(id, p);
}

void Medium::set_link_up(NodeId from, NodeId to, bool up) {
  if (up) link_down_.erase(link_key(from, to));
  else link_down_[link_key(from, to)] = true;
}

void Medium::set_node_up(NodeId id, bool up) { nodes_[static_cast<std::size_t>(id)].up = up; }

void Medium::set_partition(std::vector<int> group) {
  if (!group.empty() && group.size() != nodes_.size()) throw std::invalid_argument("set_partition: one group per node");
  partition_ = std::move(group);
}

bool Medium::link_up(NodeId a, NodeId b) const {
  if (!partition_.empty() && partition_[static_cast<std::size_t>(a)] != partition_[static_cast<std::size_t>(b)]) return false;
  return link_down_.empty() || !link_down_.count(link_key(a, b));
}

void Medium::trace_rx(Time t, NodeId src, NodeId dst, std::uint64_t id, MessageMeta meta, std::size_t bytes, Fate f,
                      double delay, Time t_sent) {
  ++stats_.fate[static_cast<std::size_t>(f)];
  ++stats_.offered;
  trace::MsgRx rx{.src = src, .dst = dst, .id = static_cast<std::int64_t>(id), .label = meta,
                  .size_bytes = static_cast<std::int64_t>(bytes), .t_sent = t_sent, .fate = to_string(f), .delay_s = {}};
  if (f == Fate::delivered) {
    rx.delay_s = delay;
    stats_.bytes_delivered += bytes;
  }
  trace_.record(trace::to_record(rx, t));
}

void Medium::report(NodeId src, NodeId dst, std::uint64_t id, MessageMeta meta, std::size_t bytes, Fate f, Time t_sent) {
  // A receiver-side verdict on a message that the medium counted as delivered.
  if (f != Fate::delivered && stats_.fate[0] > 0) {
    --stats_.fate[0];
    --stats_.offered;
    stats_.bytes_delivered -= bytes;
  }
  trace_rx(sim_.now(), src, dst, id, meta, bytes, f, 0, t_sent);
}

void Medium::radio_fate(NodeId src, NodeId dst, std::uint64_t id, MessageMeta meta, const Bytes& bytes, Time t_sent, Fate f) {
  const Time now = sim_.now();
  trace_rx(now, src, dst, id, meta, bytes->size(), f, (now - t_sent).seconds(), t_sent);
  if (f == Fate::delivered) nodes_[static_cast<std::size_t>(dst)].rx->on_receive(Delivery{src, dst, id, meta, *bytes, t_sent});
}

void Medium::deliver(NodeId src, NodeId dst, std::uint64_t id, MessageMeta meta, const Bytes& b, Time t_sent, double delay) {
  Node& rn = nodes_[static_cast<std::size_t>(dst)];
  if (!rn.up) {
    trace_rx(sim_.now(), src, dst, id, meta, b->size(), Fate::node_down, 0, t_sent);
    return;
  }
  trace_rx(sim_.now(), src, dst, id, meta, b->size(), Fate::delivered, delay, t_sent);
  rn.rx->on_receive(Delivery{src, dst, id, meta, *b, t_sent});
}

void Medium::arrive(void* p, bool run) {
  auto* pd = static_cast<Pending*>(p);
  if (run) pd->m->deliver(pd->src, pd->dst, pd->id, pd->meta, pd->bytes, pd->t_sent, pd->delay.seconds());
  pd->bytes.reset();
  pd->pool->free.push_back(pd->slot);
}

const std::vector<Medium::Node::Near>& Medium::near(NodeId src) {
  Node& s = nodes_[static_cast<std::size_t>(src)];
  if (s.near_epoch == positions_epoch_) return s.near;
  s.near.clear();
  grid_.near(s.cell, [&](NodeId n) {
    if (n == src) return;
    const double d = distance(s.pos, nodes_[static_cast<std::size_t>(n)].pos);
    if (d <= cfg_.trace_radius) s.near.push_back({n, d});
  });
  std::sort(s.near.begin(), s.near.end(), [](const Node::Near& a, const Node::Near& b) { return a.id < b.id; });
  s.near_epoch = positions_epoch_;
  return s.near;
}

std::uint64_t Medium::broadcast(NodeId src, Bytes bytes, MessageMeta meta) {
  const Time now = sim_.now();
  Node& s = nodes_[static_cast<std::size_t>(src)];
  const std::uint64_t id = next_id_++;
  const std::uint64_t seq = s.seq++;
  const std::size_t size = bytes->size();
  ++stats_.sent;
  stats_.bytes_sent += size;
  trace_.record(trace::to_record(
      trace::MsgTx{.src = src, .id = static_cast<std::int64_t>(id), .label = meta, .size_bytes = static_cast<std::int64_t>(size),
                   .payload = *bytes},
      now));

  if (radio_) {
    // The logical stages decide who is a neighbour (range, node, link); the air decides
    // the rest at the frame's end (radio.hpp). A sender that is down transmits nothing.
    std::vector<Candidate> candidates;
    for (const Node::Near& r : near(src)) {
      const Node& d = nodes_[static_cast<std::size_t>(r.id)];
      const PathDecision pd = path_.decide(PathQuery{.src = src, .dst = r.id, .distance = r.distance,
                                                     .key = LinkDraw{cfg_.seed, src, r.id, seq}, .meta = meta, .src_up = s.up,
                                                     .dst_up = d.up, .link_up = link_up(src, r.id)});
      if (pd.fate != Fate::delivered) trace_rx(now, src, r.id, id, meta, size, pd.fate, 0, now);
      else candidates.push_back({r.id});
    }
    // The key of the frame's draws: the sender's message counter; in a replay the recorded
    // broadcast's, and for a broadcast with no recorded counterpart one outside the
    // recorded keys (the top bit set), so that no two frames share their draws.
    std::uint64_t key = seq;
    if (const FateOracle* o = path_.oracle()) key = o->recorded_key(src, meta).value_or(seq | (std::uint64_t{1} << 63));
    if (s.up) radio_->send(src, id, key, meta, std::move(bytes), now, std::move(candidates));
    return id;
  }

  // Transmitter: FIFO queue with an optional limit.
  const Transmitter::Slot slot_tx = s.tx.offer(now, size, cfg_.bandwidth_bps, cfg_.queue_limit);
  const bool queue_full = slot_tx.queue_full;
  const Time tx_end = slot_tx.end;

  // Receivers: nodes within the trace radius, in id order.
  const std::vector<Node::Near>& receivers = near(src);
  for (const Node::Near& r : receivers) {
    const NodeId dst = r.id;
    const Node& d = nodes_[static_cast<std::size_t>(dst)];
    // The deterministic stages are evaluated against this run; a recorded network
    // (replay --network-from-log) supplies only what was random (path.hpp).
    const PathDecision pd = path_.decide(PathQuery{.src = src, .dst = dst, .distance = r.distance,
                                                   .key = LinkDraw{cfg_.seed, src, dst, seq}, .meta = meta, .src_up = s.up,
                                                   .dst_up = d.up, .link_up = link_up(src, dst), .queue_full = queue_full});
    imposed_ += pd.imposed ? 1 : 0;
    if (pd.fate != Fate::delivered) {
      trace_rx(now, src, dst, id, meta, size, pd.fate, 0, now);
      continue;
    }
    const Time arrival = tx_end + pd.latency;
    if (arrival == now) {
      deliver(src, dst, id, meta, bytes, now, 0.0);
      continue;
    }
    Pool& pool = *pool_;
    std::uint32_t slot;
    if (!pool.free.empty()) {
      slot = pool.free.back();
      pool.free.pop_back();
    } else {
      slot = static_cast<std::uint32_t>(pool.slots.size());
      pool.slots.emplace_back();
    }
    Pending& p = pool.slots[slot];
    p = Pending{this, &pool, src, dst, id, meta, bytes, now, arrival - now, slot};
    sim_.schedule_at(arrival, Action{&Medium::arrive, &p});
  }
  return id;
}

}  // namespace dmpc::netsim

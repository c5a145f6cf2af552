#include "dmpc/netsim/radio.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <stdexcept>
#include <string>
#include <utility>

#include "dmpc/core/rng.hpp"
#include "dmpc/core/trace_kinds.hpp"
#include "dmpc/netsim/models.hpp"
#include "dmpc/netsim/phy/table_error_rate.hpp"
#include "dmpc/netsim/phy/units.hpp"

namespace dmpc::netsim {

std::string_view to_string(MacKind k) {
  switch (k) {
    case MacKind::ideal: return "ideal";
    case MacKind::dcf: return "dcf";
    case MacKind::tdma: return "tdma";
  }
  return "?";
}

namespace {

// A broadcast as the MAC queues it.
struct Frame {
  std::uint64_t id = 0, seq = 0;
  NodeId src = 0;
  MessageMeta meta{};
  Bytes bytes;
  Time t_sent{};
  std::uint32_t mpdu = 0;
  std::uint32_t backoff = 0;    // the backoff slots it waited out (set when the MAC lets it go)
  std::vector<Candidate> cand;  // by dst, ascending
};

Fate fate_of(phy::RxReason r) {
  switch (r) {
    case phy::RxReason::delivered: return Fate::delivered;
    case phy::RxReason::collision: return Fate::collision;
    case phy::RxReason::below_sensitivity: return Fate::below_sensitivity;
    case phy::RxReason::half_duplex: return Fate::half_duplex;
    case phy::RxReason::preamble_missed: return Fate::preamble_missed;
  }
  return Fate::below_sensitivity;
}

std::unique_ptr<phy::PathLoss> make_path_loss(const RadioConfig& c) {
  switch (c.path_loss) {
    case PathLossKind::friis: return std::make_unique<phy::FriisPathLoss>(c.frequency_hz);
    case PathLossKind::log_distance:
      return std::make_unique<phy::LogDistancePathLoss>(c.exponent, c.reference_distance_m, c.reference_loss_db);
    case PathLossKind::two_ray_ground:
      return std::make_unique<phy::TwoRayGroundPathLoss>(c.frequency_hz, c.antenna_height_m, c.antenna_height_m);
  }
  throw std::invalid_argument("unknown path loss model");
}

std::unique_ptr<phy::Fading> make_fading(const RadioConfig& c) {
  switch (c.fading) {
    case FadingKind::none: return std::make_unique<phy::NoFading>();
    case FadingKind::rayleigh: return std::make_unique<phy::RayleighFading>();
    case FadingKind::nakagami: return std::make_unique<phy::NakagamiFading>(c.nakagami_m);
  }
  throw std::invalid_argument("unknown fading model");
}

}  // namespace

struct RadioChannel::Impl {
  struct Near {
    NodeId id;
    double mean_dbm;  // tx power - path loss - shadowing
    double mean_w;    // the same in W
  };
  // A node a frame reached; energy: handed to its PHY as energy only (on_energy_start),
  // for it is not addressed to the node and too weak to be anything else there.
  struct Reach {
    NodeId id;
    bool energy;
  };
  struct Node {
    Node(Impl* m, NodeId i, Point p, SpatialHash<NodeId>::Cell c, phy::PhyReceiver r)
        : impl(m), id(i), pos(p), cell(c), phy(std::move(r)) {}
    Impl* impl;
    NodeId id;
    Point pos;
    SpatialHash<NodeId>::Cell cell;
    phy::PhyReceiver phy;
    std::optional<mac::DcfMac<Frame>> dcf;
    std::optional<mac::TdmaMac<Frame>> tdma;
    bool timer_pending = false;
    Time timer_at{};
    EventId timer{};
    Time busy_from{}, busy_to{};  // the busy interval being accumulated
    std::uint64_t busy_ns = 0;
    std::vector<Near> near;
    std::uint64_t near_epoch = 0;
    // This sample period's counts (channel.sample), and the busy total at its start.
    std::int64_t sent = 0, collided = 0, rx_lost = 0;
    std::uint64_t busy_at_sample = 0;
  };
  struct AirFrame {
    Impl* impl;
    Frame f;
    Time start, end;
    std::vector<Reach> reached;  // ascending
    // Candidates the signal did not reach, with the reason as it stood when the frame went
    // on the air (node down, link down, beyond the radius): ascending.
    std::vector<std::pair<NodeId, Fate>> unreached;
  };

  Simulation& sim;
  RadioConfig cfg;
  std::uint64_t seed;
  Sink& sink;
  const phy::OfdmStandard& standard;
  phy::OfdmMode mode;
  std::shared_ptr<const phy::ErrorRateModel> model;
  std::unique_ptr<phy::PathLoss> path_loss;
  std::unique_ptr<phy::Fading> fading;
  phy::LogNormalShadowing shadowing;
  double radius;
  SpatialHash<NodeId> grid;
  std::deque<Node> nodes;  // stable addresses: timers point at them
  std::uint64_t epoch = 1;
  std::uint64_t next_signal = 1;
  RadioStats stats;

  Impl(Simulation& s, const RadioConfig& c, std::uint64_t sd, Sink& sk, double r)
      : sim(s), cfg(c), seed(sd), sink(sk), standard(c.standard ? *c.standard : phy::standard_80211a()),
        mode(*standard.mode_for_rate(c.rate_bps)), model(c.error_model == ErrorModelKind::nist ? std::shared_ptr<const phy::ErrorRateModel>(std::make_shared<phy::NistErrorRateModel>())
                                                         : std::make_shared<phy::TableErrorRateModel>()),
        path_loss(make_path_loss(c)), fading(make_fading(c)), shadowing(c.shadowing_sigma_db, sd), radius(r), grid(r) {}

  double mean_dbm(NodeId a, NodeId b, double d) const {
    return cfg.phy.tx_power_dbm - path_loss->loss_db(d) - (cfg.shadowing_sigma_db > 0 ? shadowing.loss_db(a, b) : 0.0);
  }

  const std::vector<Near>& near(Node& s) {
    if (s.near_epoch == epoch) return s.near;
    s.near.clear();
    grid.near(s.cell, [&](NodeId n) {
      if (n == s.id) return;
      const double d = distance(s.pos, nodes[static_cast<std::size_t>(n)].pos);
      if (d <= radius) {
        const double dbm = mean_dbm(s.id, n, d);
        s.near.push_back({n, dbm, phy::dbm_to_w(dbm)});
      }
    });
    std::sort(s.near.begin(), s.near.end(), [](const Near& a, const Near& b) { return a.id < b.id; });
    s.near_epoch = epoch;
    return s.near;
  }

  Duration airtime_of(std::uint32_t mpdu) const { return phy::airtime(mode, standard.timing, mpdu); }

  // Busy accounting: the union of the busy intervals the node senses.
  static void account(Node& n, Time from, Time to) {
    if (to <= from) return;
    if (from > n.busy_to) {
      n.busy_ns += static_cast<std::uint64_t>((n.busy_to - n.busy_from).ns());
      n.busy_from = from;
      n.busy_to = to;
    } else if (to > n.busy_to) {
      n.busy_to = to;
    }
  }

  // The node's busy time so far (the union of what it sensed), up to `now`.
  static std::uint64_t busy_total(const Node& n, Time now) {
    const Time to = std::min(n.busy_to, now);
    return n.busy_ns + static_cast<std::uint64_t>(std::max<std::int64_t>(0, (to - n.busy_from).ns()));
  }

  // channel.sample: at the end of each sample period, every node's view of it, in id order.
  std::int64_t period_index = 0;
  static void sample_action(void* p, bool run) {
    if (run) static_cast<Impl*>(p)->sample();
  }
  void sample() {
    const Time now = sim.now();
    const double period_ns = static_cast<double>(cfg.sample_period.ns());
    for (Node& n : nodes) {
      const std::uint64_t total = busy_total(n, now);
      const auto busy = static_cast<std::int64_t>(total - n.busy_at_sample);
      sink.radio_trace(trace::to_record(trace::ChannelSample{.node = n.id,
                                                             .period = period_index,
                                                             .busy_ns = busy,
                                                             .frames_sent = n.sent,
                                                             .frames_collided = n.collided,
                                                             .busy_fraction = static_cast<double>(busy) / period_ns,
                                                             .rx_lost_to_traffic = static_cast<double>(n.rx_lost)},
                                        now));
      n.busy_at_sample = total;
      n.sent = n.collided = n.rx_lost = 0;
    }
    ++period_index;
    schedule_sample();
  }
  void schedule_sample() {
    if (cfg.sample_period.ns() <= 0) return;
    const Time next = Time{} + cfg.sample_period * (period_index + 1);
    if (next > cfg.sample_until) return;
    sim.schedule_at(next, Action{&Impl::sample_action, this});
  }

  // The node's PHY has changed: tell its MAC how long the medium stays busy.
  void sense(Node& n) {
    const Time now = sim.now();
    if (!n.phy.cca_busy(now)) return;
    const Time until = n.phy.busy_until(now);
    account(n, now, until);
    if (n.dcf) n.dcf->busy(now, until);
  }

  static void timer_action(void* p, bool run) {
    if (!run) return;  // teardown: the channel may be gone
    auto* n = static_cast<Node*>(p);
    n->timer_pending = false;
    n->impl->on_timer(*n);
  }

  void arm(Node& n) {
    const Time now = sim.now();
    std::optional<Time> t = n.dcf ? n.dcf->next_access() : n.tdma->next_access(now);
    if (!t) return;
    if (*t < now) t = now;
    if (n.timer_pending) {
      if (n.timer_at <= *t) return;  // it fires first and re-arms
      sim.cancel(n.timer);
    }
    n.timer_pending = true;
    n.timer_at = *t;
    n.timer = sim.schedule_at(*t, Action{&Impl::timer_action, &n});
  }

  void on_timer(Node& n) {
    const Time now = sim.now();
    std::optional<Frame> f = n.dcf ? n.dcf->take(now, [this](Frame&& e) { expire(e); }) : n.tdma->take(now);
    if (f && n.dcf) f->backoff = n.dcf->taken_backoff_slots();
    if (!f) {
      arm(n);
    } else if (!sink.radio_node_up(n.id)) {
      // The sender went down while the frame waited for the air (queue, backoff, slot):
      // it never transmits; its receivers get node_down, and the next frame waits its turn.
      drop_sender_down(*f);
      arm(n);
    } else {
      transmit(n, std::move(*f));
    }
  }

  // A frame that never goes on the air: every candidate gets the same fate.
  void fate_to_all(const Frame& f, Fate fate) {
    for (const Candidate& c : f.cand) sink.radio_fate(f.src, c.dst, f.id, f.meta, f.bytes, f.t_sent, fate);
  }
  void drop_sender_down(const Frame& f) {
    ++stats.sender_down;
    fate_to_all(f, Fate::node_down);
  }
  // A frame its DCF queue discarded after its lifetime (mac::DcfConfig::max_delay).
  void expire(const Frame& f) {
    ++stats.mac_queue_expired;
    fate_to_all(f, Fate::mac_queue_expired);
  }
  void refuse(const Frame& f) {
    ++stats.mac_queue_full;
    fate_to_all(f, Fate::mac_queue_full);
  }

  // TDMA's frame has one slot per node: it is laid out once the team is complete, at the
  // first frame.
  void ensure_tdma() {
    if (cfg.mac != MacKind::tdma || nodes.front().tdma) return;
    mac::TdmaConfig t;
    t.guard = cfg.tdma_guard;
    t.slot = tdma_slot(cfg, *this);
    t.nodes = static_cast<std::uint32_t>(nodes.size());
    t.queue_limit = cfg.dcf.queue_limit;
    for (auto& n : nodes) n.tdma.emplace(t, static_cast<std::uint32_t>(n.id));
  }
  static Duration tdma_slot(const RadioConfig& c, const Impl& m) {
    return m.airtime_of(tdma_slot_payload_bytes(c) + c.mac_overhead_bytes) + c.tdma_guard;
  }

  void enqueue(Frame f) {
    ensure_tdma();
    Node& n = nodes[static_cast<std::size_t>(f.src)];
    const Time now = sim.now();
    if (!sink.radio_node_up(f.src)) {  // down during the send jitter
      drop_sender_down(f);
      return;
    }
    bool ok;
    if (n.dcf) ok = n.dcf->enqueue(f, now, f.seq, [this](Frame&& e) { expire(e); });
    else ok = n.tdma->enqueue(f, airtime_of(f.mpdu));
    if (!ok) {
      refuse(f);
      return;
    }
    arm(n);
  }

  void transmit(Node& s, Frame f) {
    const Time now = sim.now();
    const Duration dur = airtime_of(f.mpdu);
    const Time end = now + dur;
    ++stats.frames;
    ++s.sent;
    stats.bytes_on_air += f.mpdu;
    stats.airtime_ns += static_cast<std::uint64_t>(dur.ns());
    s.phy.on_tx_start(now, end);
    if (s.dcf) s.dcf->tx(now, end);
    account(s, now, end);
    auto* af = new AirFrame{this, std::move(f), now, end, {}, {}};
    // Reaches the receivers in an event of its own at this instant, after every access
    // already due now (the class comment); leaves the air at `end`.
    sim.schedule_at(now, Action{&Impl::on_air_action, af});
  }

  static void on_air_action(void* p, bool run) {
    auto* af = static_cast<AirFrame*>(p);
    if (!run) {
      delete af;
      return;
    }
    af->impl->on_air(af);
  }
  static void off_air_action(void* p, bool run) {
    auto* af = static_cast<AirFrame*>(p);
    if (run) af->impl->off_air(*af);
    delete af;
  }

  void on_air(AirFrame* af) {
    Node& s = nodes[static_cast<std::size_t>(af->f.src)];
    const NodeId src = s.id;
    auto cand = af->f.cand.begin();  // by dst, ascending, as near() is by id
    for (const Near& r : near(s)) {
      if (!sink.radio_node_up(r.id) || !sink.radio_link_up(src, r.id)) continue;
      Node& rn = nodes[static_cast<std::size_t>(r.id)];
      // Without fading the power is the mean (+ 10 log10(1) = + 0 exactly), in W too.
      const bool faded = cfg.fading != FadingKind::none;
      const double rx_dbm = faded ? r.mean_dbm + 10.0 * std::log10(fading->power_gain({seed, src, r.id, af->f.seq})) : r.mean_dbm;
      while (cand != af->f.cand.end() && cand->dst < r.id) ++cand;
      const bool addressed = cand != af->f.cand.end() && cand->dst == r.id;
      // A node the frame is not addressed to needs no outcome: when the frame is too weak
      // to be more than energy there, its PHY keeps the energy alone (the same channel, bit
      // for bit; reception.hpp). Most of a dense channel's receptions are these.
      const bool energy = !addressed && rx_dbm < rn.phy.energy_only_below_dbm();
      if (energy) {
        rn.phy.on_energy_start(af->f.id, af->start, af->end, rx_dbm, faded ? phy::dbm_to_w(rx_dbm) : r.mean_w);
      } else {
        const double u = LinkDraw{seed, src, r.id, af->f.seq}.uniform("phy.rx");
        rn.phy.on_signal_start(af->f.id, af->start, af->end, rx_dbm, mode, af->f.mpdu, u);
      }
      af->reached.push_back({r.id, energy});
      sense(rn);
      arm(rn);
    }
    // The candidates it did not reach, judged now, while the frame is on the air.
    auto hit = af->reached.begin();
    for (const Candidate& c : af->f.cand) {
      while (hit != af->reached.end() && hit->id < c.dst) ++hit;
      if (hit != af->reached.end() && hit->id == c.dst) continue;
      af->unreached.emplace_back(c.dst, !sink.radio_node_up(c.dst)          ? Fate::node_down
                                        : !sink.radio_link_up(src, c.dst) ? Fate::link_down
                                                                          : Fate::below_sensitivity);
    }
    // ns-3's PHY tells the MAC of a Wi-Fi frame only when its preamble window ends
    // (phy::PhyConfig::cca_after_detection): sense again then. The frame is still on the
    // air (airtime >= preamble > window), so `af` is alive.
    if (cfg.phy.cca_after_detection && !af->reached.empty())
      sim.schedule_at(af->start + cfg.phy.preamble_detection_duration, Action{&Impl::detected_action, af});
    sim.schedule_at(af->end, Action{&Impl::off_air_action, af});
  }
  static void detected_action(void* p, bool run) {
    if (!run) return;  // teardown: off_air_action frees the frame
    auto* af = static_cast<AirFrame*>(p);
    for (const Reach& r : af->reached) {
      Node& rn = af->impl->nodes[static_cast<std::size_t>(r.id)];
      af->impl->sense(rn);
      af->impl->arm(rn);
    }
  }

  void off_air(AirFrame& af) {
    const Time now = sim.now();
    const Frame& f = af.f;
    auto cand = f.cand.begin();
    std::int64_t lost = 0;  // candidates lost to the traffic: collision or preamble_missed
    auto fate_to = [&](NodeId dst, Fate fate) {
      if (fate == Fate::collision || fate == Fate::preamble_missed) {
        ++lost;
        ++nodes[static_cast<std::size_t>(dst)].rx_lost;
      }
      sink.radio_fate(f.src, dst, f.id, f.meta, f.bytes, f.t_sent, fate);
    };
    // Candidates that the signal never reached, with the reason judged at on_air.
    auto miss = af.unreached.begin();
    auto unreached = [&](NodeId dst) {
      while (miss != af.unreached.end() && miss->first < dst) ++miss;
      fate_to(dst, miss != af.unreached.end() && miss->first == dst ? miss->second : Fate::below_sensitivity);
    };
    for (const auto& [r, energy] : af.reached) {
      Node& rn = nodes[static_cast<std::size_t>(r)];
      if (energy) {  // not a candidate; no outcome, and nothing for its MAC but the sensing
        rn.phy.on_energy_end(f.id, now);
        sense(rn);
        arm(rn);
        continue;
      }
      const phy::RxOutcome out = rn.phy.on_signal_end(f.id, now);
      if (rn.dcf) {
        if (out.reason == phy::RxReason::delivered) rn.dcf->rx_end(now, true);
        else if (out.detected) rn.dcf->rx_end(now, false);
      }
      while (cand != f.cand.end() && cand->dst < r) unreached((cand++)->dst);
      if (cand != f.cand.end() && cand->dst == r) {
        ++cand;
        fate_to(r, sink.radio_node_up(r) ? fate_of(out.reason) : Fate::node_down);
      }
      sense(rn);
      arm(rn);
    }
    while (cand != f.cand.end()) unreached((cand++)->dst);
    Node& s = nodes[static_cast<std::size_t>(f.src)];
    if (lost > 0) {
      ++stats.frames_collided;
      ++s.collided;
    }
    sink.radio_trace(trace::to_record(trace::AirFrame{.src = f.src,
                                                      .id = static_cast<std::int64_t>(f.id),
                                                      .label = f.meta,
                                                      .start = af.start,
                                                      .bytes_on_air = f.mpdu,
                                                      .backoff_slots = static_cast<double>(f.backoff),
                                                      .reached = static_cast<double>(af.reached.size()),
                                                      .lost_to_traffic = static_cast<double>(lost)},
                                      now));
    if (s.dcf) s.dcf->tx_done(now, f.seq);
    sense(s);
    arm(s);
  }
};

namespace {
double bisect_radius(const RadioChannel& ch, double floor_dbm) {
  // The largest distance at which the mean power (shadowing at +3 sigma) is above floor_dbm.
  double lo = 0, hi = 1;
  while (ch.mean_rx_dbm(hi) >= floor_dbm && hi < 1e7) hi *= 2;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (ch.mean_rx_dbm(mid) >= floor_dbm ? lo : hi) = mid;
  }
  return hi;
}
}  // namespace

RadioChannel::RadioChannel(Simulation& sim, const RadioConfig& cfg, std::uint64_t seed, Sink& sink) : cfg_(cfg) {
  if (cfg_.mac == MacKind::ideal) throw std::invalid_argument("RadioChannel: mac is ideal");
  const phy::OfdmStandard& st = cfg_.standard ? *cfg_.standard : phy::standard_80211a();
  if (!st.mode_for_rate(cfg_.rate_bps)) throw std::invalid_argument("RadioChannel: the standard has no such rate");
  cfg_.standard = &st;
  cfg_.dcf.slot = st.timing.slot;
  cfg_.dcf.sifs = st.timing.sifs;
  cfg_.dcf.eifs_minus_difs = phy::eifs(st, 2) - phy::difs(st.timing);
  // The preamble-detection window ends while the frame is on the air (on_air relies on it):
  // the shortest frame is the MAC overhead alone.
  {
    const phy::OfdmMode md = *st.mode_for_rate(cfg_.rate_bps);
    const Duration shortest = phy::airtime(md, st.timing, cfg_.mac_overhead_bytes);
    if (cfg_.phy.preamble_detection_duration.ns() < 0 || cfg_.phy.preamble_detection_duration >= shortest)
      throw std::invalid_argument("RadioChannel: the preamble detection window (" +
                                  std::to_string(cfg_.phy.preamble_detection_duration.ns()) +
                                  " ns) must be shorter than the shortest frame's airtime (" + std::to_string(shortest.ns()) + " ns)");
  }
  // The radius needs the path loss: build it once through a temporary Impl-free call.
  impl_ = std::make_unique<Impl>(sim, cfg_, seed, sink, 1.0);
  radius_ = bisect_radius(*this, noise_floor_dbm() - cfg_.interference_cutoff_db - 3.0 * cfg_.shadowing_sigma_db);
  impl_->radius = radius_;
  impl_->grid = SpatialHash<NodeId>(radius_);
  impl_->schedule_sample();
}

RadioChannel::~RadioChannel() = default;

double RadioChannel::noise_floor_dbm() const {
  return phy::w_to_dbm(phy::thermal_noise_w(cfg_.standard->timing.channel_width_hz, cfg_.phy.noise_figure_db));
}
double RadioChannel::mean_rx_dbm(double d) const { return cfg_.phy.tx_power_dbm - impl_->path_loss->loss_db(d); }
Duration RadioChannel::airtime(std::size_t payload_bytes) const {
  return impl_->airtime_of(static_cast<std::uint32_t>(payload_bytes + cfg_.mac_overhead_bytes));
}

void RadioChannel::add_node(Point p) {
  Impl& m = *impl_;
  const auto id = static_cast<NodeId>(m.nodes.size());
  // The TDMA frame was laid out for the team at its first frame (ensure_tdma): a node
  // that joins later has no slot. Say so, before anything is added, rather than run a
  // channel it cannot use.
  if (cfg_.mac == MacKind::tdma && !m.nodes.empty() && m.nodes.front().tdma)
    throw std::logic_error("RadioChannel: TDMA needs every node before the first frame (node " + std::to_string(id) +
                           " joined after the slots were laid out)");
  m.nodes.emplace_back(&m, id, p, m.grid.cell_of(p.x, p.y), phy::PhyReceiver(cfg_.phy, *cfg_.standard, m.model));
  Impl::Node& n = m.nodes.back();
  m.grid.insert(n.cell, id);
  if (cfg_.mac == MacKind::dcf) {
    n.dcf.emplace(cfg_.dcf, m.seed, static_cast<std::uint64_t>(id));
  }
  ++m.epoch;
}

void RadioChannel::moved(NodeId id, Point p) {
  Impl& m = *impl_;
  Impl::Node& n = m.nodes[static_cast<std::size_t>(id)];
  n.pos = p;
  const auto c = m.grid.cell_of(p.x, p.y);
  m.grid.move(n.cell, c, id);
  n.cell = c;
  ++m.epoch;
}

void RadioChannel::send(NodeId src, std::uint64_t id, std::uint64_t seq, MessageMeta meta, Bytes bytes, Time t_sent,
                        std::vector<Candidate> candidates) {
  Impl& m = *impl_;
  Frame f{id, seq, src, meta, std::move(bytes), t_sent, 0, 0, std::move(candidates)};
  f.mpdu = static_cast<std::uint32_t>(f.bytes->size() + cfg_.mac_overhead_bytes);
  if (cfg_.send_jitter.ns() > 0) {
    RngStream r(m.seed, stream_key("send_jitter", static_cast<std::uint64_t>(src)), seq);
    const auto delay = Duration::nanoseconds(static_cast<std::int64_t>(r.uniform01() * static_cast<double>(cfg_.send_jitter.ns())));
    m.sim.schedule_after(delay, [&m, fr = std::move(f)]() mutable { m.enqueue(std::move(fr)); });
    return;
  }
  m.enqueue(std::move(f));
}

const RadioStats& RadioChannel::stats() const {
  Impl& m = *impl_;
  m.stats.busy_ns.assign(m.nodes.size(), 0);
  for (std::size_t i = 0; i < m.nodes.size(); ++i) m.stats.busy_ns[i] = Impl::busy_total(m.nodes[i], m.sim.now());
  return m.stats;
}

}  // namespace dmpc::netsim

#pragma once
// RadioChannel: the shared wireless channel behind the Medium when a MAC is chosen (dcf or
// tdma; docs/CHANNEL.md). Frames are real PPDUs on one shared medium: every frame occupies
// the air for its airtime, its power reaches every node within the interference radius,
// overlapping powers add up, and each receiver's PHY (phy/reception.hpp) decides. One object
// per concern, as INET's RadioMedium: path loss, shadowing, fading, the error model, one
// PhyReceiver and one MAC per node.
//
// A frame's life, each step an event in (time, seq) order:
//   queued      the Medium hands a broadcast over (after its logical stages: range,
//               node, link; medium.hpp); after the optional send jitter it enters the
//               sender's MAC queue (full: mac_queue_full for every candidate receiver);
//   on air      when the MAC grants access: the sender's PHY transmits (half duplex), and
//               the signal reaches every node within the interference radius that is up
//               and whose link from the sender is up, at
//                 rx_dbm = tx_dbm - path_loss(d) - shadowing(src, dst) + 10 log10(fading)
//               (fading drawn per frame and receiver); each PHY and each MAC hears of it;
//   off air     at the end of the airtime: each receiver's PHY gives the frame's outcome;
//               a candidate receiver (a neighbour by the logical range) gets the fate
//               delivered / collision / below_sensitivity / half_duplex / preamble_missed,
//               or node_down if it went down meanwhile; a candidate the signal did not
//               reach gets node_down / link_down / below_sensitivity as things stood
//               when the frame went on the air; the sender's MAC post-backoffs; an
//               air.frame record (trace_kinds.hpp) gives the frame's time on the air,
//               bytes, backoff and the neighbours it lost to the traffic.
// A sender that goes down with frames queued (send jitter, MAC queue, backoff, TDMA slot)
// transmits none of them: each is dropped when it would have gone on the air, node_down at
// every candidate.
// Propagation delay is not modelled (d/c is 3..300 ns over the ranges studied, far below a
// 9 us slot); a signal reaches its receivers in an event at the instant it leaves, queued
// after every channel access already due at that instant, so that two stations whose
// backoffs end at the same instant both transmit and collide, as in ns-3 and in a radio
// whose carrier sense needs microseconds to notice a new signal.
//
// Interference cut-off: a node whose mean received power (no fading, shadowing at +3
// sigma) from the sender is below the noise floor by more than `interference_cutoff_db`
// is not reached at all; the radius follows from the path loss (interference_radius()).
// Every draw is keyed: fading (seed, src, dst, frame), the reception uniform (seed, src,
// dst, frame), shadowing (seed, pair), backoff (seed, node, frame: mac/dcf.hpp), jitter
// (seed, src, frame), where `frame` is the key send() is given: the sender's message
// counter, or in a replay the recorded message's (docs/REPLAY.md).
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "dmpc/core/simulation.hpp"
#include "dmpc/core/spatial_hash.hpp"
#include "dmpc/core/trace.hpp"
#include "dmpc/netsim/mac/dcf.hpp"
#include "dmpc/netsim/mac/tdma.hpp"
#include "dmpc/netsim/phy/error_rate.hpp"
#include "dmpc/netsim/phy/fading.hpp"
#include "dmpc/netsim/phy/ofdm.hpp"
#include "dmpc/netsim/phy/path_loss.hpp"
#include "dmpc/netsim/phy/reception.hpp"
#include "dmpc/netsim/phy/shadowing.hpp"
#include "dmpc/netsim/transport.hpp"
#include "dmpc/netsim/types.hpp"

namespace dmpc::netsim {

enum class MacKind : std::uint8_t { ideal, dcf, tdma };
enum class PathLossKind : std::uint8_t { friis, log_distance, two_ray_ground };
enum class FadingKind : std::uint8_t { none, rayleigh, nakagami };
enum class ErrorModelKind : std::uint8_t { table, nist };  // table: ns-3's default (TableBasedErrorRateModel)
std::string_view to_string(MacKind k);

struct RadioConfig {
  MacKind mac = MacKind::ideal;
  const phy::OfdmStandard* standard = nullptr;  // null: 802.11a
  std::uint64_t rate_bps = 6'000'000;
  phy::PhyConfig phy;                           // tx power, thresholds, capture, rule
  PathLossKind path_loss = PathLossKind::log_distance;
  double frequency_hz = 5.18e9;                 // friis, two_ray_ground
  double exponent = 3.0, reference_distance_m = 1.0, reference_loss_db = 46.6777;  // log_distance
  double antenna_height_m = 0.2;                // two_ray_ground, both ends
  double shadowing_sigma_db = 0;
  FadingKind fading = FadingKind::none;
  double nakagami_m = 1;
  ErrorModelKind error_model = ErrorModelKind::table;
  std::uint32_t mac_overhead_bytes = 36;        // MAC header 24 + LLC/SNAP 8 + FCS 4
  double interference_cutoff_db = 10;           // below the noise floor
  mac::DcfConfig dcf;                           // slot, SIFS and EIFS are set from the standard
  Duration tdma_guard = Duration::nanoseconds(10'000);
  std::uint32_t tdma_slot_bytes = 0;            // payload bytes a slot holds; 0: kDefaultTdmaSlotBytes
  Duration send_jitter{};                       // uniform [0, send_jitter) before the MAC
  // channel.sample records: every node's busy time and frame counts over [k P, (k + 1) P),
  // recorded at (k + 1) P for every (k + 1) P <= sample_until (a run: P = dt, until the
  // end). 0: none.
  Duration sample_period{};
  Time sample_until{};
};

// The payload bytes a TDMA slot holds when tdma_slot_bytes is 0, and the one place that
// resolves it (the channel lays out its slots with it, the scenario checks warn with it).
inline constexpr std::uint32_t kDefaultTdmaSlotBytes = 512;
inline std::uint32_t tdma_slot_payload_bytes(const RadioConfig& c) {
  return c.tdma_slot_bytes ? c.tdma_slot_bytes : kDefaultTdmaSlotBytes;
}

// What the channel measured, for the summary.
struct RadioStats {
  std::uint64_t frames = 0;            // frames that went on the air
  std::uint64_t bytes_on_air = 0;      // their MPDU bytes
  std::uint64_t airtime_ns = 0;        // summed over frames
  std::uint64_t mac_queue_full = 0;    // frames refused by a MAC queue
  std::uint64_t mac_queue_expired = 0; // frames a DCF queue discarded after their lifetime
  std::uint64_t frames_collided = 0;   // frames with at least one candidate lost to collision or preamble_missed
  std::uint64_t sender_down = 0;       // frames dropped because their sender went down before the air
  std::vector<std::uint64_t> busy_ns;  // per node: time sensed busy (CCA, receiving, transmitting)
};

// One frame's receivers that the Medium decided are neighbours (within the logical range,
// up, link up at the broadcast): these get a traced fate from the channel.
struct Candidate {
  NodeId dst;
};

class RadioChannel {
 public:
  // How the channel hands results back to the Medium (which traces and delivers).
  class Sink {
   public:
    virtual ~Sink() = default;
    // A candidate's fate at the frame's end (delivered, a PHY reason, or node_down).
    virtual void radio_fate(NodeId src, NodeId dst, std::uint64_t id, MessageMeta meta, const Bytes& bytes, Time t_sent,
                            Fate f) = 0;
    virtual bool radio_node_up(NodeId n) const = 0;
    // The channel's own records (air.frame at each frame's end, channel.sample).
    virtual void radio_trace(const TraceRecord& r) = 0;
    virtual bool radio_link_up(NodeId from, NodeId to) const = 0;
  };

  RadioChannel(Simulation& sim, const RadioConfig& cfg, std::uint64_t seed, Sink& sink);
  ~RadioChannel();
  RadioChannel(const RadioChannel&) = delete;
  RadioChannel& operator=(const RadioChannel&) = delete;

  void add_node(Point p);
  void moved(NodeId n, Point p);  // the node's position changed
  // A broadcast for the air. `seq` is the sender's message counter (the key of its draws).
  // A frame the MAC cannot queue gets mac_queue_full at every candidate, through the Sink.
  void send(NodeId src, std::uint64_t id, std::uint64_t seq, MessageMeta meta, Bytes bytes, Time t_sent,
            std::vector<Candidate> candidates);

  double interference_radius() const { return radius_; }
  Duration airtime(std::size_t payload_bytes) const;
  double noise_floor_dbm() const;
  // Mean received power at distance d, without shadowing and fading.
  double mean_rx_dbm(double d) const;
  const RadioStats& stats() const;  // busy_ns up to the last event
  const RadioConfig& config() const { return cfg_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  RadioConfig cfg_;
  double radius_ = 0;
};

}  // namespace dmpc::netsim

#pragma once
// Traffic-only runs of the shared wireless channel (issue #26, points 5 and 6): static
// nodes at given positions send synthetic periodic broadcasts of a given size through the
// same Medium (and the same trace) as a study, with no controller. The workload is the
// plain-text file of the ns-3 peer (bench/peers/ns3_wifi.cc, whose header defines it), so
// that both simulators run the very same schedule (docs/CHANNEL_VALIDATION.md):
//
//   duration_s <T>                     sends happen at t < T
//   mpdu_bytes <B>                     bytes on the air per frame, 48 <= B <= 2304
//   node <id> <x_m> <y_m> <offset_s> <period_s>   ids 0..n-1 in order; period 0: never sends
//   arrivals periodic|poisson          optional header (default periodic; ours only: the
//                                      ns-3 peer refuses it as an unknown directive)
//
// '#' starts a comment to the end of the line, blank lines are ignored, fields are
// separated by blanks. The parser accepts every file ns3_wifi.cc accepts that means what
// it says, and refuses (with "FILE:LINE: ...") what ns-3 would silently misread: a value
// that does not parse, trailing fields, a negative offset or period, a header after the
// first node line, a repeated header, a duration, offset or period above 1e6 s (whose
// nanoseconds, with the gaps added, could leave a signed 64-bit integer), and a coordinate
// beyond +-1e6 m (whose distances could overflow to infinity).
//
// Times are converted as ns-3's Seconds(double) does: rounded to the nearest nanosecond.
// Node i sends at offset + k * period (integer nanoseconds, as ns-3's Now() + period) for
// every k >= 0 with the send time < T. With `arrivals poisson` each node is a Poisson
// source of mean rate 1 / period from its offset on: the first send at offset + E_0, the
// k-th at the previous + E_k, E exponential with mean period, rounded to the nanosecond,
// drawn from the keyed stream (seed, "traffic.poisson", node) draw k: the same seed gives
// the same sends whatever the other nodes do.
//
// The medium matches ns3_wifi.cc's configuration (ns3_medium_config): 802.11a at 6 Mb/s,
// log-distance 3 / 1 m / 46.6777 dB, 16.0206 dBm, the table error model, ns-3's access rule
// (no backoff on an idle medium), EIFS, a 500-frame MAC queue, CCA from the end of a
// frame's preamble window (phy::PhyConfig::cca_after_detection), and a payload of
// mpdu_bytes - 36 so that the MPDU on the air is mpdu_bytes (MAC header 24 + LLC/SNAP 8 +
// FCS 4). The logical range takes in every node (fates are decided by the air alone).
//
// "In reach" is ns3_wifi.cc's definition: the mean received power (no fading, no
// shadowing: none is configured) >= reach_dbm, -82 dBm by default (the preamble detection
// floor). The delivery ratio is delivered / expected over in-reach (sender, receiver)
// pairs, expected = frames sent by the sender.
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "dmpc/core/time.hpp"
#include "dmpc/core/trace.hpp"
#include "dmpc/netsim/medium.hpp"
#include "dmpc/netsim/types.hpp"

namespace dmpc::netsim {

struct TrafficNode {
  Point pos;
  Time offset{};
  Duration period{};  // 0: never sends
};

struct Workload {
  std::string name;  // the file, for messages
  Time duration{};
  std::uint32_t mpdu_bytes = 0;
  bool poisson = false;  // arrivals poisson: exponential gaps of mean `period`
  std::vector<TrafficNode> nodes;
};

// Throws std::invalid_argument "NAME:LINE: what" (or "NAME: what" for a missing header or
// node list) on a bad workload.
Workload parse_workload(std::string_view text, const std::string& name);
Workload read_workload(const std::string& path);

// The Medium ns3_wifi.cc's configuration corresponds to, for a workload of this MPDU size.
MediumConfig ns3_medium_config(std::uint32_t mpdu_bytes, std::uint64_t seed);

struct TrafficOptions {
  double reach_dbm = -82.0;
  std::uint64_t seed = 1;
  Duration drain = Duration::from_seconds(1.0);  // run past T, as ns3_wifi.cc (its queue's MaxDelay is 0.5 s)
  TraceSink* trace = nullptr;                    // also receives every record (e.g. an event log)
  bool cca_after_detection = true;               // false: CCA from a frame's first instant, an ablation (the default, here and in scenarios, is ns-3's)
  double interference_cutoff_db = 10;            // RadioConfig::interference_cutoff_db
};

struct TrafficPair {
  NodeId src = 0, dst = 0;
  double distance_m = 0, rx_dbm = 0;
  bool in_reach = false;
  std::uint64_t sent = 0;                    // frames the sender sent
  std::array<std::uint64_t, kFateCount> fate{};  // decisions at this receiver, by fate
  std::uint64_t delivered() const { return fate[0]; }
};

struct TrafficResult {
  std::size_t nodes = 0;
  std::uint64_t frames = 0;        // broadcasts handed to the medium
  std::uint64_t expected = 0;      // sum over frames of the in-reach receivers
  std::uint64_t delivered = 0;     // of those, delivered
  double delivery_ratio = 0;       // delivered / expected (0 if nothing expected)
  std::array<std::uint64_t, kFateCount> fate_in_reach{};
  std::array<std::uint64_t, kFateCount> fate_all{};
  std::vector<TrafficPair> pairs;  // every ordered pair src != dst, src-major
  RadioStats radio;                // frames on air, airtime, per-node busy time
  std::uint64_t events = 0;        // simulation events executed
  double run_cpu_s = 0, run_wall_s = 0;  // inside the event loop only, as ns3_wifi.cc's run_cpu_s
  double setup_cpu_s = 0;
  double reach_m = 0;              // the distance at which the mean rx power falls below reach_dbm
};

TrafficResult run_traffic(const Workload& w, const TrafficOptions& opt = {});

}  // namespace dmpc::netsim

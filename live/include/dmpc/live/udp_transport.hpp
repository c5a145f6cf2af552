#pragma once
// UdpTransport: the live netsim::Transport. Every node has its own UDP socket; a
// broadcast is one datagram (framing.hpp) to every other node's address. The receiver
// emulates what the simulated Medium decides, in the Medium's order, on top of the real
// network:
//
//   decode (size, framing, sender = owner of the sending address, Envelope, schema
//   version, header = Envelope, cycle not too far ahead) -> node_down -> out_of_range
//   (range gate, the sender's position from the header) -> random_loss / burst_loss
//   (the scenario's loss model) -> latency (the scenario's model) -> delivered
//
// with the same keyed draws as the Medium (seed, stage, src, dst, sender's seq), so a
// live run faces the loss of a simulated one. Not emulated: scripted links and
// partitions, bandwidth and the transmit queue (docs/LIVE.md).
//
// Times: a datagram read from a socket is an event at its virtual send time plus its real
// send-to-read latency x the time scale (never before the loop's current time); what the
// emulation adds is scheduled after that. The delay traced for a delivery is therefore
// the real one (scaled by the time scale) plus the emulated one. The real send-to-read latency in
// wall-clock nanoseconds is kept per delivery in LiveStats.
//
// Traces: msg.tx at send, msg.rx per decision, exactly as the Medium's; nodes beyond the
// trace radius are not receivers. A refused datagram is msg.rx with fate decode_error
// (src = the node owning the sending address, or -1).
#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/udp.hpp>

#include "dmpc/core/simulation.hpp"
#include "dmpc/core/trace.hpp"
#include "dmpc/live/framing.hpp"
#include "dmpc/netsim/medium.hpp"
#include "dmpc/netsim/path.hpp"
#include "dmpc/netsim/models.hpp"
#include "dmpc/netsim/transport.hpp"

namespace dmpc::live {

// Virtual time derived from the wall clock: t = (wall - start) * scale.
class RealtimeClock {
 public:
  explicit RealtimeClock(double scale) : scale_(scale), start_(std::chrono::steady_clock::now()) {}
  void restart() { start_ = std::chrono::steady_clock::now(); }
  // Starts at the steady-clock reading `ns` (wall_ns()): the common start of the processes
  // of one team on one host (the steady clock is the host's CLOCK_MONOTONIC).
  void restart_at(std::int64_t ns) { start_ = std::chrono::steady_clock::time_point(std::chrono::nanoseconds(ns)); }
  Time now() const {
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    return Time{} + Duration::from_seconds(wall * scale_);
  }
  double scale() const { return scale_; }
  static std::int64_t wall_ns() {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
  }

 private:
  double scale_;
  std::chrono::steady_clock::time_point start_;
};

struct UdpConfig {
  boost::asio::ip::address_v4 address = boost::asio::ip::address_v4::loopback();
  std::uint16_t base_port = 0;          // 0: ephemeral (one process only: peers need fixed ports)
  std::size_t max_datagram_bytes = 8192;
  std::uint32_t max_cycles_ahead = 2;
  Duration dt = Duration::from_seconds(0.1);  // the MPC period, for the cycle check
  // Message ids are id_base + 1, 2, ... in send order. One process: 0 (the ids of a
  // simulated run's numbering). One process per robot: robot << kIdSenderShift, so that
  // the ids of different processes never collide in a merged log.
  std::uint64_t id_base = 0;
};

// Where the sender's index starts in a message id of one process per robot.
inline constexpr int kIdSenderShift = 40;

// A send-to-read latency outside [0, kMaxPlausibleLatency] comes from a stamp that is
// not a steady-clock reading of this host (a hostile or foreign sender, a test's zero):
// counted, never part of the latency figures.
inline constexpr std::int64_t kMaxPlausibleLatencyNs = 10'000'000'000;

// a - b, saturated at the int64 range (the stamps are sender-controlled).
inline std::int64_t saturating_sub(std::int64_t a, std::int64_t b) {
  std::int64_t r = 0;
  if (__builtin_sub_overflow(a, b, &r)) return b < 0 ? INT64_MAX : INT64_MIN;
  return r;
}

struct LiveStats {
  std::uint64_t datagrams_sent = 0, send_errors = 0;  // the team's broadcasts, one datagram per peer
  std::uint64_t raw_sent = 0;                  // send_raw: from a team socket, not a broadcast
  std::uint64_t datagrams_read = 0;            // every datagram read, hostile or not
  // Read from a team socket's address, whatever it holds, also after the end (the drain):
  // the real loss is datagrams_sent + raw_sent - these.
  std::uint64_t team_datagrams_read = 0;
  std::uint64_t implausible_stamps = 0;        // decoded, but a latency outside [0, kMaxPlausibleLatencyNs]
  std::array<std::uint64_t, kDecodeFailureCount> refused{};  // by DecodeFailure
  std::vector<std::int64_t> latency_ns;        // real send-to-read latency per decoded datagram with a plausible stamp
};

// Datagrams that team sockets sent to team sockets and no team socket read (the real
// loss on the way). Additive over the processes of one team.
inline std::uint64_t real_lost(const LiveStats& s) {
  const std::uint64_t sent = s.datagrams_sent + s.raw_sent;
  return sent > s.team_datagrams_read ? sent - s.team_datagrams_read : 0;
}

class UdpTransport final : public netsim::Transport {
 public:
  UdpTransport(boost::asio::io_context& io, Simulation& sim, const netsim::MediumConfig& medium, const UdpConfig& cfg,
               TraceSink& trace, const RealtimeClock& clock);
  UdpTransport(const UdpTransport&) = delete;
  UdpTransport& operator=(const UdpTransport&) = delete;
  ~UdpTransport() override;

  // Adds a node that lives in another process: no socket here, its datagrams go to
  // address:base_port + id (one process per robot; base_port must be fixed).
  netsim::NodeId add_peer(netsim::Point p);

  // Starts reading on every socket (after every node is added).
  void start();
  // Stops the events: later datagrams are only counted, never become events.
  void stop_events() { events_ = false; }
  // Reads what is still on its way for `wall` (counted for the real loss, no events).
  void drain(std::chrono::milliseconds wall);
  void close();

  std::uint16_t port(netsim::NodeId n) const;
  std::size_t size() const { return nodes_.size(); }
  // Sends raw bytes from node `from`'s socket to node `to` (hostile-input tests and tools).
  void send_raw(netsim::NodeId from, netsim::NodeId to, const std::string& bytes);

  const netsim::MediumStats& medium_stats() const { return mstats_; }
  const LiveStats& stats() const { return stats_; }

 private:
  struct Node;
  netsim::NodeId do_add_node(netsim::Point p, netsim::Receiver& rx) override;
  std::size_t do_nodes() const override { return size(); }
  void do_set_position(netsim::NodeId n, netsim::Point p) override;
  std::uint64_t do_broadcast(netsim::NodeId src, netsim::Bytes bytes, netsim::MessageMeta meta) override;
  void do_set_node_up(netsim::NodeId n, bool up) override;
  void do_report(netsim::NodeId src, netsim::NodeId dst, std::uint64_t id, netsim::MessageMeta meta, std::size_t bytes,
                 netsim::Fate f, Time t_sent) override;

  void read_next(netsim::NodeId n);
  void on_datagram(netsim::NodeId dst, std::size_t n, std::uint16_t from_port);
  void decide(netsim::NodeId dst, const Header& h, Time t_read, std::shared_ptr<const std::string> payload);
  void refuse(netsim::NodeId dst, netsim::NodeId src, std::uint64_t id, netsim::MessageMeta label, std::size_t bytes, DecodeFailure why);
  void trace_rx(Time t, netsim::NodeId src, netsim::NodeId dst, std::uint64_t id, netsim::MessageMeta meta, std::size_t bytes,
                netsim::Fate f, Time t_sent);
  netsim::NodeId owner_of(std::uint16_t port) const;

  boost::asio::io_context& io_;
  Simulation& sim_;
  netsim::MediumConfig mcfg_;
  UdpConfig cfg_;
  TraceSink& trace_;
  const RealtimeClock& clock_;
  netsim::Path path_;  // the Medium's decision chain, on the receiving side
  std::vector<std::unique_ptr<Node>> nodes_;
  std::uint64_t next_id_ = 1;
  bool events_ = true;
  netsim::MediumStats mstats_;
  LiveStats stats_;
};

}  // namespace dmpc::live

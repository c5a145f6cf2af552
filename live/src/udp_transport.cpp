#include "dmpc/live/udp_transport.hpp"

#include <algorithm>
#include <stdexcept>

#include <boost/asio/buffer.hpp>
#include <boost/asio/socket_base.hpp>

#include "dmpc/agents/robot.hpp"  // kSchemaVersion
#include "dmpc/core/trace_kinds.hpp"
#include "wire.pb.h"

namespace dmpc::live {

namespace asio = boost::asio;
using netsim::Fate;
using netsim::NodeId;

struct UdpTransport::Node {
  explicit Node(asio::io_context& io) : socket(io) {}
  asio::ip::udp::socket socket;
  asio::ip::udp::endpoint endpoint;  // where it is bound
  asio::ip::udp::endpoint from;      // the sender of the datagram being read
  std::vector<unsigned char> buf;    // max_datagram_bytes + 1: a full buffer is an oversized datagram
  netsim::Point pos;
  netsim::Receiver* rx = nullptr;
  bool up = true;
  std::uint64_t seq = 0;
};

UdpTransport::UdpTransport(asio::io_context& io, Simulation& sim, const netsim::MediumConfig& medium, const UdpConfig& cfg,
                           TraceSink& trace, const RealtimeClock& clock)
    : io_(io), sim_(sim), mcfg_(medium), cfg_(cfg), trace_(trace), clock_(clock), path_(medium.range, medium.loss, medium.latency) {
  if (mcfg_.trace_radius <= 0) mcfg_.trace_radius = 2 * mcfg_.range.range;
  if (cfg_.max_datagram_bytes < kHeaderBytes) throw std::invalid_argument("max_datagram_bytes is smaller than the header");
}

UdpTransport::~UdpTransport() { close(); }

void UdpTransport::close() {
  for (auto& n : nodes_) {
    boost::system::error_code ec;
    n->socket.close(ec);  // NOTE: closing twice or a closed socket is harmless
  }
}

NodeId UdpTransport::add_peer(netsim::Point p) {
  if (cfg_.base_port == 0) throw std::invalid_argument("a peer in another process needs a fixed live.base_port");
  const auto id = static_cast<NodeId>(nodes_.size());
  auto n = std::make_unique<Node>(io_);
  n->endpoint = {cfg_.address, static_cast<std::uint16_t>(cfg_.base_port + id)};
  n->pos = p;
  nodes_.push_back(std::move(n));
  return id;
}

NodeId UdpTransport::do_add_node(netsim::Point p, netsim::Receiver& rx) {
  const auto id = static_cast<NodeId>(nodes_.size());
  auto n = std::make_unique<Node>(io_);
  const std::uint16_t port = cfg_.base_port == 0 ? 0 : static_cast<std::uint16_t>(cfg_.base_port + id);
  n->socket.open(asio::ip::udp::v4());
  n->socket.bind({cfg_.address, port});  // throws boost::system::system_error naming the cause
  n->socket.set_option(asio::socket_base::receive_buffer_size(1 << 20));
  n->endpoint = n->socket.local_endpoint();
  n->buf.resize(cfg_.max_datagram_bytes + 1);
  n->pos = p;
  n->rx = &rx;
  nodes_.push_back(std::move(n));
  return id;
}

std::uint16_t UdpTransport::port(NodeId n) const { return nodes_.at(static_cast<std::size_t>(n))->endpoint.port(); }

NodeId UdpTransport::owner_of(std::uint16_t port) const {
  for (std::size_t i = 0; i < nodes_.size(); ++i)
    if (nodes_[i]->endpoint.port() == port) return static_cast<NodeId>(i);
  return -1;
}

void UdpTransport::do_set_position(NodeId n, netsim::Point p) { nodes_[static_cast<std::size_t>(n)]->pos = p; }
void UdpTransport::do_set_node_up(NodeId n, bool up) { nodes_[static_cast<std::size_t>(n)]->up = up; }

void UdpTransport::start() {
  for (std::size_t i = 0; i < nodes_.size(); ++i)
    if (nodes_[i]->rx) read_next(static_cast<NodeId>(i));  // a peer's socket is in its own process
}

void UdpTransport::drain(std::chrono::milliseconds wall) {
  stop_events();
  io_.restart();
  io_.run_for(wall);
  close();
  io_.restart();
  io_.poll();  // the reads' cancellations
}

void UdpTransport::read_next(NodeId id) {
  Node& n = *nodes_[static_cast<std::size_t>(id)];
  n.socket.async_receive_from(asio::buffer(n.buf), n.from, [this, id](const boost::system::error_code& ec, std::size_t bytes) {
    if (ec == asio::error::operation_aborted) return;  // closed
    Node& nd = *nodes_[static_cast<std::size_t>(id)];
    if (!ec) on_datagram(id, bytes, nd.from.port());
    // Other errors (e.g. ICMP port unreachable reported on Linux) are not datagrams: read on.
    if (nd.socket.is_open()) read_next(id);
  });
}

void UdpTransport::send_raw(NodeId from, NodeId to, const std::string& bytes) {
  boost::system::error_code ec;
  nodes_.at(static_cast<std::size_t>(from))->socket.send_to(asio::buffer(bytes), nodes_.at(static_cast<std::size_t>(to))->endpoint, 0, ec);
  if (ec) ++stats_.send_errors;
  else ++stats_.raw_sent;
}

std::uint64_t UdpTransport::do_broadcast(NodeId src, netsim::Bytes bytes, netsim::MessageMeta meta) {
  const Time now = sim_.now();
  Node& s = *nodes_[static_cast<std::size_t>(src)];
  const std::uint64_t id = cfg_.id_base + next_id_++;
  const std::uint64_t seq = s.seq++;
  ++mstats_.sent;
  mstats_.bytes_sent += bytes->size();
  trace_.record(trace::to_record(trace::MsgTx{.src = src, .id = static_cast<std::int64_t>(id), .label = meta,
                                              .size_bytes = static_cast<std::int64_t>(bytes->size()), .payload = *bytes},
                                 now));
  if (!s.up) {  // as the Medium: a node that is down is heard by nobody; range comes first
    for (std::size_t d = 0; d < nodes_.size(); ++d) {
      const auto dst = static_cast<NodeId>(d);
      const double dist = netsim::distance(s.pos, nodes_[d]->pos);
      if (dst == src || !(dist <= mcfg_.trace_radius)) continue;
      const netsim::PathDecision pd = path_.decide(netsim::PathQuery{
          .src = src, .dst = dst, .distance = dist, .key = netsim::LinkDraw{mcfg_.seed, src, dst, seq}, .meta = meta, .src_up = false});
      trace_rx(now, src, dst, id, meta, bytes->size(), pd.fate, now);
    }
    return id;
  }
  Header h;
  h.sender = static_cast<std::uint32_t>(src);
  h.message_id = id;
  h.seq = seq;
  h.t_sent_ns = now.ns();
  h.x = s.pos.x;
  h.y = s.pos.y;
  h.label = meta;
  for (std::size_t d = 0; d < nodes_.size(); ++d) {
    if (static_cast<NodeId>(d) == src) continue;
    h.wall_sent_ns = RealtimeClock::wall_ns();
    const std::string dgram = encode(h, *bytes);
    boost::system::error_code ec;
    s.socket.send_to(asio::buffer(dgram), nodes_[d]->endpoint, 0, ec);
    if (ec) ++stats_.send_errors;
    else ++stats_.datagrams_sent;
  }
  return id;
}

void UdpTransport::on_datagram(NodeId dst, std::size_t n, std::uint16_t from_port) {
  ++stats_.datagrams_read;
  const std::int64_t wall_read = RealtimeClock::wall_ns();
  const NodeId owner = owner_of(from_port);
  if (owner >= 0) ++stats_.team_datagrams_read;
  if (!events_) return;
  const Node& rn = *nodes_[static_cast<std::size_t>(dst)];
  DecodeFailure why = DecodeFailure::none;
  std::optional<Header> h;
  if (n > cfg_.max_datagram_bytes) why = DecodeFailure::size;  // it filled the buffer: oversized (and truncated by the read)
  else h = decode(rn.buf.data(), n, why);
  if (h && (owner < 0 || h->sender != static_cast<std::uint32_t>(owner))) why = DecodeFailure::sender_address;
  std::shared_ptr<std::string> payload;
  if (why == DecodeFailure::none) {
    payload = std::make_shared<std::string>(reinterpret_cast<const char*>(rn.buf.data()) + kHeaderBytes, h->payload_bytes);
    wire::Envelope env;
    if (!env.ParseFromString(*payload)) why = DecodeFailure::envelope;
    else if (env.schema_version() != agents::kSchemaVersion) why = DecodeFailure::schema_version;
    else if (env.sender() != h->sender || static_cast<std::uint32_t>(env.kind()) != h->label.kind ||
             env.cycle() != h->label.cycle || env.iteration() != h->label.iteration)
      why = DecodeFailure::inconsistent;
  }
  // The event: at the virtual send time plus the real send-to-read latency (x the time
  // scale), and never before the loop's current time. Not at the wall clock's virtual time:
  // when the event loop lags behind the wall clock (a stall, a long solve), the sender's
  // event ran late too, and stamping the read with the wall clock would add the loop's lag
  // to every message as if it were network latency.
  // The datagram has been read: its event is never later than the wall clock's virtual
  // time, whatever its header claims.
  Time t = sim_.now();
  const Time latest = std::max(t, clock_.now());
  if (why == DecodeFailure::none && Time::from_ns(h->t_sent_ns) > latest) why = DecodeFailure::future_cycle;  // sent in the future
  if (why == DecodeFailure::none) {
    // The stamp is the sender's: saturate, and keep a latency out of the figures unless
    // it can be a steady-clock reading of this host (0 .. 10 s ago).
    const std::int64_t real_ns = saturating_sub(wall_read, h->wall_sent_ns);
    const bool plausible = real_ns >= 0 && real_ns <= kMaxPlausibleLatencyNs;
    if (plausible) stats_.latency_ns.push_back(real_ns);
    else ++stats_.implausible_stamps;
    const double real_s = plausible ? static_cast<double>(real_ns) * 1e-9 : 0.0;
    const double since_sent_s = (latest - Time::from_ns(h->t_sent_ns)).seconds();
    t = std::max(t, Time::from_ns(h->t_sent_ns) + Duration::from_seconds(std::min(real_s * clock_.scale(), since_sent_s)));
    sim_.schedule_at(t, [this, dst, hd = *h, t, payload] { decide(dst, hd, t, payload); });
    return;
  }
  ++stats_.refused[static_cast<std::size_t>(why)];
  const std::uint64_t id = h ? h->message_id : 0;
  const netsim::MessageMeta label = h ? h->label : netsim::MessageMeta{};
  sim_.schedule_at(t, [this, dst, owner, id, label, n, why] { refuse(dst, owner, id, label, n, why); });
}

void UdpTransport::refuse(NodeId dst, NodeId src, std::uint64_t id, netsim::MessageMeta label, std::size_t bytes, DecodeFailure) {
  trace_rx(sim_.now(), src, dst, id, label, bytes, Fate::decode_error, sim_.now());
}

void UdpTransport::decide(NodeId dst, const Header& h, Time t_read, std::shared_ptr<const std::string> payload) {
  const auto src = static_cast<NodeId>(h.sender);
  const Node& d = *nodes_[static_cast<std::size_t>(dst)];
  const Time t_sent = Time::from_ns(h.t_sent_ns);
  const std::size_t size = payload->size();
  const netsim::Point from{h.x, h.y};
  const double dist = netsim::distance(from, d.pos);
  // The receiver's cycle: a message far ahead of it is hostile (or from a broken clock).
  const std::uint64_t cycle_now = static_cast<std::uint64_t>(t_read.ns() / cfg_.dt.ns());
  if (h.label.cycle > cycle_now + cfg_.max_cycles_ahead) {
    ++stats_.refused[static_cast<std::size_t>(DecodeFailure::future_cycle)];
    trace_rx(t_read, src, dst, h.message_id, h.label, size, Fate::decode_error, t_sent);
    return;
  }
  if (!(dist <= mcfg_.trace_radius)) return;  // not a receiver, as in the Medium
  // The Medium's chain (netsim/path.hpp): range, node down, loss, latency. Links, partitions
  // and the transmit queue are not emulated live (docs/LIVE.md).
  const netsim::PathDecision pd = path_.decide(netsim::PathQuery{
      .src = src, .dst = dst, .distance = dist, .key = netsim::LinkDraw{mcfg_.seed, src, dst, h.seq}, .meta = h.label, .dst_up = d.up});
  if (pd.fate != Fate::delivered) {
    trace_rx(t_read, src, dst, h.message_id, h.label, size, pd.fate, t_sent);
    return;
  }
  auto deliver = [this, src, dst, id = h.message_id, label = h.label, payload, t_sent] {
    Node& rn = *nodes_[static_cast<std::size_t>(dst)];
    if (!rn.up) {
      trace_rx(sim_.now(), src, dst, id, label, payload->size(), Fate::node_down, t_sent);
      return;
    }
    trace_rx(sim_.now(), src, dst, id, label, payload->size(), Fate::delivered, t_sent);
    rn.rx->on_receive(netsim::Delivery{src, dst, id, label, *payload, t_sent});
  };
  if (pd.latency.ns() <= 0) deliver();
  else sim_.schedule_at(t_read + pd.latency, std::move(deliver));
}

void UdpTransport::trace_rx(Time t, NodeId src, NodeId dst, std::uint64_t id, netsim::MessageMeta meta, std::size_t bytes, Fate f,
                            Time t_sent) {
  ++mstats_.fate[static_cast<std::size_t>(f)];
  ++mstats_.offered;
  trace::MsgRx rx{.src = src, .dst = dst, .id = static_cast<std::int64_t>(id), .label = meta,
                  .size_bytes = static_cast<std::int64_t>(bytes), .t_sent = t_sent, .fate = netsim::to_string(f), .delay_s = {}};
  if (f == Fate::delivered) {
    rx.delay_s = (t - t_sent).seconds();
    mstats_.bytes_delivered += bytes;
  }
  trace_.record(trace::to_record(rx, t));
}

void UdpTransport::do_report(NodeId src, NodeId dst, std::uint64_t id, netsim::MessageMeta meta, std::size_t bytes, Fate f,
                             Time t_sent) {
  // A receiver-side verdict (the robot's own decode check) on a message counted as delivered.
  if (f != Fate::delivered && mstats_.fate[0] > 0) {
    --mstats_.fate[0];
    --mstats_.offered;
    mstats_.bytes_delivered -= bytes;
  }
  trace_rx(sim_.now(), src, dst, id, meta, bytes, f, t_sent);
}

}  // namespace dmpc::live

#pragma once
// Transport: what a robot needs from the network, whichever runtime carries its messages.
// The simulated Medium (medium.hpp) is one implementation, over virtual time; the live
// runtime's UDP transport (live/, dmpc::live) is the other, over real sockets. A robot
// holds a Transport& and never learns which one it has.
//
// The calls are NVI (public non-virtual, private virtual), as the netsim models: an
// implementation may keep its own non-virtual methods of the same names for callers that
// know the concrete type (the Medium's hot path does not go through the vtable).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "dmpc/core/time.hpp"
#include "dmpc/netsim/types.hpp"

namespace dmpc::netsim {

using Bytes = std::shared_ptr<const std::string>;

// One message handed to one receiver. `bytes` is valid only during on_receive.
struct Delivery {
  NodeId src, dst;
  std::uint64_t message_id;
  MessageMeta meta;
  const std::string& bytes;
  Time t_sent;
};

class Receiver {
 public:
  virtual ~Receiver() = default;
  virtual void on_receive(const Delivery& d) = 0;
};

class Transport {
 public:
  virtual ~Transport() = default;
  // Adds a node at `p` whose deliveries go to `rx`; ids are 0, 1, ... in call order.
  NodeId add_node(Point p, Receiver& rx) { return do_add_node(p, rx); }
  // How many nodes there are.
  std::size_t nodes() const { return do_nodes(); }
  // The node's position, which the range stage uses from now on.
  void set_position(NodeId n, Point p) { do_set_position(n, p); }
  // Offers `bytes` to every node that can hear `src`; returns the message id.
  std::uint64_t broadcast(NodeId src, Bytes bytes, MessageMeta meta) { return do_broadcast(src, std::move(bytes), meta); }
  // A node that is down neither sends nor receives (a crashed robot).
  void set_node_up(NodeId n, bool up) { do_set_node_up(n, up); }
  // Records a receiver-side verdict (decode_error) on a message sent at t_sent (the
  // Delivery's), so that it is counted and traced with its broadcast.
  void report(NodeId src, NodeId dst, std::uint64_t message_id, MessageMeta meta, std::size_t bytes, Fate f, Time t_sent) {
    do_report(src, dst, message_id, meta, bytes, f, t_sent);
  }

 private:
  virtual NodeId do_add_node(Point p, Receiver& rx) = 0;
  virtual std::size_t do_nodes() const = 0;
  virtual void do_set_position(NodeId n, Point p) = 0;
  virtual std::uint64_t do_broadcast(NodeId src, Bytes bytes, MessageMeta meta) = 0;
  virtual void do_set_node_up(NodeId n, bool up) = 0;
  virtual void do_report(NodeId src, NodeId dst, std::uint64_t message_id, MessageMeta meta, std::size_t bytes, Fate f,
                         Time t_sent) = 0;
};

}  // namespace dmpc::netsim

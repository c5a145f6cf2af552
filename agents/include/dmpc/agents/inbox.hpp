#pragma once
// Inbox: what a Robot keeps of the messages it has absorbed, per MPC cycle (robot.hpp has
// the policy: which cycles are kept, which messages are stale or beyond the window).
//
// Flat storage: per cycle, the beacons, updates and consensus values are vectors sorted by
// (sender, iteration), one element per key (a message repeated for the same key replaces
// the earlier one, as a map's assignment would). Emptied cycles are recycled with their
// capacity, so a robot in steady state does not allocate per message. This replaced
// std::map/std::set nodes allocated per message and freed per cycle, which at 1000 robots
// were the most memory-bound part of the run (docs/PERFORMANCE.md, "Swarm scale").
//
// have_all_* is O(1): once the neighbour set Xi of a cycle is known (set_neighbours), each
// cycle counts, per iteration, the neighbours in Xi whose update (or z) it holds. A cycle
// counted against an earlier Xi is recounted on its first query.
#include <cstdint>
#include <vector>

#include "dmpc/agents/admm.hpp"
#include "dmpc/agents/controller.hpp"

namespace dmpc::agents {

// A received message, decoded and checked (Robot::on_receive): what the inbox keeps of it.
struct InboxMessage {
  enum class Kind : std::uint8_t { beacon, update, consensus };
  Kind kind = Kind::beacon;
  bool about_me = false;  // update: it has an entry about the receiving robot
  int sender = -1;
  std::uint32_t cycle = 0, iteration = 0;
  Vec2 a = Vec2::Zero();  // beacon: x_j(t0); update: theta of the entry about the receiver; consensus: z_j
  Vec2 b = Vec2::Zero();  // beacon: theta_jj; update: y of that entry
};

class Inbox {
 public:
  // Keeps `m` in its cycle (the caller has refused stale ones).
  void absorb(const InboxMessage& m);
  // Forgets every cycle before `c` (their storage is kept for reuse).
  void drop_before(std::uint32_t c);
  void clear() { drop_before(UINT32_MAX); }
  // Xi of the current cycle, ascending by id (have_all_* count against it from now on).
  void set_neighbours(const std::vector<int>& xi);

  // The beacons of cycle c, ascending by sender (the last received per sender).
  const std::vector<NeighbourInfo>& beacons(std::uint32_t c) { return box(c).beacons; }
  // Whether every robot of Xi has sent its update (its z) of iteration k of cycle c.
  bool have_all_updates(std::uint32_t c, std::uint32_t k) { return counted(c).n_update_at(k) == xi_.size(); }
  bool have_all_z(std::uint32_t c, std::uint32_t k) { return counted(c).n_z_at(k) == xi_.size(); }
  // z_j of iteration k of cycle c, or nullptr.
  const Vec2* z(std::uint32_t c, int j, std::uint32_t k);
  // Per sender (ascending), its latest update of cycle c with iteration <= k, if that update
  // has an entry about the receiver: appended to `out`.
  void contributions(std::uint32_t c, std::uint32_t k, std::vector<Contribution>& out);
  // Entries kept (beacons, updates, consensus values), for Robot::inbox_size.
  std::size_t size() const;

 private:
  struct Update {
    int sender;
    std::uint32_t iteration;
    bool about_me;
    Vec2 theta, y;
  };
  struct Z {
    int sender;
    std::uint32_t iteration;
    Vec2 z;
  };
  struct Box {
    std::uint32_t cycle = 0;
    std::uint64_t counted_for = 0;  // the Xi generation the counts below are for (0: none)
    std::vector<NeighbourInfo> beacons;  // ascending by id
    std::vector<Update> updates;         // ascending by (sender, iteration)
    std::vector<Z> zs;                   // ascending by (sender, iteration)
    std::vector<std::uint32_t> n_update, n_z;  // per iteration: senders in Xi held
    std::size_t n_update_at(std::uint32_t k) const { return k < n_update.size() ? n_update[k] : 0; }
    std::size_t n_z_at(std::uint32_t k) const { return k < n_z.size() ? n_z[k] : 0; }
    void reset(std::uint32_t c);
  };
  Box& box(std::uint32_t c);
  Box& counted(std::uint32_t c);
  bool in_xi(int j) const;
  static void count(std::vector<std::uint32_t>& n, std::uint32_t k);

  std::vector<Box> boxes_;  // the kept cycles, few (unordered: looked up by cycle)
  std::vector<Box> spare_;  // emptied, with their capacity
  std::vector<int> xi_;
  std::uint64_t xi_generation_ = 0;
};

}  // namespace dmpc::agents

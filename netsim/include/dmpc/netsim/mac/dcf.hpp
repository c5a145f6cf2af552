#pragma once
// DcfMac: one node's 802.11 channel access for group-addressed (broadcast) frames, the DCF
// of IEEE 802.11-2016 clause 10.3 (10.3.2.3 IFS, 10.3.4.2 basic access, 10.3.4.3 backoff)
// as ns-3 3.37 implements it (ChannelAccessManager + Txop of a non-QoS AdhocWifiMac; read
// in ns-3 3.40 and confirmed by runs of ns-3 3.37, docs/CHANNEL.md). A broadcast frame has no
// ACK and is never retried, so the contention window never doubles: every backoff is
// uniform in [0, cw], cw = CWmin.
//
// The medium, as this node senses it, comes in through three notifications whose ends are
// known when they start (ns-3's NotifyRxStart/CcaBusyStart/TxStart with their durations):
//   busy(now, until)      CCA busy (energy, a locked frame, a recognised frame) until `until`;
//   rx_end(now, ok)       a locked reception ended; !ok (payload error) arms EIFS;
//   tx(now, end)          this node transmits until `end`.
// From them, as ns-3's GetAccessGrantStart:
//   grant = max(busy_end + SIFS, rx_end + SIFS (+ EIFS - DIFS after a payload error),
//               tx_end + SIFS) + aifsn * slot                       (aifsn 2: DIFS)
// and the backoff counts whole idle slots from max(backoff_start, grant) (ns-3's
// UpdateBackoff, for a non-QoS Txop: a slot counts at its end). A busy period freezes the
// count; it resumes an AIFS (or EIFS) after the medium is idle again.
//
// The access rule for a frame queued when the queue is empty and no backoff is pending:
//   ns3 (default)   medium idle: no backoff, the frame goes out AIFS after it was queued
//                   (or after the medium is idle again, if it turns busy meanwhile: still no
//                   backoff); medium busy: a backoff is drawn. This is 10.3.4.2's "transmit
//                   if the medium is idle for DIFS" as ns-3 has it; stations that queue at
//                   the same instant (robots at the start of a cycle) therefore collide.
//   always_backoff  every such frame draws a backoff, and goes out AIFS plus that many
//                   idle slots later: a de-synchronising variant (and what the one-shot
//                   burst validation assumes).
// After every transmission a new backoff is drawn (post-backoff, 10.3.4.3 and ns-3's
// NotifyChannelReleased), which counts down even while the queue is empty. At t = 0 every
// node draws one too (ns-3's Txop::DoInitialize).
//
// Backoff draws are keyed by the frame they belong to, never by how many came before:
// the initial draw is (seed, "mac.backoff", node) draw 0; a draw at enqueue (busy medium,
// always_backoff) is (seed, "mac.backoff.access", node) at the frame's key; a post-backoff
// is (seed, "mac.backoff.post", node) at the key of the frame just sent. The key is the
// sender's message counter (RadioChannel), so that a replay that gives a message its
// recorded key gives it its recorded backoffs too (docs/REPLAY.md).
//
// A frame's lifetime in the queue is max_delay (ns-3's WifiMacQueue MaxDelay, 500 ms; 0:
// none). As in ns-3, expiry is looked at only when the queue is used: when access is
// granted, every frame queued max_delay ago or more is discarded first
// (FrameExchangeManager::StartTransmission's WipeAllExpiredMpdus), and if that empties the
// queue nothing is sent and a new backoff is drawn (NotifyChannelReleased), keyed
// (seed, "mac.backoff.release", node) at the last discarded frame's key; a full queue
// discards its expired frames before it refuses a new one (WifiMacQueue::Insert). The
// caller gets each discarded frame (on_expired) to give its receivers their fate.
//
// Invariants: notifications come in non-decreasing time; the queue never holds more than
// queue_limit frames (0: unlimited); next_access() is the only time a frame can leave.
#include <cstdint>
#include <deque>
#include <optional>

#include "dmpc/core/rng.hpp"
#include "dmpc/core/time.hpp"

namespace dmpc::netsim::mac {

enum class AccessRule : std::uint8_t { ns3, always_backoff };
// How a frozen backoff counts the busy period that froze it:
//   dcf   not at all: the count resumes where it stopped, an AIFS after the medium is idle
//         again (ns-3's non-QoS Txop, 10.3.4.3);
//   edca  as one slot: a counter that was running when the medium turned busy is
//         decremented once at the AIFS boundary (10.22.2.4, ns-3's QoS Txop: "decrement
//         once at the slot boundary at the end of AIFS"); a backoff drawn at the end of
//         the station's own transmission is not. This is the slot of Bianchi's chain, in
//         which every station's counter moves once per slot, idle or busy.
enum class SlotCounting : std::uint8_t { dcf, edca };

struct DcfConfig {
  Duration slot = Duration::nanoseconds(9'000);
  Duration sifs = Duration::nanoseconds(16'000);
  std::uint32_t aifsn = 2;                              // 2: DIFS = SIFS + 2 slots (DCF)
  std::uint32_t cw = 15;                                // CWmin; 2^k - 1
  Duration eifs_minus_difs = Duration::nanoseconds(60'000);  // SIFS + ACK at the lowest rate (11a: 16 + 44 us)
  bool eifs = true;                                     // false: every station waits AIFS after any busy period
  AccessRule rule = AccessRule::ns3;
  SlotCounting counting = SlotCounting::dcf;
  std::uint32_t queue_limit = 500;                      // ns-3's WifiMacQueue MaxSize 500p; 0: unlimited
  Duration max_delay = Duration::nanoseconds(500'000'000);  // ns-3's WifiMacQueue MaxDelay; 0: no lifetime
};

template <class Frame>
class DcfMac {
 public:
  DcfMac(const DcfConfig& cfg, std::uint64_t seed, std::uint64_t node)
      : cfg_(cfg),
        access_(seed, stream_key("mac.backoff.access", node)),
        post_(seed, stream_key("mac.backoff.post", node)),
        release_(seed, stream_key("mac.backoff.release", node)) {
    generate_backoff(Time{}, RngStream(seed, stream_key("mac.backoff", node)).at(0));
  }

  // Queues a frame at `now` (`key`: its draws' key); false (and the frame is dropped) if
  // the queue is full once its expired frames are gone (each handed to on_expired(Frame&&)).
  template <class OnExpired>
  bool enqueue(Frame& f, Time now, std::uint64_t key, OnExpired&& on_expired) {  // moves from f only when it is queued
    if (cfg_.queue_limit > 0 && queue_.size() >= cfg_.queue_limit) {
      wipe_expired(now, on_expired);
      if (queue_.size() >= cfg_.queue_limit) return false;
    }
    update_backoff(now);
    if (queue_.empty() && slots_ == 0) {
      // ns-3 NeedBackoffUponAccess: a frame that finds the queue empty and no backoff.
      if (cfg_.rule == AccessRule::always_backoff) {
        generate_backoff(now, access_.at(key));
        backoff_start_ = now + aifs();
      } else if (busy(now)) {
        generate_backoff(now, access_.at(key));
      } else {
        backoff_start_ = now + aifs();  // immediate access once the medium stays idle for AIFS
      }
    }
    if (queue_.empty()) head_slots_ = slots_;  // what this frame will wait out, as things stand
    queue_.push_back(Queued{std::move(f), now + cfg_.max_delay, key});
    return true;
  }
  // The same, for a MAC whose frames never expire (max_delay 0) or whose expired frames
  // need no fate (tests).
  bool enqueue(Frame& f, Time now, std::uint64_t key) {
    return enqueue(f, now, key, [](Frame&&) {});
  }

  // The medium notifications (see the class comment).
  void busy(Time now, Time until) {
    update_backoff(now);
    note_busy_start(now);
    if (until > busy_end_) busy_end_ = until;
  }
  void rx_start(Time now, Time until) {
    update_backoff(now);
    note_busy_start(now);
    if (until > rx_end_) rx_end_ = until;
  }
  void rx_end(Time now, bool ok) {
    update_backoff(now);
    rx_end_ = now;
    rx_ok_ = ok;
  }
  void tx(Time now, Time end) {
    update_backoff(now);
    note_busy_start(now);
    tx_end_ = end;
    // A reception under way is aborted by the transmission (ns-3 NotifyTxStartNow).
    if (rx_end_ > now) {
      rx_end_ = now;
      rx_ok_ = true;
    }
  }
  // The transmission that tx() announced (of the frame with key `key`) has ended: post-backoff.
  void tx_done(Time now, std::uint64_t key) {
    generate_backoff(now, post_.at(key));
    head_slots_ = slots_;  // the next frame in the queue, if any, waits out this draw
  }

  // When the head of the queue may go out if nothing changes: nullopt with an empty queue.
  std::optional<Time> next_access() const {
    if (queue_.empty()) return std::nullopt;
    return backoff_end();
  }
  // At `now` == a time next_access() gave (or later): the frame to transmit, if the backoff
  // has really run out (a busy period since may have pushed it back: ask next_access again).
  // The frames that expired by then are discarded first (each to on_expired(Frame&&)); if
  // none is left, nothing goes and a new backoff runs (the class comment).
  template <class OnExpired>
  std::optional<Frame> take(Time now, OnExpired&& on_expired) {
    update_backoff(now);
    if (queue_.empty() || backoff_end() > now) return std::nullopt;
    if (const std::optional<std::uint64_t> last = wipe_expired(now, on_expired); last && queue_.empty()) {
      generate_backoff(now, release_.at(*last));
      head_slots_ = slots_;
      return std::nullopt;
    }
    Frame f = std::move(queue_.front().frame);
    queue_.pop_front();
    taken_slots_ = head_slots_;
    return f;
  }
  std::optional<Frame> take(Time now) {
    return take(now, [](Frame&&) {});
  }
  // The backoff slots the frame take() last returned waited out: the draw it counted down
  // (the rest of a post-backoff, when it found one running), 0 for an immediate access.
  std::uint32_t taken_backoff_slots() const { return taken_slots_; }

  bool busy(Time now) const { return busy_end_ > now || rx_end_ > now || tx_end_ > now; }
  std::size_t queued() const { return queue_.size(); }
  std::uint32_t backoff_slots() const { return slots_; }
  // The slots of the node's last backoff draw.
  std::uint32_t last_draw() const { return last_draw_; }

 private:
  Duration aifs() const { return cfg_.sifs + cfg_.slot * static_cast<std::int64_t>(cfg_.aifsn); }
  Time grant_start() const {
    Time g = busy_end_ + cfg_.sifs;
    Time rx = rx_end_ + cfg_.sifs;
    if (!rx_ok_ && cfg_.eifs) rx = rx + cfg_.eifs_minus_difs;
    if (rx > g) g = rx;
    const Time tx = tx_end_ + cfg_.sifs;
    if (tx > g) g = tx;
    return g + cfg_.slot * static_cast<std::int64_t>(cfg_.aifsn);
  }
  Time backoff_start_for() const {
    const Time g = grant_start();
    return backoff_start_ > g ? backoff_start_ : g;
  }
  // edca: the busy period that froze a running counter counts as one slot, taken at the
  // AIFS boundary. Only a counter that was running (counting idle slots) when the medium
  // turned busy earns it: not a backoff drawn during the busy period (a frame queued then,
  // or the post-backoff of a transmission that a longer frame outlasts).
  void note_busy_start(Time now) {
    if (cfg_.counting == SlotCounting::edca && slots_ > 0 && !busy(now) && backoff_start_for() <= now) running_at_busy_ = true;
  }
  std::uint32_t busy_slot() const {
    return cfg_.counting == SlotCounting::edca && slots_ > 0 && running_at_busy_ ? 1u : 0u;
  }
  Time backoff_end() const {
    return backoff_start_for() + cfg_.slot * static_cast<std::int64_t>(slots_ - busy_slot());
  }
  void update_backoff(Time now) {
    const Time bs = backoff_start_for();
    if (bs > now || slots_ == 0) return;
    const std::uint32_t extra = busy_slot();
    const auto idle = static_cast<std::uint64_t>((now - bs).ns() / cfg_.slot.ns());
    const std::uint64_t elapsed = idle + extra;
    const auto n = static_cast<std::uint32_t>(elapsed < slots_ ? elapsed : slots_);
    slots_ -= n;
    if (n > 0) running_at_busy_ = false;  // the busy slot, if any, is spent
    // The idle slots counted end here; the busy slot took no time of its own.
    backoff_start_ = bs + cfg_.slot * static_cast<std::int64_t>(n - (n >= extra ? extra : n));
  }
  // Discards the frames queued max_delay or more before `now`, oldest first (the queue is
  // in enqueue order, so they are its head); the key of the last one, if any.
  template <class OnExpired>
  std::optional<std::uint64_t> wipe_expired(Time now, OnExpired& on_expired) {
    std::optional<std::uint64_t> last;
    if (cfg_.max_delay.ns() <= 0) return last;
    while (!queue_.empty() && now >= queue_.front().expiry) {  // ns-3's container: expiryTime <= now
      last = queue_.front().key;
      Frame f = std::move(queue_.front().frame);
      queue_.pop_front();
      on_expired(std::move(f));
    }
    return last;
  }
  void generate_backoff(Time now, std::uint64_t raw) {
    last_draw_ = static_cast<std::uint32_t>(raw % (static_cast<std::uint64_t>(cfg_.cw) + 1));
    slots_ = last_draw_;
    backoff_start_ = now;
    running_at_busy_ = false;
  }

  DcfConfig cfg_;
  struct Queued {
    Frame frame;
    Time expiry;         // queued at + max_delay
    std::uint64_t key;   // its draws' key
  };
  RngStream access_, post_, release_;
  std::deque<Queued> queue_;
  std::uint32_t slots_ = 0, last_draw_ = 0, head_slots_ = 0, taken_slots_ = 0;
  Time backoff_start_{};
  Time busy_end_{}, rx_end_{}, tx_end_{};
  bool rx_ok_ = true;
  bool running_at_busy_ = false;  // edca: the counter ran when the medium last turned busy
};

}  // namespace dmpc::netsim::mac

#pragma once
// EventQueue: the pending-event set of a simulation.
//
// Order: events are ordered by the key (time, seq) and nothing else. `seq` is a counter
// that the queue assigns at insertion and never reuses, so
//   * the order is total (no two events share a key),
//   * events at equal times pop in insertion order (FIFO),
//   * the order never depends on addresses, hashing or the standard library.
//
// Structure: an implicit 4-ary min-heap of 32-byte entries. push and pop are O(log4 n)
// with n the number of entries in the heap; top is O(1).
//
// Cancellation is lazy: cancel(id) is O(1) expected (it records the seq in a set); the
// entry stays in the heap and is discarded when it reaches the top. A discarded entry's
// action is still told (run == false) so that it can release what it owns. The cancelled
// set is only consulted when it is non-empty, so runs that never cancel pay nothing.
#include <cstdint>
#include <unordered_set>
#include <utility>
#include <vector>

#include "dmpc/core/time.hpp"

namespace dmpc {

// What an event does: a plain function pointer and its context. `run` is false when the
// event was cancelled and is only being discarded.
struct Action {
  void (*fn)(void* ctx, bool run) = nullptr;
  void* ctx = nullptr;
};

// Identifies a scheduled event for cancellation. Default-constructed ids name no event.
struct EventId {
  std::uint64_t seq = 0;  // 0 is never assigned
  explicit operator bool() const { return seq != 0; }
  friend bool operator==(EventId, EventId) = default;
};

class EventQueue {
 public:
  struct Entry {
    std::int64_t t;
    std::uint64_t seq;
    Action action;
  };

  EventId push(Time t, Action a) {
    const std::uint64_t seq = next_seq_++;
    heap_.push_back(Entry{t.ns(), seq, a});
    sift_up(heap_.size() - 1);
    return EventId{seq};
  }

  // Marks an event as cancelled. Returns false if it was already cancelled. Cancelling an
  // event that already ran is the caller's error and is harmless (its seq is never seen).
  bool cancel(EventId id) {
    if (!id) return false;
    return cancelled_.insert(id.seq).second;
  }

  // Removes cancelled entries from the top; afterwards top() is a live event if any.
  bool empty() {
    skip_cancelled();
    return heap_.empty();
  }
  // Precondition: !empty().
  const Entry& top() const { return heap_.front(); }
  Time top_time() const { return Time::from_ns(heap_.front().t); }

  // Removes and returns the top entry. Precondition: !empty().
  Entry pop() {
    Entry e = heap_.front();
    remove_top();
    return e;
  }

  // Discards every entry (telling each action run == false).
  void clear() {
    for (auto& e : heap_) if (e.action.fn) e.action.fn(e.action.ctx, false);
    heap_.clear();
    cancelled_.clear();
  }

 private:
  static bool before(const Entry& a, const Entry& b) {
    return a.t < b.t || (a.t == b.t && a.seq < b.seq);
  }
  void skip_cancelled() {
    while (!cancelled_.empty() && !heap_.empty()) {
      auto it = cancelled_.find(heap_.front().seq);
      if (it == cancelled_.end()) return;
      cancelled_.erase(it);
      Entry e = heap_.front();
      remove_top();
      if (e.action.fn) e.action.fn(e.action.ctx, false);
    }
  }
  void remove_top() {
    Entry last = heap_.back();
    heap_.pop_back();
    if (heap_.empty()) return;
    // Sift `last` down from the root.
    std::size_t i = 0;
    const std::size_t n = heap_.size();
    for (;;) {
      const std::size_t c0 = 4 * i + 1;
      if (c0 >= n) break;
      std::size_t best = c0;
      const std::size_t cend = c0 + 4 < n ? c0 + 4 : n;
      for (std::size_t c = c0 + 1; c < cend; ++c)
        if (before(heap_[c], heap_[best])) best = c;
      if (!before(heap_[best], last)) break;
      heap_[i] = heap_[best];
      i = best;
    }
    heap_[i] = last;
  }
  void sift_up(std::size_t i) {
    Entry e = heap_[i];
    while (i > 0) {
      const std::size_t p = (i - 1) / 4;
      if (!before(e, heap_[p])) break;
      heap_[i] = heap_[p];
      i = p;
    }
    heap_[i] = e;
  }

  std::vector<Entry> heap_;
  std::unordered_set<std::uint64_t> cancelled_;  // membership only; never iterated
  std::uint64_t next_seq_ = 1;
};

}  // namespace dmpc

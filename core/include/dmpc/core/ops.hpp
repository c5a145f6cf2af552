#pragma once
// Asynchronous operations that a process can await alone or in combination.
//
// An Op is a single wait with an explicit state: pending, then exactly one of done,
// timed_out or cancelled. Ops compose: any_of(a, b, ...) resumes when the first completes
// (and returns its index), all_of(a, b, ...) when all have. Neither cancels the ops that
// are still pending, so one deadline TimerOp may bound a whole loop of receives.
//
// Protocol between an Op and the machinery that awaits it:
//   poll()      complete now if possible (no suspension, no event);
//   arm(w, i)   register with the source; on completion the Op calls w.notify(i);
//   disarm()    unregister; always called after resumption and by destructors.
// A Waiter lives in the awaiting coroutine's frame, so it outlives every arm/disarm pair.
// Wake-ups go through the event queue at now() (FIFO with other events), except a timer's,
// which already runs as its own event and resumes inline.
#include <array>
#include <concepts>
#include <type_traits>
#include <coroutine>
#include <cstddef>
#include <deque>
#include <optional>
#include <stdexcept>
#include <utility>
#include <vector>

#include "dmpc/core/simulation.hpp"

namespace dmpc {

enum class OpState { pending, done, timed_out, cancelled };
const char* to_string(OpState s);

struct Waiter {
  Simulation* sim = nullptr;
  std::coroutine_handle<> handle{};
  bool all = false;
  int first = -1;     // any_of: index of the first op that completed
  int remaining = 0;  // all_of: ops still pending
  bool woken = false;

  bool accepting() const { return all || first < 0; }
  void notify(int index, bool resume_inline) {
    if (woken) return;
    if (all) {
      if (--remaining > 0) return;
    } else {
      if (first >= 0) return;
      first = index;
    }
    woken = true;
    if (resume_inline) handle.resume();  // nothing may touch *this afterwards
    else sim->resume_at(sim->now(), handle);
  }
};

class Op {
 public:
  explicit Op(Simulation& sim) : sim_(&sim) {}
  Op(const Op&) = delete;
  Op& operator=(const Op&) = delete;
  virtual ~Op() = default;

  OpState state() const { return state_; }
  bool pending() const { return state_ == OpState::pending; }
  Simulation& simulation() const { return *sim_; }

  // Marks a pending op cancelled and detaches it from its source.
  void cancel() {
    disarm();
    if (state_ == OpState::pending) state_ = OpState::cancelled;
  }
  // Used by with_timeout: the deadline passed first.
  void expire() {
    disarm();
    if (state_ == OpState::pending) state_ = OpState::timed_out;
  }

  virtual bool poll() = 0;
  virtual void arm(Waiter& w, int index) {
    waiter_ = &w;
    index_ = index;
  }
  virtual void disarm() { waiter_ = nullptr; }

 protected:
  bool accepting() const { return waiter_ && waiter_->accepting(); }
  // Sets the final state, then wakes the waiter (which may resume and destroy *this).
  void complete(OpState s, bool resume_inline = false) {
    state_ = s;
    Waiter* w = waiter_;
    int i = index_;
    if (w) w->notify(i, resume_inline);
  }

  Simulation* sim_;
  OpState state_ = OpState::pending;
  Waiter* waiter_ = nullptr;
  int index_ = 0;
};

// Completes (state done) when virtual time reaches `at`. A deadline at exactly now() is
// reached only after the events already scheduled for now (it goes through the queue), so
// "wait until now" collects everything else that happens at this instant.
//
// The timer's event is scheduled on first arm and keeps its place in the queue when the op
// is disarmed and armed again (disarm only detaches the waiter), so one TimerOp can bound a
// whole loop of waits; it is cancelled when the op is destroyed.
class TimerOp final : public Op {
 public:
  TimerOp(Simulation& sim, Time at) : Op(sim), at_(at) {}
  ~TimerOp() override {
    if (ev_) sim_->cancel(ev_);
  }
  Time at() const { return at_; }
  bool poll() override {
    if (state_ == OpState::pending && at_ < sim_->now()) state_ = OpState::done;
    return state_ != OpState::pending;
  }
  void arm(Waiter& w, int index) override {
    Op::arm(w, index);
    if (!ev_ && state_ == OpState::pending) ev_ = sim_->schedule_at(at_ > sim_->now() ? at_ : sim_->now(), Action{&fire, this});
  }

 private:
  static void fire(void* p, bool run) {
    if (!run) return;
    auto* self = static_cast<TimerOp*>(p);
    self->ev_ = EventId{};
    self->complete(OpState::done, /*resume_inline=*/true);
  }
  Time at_;
  EventId ev_{};
};

inline TimerOp timeout(Simulation& sim, Duration d) { return TimerOp(sim, sim.now() + d); }

namespace detail {

template <std::size_t N>
struct AnyOfAwaiter {
  std::array<Op*, N> ops;
  Waiter waiter{};
  int ready_index = -1;

  bool await_ready() {
    for (std::size_t i = 0; i < N; ++i)
      if (ops[i]->poll()) {
        ready_index = static_cast<int>(i);
        return true;
      }
    return false;
  }
  void await_suspend(std::coroutine_handle<> h) {
    waiter.sim = &ops[0]->simulation();
    waiter.handle = h;
    for (std::size_t i = 0; i < N; ++i) ops[i]->arm(waiter, static_cast<int>(i));
  }
  std::size_t await_resume() {
    for (Op* op : ops) op->disarm();
    return static_cast<std::size_t>(ready_index >= 0 ? ready_index : waiter.first);
  }
};

template <std::size_t N>
struct AllOfAwaiter {
  std::array<Op*, N> ops;
  Waiter waiter{};

  bool await_ready() {
    bool all = true;
    for (Op* op : ops) all = op->poll() && all;  // poll every op, not just until the first miss
    return all;
  }
  void await_suspend(std::coroutine_handle<> h) {
    waiter.sim = &ops[0]->simulation();
    waiter.handle = h;
    waiter.all = true;
    for (Op* op : ops) waiter.remaining += op->pending() ? 1 : 0;
    for (std::size_t i = 0; i < N; ++i)
      if (ops[i]->pending()) ops[i]->arm(waiter, static_cast<int>(i));
  }
  void await_resume() {
    for (Op* op : ops) op->disarm();
  }
};

}  // namespace detail

// Resumes when the first of `ops` completes; returns its index (lowest index if several
// are ready without waiting).
template <class... Ops>
auto any_of(Ops&... ops) {
  static_assert(sizeof...(Ops) > 0);
  return detail::AnyOfAwaiter<sizeof...(Ops)>{{static_cast<Op*>(&ops)...}};
}
// Resumes when every op has completed.
template <class... Ops>
auto all_of(Ops&... ops) {
  static_assert(sizeof...(Ops) > 0);
  return detail::AllOfAwaiter<sizeof...(Ops)>{{static_cast<Op*>(&ops)...}};
}

// Awaits `op` for at most `d`; returns the op's final state (done or timed_out). On
// timeout the op is marked timed_out and detached from its source. Ops are pinned while
// armed, so `op` is an lvalue that outlives the co_await.
template <class O>
  requires std::derived_from<O, Op>
auto with_timeout(O& op, Duration d) {
  struct Awaiter {
    O& op;
    TimerOp timer;
    detail::AnyOfAwaiter<2> inner{{&op, &timer}};
    bool await_ready() { return inner.await_ready(); }
    void await_suspend(std::coroutine_handle<> h) { inner.await_suspend(h); }
    OpState await_resume() {
      if (inner.await_resume() == 1 && op.pending()) op.expire();
      return op.state();
    }
  };
  Simulation& sim = op.simulation();
  return Awaiter{op, TimerOp(sim, sim.now() + d)};
}

// Awaiting a single op directly: `co_await op` suspends until it completes.
template <class O>
  requires std::derived_from<std::remove_cvref_t<O>, Op>
auto operator co_await(O& op) {
  return detail::AnyOfAwaiter<1>{{&op}};
}

}  // namespace dmpc

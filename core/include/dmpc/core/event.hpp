#pragma once
// Event<T>: a one-shot signal carrying a value. Any number of processes may wait on it;
// trigger() completes all their waits (each wake goes through the queue at now(), in the
// order the waits were armed). Waiting on an already triggered event completes at once.
#include <algorithm>
#include <optional>
#include <stdexcept>
#include <vector>

#include "dmpc/core/ops.hpp"

namespace dmpc {

struct Unit {
  friend bool operator==(Unit, Unit) = default;
};

template <class T = Unit>
class Event {
 public:
  class Wait final : public Op {
   public:
    explicit Wait(Event& ev) : Op(*ev.sim_), ev_(&ev) {}
    ~Wait() override { disarm(); }
    bool poll() override {
      if (state_ == OpState::pending && ev_ && ev_->value_) {
        value_ = *ev_->value_;
        state_ = OpState::done;
      }
      return state_ != OpState::pending;
    }
    void arm(Waiter& w, int index) override {
      Op::arm(w, index);
      if (ev_ && !armed_) {
        ev_->waits_.push_back(this);
        armed_ = true;
      }
    }
    void disarm() override {
      if (ev_ && armed_) std::erase(ev_->waits_, this);
      armed_ = false;
      Op::disarm();
    }
    // Precondition: state() == OpState::done.
    const T& value() const { return *value_; }

   private:
    friend class Event;
    Event* ev_;
    bool armed_ = false;
    std::optional<T> value_;
  };

  explicit Event(Simulation& sim) : sim_(&sim) {}
  Event(const Event&) = delete;
  Event& operator=(const Event&) = delete;
  ~Event() {
    for (Wait* w : waits_) {
      w->ev_ = nullptr;
      w->armed_ = false;
    }
  }

  bool triggered() const { return value_.has_value(); }
  const T& value() const { return *value_; }

  // Triggers the event once; a second trigger is a logic error and throws.
  void trigger(T v = T{}) {
    if (value_) throw std::logic_error("Event::trigger: already triggered");
    value_.emplace(std::move(v));
    std::vector<Wait*> waits;
    waits.swap(waits_);
    for (Wait* w : waits) {
      w->armed_ = false;
      w->value_ = *value_;
      w->complete(OpState::done);
    }
  }

  Wait wait() { return Wait(*this); }

  // `co_await ev` waits and returns the value.
  auto operator co_await() {
    struct Awaiter {
      Wait w;
      detail::AnyOfAwaiter<1> inner{{&w}};
      bool await_ready() { return inner.await_ready(); }
      void await_suspend(std::coroutine_handle<> h) { inner.await_suspend(h); }
      T await_resume() {
        inner.await_resume();
        return w.value();
      }
    };
    return Awaiter{Wait(*this)};
  }

 private:
  Simulation* sim_;
  std::optional<T> value_;
  std::vector<Wait*> waits_;  // in arm order
};

}  // namespace dmpc

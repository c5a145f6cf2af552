#pragma once
// Mailbox<T>: a FIFO inbox. send() never blocks; receive() takes the oldest message.
//
// Invariants: messages are received in send order; a message sent while receivers wait is
// handed to the earliest-armed receiver that still accepts it (a receiver whose any_of has
// already been won by another op does not take it), otherwise it is queued. So no message
// is lost or duplicated by timeouts. This is the inbox every robot uses.
#include <algorithm>
#include <deque>
#include <optional>

#include "dmpc/core/ops.hpp"

namespace dmpc {

// Result of a receive with a timeout: the message, or status timed_out.
template <class T>
struct Received {
  OpState status = OpState::pending;
  std::optional<T> value;
  explicit operator bool() const { return value.has_value(); }
  T& operator*() { return *value; }
  T* operator->() { return &*value; }
};

template <class T>
class Mailbox {
 public:
  class Receive final : public Op {
   public:
    explicit Receive(Mailbox& mb) : Op(*mb.sim_), mb_(&mb) {}
    ~Receive() override { disarm(); }
    bool poll() override {
      if (state_ == OpState::pending && mb_ && !mb_->items_.empty()) {
        value_.emplace(std::move(mb_->items_.front()));
        mb_->items_.pop_front();
        state_ = OpState::done;
      }
      return state_ != OpState::pending;
    }
    void arm(Waiter& w, int index) override {
      Op::arm(w, index);
      if (mb_ && !armed_) {
        mb_->receivers_.push_back(this);
        armed_ = true;
      }
    }
    void disarm() override {
      if (mb_ && armed_) std::erase(mb_->receivers_, this);
      armed_ = false;
      Op::disarm();
    }
    std::optional<T>& value() { return value_; }

   private:
    friend class Mailbox;
    Mailbox* mb_;
    bool armed_ = false;
    std::optional<T> value_;
  };

  explicit Mailbox(Simulation& sim) : sim_(&sim) {}
  Mailbox(const Mailbox&) = delete;
  Mailbox& operator=(const Mailbox&) = delete;
  ~Mailbox() {
    for (Receive* r : receivers_) {
      r->mb_ = nullptr;
      r->armed_ = false;
    }
  }

  void send(T v) {
    for (auto it = receivers_.begin(); it != receivers_.end(); ++it) {
      Receive* r = *it;
      if (!r->accepting()) continue;
      receivers_.erase(it);
      r->armed_ = false;
      r->value_.emplace(std::move(v));
      r->complete(OpState::done);
      return;
    }
    items_.push_back(std::move(v));
  }

  // Takes the oldest queued message without waiting, if there is one.
  std::optional<T> try_receive() {
    if (items_.empty()) return std::nullopt;
    std::optional<T> v(std::move(items_.front()));
    items_.pop_front();
    return v;
  }

  std::size_t size() const { return items_.size(); }
  bool empty() const { return items_.empty(); }
  void clear() { items_.clear(); }

  Receive receive() { return Receive(*this); }

  // Waits at most until `deadline`; returns the message or status timed_out.
  auto receive_until(Time deadline) {
    struct Awaiter {
      Receive r;
      TimerOp timer;
      detail::AnyOfAwaiter<2> inner{{&r, &timer}};
      bool await_ready() { return inner.await_ready(); }
      void await_suspend(std::coroutine_handle<> h) { inner.await_suspend(h); }
      Received<T> await_resume() {
        if (inner.await_resume() == 1 && r.pending()) r.expire();
        return Received<T>{r.state(), std::move(r.value())};
      }
    };
    return Awaiter{Receive(*this), TimerOp(*sim_, deadline)};
  }
  auto receive(Duration timeout) { return receive_until(sim_->now() + timeout); }

 private:
  Simulation* sim_;
  std::deque<T> items_;
  std::vector<Receive*> receivers_;  // armed receivers in arm order
};

}  // namespace dmpc

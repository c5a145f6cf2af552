#include "dmpc/core/worker_pool.hpp"

namespace dmpc {

WorkerPool::WorkerPool(unsigned threads) {
  try {
    for (unsigned k = 1; k < threads; ++k) workers_.emplace_back([this] { worker_loop(); });
  } catch (...) {  // a thread could not be started: stop and join those that were
    {
      std::lock_guard lk(m_);
      stop_ = true;
    }
    work_cv_.notify_all();
    for (auto& w : workers_) w.join();
    throw;
  }
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard lk(m_);
    stop_ = true;
  }
  work_cv_.notify_all();
  for (auto& w : workers_) w.join();
}

void WorkerPool::drain(std::unique_lock<std::mutex>& lk, bool from_back) {
  while (next_ < end_) {
    const std::size_t i = from_back ? --end_ : next_++;
    const Body body = body_;
    void* const ctx = ctx_;
    lk.unlock();
    body(ctx, i);
    lk.lock();
    if (++done_ == n_) done_cv_.notify_one();
  }
}

void WorkerPool::run(std::size_t n, Body body, void* ctx) {
  if (workers_.empty() || n < 2) {
    for (std::size_t i = 0; i < n; ++i) body(ctx, i);
    return;
  }
  std::unique_lock lk(m_);
  body_ = body;
  ctx_ = ctx;
  n_ = end_ = n;
  next_ = done_ = 0;
  ++generation_;
  work_cv_.notify_all();
  drain(lk, false);
  done_cv_.wait(lk, [this] { return done_ == n_; });
  n_ = end_ = next_ = done_ = 0;  // a worker that wakes now finds nothing to claim
}

void WorkerPool::worker_loop() {
  std::uint64_t seen = 0;
  std::unique_lock lk(m_);
  for (;;) {
    work_cv_.wait(lk, [&] { return stop_ || generation_ != seen; });
    if (stop_) return;
    seen = generation_;
    drain(lk, true);
  }
}

}  // namespace dmpc

#include "dmpc/core/worker_pool.hpp"

namespace dmpc {

WorkerPool::WorkerPool(unsigned threads) {
  for (unsigned k = 1; k < threads; ++k) workers_.emplace_back([this] { worker_loop(); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard lk(m_);
    stop_ = true;
  }
  work_cv_.notify_all();
  for (auto& w : workers_) w.join();
}

void WorkerPool::drain() {
  for (std::size_t i; (i = next_.fetch_add(1, std::memory_order_relaxed)) < n_;) body_(ctx_, i);
}

void WorkerPool::run(std::size_t n, Body body, void* ctx) {
  if (workers_.empty() || n < 2) {
    for (std::size_t i = 0; i < n; ++i) body(ctx, i);
    return;
  }
  {
    std::lock_guard lk(m_);
    body_ = body;
    ctx_ = ctx;
    n_ = n;
    next_.store(0, std::memory_order_relaxed);
    busy_ = workers_.size();
    ++generation_;
  }
  work_cv_.notify_all();
  drain();
  std::unique_lock lk(m_);
  done_cv_.wait(lk, [this] { return busy_ == 0; });
}

void WorkerPool::worker_loop() {
  std::uint64_t seen = 0;
  for (;;) {
    {
      std::unique_lock lk(m_);
      work_cv_.wait(lk, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
    }
    drain();
    std::lock_guard lk(m_);
    if (--busy_ == 0) done_cv_.notify_one();
  }
}

}  // namespace dmpc

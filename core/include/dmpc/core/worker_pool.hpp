#pragma once
// WorkerPool: a fixed set of std::threads that runs one batch of independent jobs at a
// time, for Simulation::offload (docs/DETERMINISM.md, "Multi-core runs").
//
// Invariants:
//  * run(n, body) calls body(i) exactly once for every i in [0, n), on the workers and on
//    the calling thread, and returns when all calls have returned. Which thread runs
//    which i, and in what order, is unspecified: the bodies must be independent. (The
//    caller claims from the front, the workers from the back, so that a batch of the same
//    jobs splits about the same way every time and each job's data stays with one core:
//    measured 6 % less wall time on 1000 robots, docs/PERFORMANCE.md.)
//  * Everything the caller wrote before run() happens-before every body(i); every body(i)
//    happens-before run() returns (each index is claimed and completed under the mutex).
//  * run() waits for the bodies, not for the workers: a worker that wakes late (a busy
//    machine) finds nothing left to claim, and the caller has not waited for it.
//  * A pool of one thread has no workers: run() calls the bodies inline, in index order.
//  * body must not throw (Simulation's jobs catch their exceptions themselves).
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

namespace dmpc {

class WorkerPool {
 public:
  using Body = void (*)(void* ctx, std::size_t i) noexcept;

  // `threads` >= 1 counts the calling thread: threads - 1 workers are started.
  explicit WorkerPool(unsigned threads);
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;
  ~WorkerPool();

  unsigned threads() const { return static_cast<unsigned>(workers_.size()) + 1; }
  void run(std::size_t n, Body body, void* ctx);

 private:
  void worker_loop();
  // Claims and runs indices of the current batch until none is left. Called with `lk`
  // held; returns with it held.
  void drain(std::unique_lock<std::mutex>& lk, bool from_back);

  std::vector<std::thread> workers_;
  // Everything below is guarded by m_.
  std::mutex m_;
  std::condition_variable work_cv_, done_cv_;
  std::uint64_t generation_ = 0;  // counts batches
  bool stop_ = false;
  Body body_ = nullptr;  // the current batch
  void* ctx_ = nullptr;
  std::size_t n_ = 0, next_ = 0, end_ = 0, done_ = 0;  // [next_, end_) unclaimed
};

}  // namespace dmpc

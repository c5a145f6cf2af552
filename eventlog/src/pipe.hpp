#pragma once
// The hand-off of encoded chunks from the recording thread to the writer thread (or, in
// inline mode, to the writing function on the recording thread itself).
//
// The recording side fills current() and submit()s it; the writer thread takes chunks in
// order and calls `write` on each. At most kMaxQueued chunks wait (submit() blocks while the
// queue is full); written chunks are kept for reuse. The writer polls its queue instead of
// being woken per chunk (docs/PERFORMANCE.md, "The event log"). An exception from `write`
// (or from the setup the thread runs first) stops the writer: it is kept and rethrown by
// the next submit(), wait_idle() or rethrow_if_failed() on the recording side.
// Invariant: the recording side's fields and the shared ones sit on cache lines of their
// own, apart from the writer's: no false sharing (docs/PERFORMANCE.md).
#include <chrono>
#include <condition_variable>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "codec.hpp"

namespace dmpc::eventlog {

inline constexpr std::size_t kCacheLine = 128;  // two lines: the adjacent-line prefetcher pairs them

class Pipe {
 public:
  using Write = std::function<void(const Chunk&)>;
  Pipe(bool background, Write write) : background_(background), write_(std::move(write)) {}
  ~Pipe() { abort(); }
  Pipe(const Pipe&) = delete;
  Pipe& operator=(const Pipe&) = delete;

  // Background mode: starts the writer thread, which runs `setup` before the first chunk.
  void start(std::function<void()> setup);
  Chunk& current() { return current_; }
  // Hands the current chunk over (inline mode: writes it), asking for a commit after it.
  void submit(bool commit);
  // Waits until every submitted chunk is written; rethrows a writer error.
  void wait_idle();
  void rethrow_if_failed();
  // Joins the writer thread once it has written every chunk.
  void stop();
  // Joins the writer thread after it has written at most the chunk it is writing.
  void abort();

 private:
  static constexpr std::size_t kMaxQueued = 64;
  static constexpr std::chrono::milliseconds kPoll{2};
  void loop();
  void failed();  // in a catch block on the writer thread
  void join(bool drop_queue);

  // Recording side.
  alignas(kCacheLine) Chunk current_;
  bool background_;
  // Between the two sides.
  alignas(kCacheLine) mutable std::mutex mu_;
  std::condition_variable work_cv_;  // the writer waits for chunks (and polls: kPoll)
  std::condition_variable done_cv_;  // the recording side waits for room, or for the writer to be idle
  std::deque<Chunk> queue_;
  std::vector<Chunk> spare_;  // written chunks, cleared, for reuse (their memory is mapped already)
  bool busy_ = false, stop_ = false;
  std::exception_ptr error_;
  Write write_;
  std::thread thread_;
};

}  // namespace dmpc::eventlog

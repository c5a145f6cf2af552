#include "pipe.hpp"

#include <pthread.h>

namespace dmpc::eventlog {

void Pipe::start(std::function<void()> setup) {
  busy_ = true;
  thread_ = std::thread([this, setup = std::move(setup)] {
    pthread_setname_np(pthread_self(), "dmpcsim-log");  // its own name in perf, top -H, gdb
    try {
      setup();
    } catch (...) {
      failed();
      return;
    }
    {
      std::lock_guard lk(mu_);
      busy_ = false;
    }
    done_cv_.notify_all();
    loop();
  });
}

// Keeps the error for the recording side and stops.
void Pipe::failed() {
  {
    std::lock_guard lk(mu_);
    error_ = std::current_exception();
    queue_.clear();
    busy_ = false;
  }
  done_cv_.notify_all();
}

void Pipe::rethrow_if_failed() {
  std::lock_guard lk(mu_);
  if (error_) std::rethrow_exception(error_);
}

void Pipe::submit(bool commit) {
  current_.commit = commit;
  if (!background_) {
    rethrow_if_failed();
    try {
      write_(current_);
    } catch (...) {
      std::lock_guard lk(mu_);
      error_ = std::current_exception();
      throw;
    }
    current_.clear();
    return;
  }
  bool wake = false;
  {
    std::unique_lock lk(mu_);
    done_cv_.wait(lk, [this] { return queue_.size() < kMaxQueued || error_; });
    if (error_) std::rethrow_exception(error_);
    queue_.push_back(std::move(current_));
    wake = queue_.size() >= kMaxQueued / 2;
    current_ = Chunk{};
    if (!spare_.empty()) {  // a chunk the writer is done with: its memory is already mapped
      current_ = std::move(spare_.back());
      spare_.pop_back();
    }
  }
  // No wake-up: the writer polls (see loop), unless the queue fills.
  if (wake) work_cv_.notify_one();
}

void Pipe::loop() {
  for (;;) {
    Chunk c;
    {
      std::unique_lock lk(mu_);
      while (queue_.empty() && !stop_) work_cv_.wait_for(lk, kPoll);
      if (queue_.empty()) return;  // stop_ and drained
      c = std::move(queue_.front());
      queue_.pop_front();
      busy_ = true;
    }
    try {
      write_(c);
    } catch (...) {
      failed();
      return;
    }
    c.clear();
    {
      std::lock_guard lk(mu_);
      busy_ = false;
      spare_.push_back(std::move(c));  // at most kMaxQueued + 2 chunks exist
    }
    done_cv_.notify_all();  // no system call unless someone waits
  }
}

void Pipe::wait_idle() {
  if (!background_) return;
  work_cv_.notify_one();
  std::unique_lock lk(mu_);
  done_cv_.wait(lk, [this] { return (queue_.empty() && !busy_) || error_; });
  if (error_) std::rethrow_exception(error_);
}

void Pipe::join(bool drop_queue) {
  if (!thread_.joinable()) return;
  {
    std::lock_guard lk(mu_);
    stop_ = true;
    if (drop_queue) queue_.clear();
  }
  work_cv_.notify_all();
  thread_.join();
}

void Pipe::stop() { join(false); }
void Pipe::abort() { join(true); }

}  // namespace dmpc::eventlog

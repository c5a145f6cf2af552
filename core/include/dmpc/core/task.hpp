#pragma once
// Task<T>: a lazy, move-only coroutine producing a T.
//
// Invariants (after cppcoro's task):
//  * Lazy: the body does not start until the Task is co_awaited (or spawned as a process).
//  * Symmetric transfer: awaiting a Task transfers control to its frame, and its final
//    suspend transfers back to the awaiting coroutine, so deep chains use no stack.
//  * An exception thrown in the body is stored and rethrown at the co_await site.
//  * The Task object owns its frame; destroying the Task destroys the frame, and with it
//    every Task that frame is awaiting. This is how a Simulation frees suspended chains.
#include <coroutine>
#include <cstddef>
#include <exception>
#include <new>
#include <optional>
#include <utility>

namespace dmpc {

template <class T = void>
class Task;

namespace detail {

// Coroutine frames, recycled per thread by size class: a run creates and destroys a few
// frames per robot and ADMM iteration (exchange_updates, collect_until, ...), and with
// thousands of robots the general allocator's cost for these was a tenth of the engine
// thread's serial work. Blocks go back to a free list of their class (at most `keep` a
// class) and are reused by the next frame of that class on the same thread.
// Under AddressSanitizer the frames go back to the heap when destroyed, so that a use of a
// destroyed frame is still reported. Blocks are of their class's size either way, so a
// block may be freed where the cache is on even if it was allocated where it is off.
#if defined(__SANITIZE_ADDRESS__)
#define DMPC_FRAME_CACHE_OFF 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define DMPC_FRAME_CACHE_OFF 1
#endif
#endif
#ifdef DMPC_FRAME_CACHE_OFF
inline constexpr bool kFrameCache = false;
#undef DMPC_FRAME_CACHE_OFF
#else
inline constexpr bool kFrameCache = true;
#endif
class FrameCache {
 public:
  static void* allocate(std::size_t n) {
    const std::size_t c = class_of(n);
    if (c >= classes) return ::operator new(n);
    if (kFrameCache && !dead()) {
      Lists& l = lists();
      if (void* p = l.head[c]) {
        l.head[c] = *static_cast<void**>(p);
        --l.count[c];
        return p;
      }
    }
    return ::operator new(c * granule);
  }
  static void deallocate(void* p, std::size_t n) noexcept {
    const std::size_t c = class_of(n);
    if (kFrameCache && c < classes && !dead()) {
      Lists& l = lists();
      if (l.count[c] < keep) {
        *static_cast<void**>(p) = l.head[c];
        l.head[c] = p;
        ++l.count[c];
        return;
      }
    }
    ::operator delete(p);
  }

 private:
  static constexpr std::size_t granule = 64, classes = 64, keep = 4096;  // frames below 4 KiB
  static std::size_t class_of(std::size_t n) { return (n + granule - 1) / granule; }
  struct Lists {
    void* head[classes] = {};
    std::size_t count[classes] = {};
    ~Lists() {
      dead() = true;
      for (void* p : head)
        while (p) {
          void* next = *static_cast<void**>(p);
          ::operator delete(p);
          p = next;
        }
    }
  };
  static Lists& lists() {
    thread_local Lists l;
    return l;
  }
  // Set once the thread's lists are destroyed (a frame freed after that goes to the heap).
  static bool& dead() {
    thread_local bool d = false;
    return d;
  }
};

struct TaskPromiseBase {
  static void* operator new(std::size_t n) { return FrameCache::allocate(n); }
  static void operator delete(void* p, std::size_t n) noexcept { FrameCache::deallocate(p, n); }

  std::coroutine_handle<> continuation = std::noop_coroutine();
  std::exception_ptr exception;

  struct FinalAwaiter {
    bool await_ready() const noexcept { return false; }
    template <class P>
    std::coroutine_handle<> await_suspend(std::coroutine_handle<P> h) const noexcept {
      return h.promise().continuation;
    }
    void await_resume() const noexcept {}
  };
  std::suspend_always initial_suspend() const noexcept { return {}; }
  FinalAwaiter final_suspend() const noexcept { return {}; }
  void unhandled_exception() noexcept { exception = std::current_exception(); }
};

template <class T>
struct TaskPromise : TaskPromiseBase {
  std::optional<T> value;
  Task<T> get_return_object() noexcept;
  template <class U>
  void return_value(U&& v) { value.emplace(std::forward<U>(v)); }
  T take() {
    if (exception) std::rethrow_exception(exception);
    return std::move(*value);
  }
};

template <>
struct TaskPromise<void> : TaskPromiseBase {
  Task<void> get_return_object() noexcept;
  void return_void() const noexcept {}
  void take() const {
    if (exception) std::rethrow_exception(exception);
  }
};

}  // namespace detail

template <class T>
class [[nodiscard]] Task {
 public:
  using promise_type = detail::TaskPromise<T>;
  using handle_type = std::coroutine_handle<promise_type>;

  Task() = default;
  explicit Task(handle_type h) : h_(h) {}
  Task(Task&& o) noexcept : h_(std::exchange(o.h_, {})) {}
  Task& operator=(Task&& o) noexcept {
    if (this != &o) {
      if (h_) h_.destroy();
      h_ = std::exchange(o.h_, {});
    }
    return *this;
  }
  Task(const Task&) = delete;
  Task& operator=(const Task&) = delete;
  ~Task() {
    if (h_) h_.destroy();
  }

  bool valid() const { return static_cast<bool>(h_); }
  bool done() const { return h_ && h_.done(); }

  auto operator co_await() && noexcept {
    struct Awaiter {
      handle_type h;
      bool await_ready() const noexcept { return !h || h.done(); }
      std::coroutine_handle<> await_suspend(std::coroutine_handle<> cont) noexcept {
        h.promise().continuation = cont;
        return h;
      }
      T await_resume() { return h.promise().take(); }
    };
    return Awaiter{h_};
  }

 private:
  handle_type h_{};
};

namespace detail {
template <class T>
Task<T> TaskPromise<T>::get_return_object() noexcept {
  return Task<T>(std::coroutine_handle<TaskPromise<T>>::from_promise(*this));
}
inline Task<void> TaskPromise<void>::get_return_object() noexcept {
  return Task<void>(std::coroutine_handle<TaskPromise<void>>::from_promise(*this));
}
}  // namespace detail

}  // namespace dmpc

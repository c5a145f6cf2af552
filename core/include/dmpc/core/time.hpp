#pragma once
// Virtual time for the simulator: strong types over int64 nanoseconds.
//
// Range: int64 nanoseconds covers about +/-292 years, far beyond any scenario. There is
// deliberately no implicit conversion from double: a double of seconds becomes a Duration
// only through Duration::from_seconds(), which rounds to the nearest nanosecond, so the
// place where floating point meets virtual time is always visible.
#include <compare>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

namespace dmpc {

class Duration {
 public:
  constexpr Duration() = default;
  static constexpr Duration nanoseconds(std::int64_t ns) { return Duration(ns); }
  // Rounds to the nearest nanosecond; throws on NaN or values outside the int64 range.
  static Duration from_seconds(double s) {
    const double ns = std::round(s * 1e9);
    if (!std::isfinite(ns) || ns > 9.2e18 || ns < -9.2e18)
      throw std::out_of_range("Duration::from_seconds: " + std::to_string(s) + " s is not representable");
    return Duration(static_cast<std::int64_t>(ns));
  }
  static constexpr Duration max() { return Duration(std::numeric_limits<std::int64_t>::max()); }

  constexpr std::int64_t ns() const { return ns_; }
  constexpr double seconds() const { return static_cast<double>(ns_) * 1e-9; }

  friend constexpr auto operator<=>(Duration, Duration) = default;
  friend constexpr Duration operator+(Duration a, Duration b) { return Duration(a.ns_ + b.ns_); }
  friend constexpr Duration operator-(Duration a, Duration b) { return Duration(a.ns_ - b.ns_); }
  friend constexpr Duration operator*(Duration a, std::int64_t k) { return Duration(a.ns_ * k); }
  friend constexpr Duration operator*(std::int64_t k, Duration a) { return Duration(a.ns_ * k); }
  friend constexpr std::int64_t operator/(Duration a, Duration b) { return a.ns_ / b.ns_; }
  constexpr Duration& operator+=(Duration o) { ns_ += o.ns_; return *this; }
  constexpr Duration& operator-=(Duration o) { ns_ -= o.ns_; return *this; }

 private:
  constexpr explicit Duration(std::int64_t ns) : ns_(ns) {}
  std::int64_t ns_ = 0;
};

// A point on the simulation's virtual time line; the epoch is the start of the run.
class Time {
 public:
  constexpr Time() = default;
  static constexpr Time from_ns(std::int64_t ns) { return Time(ns); }
  static constexpr Time max() { return Time(std::numeric_limits<std::int64_t>::max()); }
  constexpr std::int64_t ns() const { return ns_; }
  constexpr double seconds() const { return static_cast<double>(ns_) * 1e-9; }

  friend constexpr auto operator<=>(Time, Time) = default;
  friend constexpr Time operator+(Time t, Duration d) { return Time(t.ns_ + d.ns()); }
  friend constexpr Time operator-(Time t, Duration d) { return Time(t.ns_ - d.ns()); }
  friend constexpr Duration operator-(Time a, Time b) { return Duration::nanoseconds(a.ns_ - b.ns_); }
  constexpr Time& operator+=(Duration d) { ns_ += d.ns(); return *this; }

 private:
  constexpr explicit Time(std::int64_t ns) : ns_(ns) {}
  std::int64_t ns_ = 0;
};

// A time in seconds as the integer clock says it: seconds() is ns * 1e-9, which is off by
// an ulp for most ns (60 s gives 60.00000000000001, 4.1 s 4.1000000000000005); the
// nearest integer ns of it is the clock's (ns * 1e-9 * 1e9 is within 3e-16 ns per ns of
// it: exact for times shorter than 10^14 ns, a day), and ns / 1e9 is the double nearest
// to that many seconds, as the event log's t_ns / 1e9 gives it. Non-finite: as it is.
inline double exact_seconds(double s) {
  if (!std::isfinite(s)) return s;
  return static_cast<double>(std::llround(s * 1e9)) / 1e9;
}

namespace literals {
constexpr Duration operator""_ns(unsigned long long v) { return Duration::nanoseconds(static_cast<std::int64_t>(v)); }
constexpr Duration operator""_us(unsigned long long v) { return Duration::nanoseconds(static_cast<std::int64_t>(v) * 1'000); }
constexpr Duration operator""_ms(unsigned long long v) { return Duration::nanoseconds(static_cast<std::int64_t>(v) * 1'000'000); }
constexpr Duration operator""_s(unsigned long long v) { return Duration::nanoseconds(static_cast<std::int64_t>(v) * 1'000'000'000); }
}  // namespace literals

}  // namespace dmpc

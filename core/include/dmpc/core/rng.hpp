#pragma once
// Counter-based random streams and our own distributions.
//
// A stream is identified by (seed, key): the key names what the stream decides, e.g.
// stream_key("loss", src, dst). Draw n of a stream is a pure function
//   u64(n) = mix(seed_key + (n + 1) * gamma)     (SplitMix64's output function)
// so a draw never depends on how many draws happened in any other stream, and a stream
// may be jumped to any counter in O(1).
//
// The distributions are written here (not std::*_distribution, whose algorithms differ
// between standard libraries). They use only std::log, std::sqrt and std::cos from libm;
// results are bit-identical wherever those are (glibc's are the same on every x86-64
// machine). See docs/DETERMINISM.md.
#include <cstdint>
#include <string_view>

namespace dmpc {

// SplitMix64's finaliser: a bijective 64-bit mixer.
constexpr std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
// Order-sensitive combination of two words into one.
constexpr std::uint64_t hash_combine(std::uint64_t h, std::uint64_t v) {
  return mix64(h ^ (v + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2)));
}
constexpr std::uint64_t hash_label(std::string_view s) {
  std::uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a
  for (char c : s) h = (h ^ static_cast<unsigned char>(c)) * 0x100000001b3ULL;
  return h;
}
constexpr std::uint64_t stream_key(std::string_view label, std::uint64_t a = 0, std::uint64_t b = 0,
                                   std::uint64_t c = 0) {
  return hash_combine(hash_combine(hash_combine(hash_label(label), a), b), c);
}

class RngStream {
 public:
  RngStream(std::uint64_t seed, std::uint64_t key, std::uint64_t counter = 0)
      : base_(hash_combine(mix64(seed), key)), counter_(counter) {}

  // The n-th raw draw of this stream, independent of the stream's position.
  std::uint64_t at(std::uint64_t n) const { return mix64(base_ + (n + 1) * 0x9e3779b97f4a7c15ULL); }
  std::uint64_t next_u64() { return at(counter_++); }
  std::uint64_t counter() const { return counter_; }
  void seek(std::uint64_t n) { counter_ = n; }

  // Uniform on [0, 1) with 53 random bits.
  double uniform01() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform01(); }
  // Bernoulli(p): true with probability p (p <= 0 never, p >= 1 always).
  bool bernoulli(double p) { return uniform01() < p; }
  // Exponential with the given mean, by inversion.
  double exponential(double mean);
  // Normal(mean, sd) by Box-Muller; consumes two draws per value.
  double normal(double mean, double sd);
  // Normal(mean, sd) conditioned on [lo, hi], by rejection (at most 64 tries, then the
  // clamped mean; for a window of at least +/-1 sd around the mean that is < 0.32^64).
  double truncated_normal(double mean, double sd, double lo, double hi);
  // Number of Bernoulli(p) trials up to and including the first success (support 1, 2, ...).
  std::uint64_t geometric(double p);

 private:
  std::uint64_t base_;
  std::uint64_t counter_;
};

}  // namespace dmpc

#pragma once
// The per-receiver stages of a path: range gate, loss, latency. Each is a small class with
// a public non-virtual decision and a private virtual hook (NVI, as ns-3's ErrorModel), so
// that a new model is one subclass and the medium's call sites never change.
//
// Every random decision is a keyed draw: stream (seed, stage, src, dst), counter = the
// sender's message sequence number. A draw therefore never depends on traffic on other
// links or on how many draws other stages made.
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <string_view>

#include "dmpc/core/rng.hpp"
#include "dmpc/core/time.hpp"
#include "dmpc/netsim/types.hpp"

namespace dmpc::netsim {

// Identifies one transmission on one directed link, for keyed draws.
struct LinkDraw {
  std::uint64_t seed;
  NodeId src, dst;
  std::uint64_t seq;  // the sender's message counter
  double uniform(std::string_view stage, std::uint64_t sub = 0) const {
    RngStream s(seed, stream_key(stage, static_cast<std::uint64_t>(src), static_cast<std::uint64_t>(dst), sub));
    s.seek(seq);
    return s.uniform01();
  }
  RngStream stream(std::string_view stage) const {
    RngStream s(seed, stream_key(stage, static_cast<std::uint64_t>(src), static_cast<std::uint64_t>(dst)));
    s.seek(seq * 4);  // up to 4 draws per message (normal uses 2)
    return s;
  }
};

class RangeGate {
 public:
  virtual ~RangeGate() = default;
  // True if a message over `d` metres gets through the range stage.
  bool reaches(double d, const LinkDraw& k) const { return do_reaches(d, k); }
  double range() const { return do_range(); }

 private:
  virtual bool do_reaches(double d, const LinkDraw& k) const = 0;
  virtual double do_range() const = 0;
};

class LossModel {
 public:
  virtual ~LossModel() = default;
  // delivered, random_loss or burst_loss. May advance per-link state (Gilbert-Elliott).
  Fate drops(const LinkDraw& k) { return do_drops(k); }

 private:
  virtual Fate do_drops(const LinkDraw& k) = 0;
};

class LatencyModel {
 public:
  virtual ~LatencyModel() = default;
  Duration delay(const LinkDraw& k) const { return do_delay(k); }

 private:
  virtual Duration do_delay(const LinkDraw& k) const = 0;
};

// The configurations are typed: a model is an enum, never a string, and a config that
// reaches these types has been validated at the boundary (dmpc::study's scenario loader,
// docs/SCENARIOS.md). The factories below still refuse a config that breaks a model's
// invariant (std::invalid_argument), as a contract check for programmatic callers.
enum class RangeKind { unit_disk, linear };
enum class LossKind { none, bernoulli, gilbert_elliott };
enum class JitterKind { none, uniform, normal, exponential };
std::string_view to_string(RangeKind k);
std::string_view to_string(LossKind k);
std::string_view to_string(JitterKind k);

struct RangeConfig {
  RangeKind kind = RangeKind::unit_disk;
  double range = 1.0;
  double full = 0.0;               // linear: probability 1 up to here
  double edge_probability = 1.0;   // linear: probability at `range`
};
struct LossConfig {
  LossKind model = LossKind::none;
  double p = 0;                    // bernoulli
  double p_good_to_bad = 0, p_bad_to_good = 1;  // gilbert_elliott transitions
  double loss_in_good = 0, loss_in_bad = 1;
  // Derives the transitions from a mean loss L and mean burst length b (loss 0 in Good,
  // 1 in Bad): r = 1/b, p = L r / (1 - L). Throws std::invalid_argument outside 0<L<1, b>=1.
  static LossConfig gilbert_elliott_from_mean(double mean_loss, double mean_burst);
  double stationary_loss() const;  // pi_G h_G + pi_B h_B
};
struct LatencyConfig {
  double base_s = 0;
  JitterKind jitter = JitterKind::none;
  double jitter_s = 0;             // uniform: +-jitter_s; normal: sd; exponential: mean
};

// Throw std::invalid_argument naming the offending field.
std::unique_ptr<RangeGate> make_range_gate(const RangeConfig& c);
std::unique_ptr<LossModel> make_loss_model(const LossConfig& c);
std::unique_ptr<LatencyModel> make_latency_model(const LatencyConfig& c);

}  // namespace dmpc::netsim

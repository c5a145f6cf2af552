#include "dmpc/netsim/models.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dmpc::netsim {
namespace {

class UnitDisk final : public RangeGate {
 public:
  explicit UnitDisk(double r) : r_(r) {}

 private:
  bool do_reaches(double d, const LinkDraw&) const override { return d <= r_; }
  double do_range() const override { return r_; }
  double r_;
};

// Delivery probability 1 up to `full`, falling linearly to `edge` at `range`, 0 beyond.
class LinearFalloff final : public RangeGate {
 public:
  LinearFalloff(double r, double full, double edge) : r_(r), full_(full), edge_(edge) {}

 private:
  bool do_reaches(double d, const LinkDraw& k) const override {
    if (d > r_) return false;
    if (d <= full_) return true;
    const double p = 1.0 - (1.0 - edge_) * (d - full_) / (r_ - full_);
    return k.uniform("net.range") < p;
  }
  double do_range() const override { return r_; }
  double r_, full_, edge_;
};

class NoLoss final : public LossModel {
  Fate do_drops(const LinkDraw&) override { return Fate::delivered; }
};

class Bernoulli final : public LossModel {
 public:
  explicit Bernoulli(double p) : p_(p) {}

 private:
  Fate do_drops(const LinkDraw& k) override { return k.uniform("net.loss") < p_ ? Fate::random_loss : Fate::delivered; }
  double p_;
};

// Two-state Markov chain per directed link, advanced once per message that reaches the loss
// stage on that link. The first message starts from the stationary distribution. A loss in
// the Bad state is traced as burst_loss, in the Good state as random_loss.
class GilbertElliott final : public LossModel {
 public:
  explicit GilbertElliott(const LossConfig& c) : c_(c) {}

 private:
  Fate do_drops(const LinkDraw& k) override {
    const std::uint64_t key = (static_cast<std::uint64_t>(static_cast<std::uint32_t>(k.src)) << 32) |
                              static_cast<std::uint32_t>(k.dst);
    auto [it, fresh] = bad_.try_emplace(key, false);  // lookup only; never iterated
    const double u_state = k.uniform("net.ge.state");
    if (fresh) {
      const double pi_bad = c_.p_good_to_bad / (c_.p_good_to_bad + c_.p_bad_to_good);
      it->second = u_state < pi_bad;
    } else {
      it->second = it->second ? !(u_state < c_.p_bad_to_good) : (u_state < c_.p_good_to_bad);
    }
    const bool bad = it->second;
    const double h = bad ? c_.loss_in_bad : c_.loss_in_good;
    if (k.uniform("net.ge.loss") < h) return bad ? Fate::burst_loss : Fate::random_loss;
    return Fate::delivered;
  }
  LossConfig c_;
  std::map<std::uint64_t, bool> bad_;
};

class Latency final : public LatencyModel {
 public:
  explicit Latency(const LatencyConfig& c) : c_(c), base_(Duration::from_seconds(c.base_s)) {}

 private:
  Duration do_delay(const LinkDraw& k) const override {
    if (c_.jitter == JitterKind::none || c_.jitter_s == 0) return base_;
    RngStream s = k.stream("net.latency");
    double j = 0;
    if (c_.jitter == JitterKind::uniform) j = s.uniform(-c_.jitter_s, c_.jitter_s);
    else if (c_.jitter == JitterKind::normal) j = s.truncated_normal(0, c_.jitter_s, -std::min(c_.base_s, 3 * c_.jitter_s), 3 * c_.jitter_s);
    else j = s.exponential(c_.jitter_s);
    return Duration::from_seconds(std::max(0.0, c_.base_s + j));
  }
  LatencyConfig c_;
  Duration base_;
};

}  // namespace

LossConfig LossConfig::gilbert_elliott_from_mean(double L, double b) {
  if (!(L > 0 && L < 1)) throw std::invalid_argument("mean_loss must be in (0, 1)");
  if (!(b >= 1)) throw std::invalid_argument("mean_burst must be >= 1 (messages)");
  LossConfig c;
  c.model = LossKind::gilbert_elliott;
  c.p_bad_to_good = 1.0 / b;
  c.p_good_to_bad = L * c.p_bad_to_good / (1 - L);
  if (c.p_good_to_bad > 1) throw std::invalid_argument("mean_loss and mean_burst give p_good_to_bad > 1");
  return c;
}

double LossConfig::stationary_loss() const {
  if (model == LossKind::bernoulli) return p;
  if (model != LossKind::gilbert_elliott) return 0;
  const double pb = p_good_to_bad / (p_good_to_bad + p_bad_to_good);
  return (1 - pb) * loss_in_good + pb * loss_in_bad;
}

std::string_view to_string(RangeKind k) {
  switch (k) {
    case RangeKind::unit_disk: return "unit_disk";
    case RangeKind::linear: return "linear";
  }
  return "?";
}
std::string_view to_string(LossKind k) {
  switch (k) {
    case LossKind::none: return "none";
    case LossKind::bernoulli: return "bernoulli";
    case LossKind::gilbert_elliott: return "gilbert_elliott";
  }
  return "?";
}
std::string_view to_string(JitterKind k) {
  switch (k) {
    case JitterKind::none: return "none";
    case JitterKind::uniform: return "uniform";
    case JitterKind::normal: return "normal";
    case JitterKind::exponential: return "exponential";
  }
  return "?";
}

std::unique_ptr<RangeGate> make_range_gate(const RangeConfig& c) {
  if (!(c.range > 0) || !std::isfinite(c.range)) throw std::invalid_argument("range_m must be finite and > 0");
  switch (c.kind) {
    case RangeKind::unit_disk: return std::make_unique<UnitDisk>(c.range);
    case RangeKind::linear:
      if (!(c.full >= 0 && c.full < c.range)) throw std::invalid_argument("range_model.full_m must be in [0, range_m)");
      if (!(c.edge_probability >= 0 && c.edge_probability <= 1)) throw std::invalid_argument("range_model.edge_probability must be in [0, 1]");
      return std::make_unique<LinearFalloff>(c.range, c.full, c.edge_probability);
  }
  throw std::invalid_argument("range_model.kind: unknown kind");
}

std::unique_ptr<LossModel> make_loss_model(const LossConfig& c) {
  auto prob = [](double v, const char* name) {
    if (!(v >= 0 && v <= 1)) throw std::invalid_argument(std::string("loss.") + name + " must be in [0, 1]");
  };
  switch (c.model) {
    case LossKind::none: return std::make_unique<NoLoss>();
    case LossKind::bernoulli:
      prob(c.p, "p");
      return std::make_unique<Bernoulli>(c.p);
    case LossKind::gilbert_elliott:
      prob(c.p_good_to_bad, "p_good_to_bad");
      prob(c.p_bad_to_good, "p_bad_to_good");
      prob(c.loss_in_good, "loss_in_good");
      prob(c.loss_in_bad, "loss_in_bad");
      if (c.p_good_to_bad + c.p_bad_to_good <= 0) throw std::invalid_argument("loss: p_good_to_bad + p_bad_to_good must be > 0");
      return std::make_unique<GilbertElliott>(c);
  }
  throw std::invalid_argument("loss.model: unknown model");
}

std::unique_ptr<LatencyModel> make_latency_model(const LatencyConfig& c) {
  if (!(c.base_s >= 0) || !std::isfinite(c.base_s)) throw std::invalid_argument("latency.base_s must be finite and >= 0");
  if (!(c.jitter_s >= 0) || !std::isfinite(c.jitter_s)) throw std::invalid_argument("latency.jitter_s must be finite and >= 0");
  return std::make_unique<Latency>(c);
}

}  // namespace dmpc::netsim

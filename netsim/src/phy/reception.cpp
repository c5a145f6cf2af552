#include "dmpc/netsim/phy/reception.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "dmpc/netsim/phy/units.hpp"

namespace dmpc::netsim::phy {

std::string_view to_string(StartDecision d) {
  switch (d) {
    case StartDecision::detecting: return "detecting";
    case StartDecision::captured: return "captured";
    case StartDecision::busy: return "busy";
    case StartDecision::below_sensitivity: return "below_sensitivity";
    case StartDecision::transmitting: return "transmitting";
  }
  return "?";
}

std::string_view to_string(RxReason r) {
  switch (r) {
    case RxReason::delivered: return "delivered";
    case RxReason::collision: return "collision";
    case RxReason::below_sensitivity: return "below_sensitivity";
    case RxReason::half_duplex: return "half_duplex";
    case RxReason::preamble_missed: return "preamble_missed";
  }
  return "?";
}

namespace {
void require_finite(double v, const char* field) {
  if (!std::isfinite(v)) throw std::invalid_argument(std::string(field) + " must be finite");
}
const PhyConfig& checked(const PhyConfig& c) {
  require_finite(c.tx_power_dbm, "tx_power_dbm");
  require_finite(c.noise_figure_db, "noise_figure_db");
  require_finite(c.rx_sensitivity_dbm, "rx_sensitivity_dbm");
  require_finite(c.cca_ed_threshold_dbm, "cca_ed_threshold_dbm");
  require_finite(c.preamble_snr_threshold_db, "preamble_snr_threshold_db");
  require_finite(c.preamble_min_rssi_dbm, "preamble_min_rssi_dbm");
  require_finite(c.capture_margin_db, "capture_margin_db");
  require_finite(c.sinr_threshold_db, "sinr_threshold_db");
  if (c.preamble_detection_duration < Duration{})
    throw std::invalid_argument("preamble_detection_duration must be >= 0");
  if (c.capture_window < Duration{}) throw std::invalid_argument("capture_window must be >= 0");
  return c;
}
}  // namespace

PhyReceiver::PhyReceiver(const PhyConfig& config, const OfdmStandard& standard,
                         std::shared_ptr<const ErrorRateModel> model)
    : config_(checked(config)),
      standard_(standard),
      model_(std::move(model)),
      interference_(thermal_noise_w(standard.timing.channel_width_hz, config.noise_figure_db)),
      ed_w_(dbm_to_w(config.cca_ed_threshold_dbm)) {
  if (!model_) throw std::invalid_argument("error rate model must not be null");
  frames_.reserve(16);
}

std::optional<SignalId> PhyReceiver::locked() const {
  if (!locked_) return std::nullopt;
  return frames_[*locked_].id;
}

bool PhyReceiver::locking(Time t) const { return locked_ && frames_[*locked_].end > t; }

bool PhyReceiver::preamble_detected(double rssi_dbm, double snr) const {
  return rssi_dbm >= config_.preamble_min_rssi_dbm && ratio_to_db(snr) >= config_.preamble_snr_threshold_db;
}

std::size_t PhyReceiver::index_of(SignalId id) const {
  for (std::size_t i = 0; i < frames_.size(); ++i)
    if (frames_[i].id == id) return i;
  throw std::invalid_argument("unknown signal id " + std::to_string(id));
}

void PhyReceiver::advance(Time t) {
  if (t < now_) throw std::invalid_argument("PhyReceiver: calls must come in non-decreasing time");
  // Close the detection windows that end by t, earliest first (ties: earliest arrival).
  for (;;) {
    std::optional<std::size_t> next;
    for (std::size_t i = 0; i < frames_.size(); ++i) {
      if (frames_[i].stage != Stage::detecting) continue;
      const Time due = frames_[i].start + config_.preamble_detection_duration;
      if (due <= t && (!next || due < frames_[*next].start + config_.preamble_detection_duration)) next = i;
    }
    if (!next) break;
    end_detection(*next, frames_[*next].start + config_.preamble_detection_duration);
  }
  now_ = t;
}

void PhyReceiver::end_detection(std::size_t i, Time at) {
  Tracked& f = frames_[i];
  // ns-3 EndPreambleDetectionPeriod: only the strongest preamble being detected may sync
  // (strict >, so the earliest wins a tie).
  std::optional<std::size_t> best;
  for (std::size_t j = 0; j < frames_.size(); ++j)
    if (frames_[j].stage == Stage::detecting && (!best || frames_[j].power_w > frames_[*best].power_w)) best = j;
  if (*best != i) {
    f.stage = Stage::lost_detection;
    return;
  }
  const double snr = f.power_w / (interference_.noise_w() + interference_.interference_before_w(at, f.id));
  if (!preamble_detected(f.rssi_dbm, snr)) {
    f.stage = Stage::failed_detection;
    return;
  }
  f.stage = Stage::locked;
  locked_ = i;
  last_detected_ = at;
  for (auto& o : frames_)
    if (o.stage == Stage::detecting) o.stage = Stage::lost_detection;
}

StartDecision PhyReceiver::on_signal_start(SignalId id, Time start, Time end, double rx_power_dbm,
                                           const OfdmMode& mode, std::uint64_t bytes) {
  require_finite(rx_power_dbm, "rx_power_dbm");
  advance(start);
  if (locked_ && !locking(start)) locked_.reset();  // it ended; its outcome comes at on_signal_end
  const double power_w = dbm_to_w(rx_power_dbm);
  interference_.add(id, start, end, power_w);
  Tracked f{id, start, end, power_w, rx_power_dbm, mode, bytes, Stage::detecting};
  StartDecision d = StartDecision::detecting;
  if (tx_start_ <= start && start < tx_end_) {
    f.stage = Stage::half_duplex;
    d = StartDecision::transmitting;
  } else if (rx_power_dbm < config_.rx_sensitivity_dbm) {
    f.stage = Stage::below_sensitivity;
    d = StartDecision::below_sensitivity;
  } else if (locked_) {
    Tracked& l = frames_[*locked_];
    const bool capture = config_.capture_enabled && start <= last_detected_ + config_.capture_window &&
                         start <= l.start + config_.capture_window &&
                         rx_power_dbm > l.rssi_dbm + config_.capture_margin_db;
    if (capture) {
      l.stage = Stage::captured_away;
      locked_.reset();
      d = StartDecision::captured;
    } else {
      f.stage = Stage::busy;
      d = StartDecision::busy;
    }
  }
  frames_.push_back(f);
  return d;
}

void PhyReceiver::on_tx_start(Time start, Time end) {
  if (end < start) throw std::invalid_argument("transmission end must not be before its start");
  advance(start);
  tx_start_ = start;
  tx_end_ = end;
  for (auto& f : frames_)
    if ((f.stage == Stage::detecting || f.stage == Stage::locked) && f.end > start) f.stage = Stage::half_duplex;
  locked_.reset();
}

bool PhyReceiver::alone_ok(const Tracked& f, double u) const {
  if (f.rssi_dbm < config_.rx_sensitivity_dbm) return false;
  const double snr = f.power_w / interference_.noise_w();
  if (!preamble_detected(f.rssi_dbm, snr)) return false;
  if (config_.rule == DecisionRule::sinr_threshold) return ratio_to_db(snr) >= config_.sinr_threshold_db;
  return u < frame_success_alone(snr, f.end - f.start, f.mode, standard_, *model_).total();
}

RxOutcome PhyReceiver::on_signal_end(SignalId id, Time t, double u) {
  if (!(u >= 0.0 && u < 1.0)) throw std::invalid_argument("u must be a uniform in [0, 1)");
  advance(t);
  const std::size_t i = index_of(id);
  const Tracked f = frames_[i];
  RxOutcome out;
  out.id = id;
  out.rssi_dbm = f.rssi_dbm;
  out.bytes = f.bytes;
  out.min_sinr_db = ratio_to_db(interference_.min_sinr(id));
  switch (f.stage) {
    case Stage::half_duplex: out.reason = RxReason::half_duplex; break;
    case Stage::below_sensitivity: out.reason = RxReason::below_sensitivity; break;
    case Stage::locked: {
      double p;
      if (config_.rule == DecisionRule::error_model)
        p = frame_success(interference_, id, f.mode, standard_, *model_).total();
      else
        p = out.min_sinr_db >= config_.sinr_threshold_db ? 1.0 : 0.0;
      out.success_probability = p;
      if (u < p) {
        out.reason = RxReason::delivered;
      } else {
        out.reason = alone_ok(f, u) ? RxReason::collision : RxReason::below_sensitivity;
        out.detected = true;
      }
      break;
    }
    case Stage::captured_away:
      out.reason = alone_ok(f, u) ? RxReason::collision : RxReason::below_sensitivity;
      break;
    case Stage::detecting:  // shorter than the detection window: never locked
    case Stage::busy:
    case Stage::lost_detection:
    case Stage::failed_detection:
      out.reason = alone_ok(f, u) ? RxReason::preamble_missed : RxReason::below_sensitivity;
      break;
  }
  if (locked_ == i) locked_.reset();
  frames_.erase(frames_.begin() + static_cast<std::ptrdiff_t>(i));
  if (locked_ && *locked_ > i) --*locked_;
  // Keep every signal that overlaps a frame still awaiting its outcome.
  Time horizon = now_;
  for (const auto& o : frames_) horizon = std::min(horizon, o.start);
  interference_.prune(horizon);
  return out;
}

bool PhyReceiver::cca_busy(Time t) {
  advance(t);
  if (tx_start_ <= t && t < tx_end_) return true;
  if (locking(t)) return true;
  return interference_.energy_w(t) >= ed_w_;
}

Time PhyReceiver::busy_until(Time t) {
  advance(t);
  Time at = t;
  for (;;) {
    Time next = at;
    if (tx_start_ <= next && next < tx_end_) next = tx_end_;
    if (locked_ && frames_[*locked_].end > next) next = frames_[*locked_].end;
    next = interference_.energy_below_at(ed_w_, next);
    if (next == at) return at;
    at = next;
  }
}

}  // namespace dmpc::netsim::phy

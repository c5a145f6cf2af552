#include "dmpc/netsim/phy/reception.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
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
  require_finite(c.cca_sensitivity_dbm, "cca_sensitivity_dbm");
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
      ed_w_(dbm_to_w(config.cca_ed_threshold_dbm)),
      sensitivity_dbm_(config.rx_sensitivity_dbm + ratio_to_db(standard.timing.channel_width_hz / 20e6)) {
  if (!model_) throw std::invalid_argument("error rate model must not be null");
  frames_.reserve(16);
  // Below all three it cannot lock (preamble_min_rssi), be recognised (cca_sensitivity) or
  // alone reach energy detection; nor capture a locked frame (at least preamble_min_rssi)
  // unless the margin is negative.
  energy_only_below_dbm_ = std::min({config_.preamble_min_rssi_dbm, config_.cca_sensitivity_dbm, config_.cca_ed_threshold_dbm});
  if (config_.capture_enabled && config_.capture_margin_db < 0)
    energy_only_below_dbm_ = -std::numeric_limits<double>::infinity();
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

void PhyReceiver::throw_time_order() {
  throw std::invalid_argument("PhyReceiver: calls must come in non-decreasing time");
}

void PhyReceiver::run_deadlines(Time t) {
  // Run the internal deadlines due by t, earliest first (ties: earliest arrival): the end
  // of each detection window, and the end of the locked frame's SIGNAL field. Frames
  // detect only while nothing is locked, so the two kinds never compete.
  // next_deadline_ is a lower bound of the earliest deadline still pending (Time::max():
  // none): before it there is nothing to run and no frame to scan (advance()).
  const bool judge_header = config_.rule == DecisionRule::error_model;
  for (;;) {
    std::optional<std::size_t> next;
    Time next_due = Time::max(), later = Time::max();
    for (std::size_t i = 0; i < frames_.size(); ++i) {
      const Tracked& f = frames_[i];
      Time due;
      if (f.stage == Stage::detecting)
        due = f.start + config_.preamble_detection_duration;
      else if (f.stage == Stage::locked && judge_header && !f.header_checked)
        due = std::min(f.end, f.start + phy_header_duration(standard_.timing));
      else
        continue;
      if (due <= t && due < next_due) {
        next = i;
        next_due = due;
      } else if (due > t && due < later) {
        later = due;
      }
    }
    if (!next) {
      next_deadline_ = later;
      break;
    }
    if (frames_[*next].stage == Stage::detecting)
      end_detection(*next, next_due);
    else
      end_header(*next);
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

void PhyReceiver::end_header(std::size_t i) {
  Tracked& f = frames_[i];
  f.header_checked = true;
  const Time header_start = f.start + standard_.timing.preamble;
  const Time header_end = header_start + standard_.timing.signal;
  // Every signal overlapping the SIGNAL field has started by now, so this is final.
  const double p = chunks_success(interference_.sinr_chunks(f.id, header_start, header_end),
                                  standard_.header_mode(), *model_);
  if (f.u < p) return;
  f.stage = Stage::header_failed;  // ns-3: AbortCurrentReception(L_SIG_FAILURE)
  if (locked_ == i) locked_.reset();
}

StartDecision PhyReceiver::on_signal_start(SignalId id, Time start, Time end, double rx_power_dbm,
                                           const OfdmMode& mode, std::uint64_t bytes, double u) {
  require_finite(rx_power_dbm, "rx_power_dbm");
  if (!(u >= 0.0 && u < 1.0)) throw std::invalid_argument("u must be a uniform in [0, 1)");
  advance(start);
  if (locked_ && !locking(start)) locked_.reset();  // it ended; its outcome comes at on_signal_end
  const double power_w = dbm_to_w(rx_power_dbm);
  Tracked f{id, start, end, power_w, rx_power_dbm, mode, bytes, u, Stage::detecting, false};
  StartDecision d = StartDecision::detecting;
  if (transmitting_at(start)) {
    f.stage = Stage::half_duplex;
    d = StartDecision::transmitting;
  } else if (rx_power_dbm < sensitivity_dbm_) {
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
  f.recognised = f.stage != Stage::below_sensitivity && rx_power_dbm >= config_.cca_sensitivity_dbm;
  interference_.add(id, start, end, power_w, f.stage != Stage::below_sensitivity);
  if (f.stage == Stage::detecting) next_deadline_ = std::min(next_deadline_, f.start + config_.preamble_detection_duration);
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

bool PhyReceiver::alone_ok(const Tracked& f) const {
  if (f.rssi_dbm < sensitivity_dbm_) return false;
  const double snr = f.power_w / interference_.noise_w();
  if (!preamble_detected(f.rssi_dbm, snr)) return false;
  if (config_.rule == DecisionRule::sinr_threshold) return ratio_to_db(snr) >= config_.sinr_threshold_db;
  return f.u < frame_success_alone(snr, f.end - f.start, f.mode, standard_, *model_).total();
}

RxOutcome PhyReceiver::on_signal_end(SignalId id, Time t) {
  advance(t);
  const std::size_t i = index_of(id);
  const Tracked f = frames_[i];
  RxOutcome out;
  out.id = id;
  out.rssi_dbm = f.rssi_dbm;
  out.bytes = f.bytes;
  // Only a frame the PHY locked onto is decoded: the SINR of any other (energy only, or
  // never locked) is not evaluated; the pass over the overlapping signals is most of a
  // dense channel's cost.
  // One pass gives the chunks of the whole frame: its minimum SINR, and the header's and
  // payload's success from the same chunks, clipped (interference.hpp).
  const bool was_locked = f.stage == Stage::locked || f.stage == Stage::header_failed || f.stage == Stage::captured_away;
  std::span<const SinrChunk> chunks;
  if (was_locked) chunks = interference_.sinr_chunks(id, f.start, f.end);
  out.min_sinr_db = was_locked ? ratio_to_db(min_sinr(chunks, f.power_w / interference_.noise_w()))
                               : std::numeric_limits<double>::quiet_NaN();
  const auto success = [&] { return frame_success(chunks, f.start, f.end, f.mode, standard_, *model_).total(); };
  switch (f.stage) {
    case Stage::half_duplex: out.reason = RxReason::half_duplex; break;
    case Stage::below_sensitivity: out.reason = RxReason::below_sensitivity; break;
    case Stage::locked: {
      double p;
      if (config_.rule == DecisionRule::error_model)
        p = success();
      else
        p = out.min_sinr_db >= config_.sinr_threshold_db ? 1.0 : 0.0;
      out.success_probability = p;
      if (f.u < p) {
        out.reason = RxReason::delivered;
      } else {
        out.reason = alone_ok(f) ? RxReason::collision : RxReason::below_sensitivity;
        out.detected = true;
      }
      break;
    }
    case Stage::header_failed:
      out.success_probability = success();
      out.reason = alone_ok(f) ? RxReason::collision : RxReason::below_sensitivity;
      break;
    case Stage::captured_away:
      out.reason = alone_ok(f) ? RxReason::collision : RxReason::below_sensitivity;
      break;
    case Stage::detecting:  // shorter than the detection window: never locked
    case Stage::busy:
    case Stage::lost_detection:
    case Stage::failed_detection:
      out.reason = alone_ok(f) ? RxReason::preamble_missed : RxReason::below_sensitivity;
      break;
  }
  if (locked_ == i) locked_.reset();
  frames_.erase(frames_.begin() + static_cast<std::ptrdiff_t>(i));
  if (locked_ && *locked_ > i) --*locked_;
  prune_to_pending();
  return out;
}

void PhyReceiver::prune_to_pending() {
  // Keep every signal that overlaps a frame still awaiting its outcome.
  Time horizon = now_;
  for (const auto& o : frames_) horizon = std::min(horizon, o.start);
  interference_.prune(horizon);
}

void PhyReceiver::on_energy_start(SignalId id, Time start, Time end, double rx_power_dbm, double rx_power_w) {
  require_finite(rx_power_dbm, "rx_power_dbm");
  if (!(rx_power_dbm < energy_only_below_dbm_))
    throw std::invalid_argument("on_energy_start: a signal at " + std::to_string(rx_power_dbm) +
                                " dBm may be decoded or recognised here (energy only below " +
                                std::to_string(energy_only_below_dbm_) + " dBm)");
  // What on_signal_start does for such a signal, without the frame's own bookkeeping: it
  // would be marked below_sensitivity (energy only) or go to the preamble detector
  // (windowed), which it could not pass.
  advance(start);
  if (locked_ && !locking(start)) locked_.reset();
  interference_.add_unique(id, start, end, rx_power_w, transmitting_at(start) || rx_power_dbm >= sensitivity_dbm_);
}

void PhyReceiver::on_energy_end(SignalId id, Time t) {
  // The signal may already be gone: an energy-only signal holds no frame's place, so a
  // prune at its end instant (another signal's end) drops it first.
  static_cast<void>(id);
  advance(t);
  prune_to_pending();
}

bool PhyReceiver::cca_busy(Time t) {
  advance(t);
  if (transmitting_at(t)) return true;
  if (locking(t)) return true;
  const Duration window = config_.preamble_detection_duration;
  for (const auto& f : frames_) {
    const bool in_window = config_.cca_after_detection && f.stage != Stage::below_sensitivity && t < f.start + window;
    if (!in_window && f.recognised && f.start <= t && t < f.end) return true;
  }
  // Energy detection. Most calls on a dense channel end here: the total of every signal
  // kept is below the threshold, so the energy at t is too.
  if (interference_.total_w() < ed_w_) return false;
  // The energy of the signals still in their detection window (cca_after_detection) does
  // not count yet; the windowed mark is "not below_sensitivity" of the frames and of the
  // energy-only signals alike, in the order they came.
  double hidden_w = 0;
  if (config_.cca_after_detection)
    for (const auto& s : interference_.signals())
      if (s.windowed && t < s.start + window && s.start <= t && t < s.end) hidden_w += s.power_w;
  return interference_.energy_w(t) - hidden_w >= ed_w_;
}

Time PhyReceiver::busy_until(Time t) {
  advance(t);
  Time at = t;
  for (;;) {
    Time next = at;
    if (transmitting_at(next)) next = tx_end_;
    if (locked_ && frames_[*locked_].end > next) next = frames_[*locked_].end;
    for (const auto& f : frames_)
      if (f.recognised && f.start <= next && next < f.end &&
          !(config_.cca_after_detection && next < f.start + config_.preamble_detection_duration))
        next = f.end;
    if (interference_.total_w() >= ed_w_) next = interference_.energy_below_at(ed_w_, next);
    if (next == at) return at;
    at = next;
  }
}

}  // namespace dmpc::netsim::phy

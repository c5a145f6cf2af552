#include "dmpc/netsim/phy/interference.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace dmpc::netsim::phy {

Interference::Interference(double noise_w) : noise_w_(noise_w) {
  if (!std::isfinite(noise_w) || noise_w <= 0) throw std::invalid_argument("noise_w must be finite and > 0");
  signals_.reserve(16);
  times_.reserve(34);
  chunks_.reserve(33);
}

void Interference::add(SignalId id, Time start, Time end, double power_w, bool windowed) {
  if (find(id)) throw std::invalid_argument("signal id " + std::to_string(id) + " is already on the air");
  add_unique(id, start, end, power_w, windowed);
}

void Interference::add_unique(SignalId id, Time start, Time end, double power_w, bool windowed) {
  if (end < start) throw std::invalid_argument("signal end must not be before its start");
  if (!std::isfinite(power_w) || power_w < 0) throw std::invalid_argument("signal power_w must be finite and >= 0");
  signals_.push_back({id, start, end, power_w, windowed});
  total_w_ += power_w;  // the in-order sum, extended by one term
  min_end_ = std::min(min_end_, end);
}

void Interference::prune(Time t) {
  if (t < min_end_) return;  // nothing ends by t
  std::erase_if(signals_, [t](const Signal& s) { return s.end <= t; });
  total_w_ = 0;
  min_end_ = Time::max();
  for (const auto& s : signals_) {
    total_w_ += s.power_w;
    min_end_ = std::min(min_end_, s.end);
  }
}

const Signal* Interference::find(SignalId id) const {
  for (const auto& s : signals_)
    if (s.id == id) return &s;
  return nullptr;
}

const Signal& Interference::get(SignalId id) const {
  const Signal* s = find(id);
  if (!s) throw std::invalid_argument("unknown signal id " + std::to_string(id));
  return *s;
}

double Interference::energy_w(Time t) const {
  double sum = 0;
  for (const auto& s : signals_)
    if (s.start <= t && t < s.end) sum += s.power_w;
  return sum;
}

double Interference::interference_before_w(Time t, SignalId exclude) const {
  double sum = 0;
  for (const auto& s : signals_)
    if (s.id != exclude && s.start < t && t <= s.end) sum += s.power_w;
  return sum;
}

Time Interference::energy_below_at(double threshold_w, Time t) {
  if (energy_w(t) < threshold_w) return t;
  // Energy only changes at a start or an end; the first such time after t where it is
  // below the threshold is the answer. Only an end can be that time: at a time where no
  // signal ends, the signals on the air are those of the change before it plus the ones
  // starting, a superset summed in the same order, so the energy is no lower (rounding is
  // monotone) and was not below then either (or t itself was not).
  times_.clear();
  for (const auto& s : signals_)
    if (s.end > t) times_.push_back(s.end);
  std::sort(times_.begin(), times_.end());
  for (Time c : times_)
    if (energy_w(c) < threshold_w) return c;
  return Time::max();  // only for threshold_w <= 0: never below
}

std::span<const SinrChunk> Interference::sinr_chunks(SignalId id, Time from, Time to) {
  const Signal& f = get(id);
  from = std::max(from, f.start);
  to = std::min(to, f.end);
  chunks_.clear();
  if (!(from < to)) return {};
  times_.clear();
  times_.push_back(from);
  times_.push_back(to);
  // Only the signals that overlap [from, to) can be active in a chunk: the chunk sums run
  // over them alone, in the order of signals_, so that each sum is the one a pass over
  // every signal gives, bit for bit (the others add nothing), at a cost of overlapping
  // signals x chunks instead of all signals x chunks.
  overlapping_.clear();
  for (const auto& s : signals_) {
    if (s.id == id || s.end <= from || s.start >= to) continue;
    overlapping_.push_back(&s);
    if (s.start > from) times_.push_back(s.start);
    if (s.end < to) times_.push_back(s.end);
  }
  std::sort(times_.begin(), times_.end());
  times_.erase(std::unique(times_.begin(), times_.end()), times_.end());
  for (std::size_t i = 0; i + 1 < times_.size(); ++i) {
    const Time a = times_[i];
    double other = 0;
    for (const Signal* s : overlapping_)
      if (s->start <= a && a < s->end) other += s->power_w;
    chunks_.push_back({a, times_[i + 1], f.power_w / (noise_w_ + other)});
  }
  return chunks_;
}

double Interference::min_sinr(SignalId id) {
  const Signal& f = get(id);
  return phy::min_sinr(sinr_chunks(id, f.start, f.end), f.power_w / noise_w_);
}

double min_sinr(std::span<const SinrChunk> chunks, double snr) {
  double m = std::numeric_limits<double>::infinity();
  for (const auto& c : chunks) m = std::min(m, c.sinr);
  return std::isinf(m) ? snr : m;  // a zero-length signal: its SNR
}

std::uint64_t bits_in(std::uint64_t rate_bps, Duration d) {
  if (d.ns() <= 0) return 0;
  const auto ns = static_cast<std::uint64_t>(d.ns());
  constexpr std::uint64_t kNsPerS = 1'000'000'000;
  // rate * (q + r / 1e9) without overflow for rates < 1.8e10 b/s.
  return rate_bps * (ns / kNsPerS) + rate_bps * (ns % kNsPerS) / kNsPerS;
}

double chunks_success(std::span<const SinrChunk> chunks, const OfdmMode& mode, const ErrorRateModel& model) {
  double p = 1.0;
  for (const auto& c : chunks)
    p *= model.chunk_success_rate(mode, c.sinr, bits_in(mode.data_rate_bps, c.end - c.start));
  return p;
}

double chunks_success(std::span<const SinrChunk> chunks, Time from, Time to, const OfdmMode& mode,
                      const ErrorRateModel& model) {
  double p = 1.0;
  for (const auto& c : chunks) {
    const Time a = std::max(c.start, from), b = std::min(c.end, to);
    if (a < b) p *= model.chunk_success_rate(mode, c.sinr, bits_in(mode.data_rate_bps, b - a));
  }
  return p;
}

FrameSuccess frame_success(std::span<const SinrChunk> frame_chunks, Time start, Time end, const OfdmMode& mode,
                           const OfdmStandard& standard, const ErrorRateModel& model) {
  const Time header_start = start + standard.timing.preamble;
  const Time payload_start = header_start + standard.timing.signal;
  FrameSuccess r;
  r.header = chunks_success(frame_chunks, header_start, std::min(payload_start, end), standard.header_mode(), model);
  r.payload = chunks_success(frame_chunks, payload_start, end, mode, model);
  return r;
}

FrameSuccess frame_success(Interference& interference, SignalId id, const OfdmMode& mode,
                           const OfdmStandard& standard, const ErrorRateModel& model) {
  const Signal* f = interference.find(id);
  if (!f) throw std::invalid_argument("unknown signal id " + std::to_string(id));
  const Time start = f->start, end = f->end;
  return frame_success(interference.sinr_chunks(id, start, end), start, end, mode, standard, model);
}

FrameSuccess frame_success_alone(double sinr, Duration duration, const OfdmMode& mode, const OfdmStandard& standard,
                                 const ErrorRateModel& model) {
  const Duration header = std::min(standard.timing.signal, std::max(Duration{}, duration - standard.timing.preamble));
  const Duration payload = std::max(Duration{}, duration - phy_header_duration(standard.timing));
  FrameSuccess r;
  const OfdmMode& h = standard.header_mode();
  r.header = model.chunk_success_rate(h, sinr, bits_in(h.data_rate_bps, header));
  r.payload = model.chunk_success_rate(mode, sinr, bits_in(mode.data_rate_bps, payload));
  return r;
}

}  // namespace dmpc::netsim::phy

#pragma once
// Per-receiver interference bookkeeping, as ns-3's InterferenceHelper
// (src/wifi/model/interference-helper.cc): every signal that reaches the receiver's
// antenna, decodable or not, is kept with its received power; the SINR of a frame of
// interest is piecewise constant between the starts and ends of the other signals:
//   SINR(chunk) = P_frame / (N + sum of P_other over the others on the air in the chunk),
// powers in W (they add in W, never in dB). A signal occupies [start, end): it is on the
// air at t iff start <= t < end, so one that ends when another starts does not overlap it.
//
// A frame's success probability is the product of the chunks' success rates, each chunk
// counting bits = floor(rate_bps * chunk duration) (ns-3: static_cast<uint64_t>(rate *
// duration.GetSeconds()); here in integer arithmetic, so 4 us at 6 Mb/s is 24 bits, not
// 23 when the double falls short), in two parts, as ns-3's OfdmPhy:
//   PHY header  only the SIGNAL field [start + preamble, start + preamble + SIGNAL), at the
//               standard's header mode (BPSK 1/2). The training preamble itself is not
//               decoded bit by bit: the preamble detection model judges it (reception.hpp).
//               ns-3: CalculatePhyHeaderPer(..., WIFI_PPDU_FIELD_NON_HT_HEADER).
//   payload     [start + preamble + SIGNAL, end) at the frame's mode (CalculatePayloadPer
//               with the whole PSDU as one window; no A-MPDU here).
//
// Cost: signals live in one small vector (a receiver hears a handful at a time); queries
// are O(n^2) in the number of live signals with no allocation once the scratch buffers
// have grown; prune() drops signals that can no longer matter.
#include <cstdint>
#include <span>
#include <vector>

#include "dmpc/core/time.hpp"
#include "dmpc/netsim/phy/error_rate.hpp"
#include "dmpc/netsim/phy/ofdm.hpp"

namespace dmpc::netsim::phy {

using SignalId = std::uint64_t;

struct Signal {
  SignalId id;
  Time start, end;  // [start, end)
  double power_w;
  // The receiver's own mark, kept for it (PhyReceiver: the signal went to the preamble
  // detector, so it is hidden from energy detection in its detection window).
  bool windowed = false;
};

struct SinrChunk {
  Time start, end;  // [start, end), end > start
  double sinr;      // linear
};

// Success probabilities of one frame's two parts; delivered with probability total().
struct FrameSuccess {
  double header = 1.0;
  double payload = 1.0;
  double total() const { return header * payload; }
};

class Interference {
 public:
  // noise_w > 0: the receiver's noise floor (thermal_noise_w), added to every chunk.
  explicit Interference(double noise_w);
  double noise_w() const { return noise_w_; }

  // Throws std::invalid_argument for end < start, a negative or non-finite power, or an id
  // already present.
  void add(SignalId id, Time start, Time end, double power_w, bool windowed = false);
  // add() without the search for a duplicate id, for a caller whose ids are unique by
  // construction (a medium's frame ids); the other checks stay.
  void add_unique(SignalId id, Time start, Time end, double power_w, bool windowed = false);
  // Forgets signals with end <= t (they cannot overlap anything from t on).
  void prune(Time t);
  const Signal* find(SignalId id) const;
  std::size_t size() const { return signals_.size(); }
  // The signals kept, in the order they were added.
  std::span<const Signal> signals() const { return signals_; }
  // The sum of every kept signal's power, added in the order of signals(): an upper bound,
  // bit for bit, of energy_w(t) at every t, since each of those sums adds a subset of the
  // same non-negative terms in the same order and rounding is monotone. So total_w() < x
  // proves energy_w(t) < x for all t without a pass over the signals.
  double total_w() const { return total_w_; }

  // Total received power at t (all signals on the air at t), W.
  double energy_w(Time t) const;
  // Power of the signals other than `exclude` on the air just before t (start < t <= end):
  // ns-3's CalculateNoiseInterferenceW at Now() = t, which counts the changes strictly
  // before now. Used for the preamble detection SNR at the end of the detection window.
  double interference_before_w(Time t, SignalId exclude) const;
  // The first time T >= t at which energy_w(T) < threshold_w, given the signals known now
  // (ns-3's GetEnergyDuration, as a time rather than a duration). t itself if already below.
  Time energy_below_at(double threshold_w, Time t);

  // The SINR chunks of signal `id` over [from, to) (clipped to the signal). The view is
  // valid until the next non-const call. Throws std::invalid_argument for an unknown id.
  std::span<const SinrChunk> sinr_chunks(SignalId id, Time from, Time to);
  // Minimum SINR over the whole signal (linear), for a threshold decision rule.
  double min_sinr(SignalId id);

 private:
  const Signal& get(SignalId id) const;
  double noise_w_;
  double total_w_ = 0;
  Time min_end_ = Time::max();  // the earliest end among signals_ (prune has nothing before it)
  std::vector<Signal> signals_;
  std::vector<Time> times_;         // scratch
  std::vector<SinrChunk> chunks_;   // scratch
  std::vector<const Signal*> overlapping_;  // scratch: the signals overlapping a sinr_chunks window
};

// The minimum SINR over a frame's chunks; `snr` (its SNR alone) when there are none.
double min_sinr(std::span<const SinrChunk> chunks, double snr);
// Bits sent in `d` at `rate_bps`: floor(rate_bps * d), exact.
std::uint64_t bits_in(std::uint64_t rate_bps, Duration d);
// Product over chunks of chunk_success_rate(mode, sinr, bits_in(mode rate, chunk)).
double chunks_success(std::span<const SinrChunk> chunks, const OfdmMode& mode, const ErrorRateModel& model);
// The same over the part [from, to) of a wider run of chunks (a whole frame's): each chunk
// clipped to the window. These are the chunks sinr_chunks(id, from, to) gives (the same
// boundaries inside the window, the same SINR, computed at the same chunk start over the
// same signals), so the product is the same bit for bit, with one pass for both parts.
double chunks_success(std::span<const SinrChunk> chunks, Time from, Time to, const OfdmMode& mode,
                      const ErrorRateModel& model);
// Header and payload success from the chunks of the whole frame [start, end) of `standard`.
FrameSuccess frame_success(std::span<const SinrChunk> frame_chunks, Time start, Time end, const OfdmMode& mode,
                           const OfdmStandard& standard, const ErrorRateModel& model);
// Header and payload success of signal `id` sent in `mode` under `standard`, as above.
FrameSuccess frame_success(Interference& interference, SignalId id, const OfdmMode& mode,
                           const OfdmStandard& standard, const ErrorRateModel& model);
// The same for a frame of `duration` alone at a constant SINR (no interference).
FrameSuccess frame_success_alone(double sinr_linear, Duration duration, const OfdmMode& mode,
                                 const OfdmStandard& standard, const ErrorRateModel& model);

}  // namespace dmpc::netsim::phy

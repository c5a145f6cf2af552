#pragma once
// One node's PHY receiver: a state machine driven by calls, with no Simulation inside. The
// medium calls on_signal_start / on_signal_end for every signal that reaches this node
// (in non-decreasing time order), on_tx_start when the node transmits; the MAC asks
// cca_busy / busy_until. It follows ns-3's PhyEntity and OfdmPhy (src/wifi/model/
// phy-entity.cc, ofdm-phy.cc, read in ns-3.40) with ThresholdPreambleDetectionModel and
// SimpleFrameCaptureModel, for the 802.11 OFDM PHY of clause 17, in INET's steps:
//
//   arrival     on_signal_start(..., u): the signal's power is added to the interference
//               (always, whatever happens to the frame; ns-3's SpectrumWifiPhy does the
//               same, YansWifiChannel drops a signal below the sensitivity before the
//               PHY), then
//                 transmitting now                   -> half_duplex (dropped, ns-3 TXING)
//                 rx power < sensitivity             -> below_sensitivity (energy only)
//                 locked onto a frame, capture rule  -> captured: the locked frame is
//                                                       dropped, the new one is listened to
//                 locked onto a frame, otherwise     -> busy: dropped (ns-3 RXING /
//                                                       BUSY_DECODING_PREAMBLE)
//                 not locked                         -> detecting
//               The sensitivity is rx_sensitivity_dbm per 20 MHz, as ns-3 normalises it:
//               rx_sensitivity_dbm + 10 log10(width / 20 MHz) (-104 dBm at 10 MHz).
//   listening   preamble detection: at start + preamble_detection_duration (4 us), among
//               the frames still detecting only the strongest (ties: the earliest) may
//               lock on, and it does iff rssi >= preamble_min_rssi_dbm (-82) and
//               SNR >= preamble_snr_threshold_db (4), SNR = P / (N + interference just
//               before that instant). When it locks, every other detecting frame is dropped;
//               a weaker frame whose window ends first is dropped (ns-3 picks maxEvent).
//   reception   locked from detection on. At start + preamble + SIGNAL the PHY header is
//               judged (error_model rule only): it passes iff u < P_header over the SIGNAL
//               field; if not, the lock is released there (ns-3: L_SIG_FAILURE, ABORT) and
//               the receiver may sync to a later frame. The lock is also lost to a capture
//               or to on_tx_start.
//   interference, SNIR, decision   on_signal_end(id, t): the SINR chunks over the frame
//               (interference.hpp) and the decision rule:
//                 error_model      delivered iff u < P_header * P_payload. ns-3 draws the
//                                  header and the payload separately; one uniform u with
//                                  "header ok iff u < P_header" and "delivered iff
//                                  u < P_header P_payload" has the same joint law, so
//                                  the caller's single keyed draw decides both.
//                 sinr_threshold   delivered iff min SINR over the frame >= sinr_threshold_db
//                                  (no header step; u is not used).
//
// Capture (ns-3 SimpleFrameCaptureModel, used only when capture_enabled; ns-3's
// WifiPhyHelper installs no frame capture model by default, hence false here): a new
// frame arriving at t while frame L is locked takes over iff
//     t <= time L's preamble was detected + capture_window   (FrameCaptureModel::IsInCaptureWindow)
//  && t <= L.start + capture_window                           (CaptureNewFrame)
//  && rx_dbm(new) > rx_dbm(L) + capture_margin_db             (strict, margin 5 dB)
// with capture_window = 16 us. The new frame then goes through preamble detection like any
// other (ns-3: AbortCurrentReception(FRAME_CAPTURE_PACKET_SWITCH), StartPreambleDetectionPeriod).
//
// Outcomes (RxReason), decided at on_signal_end, the first that applies:
//   half_duplex        the node was transmitting when the frame started, or started to
//                      transmit while listening to / locked onto it.
//   below_sensitivity  the frame would be lost even alone: rx power < the sensitivity, or
//                      its preamble would fail detection with noise only, or the rule fails
//                      with noise only (error_model: u >= P_alone, with the same u).
//   delivered          locked to the end and the rule succeeds.
//   collision          it would have succeeded alone but failed because of interference:
//                      its header or payload failed, or it was captured away.
//   preamble_missed    it would have succeeded alone but was never locked onto: it arrived
//                      while another frame was locked and did not capture it, it lost the
//                      detection window to a stronger preamble, or its preamble SNR fell
//                      below the threshold because of interference.
// `detected` (the MAC's EIFS trigger, ns-3's NotifyRxEndError) is true only for a frame
// whose header passed and whose payload then failed; a header failure or a capture aborts
// the reception without it, as in ns-3 (802.11-2016 10.3.2.3.7 would also count a
// PHY-RXEND error on the header; ns-3 does not, and neither do we).
//
// Timing ties: internal deadlines (end of a detection window, end of the SIGNAL field) at
// time <= t run before a call at t, so a signal that starts exactly when a window closes
// is not in that window. A locked frame stops locking at its end even if its
// on_signal_end comes after another call at the same time.
//
// CCA (17.3.10.6, ns-3's PhyEntity::GetCcaIndication): busy while transmitting, while a
// frame is locked, while the total energy is >= cca_ed_threshold_dbm (-62), and while a
// recognised Wi-Fi frame is on the air: one that reached the PHY (at or above the
// sensitivity) with rx power >= cca_sensitivity_dbm (-82, ns-3's CcaSensitivity), whether
// locked, dropped or lost to half duplex. ns-3 holds that last kind busy until the total
// energy drops below -82 dBm; we hold it until the frame ends, which differs only when
// other signals keep the sum above -82 dBm after it.
//
// Departures from ns-3, all deliberate: the CCA rule just above; a frame counts as
// recognised from its first instant (ns-3: after its 4 us detection window; with
// cca_after_detection, as ns-3: neither recognised nor counted for energy detection before
// start + preamble_detection_duration; busy_until still counts its energy from its start,
// which matters only when another cause keeps the medium busy into those 4 us); one spatial
// stream, no A-MPDU, no channel bonding; bits per chunk are floored in integer arithmetic
// (interference.hpp).
//
// How a medium drives one receiver per node, for a frame (src, seq) heard at node dst:
//   rx_dbm = tx_dbm - path_loss.loss_db(d) - shadowing.loss_db(src, dst)
//            + 10 log10(fading.power_gain({seed, src, dst, seq}))
//   u      = LinkDraw{seed, src, dst, seq}.uniform("phy.rx")
//   phy[dst].on_signal_start(id, t0 + delay, t0 + delay + airtime, rx_dbm, mode, bytes, u)
//   ... at the end: phy[dst].on_signal_end(id, t_end) -> RxOutcome (delivered or a reason)
// and phy[src].on_tx_start(t0, t0 + airtime) for the sender itself. The outcome depends
// only on the calls, never on wall clock or container order.
//
// Invariants: calls come in non-decreasing time (else std::invalid_argument); every
// started signal is ended exactly once; memory stays bounded by the signals on the air.
#include <cstdint>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include "dmpc/core/time.hpp"
#include "dmpc/netsim/phy/error_rate.hpp"
#include "dmpc/netsim/phy/interference.hpp"
#include "dmpc/netsim/phy/ofdm.hpp"
#include "dmpc/netsim/phy/units.hpp"

namespace dmpc::netsim::phy {

enum class DecisionRule : std::uint8_t { error_model, sinr_threshold };

// ns-3's defaults (3.37..3.40) where it has one (WifiPhy, ThresholdPreambleDetectionModel,
// SimpleFrameCaptureModel, FrameCaptureModel attributes).
struct PhyConfig {
  double tx_power_dbm = 16.0206;          // WifiPhy TxPowerStart/End (40 mW); for the medium
  double noise_figure_db = 7.0;           // WifiPhy RxNoiseFigure
  double rx_sensitivity_dbm = -101.0;     // WifiPhy RxSensitivity, per 20 MHz
  double cca_ed_threshold_dbm = -62.0;    // WifiPhy CcaEdThreshold
  double cca_sensitivity_dbm = -82.0;     // WifiPhy CcaSensitivity (recognised Wi-Fi frames)
  double preamble_snr_threshold_db = 4.0; // ThresholdPreambleDetectionModel Threshold
  double preamble_min_rssi_dbm = -82.0;   // ThresholdPreambleDetectionModel MinimumRssi
  Duration preamble_detection_duration = Duration::nanoseconds(4'000);  // WifiPhy PreambleDetectionDuration
  bool capture_enabled = false;           // ns-3 installs no frame capture model by default
  // false: a recognised frame holds CCA busy from its first instant (and its energy counts
  // for energy detection at once). true: as ns-3, whose PHY tells the MAC nothing while a
  // Wi-Fi preamble is in its detection window: a frame (not below the sensitivity) counts
  // for CCA only from start + preamble_detection_duration, so a station whose access falls
  // in those 4 us transmits and collides (docs/CHANNEL_VALIDATION.md: cluster_40_100_rand).
  // The medium must then sense again at that instant (radio.cpp does). On by default: it
  // is ns-3's behaviour and a real radio's (a CCA takes microseconds to notice a signal);
  // false counts a frame from its first instant (dmpcsim traffic --cca-at-signal-start).
  bool cca_after_detection = true;
  double capture_margin_db = 5.0;         // SimpleFrameCaptureModel Margin
  Duration capture_window = Duration::nanoseconds(16'000);  // FrameCaptureModel CaptureWindow
  DecisionRule rule = DecisionRule::error_model;
  double sinr_threshold_db = 10.0;        // only for DecisionRule::sinr_threshold
};

// What on_signal_start did with the frame (the arrival step above): detecting = listening
// to its preamble; captured = it took over the locked frame and is now detecting; busy =
// dropped, another frame is locked; below_sensitivity = energy only; transmitting = half
// duplex.
enum class StartDecision : std::uint8_t { detecting, captured, busy, below_sensitivity, transmitting };
enum class RxReason : std::uint8_t { delivered, collision, below_sensitivity, half_duplex, preamble_missed };
std::string_view to_string(StartDecision d);
std::string_view to_string(RxReason r);

struct RxOutcome {
  SignalId id = 0;
  RxReason reason = RxReason::below_sensitivity;
  bool detected = false;             // header passed, payload failed: the MAC defers EIFS
  double rssi_dbm = 0;
  double min_sinr_db = 0;            // over the whole frame, with interference; NaN for a frame never locked onto (not evaluated)
  double success_probability = 0;    // under the rule with interference for a frame that was locked
                                     // (header * payload); 0 for one never locked
  std::uint64_t bytes = 0;           // as given at the start
};

class PhyReceiver {
 public:
  // The error model is shared (it is stateless); throws std::invalid_argument for a null
  // model or a non-finite setting.
  PhyReceiver(const PhyConfig& config, const OfdmStandard& standard, std::shared_ptr<const ErrorRateModel> model);

  // A signal of `bytes` sent in `mode` reaches the antenna over [start, end) at rx_power_dbm.
  // u: the caller's keyed uniform in [0, 1) for this frame at this receiver (e.g.
  // LinkDraw{seed, src, dst, seq}.uniform("phy.rx")); it decides header and payload.
  StartDecision on_signal_start(SignalId id, Time start, Time end, double rx_power_dbm, const OfdmMode& mode,
                                std::uint64_t bytes, double u);
  // This node transmits over [start, end): whatever it was receiving is lost.
  void on_tx_start(Time start, Time end);
  // The signal ends at t (its end as given): its outcome.
  RxOutcome on_signal_end(SignalId id, Time t);

  // Energy only. A signal weaker than energy_only_below_dbm() can never lock, capture or be
  // recognised here: its outcome is below_sensitivity or half_duplex, and its only effect on
  // anything else is its power (interference, energy detection). A caller that does not need
  // its outcome (the medium, for a node the frame is not addressed to) may hand it in with
  // on_energy_start / on_energy_end instead: every other frame's outcome, cca_busy and
  // busy_until are then bit for bit what on_signal_start / on_signal_end would give
  // (tests/netsim_phy_test.cpp, EnergyOnly.*), at the cost of an interference entry alone.
  // -infinity (no signal qualifies) with capture on and a negative capture margin.
  double energy_only_below_dbm() const { return energy_only_below_dbm_; }
  // rx_power_w: dbm_to_w(rx_power_dbm), which a caller that keeps it need not recompute.
  // The id must be new here; unlike on_signal_start's, that is not checked (it costs a pass
  // over the signals, and an energy-only signal is never looked up again).
  // Throws std::invalid_argument for a signal at or above energy_only_below_dbm().
  void on_energy_start(SignalId id, Time start, Time end, double rx_power_dbm, double rx_power_w);
  void on_energy_start(SignalId id, Time start, Time end, double rx_power_dbm) {
    on_energy_start(id, start, end, rx_power_dbm, dbm_to_w(rx_power_dbm));
  }
  void on_energy_end(SignalId id, Time t);

  // Transmitting, or a frame locked, or energy >= cca_ed_threshold_dbm, or a recognised
  // frame on the air (see CCA above).
  bool cca_busy(Time t);
  // The first time >= t at which cca_busy would turn false given the signals known now and
  // the current lock (a lock that may still come, or a header that may still fail, is not
  // foreseen).
  Time busy_until(Time t);

  std::optional<SignalId> locked() const;
  // Signals kept for interference and frames awaiting their end (bounded by what is on
  // the air plus what overlaps a pending frame).
  std::size_t signals_tracked() const { return interference_.size(); }
  std::size_t frames_pending() const { return frames_.size(); }
  double noise_w() const { return interference_.noise_w(); }
  const PhyConfig& config() const { return config_; }

 private:
  enum class Stage : std::uint8_t { detecting, locked, busy, lost_detection, failed_detection, header_failed,
                                    captured_away, half_duplex, below_sensitivity };
  struct Tracked {
    SignalId id;
    Time start, end;
    double power_w, rssi_dbm;
    OfdmMode mode;
    std::uint64_t bytes;
    double u;
    Stage stage;
    bool recognised;  // holds CCA busy while on the air
    bool header_checked = false;
  };

  // Runs the internal deadlines due by t. Inline for the common case, on a dense channel
  // most calls: nothing due before next_deadline_.
  void advance(Time t) {
    if (t < now_) throw_time_order();
    if (t < next_deadline_) {
      now_ = t;
      return;
    }
    run_deadlines(t);
  }
  [[noreturn]] static void throw_time_order();
  void run_deadlines(Time t);
  void end_detection(std::size_t i, Time at);
  void end_header(std::size_t i);
  bool locking(Time t) const;
  bool preamble_detected(double rssi_dbm, double snr) const;
  bool alone_ok(const Tracked& f) const;
  std::size_t index_of(SignalId id) const;
  bool transmitting_at(Time t) const { return tx_start_ <= t && t < tx_end_; }
  // Forgets the signals that cannot overlap a frame still awaiting its outcome.
  void prune_to_pending();

  PhyConfig config_;
  OfdmStandard standard_;
  std::shared_ptr<const ErrorRateModel> model_;
  Interference interference_;
  double ed_w_;
  double sensitivity_dbm_;  // normalised to the channel width
  double energy_only_below_dbm_;
  std::vector<Tracked> frames_;  // arrival order
  std::optional<std::size_t> locked_;
  Time now_{};
  Time next_deadline_ = Time::max();  // a lower bound of the earliest pending deadline (advance)
  Time last_detected_{};
  Time tx_start_{}, tx_end_{};
};

}  // namespace dmpc::netsim::phy

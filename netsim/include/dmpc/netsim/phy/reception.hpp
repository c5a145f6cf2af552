#pragma once
// One node's PHY receiver: a state machine driven by calls, with no Simulation inside. The
// medium calls on_signal_start / on_signal_end for every signal that reaches this node
// (in non-decreasing time order), on_tx_start when the node transmits; the MAC asks
// cca_busy / busy_until. It follows ns-3's PhyEntity (src/wifi/model/phy-entity.cc,
// ns-3.37..3.40) with ThresholdPreambleDetectionModel and SimpleFrameCaptureModel, for the
// 802.11 OFDM PHY of clause 17, and INET's reception steps:
//
//   arrival     on_signal_start: the signal's power is added to the interference
//               (always, whatever happens to the frame), then
//                 transmitting now                   -> half_duplex (dropped)
//                 rx power < rx_sensitivity_dbm      -> below_sensitivity (energy only;
//                                                       ns-3's WifiPhy "too weak to process")
//                 locked onto a frame, capture rule  -> captured: the locked frame is
//                                                       dropped, the new one is listened to
//                 locked onto a frame, otherwise     -> busy: dropped (ns-3 RXING /
//                                                       BUSY_DECODING_PREAMBLE)
//                 not locked                         -> detecting
//   listening   preamble detection: at start + preamble_detection_duration (4 us), among
//               the frames still detecting only the strongest (ties: the earliest) may
//               lock on, and it does iff rssi >= preamble_min_rssi_dbm (-82) and
//               SNR >= preamble_snr_threshold_db (4), SNR = P / (N + interference just
//               before that instant). When it locks, every other detecting frame is dropped;
//               a weaker frame whose window ends first is dropped (ns-3 picks maxEvent).
//   reception   locked from detection to the frame's end; the lock is lost to a capture
//               or to on_tx_start.
//   interference, SNIR, decision   on_signal_end(id, t, u): the SINR chunks over the
//               frame (interference.hpp) and the decision rule:
//                 error_model      delivered iff u < P_header * P_payload (ns-3 draws the
//                                  header and the payload separately; one uniform u in
//                                  [0, 1) compared with the product has the same law);
//                 sinr_threshold   delivered iff min SINR over the frame >= sinr_threshold_db.
//
// Capture (ns-3 SimpleFrameCaptureModel, used only when capture_enabled; ns-3's
// YansWifiPhyHelper installs no frame capture model by default, hence false here): a new
// frame arriving at t while frame L is locked takes over iff
//     t <= time L's preamble was detected + capture_window   (FrameCaptureModel::IsInCaptureWindow)
//  && t <= L.start + capture_window                           (CaptureNewFrame)
//  && rx_dbm(new) > rx_dbm(L) + capture_margin_db             (strict, margin 5 dB)
// with capture_window = 16 us. The new frame then goes through preamble detection like any
// other (ns-3: AbortCurrentReception(FRAME_CAPTURE_PACKET_SWITCH), StartPreambleDetectionPeriod).
//
// Outcomes (RxReason), decided at on_signal_end with the caller's uniform u, in this order:
//   half_duplex        the node was transmitting when the frame started, or started to
//                      transmit while listening to / locked onto it.
//   below_sensitivity  the frame would be lost even alone: rx power < rx_sensitivity_dbm,
//                      or its preamble would fail detection with noise only, or the rule
//                      fails with noise only (error_model: u >= P_alone, the same u).
//   delivered          locked to the end and the rule succeeds.
//   collision          it would have succeeded alone but failed because of interference:
//                      locked to the end and the rule failed, or captured away.
//   preamble_missed    it would have succeeded alone but was never locked onto: it arrived
//                      while another frame was locked and did not capture it, it lost the
//                      detection window to a stronger preamble, or its preamble SNR fell
//                      below the threshold because of interference.
// `detected` (the MAC's EIFS trigger, ns-3's RxEndError) is true only for a frame that was
// locked to its end and then not delivered.
//
// Timing ties: internal deadlines (end of a detection window) at time <= t run before a
// call at t, so a signal that starts exactly when a window closes is not in that window.
// A locked frame stops locking at its end even if its on_signal_end comes after another
// call at the same time.
//
// Departures from ns-3, all deliberate: a PHY header (SIGNAL) failure is decided at the
// frame's end, so the receiver stays locked until then (ns-3 unlocks at the header's end
// and may sync to another frame); CCA has only the energy-detection threshold and the lock
// (ns-3.37+ also holds CCA busy at -82 dBm "CCA sensitivity" for an undecodable but
// recognised PPDU); one spatial stream, no A-MPDU, no channel bonding.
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

namespace dmpc::netsim::phy {

enum class DecisionRule : std::uint8_t { error_model, sinr_threshold };

// ns-3.37's defaults where it has one (WifiPhy, ThresholdPreambleDetectionModel,
// SimpleFrameCaptureModel, FrameCaptureModel attributes).
struct PhyConfig {
  double tx_power_dbm = 16.0206;          // WifiPhy TxPowerStart/End (40 mW); for the medium
  double noise_figure_db = 7.0;           // WifiPhy RxNoiseFigure
  double rx_sensitivity_dbm = -101.0;     // WifiPhy RxSensitivity
  double cca_ed_threshold_dbm = -62.0;    // WifiPhy CcaEdThreshold
  double preamble_snr_threshold_db = 4.0; // ThresholdPreambleDetectionModel Threshold
  double preamble_min_rssi_dbm = -82.0;   // ThresholdPreambleDetectionModel MinimumRssi
  Duration preamble_detection_duration = Duration::nanoseconds(4'000);  // WifiPhy PreambleDetectionDuration
  bool capture_enabled = false;           // ns-3 installs no frame capture model by default
  double capture_margin_db = 5.0;         // SimpleFrameCaptureModel Margin
  Duration capture_window = Duration::nanoseconds(16'000);  // FrameCaptureModel CaptureWindow
  DecisionRule rule = DecisionRule::error_model;
  double sinr_threshold_db = 10.0;        // only for DecisionRule::sinr_threshold
};

enum class StartDecision : std::uint8_t { detecting, captured, busy, below_sensitivity, transmitting };
enum class RxReason : std::uint8_t { delivered, collision, below_sensitivity, half_duplex, preamble_missed };
std::string_view to_string(StartDecision d);
std::string_view to_string(RxReason r);

struct RxOutcome {
  SignalId id = 0;
  RxReason reason = RxReason::below_sensitivity;
  bool detected = false;             // locked to the end, not delivered: the MAC defers EIFS
  double rssi_dbm = 0;
  double min_sinr_db = 0;            // over the whole frame, with interference
  double success_probability = 0;    // under the rule with interference; 0 if never locked to the end
  std::uint64_t bytes = 0;           // as given at the start
};

class PhyReceiver {
 public:
  // The error model is shared (it is stateless); throws std::invalid_argument for a null
  // model or a non-finite setting.
  PhyReceiver(const PhyConfig& config, const OfdmStandard& standard, std::shared_ptr<const ErrorRateModel> model);

  // A signal of `bytes` sent in `mode` reaches the antenna over [start, end) at rx_power_dbm.
  StartDecision on_signal_start(SignalId id, Time start, Time end, double rx_power_dbm, const OfdmMode& mode,
                                std::uint64_t bytes);
  // This node transmits over [start, end): whatever it was receiving is lost.
  void on_tx_start(Time start, Time end);
  // The signal ends at t (its end as given); u is the caller's keyed uniform in [0, 1).
  RxOutcome on_signal_end(SignalId id, Time t, double u);

  // Energy >= cca_ed_threshold_dbm, or a frame locked, or transmitting.
  bool cca_busy(Time t);
  // The first time >= t at which cca_busy would turn false given the signals known now and
  // the current lock (a frame still in its detection window counts by its energy only).
  Time busy_until(Time t);

  std::optional<SignalId> locked() const;
  double noise_w() const { return interference_.noise_w(); }
  const PhyConfig& config() const { return config_; }

 private:
  enum class Stage : std::uint8_t { detecting, locked, busy, lost_detection, failed_detection, captured_away,
                                    half_duplex, below_sensitivity };
  struct Tracked {
    SignalId id;
    Time start, end;
    double power_w, rssi_dbm;
    OfdmMode mode;
    std::uint64_t bytes;
    Stage stage;
  };

  void advance(Time t);
  void end_detection(std::size_t i, Time at);
  bool locking(Time t) const;
  bool preamble_detected(double rssi_dbm, double snr) const;
  bool alone_ok(const Tracked& f, double u) const;
  std::size_t index_of(SignalId id) const;

  PhyConfig config_;
  OfdmStandard standard_;
  std::shared_ptr<const ErrorRateModel> model_;
  Interference interference_;
  double ed_w_;
  std::vector<Tracked> frames_;  // arrival order
  std::optional<std::size_t> locked_;
  Time now_{};
  Time last_detected_{};
  Time tx_start_{}, tx_end_{};
};

}  // namespace dmpc::netsim::phy

#pragma once
// Deterministic large-scale path loss: a loss in dB (positive = weaker) as a function of
// the transmitter-receiver distance in metres. The medium computes
//   rx_dbm = tx_dbm - path_loss.loss_db(d) - shadowing_db + 10 log10(fading_gain).
//
// Each model ports one ns-3 class of src/propagation/model/propagation-loss-model.cc
// (read in ns-3.40; these functions predate 3.37), including their behaviour at short range:
//   FriisPathLoss        FriisPropagationLossModel: L = -10 log10(lambda^2 / (16 pi^2 d^2 L_sys)),
//                        lambda = c / f, c = 299792458 m/s; d <= 0 gives min_loss_db; the
//                        result is max(L, min_loss_db). ns-3's SystemLoss is a linear
//                        factor (default 1); here it is given in dB (default 0 dB = 1).
//   LogDistancePathLoss  LogDistancePropagationLossModel: L = L0 + 10 n log10(d / d0) for
//                        d > d0, and exactly L0 for d <= d0 (ns-3 returns the reference
//                        loss below the reference distance, not 0 dB and not an
//                        extrapolation). ns-3's defaults: n = 3, d0 = 1 m, L0 = 46.6777 dB
//                        (Friis at 1 m and 5.15 GHz).
//   TwoRayGroundPathLoss TwoRayGroundPropagationLossModel: d <= min_distance_m (ns-3's
//                        MinDistance, default 0.5 m) gives 0 dB; d <= dCross =
//                        4 pi ht hr / lambda gives Friis (with the system loss, without a
//                        minimum loss); beyond, L = -10 log10(ht^2 hr^2 / (d^4 L_sys)).
//                        The antenna heights are fixed per model (ns-3 takes the nodes'
//                        z + HeightAboveZ); our nodes live in the plane.
//
// Invariants: constructors refuse impossible parameters with std::invalid_argument naming
// the field; loss_db refuses a negative or non-finite distance the same way.
#include <memory>

namespace dmpc::netsim::phy {

inline constexpr double kSpeedOfLight = 299792458.0;  // m/s, as ns-3

class PathLoss {
 public:
  virtual ~PathLoss() = default;
  // Loss in dB over `distance_m` >= 0 metres.
  double loss_db(double distance_m) const;

 private:
  virtual double do_loss_db(double distance_m) const = 0;
};

class FriisPathLoss final : public PathLoss {
 public:
  explicit FriisPathLoss(double frequency_hz, double system_loss_db = 0.0, double min_loss_db = 0.0);
  double wavelength_m() const { return lambda_; }

 private:
  double do_loss_db(double d) const override;
  double lambda_, system_loss_linear_, min_loss_db_;
};

class LogDistancePathLoss final : public PathLoss {
 public:
  // exponent >= 1 (free space is 2), reference_distance_m > 0, reference_loss_db finite.
  LogDistancePathLoss(double exponent, double reference_distance_m, double reference_loss_db);

 private:
  double do_loss_db(double d) const override;
  double exponent_, d0_, l0_db_;
};

class TwoRayGroundPathLoss final : public PathLoss {
 public:
  TwoRayGroundPathLoss(double frequency_hz, double height_tx_m, double height_rx_m, double system_loss_db = 0.0,
                       double min_distance_m = 0.5);
  // Below this distance the model is Friis.
  double crossover_distance_m() const { return d_cross_; }

 private:
  double do_loss_db(double d) const override;
  double lambda_, ht_, hr_, system_loss_linear_, min_distance_, d_cross_;
};

}  // namespace dmpc::netsim::phy

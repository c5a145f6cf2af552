#include "dmpc/netsim/phy/path_loss.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "dmpc/netsim/phy/units.hpp"

namespace dmpc::netsim::phy {
namespace {
void require(bool ok, const char* field, const char* what) {
  if (!ok) throw std::invalid_argument(std::string(field) + " " + what);
}
void require_positive(double v, const char* field) {
  require(std::isfinite(v) && v > 0, field, "must be finite and > 0");
}
void require_finite(double v, const char* field) { require(std::isfinite(v), field, "must be finite"); }
constexpr double kPi = std::numbers::pi;
}  // namespace

double PathLoss::loss_db(double distance_m) const {
  require(std::isfinite(distance_m) && distance_m >= 0, "distance_m", "must be finite and >= 0");
  return do_loss_db(distance_m);
}

FriisPathLoss::FriisPathLoss(double frequency_hz, double system_loss_db, double min_loss_db) {
  require_positive(frequency_hz, "frequency_hz");
  require_finite(system_loss_db, "system_loss_db");
  require_finite(min_loss_db, "min_loss_db");
  lambda_ = kSpeedOfLight / frequency_hz;
  system_loss_linear_ = db_to_ratio(system_loss_db);
  min_loss_db_ = min_loss_db;
}

double FriisPathLoss::do_loss_db(double d) const {
  if (d <= 0) return min_loss_db_;
  const double loss = -10.0 * std::log10(lambda_ * lambda_ / (16.0 * kPi * kPi * d * d * system_loss_linear_));
  return std::max(loss, min_loss_db_);
}

LogDistancePathLoss::LogDistancePathLoss(double exponent, double reference_distance_m, double reference_loss_db)
    : exponent_(exponent), d0_(reference_distance_m), l0_db_(reference_loss_db) {
  require(std::isfinite(exponent) && exponent >= 1, "exponent", "must be finite and >= 1");
  require_positive(reference_distance_m, "reference_distance_m");
  require_finite(reference_loss_db, "reference_loss_db");
}

double LogDistancePathLoss::do_loss_db(double d) const {
  if (d <= d0_) return l0_db_;
  return l0_db_ + 10.0 * exponent_ * std::log10(d / d0_);
}

TwoRayGroundPathLoss::TwoRayGroundPathLoss(double frequency_hz, double height_tx_m, double height_rx_m,
                                           double system_loss_db, double min_distance_m) {
  require_positive(frequency_hz, "frequency_hz");
  require_positive(height_tx_m, "height_tx_m");
  require_positive(height_rx_m, "height_rx_m");
  require_finite(system_loss_db, "system_loss_db");
  require(std::isfinite(min_distance_m) && min_distance_m >= 0, "min_distance_m", "must be finite and >= 0");
  lambda_ = kSpeedOfLight / frequency_hz;
  ht_ = height_tx_m;
  hr_ = height_rx_m;
  system_loss_linear_ = db_to_ratio(system_loss_db);
  min_distance_ = min_distance_m;
  d_cross_ = 4.0 * kPi * ht_ * hr_ / lambda_;
}

double TwoRayGroundPathLoss::do_loss_db(double d) const {
  if (d <= min_distance_) return 0.0;
  if (d <= d_cross_) {
    const double t = kPi * d;
    return -10.0 * std::log10(lambda_ * lambda_ / (16.0 * t * t * system_loss_linear_));
  }
  const double h = ht_ * hr_;
  const double d2 = d * d;
  return -10.0 * std::log10(h * h / (d2 * d2 * system_loss_linear_));
}

}  // namespace dmpc::netsim::phy

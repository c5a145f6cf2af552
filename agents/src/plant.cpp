// The robot's plant: its state integrated under the applied theta, sampled as state records.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "robot_trace.hpp"

namespace dmpc::agents {

// A state or an applied theta that is NaN or infinite ends the run (its process fails, and
// the run with it): nothing computed from it would mean anything, convergence least.
void Robot::fail_non_finite(Time t, const char* what, const std::string& detail) const {
  throw std::runtime_error("robot " + std::to_string(id_) + " went non-finite at t = " + format_fixed(t.seconds(), 6) +
                           " s: " + what +
                           " is not finite (" + detail + ")");
}

void Robot::advance_plant(Time t) {
  const Duration seg = t - plant_t_;
  if (seg.ns() <= 0) return;
  // A full period uses the configured dt in seconds, exactly as the ideal team loop does;
  // a partial one (theta changed mid-period) gets proportionally fewer substeps.
  const bool full = seg == timing_.dt;
  const double len = full ? timing_.dt_s : seg.seconds();
  const int sub = full ? timing_.plant_substeps
                       : std::max(1, static_cast<int>(std::lround(timing_.plant_substeps * len / timing_.dt_s)));
  x_ = integrate_plant(curve_, cfg_.field, timing_.plant_integrator, x_, applied_, len, sub);
  phi_ = curve_.phi(x_);
  if (!std::isfinite(x_.x()) || !std::isfinite(x_.y()) || !std::isfinite(phi_))
    fail_non_finite(t, "its state", "x = (" + robot_num(x_.x()) + ", " + robot_num(x_.y()) + "), phi = " + robot_num(phi_) +
                           " after integrating theta = (" + robot_num(applied_.x()) + ", " + robot_num(applied_.y()) + ")");
  plant_t_ = t;
  medium_.set_position(node_, {x_.x(), x_.y()});
  trace_plant();
}

void Robot::trace_plant() {
  emit(trace::PlantStep{.robot = id_, .x = x_.x(), .y = x_.y(), .theta1 = applied_.x(), .theta2 = applied_.y(), .phi = phi_});
}

void Robot::record_state(Time t) { states_.push_back({t.seconds(), id_, x_, applied_, phi_}); }

}  // namespace dmpc::agents

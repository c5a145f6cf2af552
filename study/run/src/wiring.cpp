#include "dmpc/run/wiring.hpp"

namespace dmpc::study {

std::unique_ptr<agents::Curve> make_curve(const RunConfig& rc) {
  return agents::CurveRegistry::instance().make(rc.curve_name, rc.curve_params);
}

std::unique_ptr<agents::Robot> make_robot(Simulation& sim, netsim::Transport& medium, TraceSink& trace,
                                          const agents::Curve& curve, const RunConfig& rc, int id) {
  agents::RobotTiming timing = rc.timing;
  timing.team = rc.start.size();  // the receive path's bounds (a re-driven robot's medium is smaller)
  return std::make_unique<agents::Robot>(sim, medium, trace, id, curve, rc.controller, solver_factory(rc), timing,
                                         rc.start[static_cast<std::size_t>(id)]);
}

}  // namespace dmpc::study

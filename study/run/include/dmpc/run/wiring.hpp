#pragma once
// The robot wiring of a run, shared by `run` (runner.cpp) and the replays: the scenario's
// curve and a robot (with the scenario's solver_factory) built from them. Both build their robots here,
// so that a replayed robot is the robot that ran.
#include <memory>

#include "dmpc/agents/robot.hpp"
#include "dmpc/scenario/scenario.hpp"

namespace dmpc::study {

// The scenario's curve (the registry's model with the scenario's parameters).
std::unique_ptr<agents::Curve> make_curve(const RunConfig& rc);

// Robot `id` of the scenario, at its start position, on `medium`, tracing into `trace`.
std::unique_ptr<agents::Robot> make_robot(Simulation& sim, netsim::Transport& medium, TraceSink& trace,
                                          const agents::Curve& curve, const RunConfig& rc, int id);

}  // namespace dmpc::study

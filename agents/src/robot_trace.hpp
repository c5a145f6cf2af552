#pragma once
// Robot::emit, shared by the robot's source files (robot.cpp, cycle_phases.cpp, plant.cpp):
// a trace record of a kind of core/trace_kinds.hpp, stamped with the simulation's now().
#include <string>

#include "dmpc/agents/robot.hpp"
#include "dmpc/core/format.hpp"
#include "dmpc/core/trace_kinds.hpp"

namespace dmpc::agents {

template <class Kind>
void Robot::emit(const Kind& k) {
  trace_.record(trace::to_record(k, sim_.now()));
}

// A number for a failure message.
inline std::string robot_num(double v) { return format_number(v, 6); }

}  // namespace dmpc::agents

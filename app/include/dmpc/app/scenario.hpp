#pragma once
// Loading and validating scenario files (text-format dmpc.scenario.Scenario).
//
// Every error names its origin: "FILE:LINE:COL: field.path: message" for a field written
// in the file, "--set field.path=VALUE: message" for an override, "FILE: field.path:
// message" for a field left at its default. Errors are ScenarioError (exit status 2).
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <google/protobuf/text_format.h>

#include "dmpc/agents/robot.hpp"
#include "dmpc/netsim/medium.hpp"
#include "scenario.pb.h"

namespace dmpc::app {

class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The whole file; throws ScenarioError "PATH: cannot open the WHAT".
std::string read_text_file(const std::string& path, const std::string& what);

// Parses text-format `text` into `msg`, recording field locations into `tree`; a syntax
// error throws ScenarioError "SOURCE:LINE:COL: message".
void parse_text_format(const std::string& text, const std::string& source, google::protobuf::Message& msg,
                       google::protobuf::TextFormat::ParseInfoTree& tree);

struct Override {
  std::string path;   // e.g. network.loss.p, faults[0].t_s, curve.params.a
  std::string value;  // text-format value; messages as {...}
};
Override parse_override(const std::string& arg);  // "path=value"

// Everything the runner needs, validated and with defaults filled in.
struct RunConfig {
  std::string name;
  std::string source;        // the file name, for messages
  std::string scenario_text; // the effective scenario (after overrides), text format
  std::uint64_t seed = 0;
  double duration_s = 60;
  std::string curve_name;
  agents::CurveParams curve_params;
  std::vector<agents::Vec2> start;
  double robot_radius = 0.3;
  agents::ControllerConfig controller;
  std::string solver = "newton";
  agents::SolverOptions solver_options;
  agents::RobotTiming timing;
  netsim::MediumConfig medium;
  struct Fault {
    double t_s;
    std::string kind;
    int a, b;
    bool one_way;
    std::vector<int> group;  // partition: group per robot
  };
  std::vector<Fault> faults;
};

// Reads, applies overrides (in order), validates. Throws ScenarioError.
RunConfig load_scenario(const std::string& path, const std::vector<Override>& overrides = {},
                        const std::uint64_t* seed_override = nullptr);
// The same from text already in memory (`source` names it in errors).
RunConfig load_scenario_text(const std::string& text, const std::string& source,
                             const std::vector<Override>& overrides = {}, const std::uint64_t* seed_override = nullptr);

// The ideal-network team loop's configuration for the same scenario (for the
// equivalence test and the ideal baseline).
agents::TeamConfig team_config(const RunConfig& rc);

}  // namespace dmpc::app

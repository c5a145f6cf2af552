#pragma once
// Loading and validating scenario files (text-format dmpc.scenario.Scenario).
//
// The scenario is parsed once, here, into typed configs (enums and variants, no strings
// that are parsed again at run time), and validated once, in one pass before anything
// runs: every number finite and in its documented range, every duration a whole number
// of nanoseconds, every derived count (cycles, prediction steps) bounded, every field
// that the selected model would ignore refused (docs/SCENARIOS.md lists each field with
// its default, unit and valid range).
//
// Every error names its origin: "FILE:LINE:COL: field.path: message" for a field written
// in the file, "--set PATH: field.path: message" for a value set by an override (PATH=VALUE
// when the override itself cannot be applied), "FILE:
// field.path: message" for a field left at its default. Errors are ScenarioError (exit
// status 2); field() gives the path without parsing the message.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <google/protobuf/text_format.h>

#include "dmpc/agents/robot.hpp"
#include "dmpc/scenario/placement.hpp"
#include "dmpc/netsim/medium.hpp"
#include "scenario.pb.h"

namespace dmpc::study {

class ScenarioError : public std::runtime_error {
 public:
  explicit ScenarioError(const std::string& what, std::string field = {}, std::vector<std::string> blamed_sets = {})
      : std::runtime_error(what), field_(std::move(field)), blamed_sets_(std::move(blamed_sets)) {}
  // The scenario field the error is about, e.g. "network.loss.p" or "faults[0].t_s";
  // empty for an error that concerns no field (a syntax error, an unreadable file).
  const std::string& field() const { return field_; }
  // The paths of the --set overrides that the error blames (as given to --set, e.g.
  // "network.loss.model"); empty when the error is the file's.
  const std::vector<std::string>& blamed_sets() const { return blamed_sets_; }

 private:
  std::string field_;
  std::vector<std::string> blamed_sets_;
};

// Input files larger than this are refused (so `dmpcsim run /dev/zero` ends).
inline constexpr std::size_t kMaxInputBytes = 16u << 20;

// The whole file; throws ScenarioError "PATH: cannot open the WHAT", "PATH: is a
// directory, not a WHAT", or "PATH: the WHAT is larger than N bytes".
std::string read_text_file(const std::string& path, const std::string& what, std::size_t max_bytes = kMaxInputBytes);

// Parses text-format `text` into `msg`, recording field locations into `tree`; a syntax
// error throws ScenarioError "SOURCE:LINE:COL: message".
void parse_text_format(const std::string& text, const std::string& source, google::protobuf::Message& msg,
                       google::protobuf::TextFormat::ParseInfoTree& tree);

struct Override {
  std::string path;   // e.g. network.loss.p, faults[0].t_s, curve.params.a
  std::string value;  // text-format value; messages as {...}; a string field takes a bare word
};
Override parse_override(const std::string& arg);  // "path=value"

// How a scenario is loaded. The documented limits (docs/SCENARIOS.md, "Limits": robots,
// admm.n_max, duration, cycles, prediction steps, plant substeps, faults) are refused
// unless allow_large, which raises them to what memory and the integer clock permit.
struct LoadOptions {
  bool allow_large = false;                  // dmpcsim --allow-large
  std::size_t max_file_bytes = kMaxInputBytes;
};

enum class SolverBackend { newton, ipopt };
std::string_view to_string(SolverBackend b);

enum class FaultKind { link_down, link_up, node_crash, node_restart, partition, heal };
std::string_view to_string(FaultKind k);

// Everything the runner needs, validated and with defaults filled in.
// The largest seed: SQLite's integers (the event log's run.seed, a sweep's runs.seed) are
// signed 64-bit, so that a seed above 2^63 - 1 would read back negative.
inline constexpr std::uint64_t kMaxSeed = 9223372036854775807ull;

struct RunConfig {
  std::string name;
  std::string source;        // the file name, for messages
  std::string scenario_text; // the effective scenario (after overrides), text format
  std::uint64_t seed = 0;
  double duration_s = 60;
  std::string curve_name;
  agents::CurveParams curve_params;
  std::vector<agents::Vec2> start;  // the placement's positions, robot i at start[i]
  Placement placement;              // how `start` was made (for reports; start is authoritative)
  double robot_radius = 0.3;
  agents::ControllerConfig controller;
  SolverBackend solver_backend = SolverBackend::newton;
  agents::SolverOptions solver_options;
  agents::RobotTiming timing;
  netsim::MediumConfig medium;
  struct Fault {
    double t_s;
    Duration t;              // t_s, exactly in nanoseconds
    FaultKind kind;
    int a, b;
    bool one_way;
    std::vector<int> group;  // partition: group per robot
  };
  std::vector<Fault> faults;
  // Combinations that are valid but make a study meaningless or suspicious (e.g. a range
  // below 2r, a waiting window shorter than the latency). The command prints them on
  // stderr and copies them into the summary's `warnings`.
  std::vector<std::string> warnings;
};

// The path that load_scenario reads from standard input (errors name it <stdin>).
inline constexpr std::string_view kStdinPath = "-";

// Reads (with a size cap; kStdinPath: standard input), applies overrides (in order),
// validates. Throws ScenarioError.
RunConfig load_scenario(const std::string& path, const std::vector<Override>& overrides = {},
                        const std::uint64_t* seed_override = nullptr, const LoadOptions& options = {});
// The same from text already in memory (`source` names it in errors).
RunConfig load_scenario_text(const std::string& text, const std::string& source,
                             const std::vector<Override>& overrides = {}, const std::uint64_t* seed_override = nullptr,
                             const LoadOptions& options = {});
// The text that load_scenario reads from `path` (kStdinPath: standard input), with its
// checks: a size cap, and an empty or blank input refused. Throws ScenarioError.
std::string read_scenario_file(const std::string& path, const LoadOptions& options = {});
// The name load_scenario gives `path` in errors: the path itself, or <stdin>.
std::string scenario_source(const std::string& path);

// The solver factory for robots of this scenario.
std::function<std::unique_ptr<agents::Solver>()> solver_factory(const RunConfig& rc);

// The ideal-network team loop's configuration for the same scenario (for the
// equivalence test and the ideal baseline).
agents::TeamConfig team_config(const RunConfig& rc);

}  // namespace dmpc::study

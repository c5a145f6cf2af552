#pragma once
// The run summary: a RunResult as the message dmpc.summary.Summary (proto/summary.proto,
// its one declaration), written and read as JSON with protobuf's JSON mapping, and its
// metrics found by walking the message's descriptor (for sweeps).
//
// JSON mapping (docs/SUMMARY.md): original field names, every field printed, 64-bit
// integers as strings, a "none" (no collision, never converged) as an absent field, and
// other non-finite numbers as "NaN", "Infinity" or "-Infinity".
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "dmpc/run/runner.hpp"
#include "summary.pb.h"

namespace dmpc::study {

summary::Summary to_summary(const RunResult& r);

// What was run, as the command knows it (the summary's `provenance`). The version and
// revision come from the command (app/), which is built with them; this library is not.
struct Provenance {
  std::vector<std::string> overrides;  // --set PATH=VALUE, in order
  std::string scenario_text;           // the effective scenario (RunConfig::scenario_text)
  std::string origin = "run";          // run, network-from-log or live
  std::string version, revision;
};
// The largest effective scenario text copied into the summary; a larger one is named by
// its hash only (the --db log keeps every text: run.scenario_text).
inline constexpr std::size_t kSummaryScenarioTextMax = 8192;
// Sets s.provenance from `p`: the overrides, the scenario text's FNV-1a hash (and the text
// when at most kSummaryScenarioTextMax bytes), the origin, version and revision.
void set_provenance(summary::Summary& s, const Provenance& p);
// The FNV-1a 64-bit hash of `text` as 16 hex digits (the summary's scenario_fnv1a).
std::string fnv1a_hex(std::string_view text);

// The JSON text of a summary (pretty-printed, ends with a newline).
std::string summary_json(const summary::Summary& s);
std::string summary_json(const RunResult& r);
// Parses summary JSON; throws std::runtime_error "SOURCE: not a run summary (why)".
summary::Summary parse_summary_json(const std::string& json, const std::string& source);

// The differences of two summaries' reproducible parts (every field but the measured
// wall-clock ones, dmpc.summary.wall_clock, at any depth, and the provenance: how the run
// was started, not what it did), as text ("" if none).
std::string reproducible_differences(const summary::Summary& a, const summary::Summary& b);

// A readable summary for the terminal.
std::string summary_text(const RunResult& r);
// The shared wireless channel's part (summary_channel.cpp): the summary's `channel`
// message and the terminal's `channel` line ("" on the ideal channel).
void set_channel(summary::Summary& s, const RunResult& r);
std::string channel_text(const RunResult& r);
// A time as the terminal texts print it: two decimals ("29.80", "0.10", "1234.50").
std::string seconds_text(double t);

// The metrics of a summary, in field order, by their dotted field path (e.g.
// messages.dropped.random_loss): every singular numeric field that is neither marked
// not_metric nor wall_clock. A field with presence that is absent, or a value that is
// not finite, is NaN (missing). Each derived 0/1 metric follows the field it derives
// from: `collided` (collisions > 0) and `converged` (convergence_time_s present).
std::vector<std::pair<std::string, double>> summary_metrics(const summary::Summary& s);
// The names summary_metrics() gives, in its order.
const std::vector<std::string>& summary_metric_names();
// Whether a metric is a 0/1 rate (aggregated with the Wilson interval).
bool is_rate_metric(const std::string& name);

}  // namespace dmpc::study

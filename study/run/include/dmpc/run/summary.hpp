#pragma once
// The run summary: a RunResult as the message dmpc.summary.Summary (proto/summary.proto,
// its one declaration), written and read as JSON with protobuf's JSON mapping, and its
// metrics found by walking the message's descriptor (for sweeps).
//
// JSON mapping (docs/SUMMARY.md): original field names, every field printed, 64-bit
// integers as strings, a "none" (no collision, never converged) as an absent field, and
// other non-finite numbers as "NaN", "Infinity" or "-Infinity".
#include <string>
#include <utility>
#include <vector>

#include "dmpc/run/runner.hpp"
#include "summary.pb.h"

namespace dmpc::study {

summary::Summary to_summary(const RunResult& r);

// The JSON text of a summary (pretty-printed, ends with a newline).
std::string summary_json(const summary::Summary& s);
std::string summary_json(const RunResult& r);
// Parses summary JSON; throws std::runtime_error "SOURCE: not a run summary (why)".
summary::Summary parse_summary_json(const std::string& json, const std::string& source);

// The differences of two summaries' reproducible parts (every field but the measured
// wall-clock ones, dmpc.summary.wall_clock, at any depth), as text ("" if none).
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

#pragma once
// Private to the scenario loader: where a field was written (Locator) and the value rules
// that every section's conversion uses (Check). The only place that turns a bad value into
// a ScenarioError, so every refusal has the same form and names the same origin.
#include <google/protobuf/text_format.h>

#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "dmpc/scenario/scenario.hpp"
#include "dmpc/core/time.hpp"

namespace dmpc::study::detail {

// A field path: names, each with an element index (-1: none).
using Path = std::vector<std::pair<std::string, int>>;
Path P(std::initializer_list<const char*> names);
Path at(Path p, const char* name, int index = -1);
std::string dotted(const Path& p);

// The limits that LoadOptions::allow_large lifts (docs/SCENARIOS.md, "Limits").
struct Limits {
  double robots, n_max, duration_s, cycles, prediction_steps, plant_substeps, faults, neighbor_hold_cycles;
};
Limits limits(bool allow_large);

class Locator {
 public:
  Locator(std::string source, const google::protobuf::TextFormat::ParseInfoTree* tree, std::vector<Override> overrides)
      : source_(std::move(source)), tree_(tree), overrides_(std::move(overrides)) {}

  // Throws ScenarioError about the first path, blamed on the first of `paths` that an
  // override set (a value derived from several fields is blamed on the one the user
  // changed on the command line), else on where the first path was written.
  [[noreturn]] void fail(std::initializer_list<Path> paths, const std::string& msg) const;
  [[noreturn]] void fail(const Path& path, const std::string& msg) const { fail({path}, msg); }

  // True if the field was written: in the file, or by an override of it or of a message
  // around it. Proto3 scalars have no presence, so this is how "set explicitly" is told
  // from "left at the default" for them.
  bool written(const Path& path) const;

  const std::string& source() const { return source_; }

 private:
  std::vector<std::string> blamed(const std::string& field) const;
  bool file_location(const Path& path, bool whole, int& line, int& col) const;

  std::string source_;
  const google::protobuf::TextFormat::ParseInfoTree* tree_;
  std::vector<Override> overrides_;
};

// Value rules. Ranges are closed unless the bound is named open; every number must be
// finite. Each check returns the value it accepted.
class Check {
 public:
  explicit Check(const Locator& L) : L_(L) {}
  enum Bound { closed, open };
  double real(const Path& p, double v, double lo, double hi, const char* unit, Bound lo_b = closed, Bound hi_b = closed) const;
  // A count (integer-valued) in [lo, hi]; `limit` names the documented limit that
  // allow_large lifts, for the message.
  std::int64_t count(const Path& p, double v, double lo, double hi, const char* what, bool is_limit) const;
  // Seconds that convert exactly to integer nanoseconds, in [lo, hi] s.
  Duration duration(const Path& p, double s, double lo, double hi, Bound lo_b = closed) const;
  // A field that the selected model or kind ignores must not be set.
  void unused(const Path& p, bool set, const std::string& because, const std::string& hint) const;
  // The same, ignored because of the field `cause` (blamed if an override set it: --set
  // robots.start over a file's robots.count names the --set).
  void unused(const Path& p, bool set, const std::string& because, const std::string& hint, const Path& cause) const;
  const Locator& loc() const { return L_; }

 private:
  const Locator& L_;
};

// The sections of the conversion, in the order convert() runs them (each may read what
// an earlier one filled in: robots need the radius, faults the robot count and duration).
void convert_run(const scenario::Scenario& sc, const Check& C, const Limits& lim, RunConfig& rc);
void convert_curve(const scenario::Scenario& sc, const Check& C, RunConfig& rc);
void convert_robots(const scenario::Robots& rb, const Check& C, const Limits& lim, RunConfig& rc);
void convert_controller(const scenario::Controller& c, const Check& C, const Limits& lim, RunConfig& rc);
void convert_solver(const scenario::Scenario& sc, const Check& C, const Limits& lim, RunConfig& rc);
void convert_timing(const scenario::Timing& t, const Check& C, const Limits& lim, RunConfig& rc);
void convert_network(const scenario::Network& n, const Check& C, RunConfig& rc);
// network.channel (scenario_channel.cpp); after timing, called by convert_network.
void convert_channel(const scenario::Network& n, const Check& C, RunConfig& rc);
void convert_faults(const scenario::Scenario& sc, const Check& C, const Limits& lim, RunConfig& rc);
void collect_warnings(const scenario::Scenario& sc, const Check& C, RunConfig& rc);

// All sections: the one validation pass. Throws ScenarioError.
RunConfig convert(const scenario::Scenario& sc, const Locator& L, const LoadOptions& options);

// The value formatted for a message, shortest round trip ("0.1", "nan", "1e+300").
std::string num(double v);

// One enum from its names; "" is the default (the first). Refuses others, listing them.
template <class E>
E choose(const Check& C, const Path& p, const std::string& v, std::initializer_list<std::pair<const char*, E>> names) {
  if (v.empty()) return names.begin()->second;
  std::string list;
  for (const auto& [n, e] : names) {
    if (v == n) return e;
    list += (list.empty() ? "" : ", ") + std::string(n);
  }
  C.loc().fail(p, "'" + v + "' is not one of " + list);
}

}  // namespace dmpc::study::detail

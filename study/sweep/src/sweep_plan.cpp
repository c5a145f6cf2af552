// Sweep plans: a sweep file expanded into its runs, each run's scenario validated before
// any runs (dmpc/sweep/sweep.hpp, docs/SWEEPS.md).
#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "dmpc/core/format.hpp"
#include "dmpc/run/summary.hpp"
#include "dmpc/scenario/format.hpp"
#include "dmpc/sweep/sweep.hpp"
#include "sweep.pb.h"
#include "sweep_dir.hpp"

namespace dmpc::study {

namespace pb = google::protobuf;
namespace fs = std::filesystem;
using sweep_dir::column_name;

namespace {


// "FILE:LINE:COL: " for a field of the sweep (top level, or of axes[i]); "FILE: " if the
// field was not written.
class SweepLocator {
 public:
  SweepLocator(std::string source, const pb::TextFormat::ParseInfoTree* tree) : source_(std::move(source)), tree_(tree) {}
  std::string at(const char* field, int index = -1) const { return where(tree_, sweep::Sweep::descriptor(), field, index); }
  std::string at_axis(int axis, const char* field, int index = -1) const {
    const pb::FieldDescriptor* f = sweep::Sweep::descriptor()->FindFieldByName("axes");
    const pb::TextFormat::ParseInfoTree* t = tree_->GetTreeForNested(f, axis);
    if (!t) return at("axes", axis);
    const std::string w = where(t, sweep::Axis::descriptor(), field, index);
    return w == source_ + ": " ? at("axes", axis) : w;
  }

 private:
  std::string where(const pb::TextFormat::ParseInfoTree* t, const pb::Descriptor* d, const char* field, int index) const {
    const pb::FieldDescriptor* f = d->FindFieldByName(field);
    if (t && f) {
      auto loc = t->GetLocation(f, f->is_repeated() ? std::max(index, 0) : -1);
      // An element of a list written [a, b, ...] has no location of its own after the
      // first: name the list's.
      if (loc.line < 0 && f->is_repeated() && index > 0) loc = t->GetLocation(f, 0);
      if (loc.line >= 0) return source_ + ":" + std::to_string(loc.line + 1) + ":" + std::to_string(loc.column + 1) + ": ";
    }
    return source_ + ": ";
  }
  std::string source_;
  const pb::TextFormat::ParseInfoTree* tree_;
};

// Twelve significant digits: from + i * step without the last-bit noise (0.30000000000000004).
std::string range_value(double v) { return format_number(v, 12); }

// Axis i of the sweep, its values expanded and checked.
// An axis value's label when none is given: the value, but a string value bare (the
// text-format value "\"gilbert_elliott\"" labels its runs gilbert_elliott in
// results.sqlite and results.csv, not with its quotes).
std::string default_label(const std::string& value) {
  const bool literal = value.size() >= 2 && (value.front() == '"' || value.front() == '\'') && value.back() == value.front();
  if (!literal) return value;
  std::string bare;
  pb::io::Tokenizer::ParseString(value, &bare);
  return bare;
}

SweepAxis read_axis(const sweep::Axis& a, int i, const SweepLocator& L) {
  const std::string at = "axes[" + std::to_string(i) + "]";
  SweepAxis ax;
  ax.field = a.field();
  if (ax.field.empty()) throw ScenarioError(L.at("axes", i) + at + ".field: missing (a scenario field path, e.g. network.loss.p)");
  if (ax.field == "live" || ax.field.rfind("live.", 0) == 0)
    throw ScenarioError(L.at_axis(i, "field") + at + ".field: " + ax.field +
                        " changes nothing in a sweep: its runs are dmpcsim run, which ignores the live section (docs/SCENARIOS.md)");
  const bool has_range = a.has_range();
  if (has_range && a.values_size() > 0) throw ScenarioError(L.at_axis(i, "range") + at + ": give values or range, not both");
  if (has_range) {
    const auto& r = a.range();
    if (!(r.step() > 0)) throw ScenarioError(L.at_axis(i, "range") + at + ".range.step: must be positive");
    if (!(r.to() >= r.from())) throw ScenarioError(L.at_axis(i, "range") + at + ".range: to must not be below from");
    const double n = std::floor((r.to() - r.from()) / r.step() * (1 + 1e-9) + 1e-9);
    if (n > 100000) throw ScenarioError(L.at_axis(i, "range") + at + ".range: more than 100000 values");
    for (int k = 0; k <= static_cast<int>(n); ++k) ax.values.push_back(range_value(r.from() + k * r.step()));
  } else {
    for (const auto& v : a.values()) ax.values.push_back(v);
  }
  if (ax.values.empty()) throw ScenarioError(L.at("axes", i) + at + ": no values (give values or range)");
  if (a.labels_size() > 0 && a.labels_size() != static_cast<int>(ax.values.size()))
    throw ScenarioError(L.at_axis(i, "labels") + at + ".labels: " + std::to_string(a.labels_size()) + " labels for " +
                        std::to_string(ax.values.size()) + " values");
  for (std::size_t k = 0; k < ax.values.size(); ++k)
    ax.labels.push_back(a.labels_size() > 0 ? a.labels(static_cast<int>(k)) : default_label(ax.values[k]));
  ax.name = a.name().empty() ? column_name(ax.field) : a.name();
  if (column_name(ax.name) != ax.name)
    throw ScenarioError(L.at_axis(i, "name") + at + ".name: '" + ax.name + "' is not a column name (letters, digits, _)");
  ax.zip = a.zip();
  ax.unit = a.unit();
  return ax;
}

void read_axes(SweepPlan& plan, const sweep::Sweep& sw, const SweepLocator& L) {
  std::set<std::string> names;
  for (int i = 0; i < sw.axes_size(); ++i) {
    SweepAxis ax = read_axis(sw.axes(i), i, L);
    if (!names.insert(ax.name).second)
      throw ScenarioError(L.at_axis(i, "name") + "axes[" + std::to_string(i) + "].name: '" + ax.name +
                          "' is used by another axis; name one of them");
    plan.axes.push_back(std::move(ax));
  }
  for (const auto& m : sweep_metric_names())
    if (names.count(column_name(m)))
      throw ScenarioError(plan.source + ": an axis is named '" + column_name(m) + "', like a metric; rename it");
}

// Dimensions: a lone axis, or a zip group (in order of first appearance).
std::vector<std::vector<std::size_t>> dimensions(const SweepPlan& plan, const SweepLocator& L) {
  std::vector<std::vector<std::size_t>> dims;
  std::map<std::string, std::size_t> group_dim;
  for (std::size_t i = 0; i < plan.axes.size(); ++i) {
    const std::string& z = plan.axes[i].zip;
    if (z.empty()) {
      dims.push_back({i});
    } else if (auto it = group_dim.find(z); it != group_dim.end()) {
      const std::size_t first = dims[it->second].front();
      if (plan.axes[i].values.size() != plan.axes[first].values.size())
        throw ScenarioError(L.at_axis(static_cast<int>(i), "zip") + "axes[" + std::to_string(i) + "]: zip group '" + z + "' has " +
                            std::to_string(plan.axes[first].values.size()) + " values in axes[" + std::to_string(first) +
                            "] but " + std::to_string(plan.axes[i].values.size()) + " here; zipped axes advance together");
      dims[it->second].push_back(i);
    } else {
      group_dim[z] = dims.size();
      dims.push_back({i});
    }
  }
  return dims;
}

// The sweep's fixed overrides (`set`), in order.
std::vector<Override> fixed_overrides(const sweep::Sweep& sw, const SweepLocator& L) {
  std::vector<Override> fixed;
  for (int i = 0; i < sw.set_size(); ++i) {
    try {
      fixed.push_back(parse_override(sw.set(i)));
    } catch (const ScenarioError& e) {
      throw ScenarioError(L.at("set", i) + "set[" + std::to_string(i) + "]: " + e.what());
    }
  }
  return fixed;
}

void read_seeds(SweepPlan& plan, const sweep::Sweep& sw, const SweepLocator& L, const std::vector<Override>& fixed) {
  if (sw.seed_list_size() > 0 && sw.has_seeds()) throw ScenarioError(L.at("seeds") + "seeds: give seeds or seed_list, not both");
  // The base scenario's seed (after the fixed overrides) starts the seed sequence.
  std::uint64_t base_seed = 0;
  try {
    base_seed = load_scenario_text(plan.base_text, plan.base_source, fixed).seed;
  } catch (const ScenarioError& e) {
    throw ScenarioError(L.at("base") + "base: " + e.what());
  }
  if (sw.seed_list_size() > 0) {
    std::set<std::uint64_t> seen;
    for (int i = 0; i < sw.seed_list_size(); ++i) {
      if (sw.seed_list(i) > kMaxSeed)
        throw ScenarioError(L.at("seed_list", i) + "seed_list[" + std::to_string(i) + "]: seed " + std::to_string(sw.seed_list(i)) +
                            " is above 9223372036854775807 (2^63 - 1: the results store seeds as signed 64-bit integers)");
      if (!seen.insert(sw.seed_list(i)).second)
        throw ScenarioError(L.at("seed_list", i) + "seed_list[" + std::to_string(i) + "]: seed " + std::to_string(sw.seed_list(i)) +
                            " is listed twice");
      plan.seeds.push_back(sw.seed_list(i));
    }
    return;
  }
  const std::uint32_t n = sw.has_seeds() ? sw.seeds() : 1;
  if (n == 0) throw ScenarioError(L.at("seeds") + "seeds: must be at least 1");
  // The same bound as the combinations' (expand): the seeds are listed before any run.
  if (n > 1000000) throw ScenarioError(L.at("seeds") + "seeds: " + std::to_string(n) + " is more than a million seeds");
  if (base_seed > kMaxSeed - (n - 1))  // base_seed <= kMaxSeed: the base scenario was checked
    throw ScenarioError(L.at("seeds") + "seeds: " + std::to_string(n) + " seeds from the base scenario's seed " + std::to_string(base_seed) +
                        " would pass 9223372036854775807 (2^63 - 1, the largest seed)");
  for (std::uint32_t k = 0; k < n; ++k) plan.seeds.push_back(base_seed + k);
}

void read_metrics(SweepPlan& plan, const sweep::Sweep& sw, const SweepLocator& L) {
  const auto& known = sweep_metric_names();
  // A metric by its field path (messages.dropped.random_loss) or by its column name in the
  // results (messages_dropped_random_loss).
  const auto column = [](std::string s) {
    std::replace(s.begin(), s.end(), '.', '_');
    return s;
  };
  for (int i = 0; i < sw.metrics_size(); ++i) {
    std::string m = sw.metrics(i);
    for (const auto& k : known)
      if (k != m && column(k) == m) m = k;
    if (std::find(known.begin(), known.end(), m) == known.end()) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      throw ScenarioError(L.at("metrics", i) + "metrics[" + std::to_string(i) + "]: unknown metric '" + m + "' (metrics: " + list + ")");
    }
    if (std::find(plan.metrics.begin(), plan.metrics.end(), m) != plan.metrics.end())
      throw ScenarioError(L.at("metrics", i) + "metrics[" + std::to_string(i) + "]: '" + sw.metrics(i) + "' is listed twice");
    plan.metrics.push_back(m);
  }
  if (plan.metrics.empty()) plan.metrics = known;
}

// Where a run's scenario error points: at the value of the axis that the error blames,
// if one does (the error names the override "--set FIELD=..."), else at the sweep file.
// Where a refused run's error points in the sweep file: the axis whose --set the
// scenario error blames (ScenarioError::blamed_sets), else the sweep file itself.
std::string blamed_location(const ScenarioError& e, const SweepPlan& plan, const sweep::Sweep& sw, const SweepLocator& L,
                            const std::vector<std::size_t>& value) {
  for (std::size_t a = 0; a < plan.axes.size(); ++a) {
    const std::string& f = plan.axes[a].field;
    if (std::find(e.blamed_sets().begin(), e.blamed_sets().end(), f) != e.blamed_sets().end()) {
      const bool listed = plan.axes[a].values.size() == static_cast<std::size_t>(sw.axes(static_cast<int>(a)).values_size());
      return L.at_axis(static_cast<int>(a), listed ? "values" : "range", static_cast<int>(value[a]));
    }
  }
  return plan.source + ": ";
}

// Combination c's runs, one per seed, each with its scenario validated.
void add_runs(SweepPlan& plan, std::size_t c, const std::vector<std::size_t>& value, const std::vector<Override>& ov,
              const std::string& desc, const sweep::Sweep& sw, const SweepLocator& L) {
  for (const std::uint64_t seed : plan.seeds) {
    PlannedRun r;
    r.index = plan.runs.size();
    r.combination = c;
    r.seed = seed;
    r.value = value;
    try {
      r.scenario_text = load_scenario_text(plan.base_text, plan.base_source, ov, &r.seed).scenario_text;
    } catch (const ScenarioError& e) {
      throw ScenarioError(blamed_location(e, plan, sw, L, value) + "combination " + std::to_string(c) + " (" +
                          (desc.empty() ? "no axes" : desc) + ", seed " + std::to_string(r.seed) + "): " + e.what());
    }
    plan.runs.push_back(std::move(r));
  }
}

// Expansion: combinations in row-major order over the dimensions, seeds innermost.
void expand(SweepPlan& plan, const std::vector<std::vector<std::size_t>>& dims, const std::vector<Override>& fixed,
            const sweep::Sweep& sw, const SweepLocator& L) {
  std::size_t combos = 1;
  for (const auto& d : dims) {
    combos *= plan.axes[d.front()].values.size();
    if (combos > 1000000) throw ScenarioError(plan.source + ": more than a million combinations");
  }
  plan.combinations = combos;
  std::vector<std::size_t> digit(dims.size(), 0);
  for (std::size_t c = 0; c < combos; ++c) {
    std::vector<std::size_t> value(plan.axes.size());
    std::vector<Override> ov = fixed;
    std::string desc;
    for (std::size_t d = 0; d < dims.size(); ++d)
      for (std::size_t a : dims[d]) {
        value[a] = digit[d];
        ov.push_back({plan.axes[a].field, plan.axes[a].values[digit[d]]});
        desc += (desc.empty() ? "" : ", ") + plan.axes[a].name + "=" + plan.axes[a].labels[digit[d]];
      }
    add_runs(plan, c, value, ov, desc, sw, L);
    for (std::size_t d = dims.size(); d-- > 0;) {  // the last dimension varies fastest
      if (++digit[d] < plan.axes[dims[d].front()].values.size()) break;
      digit[d] = 0;
    }
  }
}

// The plan of a parsed sweep (`tree`: where its fields were written).
SweepPlan build_plan(const sweep::Sweep& sw, const pb::TextFormat::ParseInfoTree& tree, const std::string& sweep_text,
                     const std::string& source, const std::string& base_text, const std::string& base_source) {
  const SweepLocator L(source, &tree);
  SweepPlan plan;
  plan.name = sw.name().empty() ? fs::path(source).stem().string() : sw.name();
  plan.source = source;
  plan.sweep_text = sweep_text;
  plan.base_source = base_source;
  plan.base_text = base_text;
  read_axes(plan, sw, L);
  const auto dims = dimensions(plan, L);
  const std::vector<Override> fixed = fixed_overrides(sw, L);
  read_seeds(plan, sw, L, fixed);
  read_metrics(plan, sw, L);
  expand(plan, dims, fixed, sw, L);
  return plan;
}

}  // namespace

const std::vector<std::string>& sweep_metric_names() { return summary_metric_names(); }

Shard parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  Shard s;
  try {
    if (slash == std::string::npos) throw std::invalid_argument("");
    std::size_t a = 0, b = 0;
    s.index = std::stoul(text.substr(0, slash), &a);
    s.count = std::stoul(text.substr(slash + 1), &b);
    if (a != slash || b != text.size() - slash - 1) throw std::invalid_argument("");
  } catch (const std::exception&) {
    throw std::invalid_argument("--shard " + text + ": expected I/N, e.g. 2/8");
  }
  if (s.count < 1 || s.index < 1 || s.index > s.count)
    throw std::invalid_argument("--shard " + text + ": I must lie in 1..N");
  return s;
}

SweepPlan load_sweep_text(const std::string& sweep_text, const std::string& source, const std::string& base_text,
                          const std::string& base_source) {
  sweep::Sweep sw;
  pb::TextFormat::ParseInfoTree tree;
  parse_text_format(sweep_text, source, sw, tree);
  return build_plan(sw, tree, sweep_text, source, base_text, base_source);
}

namespace {

// `text` as a text-format string literal: quotes, backslashes and control bytes escaped.
std::string string_literal(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"' || c == '\\') out += '\\', out += c;
    else if (c == '\n') out += "\\n";
    else if (static_cast<unsigned char>(c) < 0x20) {
      out += dmpc::format("\\%03o", static_cast<unsigned char>(c));
    } else out += c;
  }
  return out + "\"";
}

}  // namespace

SweepPlan load_sweep(const std::string& path, const std::vector<std::string>& sets) {
  std::string text = read_text_file(path, "sweep file");
  // `dmpcsim sweep --set` means what a `set:` line means: the sweep's text gets the line,
  // so that the stored sweep.textproto (resume, merge, report) holds the sweep as it ran.
  // A malformed one is refused here, by its option: no line of the file is to blame.
  if (!sets.empty()) {
    if (!text.empty() && text.back() != '\n') text += '\n';
    text += "# dmpcsim sweep --set\n";
    for (const auto& o : sets) {
      parse_override(o);  // "--set ARG: expected path.to.field=value"
      text += "set: " + string_literal(o) + "\n";
    }
  }
  sweep::Sweep sw;
  pb::TextFormat::ParseInfoTree tree;
  parse_text_format(text, path, sw, tree);
  if (sw.base().empty()) throw ScenarioError(path + ": base: missing (the base scenario file, relative to the sweep file)");
  const fs::path base = fs::path(path).parent_path() / sw.base();  // relative to the sweep file
  if (!fs::is_regular_file(base))
    throw ScenarioError(SweepLocator(path, &tree).at("base") + "base: cannot open the scenario file " + base.string());
  return build_plan(sw, tree, text, path, read_text_file(base.string(), "scenario file"), base.string());
}

std::string stored_sweep_name(const std::string& dir) {
  const std::string s = (fs::path(dir) / "sweep.textproto").string();
  sweep::Sweep sw;
  pb::TextFormat::ParseInfoTree tree;
  parse_text_format(read_text_file(s, "sweep file"), s, sw, tree);
  if (!sw.name().empty()) return sw.name();
  std::string source = s;
  std::ifstream names(fs::path(dir) / "sources.txt");
  std::getline(names, source);
  return fs::path(source.empty() ? s : source).stem().string();  // as load_sweep_text names it
}

SweepPlan stored_plan(const std::string& dir) {
  const std::string s = (fs::path(dir) / "sweep.textproto").string();
  const std::string b = (fs::path(dir) / "base.textproto").string();
  if (!fs::exists(s) || !fs::exists(b)) throw ScenarioError(dir + ": not a sweep directory (no sweep.textproto and base.textproto)");
  // The files' original names (for the default sweep name, the results' provenance and
  // messages), so that a merged directory's results equal the unsharded ones.
  std::string source = s, base_source = b;
  std::ifstream names(fs::path(dir) / "sources.txt");
  std::string a, c;
  if (std::getline(names, a) && std::getline(names, c)) source = a, base_source = c;
  return load_sweep_text(read_text_file(s, "sweep file"), source, read_text_file(b, "scenario file"), base_source);
}

}  // namespace dmpc::study

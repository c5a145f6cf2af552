#include "dmpc/app/sweep.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <google/protobuf/text_format.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "dmpc/app/runner.hpp"
#include "dmpc/app/stats.hpp"
#include "dmpc/eventlog/sqlite.hpp"
#include "sweep.pb.h"

extern char** environ;

namespace dmpc::app {

namespace pb = google::protobuf;
namespace fs = std::filesystem;
using eventlog::Database;
using eventlog::Statement;
using eventlog::Transaction;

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
      const auto loc = t->GetLocation(f, f->is_repeated() ? std::max(index, 0) : -1);
      if (loc.line >= 0) return source_ + ":" + std::to_string(loc.line + 1) + ":" + std::to_string(loc.column + 1) + ": ";
    }
    return source_ + ": ";
  }
  std::string source_;
  const pb::TextFormat::ParseInfoTree* tree_;
};

std::string format_number(double v) {
  // Twelve significant digits: from + i * step without the last-bit noise (0.30000000000000004).
  char b[64];
  std::snprintf(b, sizeof b, "%.12g", v);
  return b;
}

bool parse_number(const std::string& s, double& out) {
  if (s.empty()) return false;
  const char* end = s.data() + s.size();
  const auto r = std::from_chars(s.data(), end, out);
  return r.ec == std::errc() && r.ptr == end;
}

std::string column_name(const std::string& path) {
  std::string o;
  for (char c : path) o += (std::isalnum(static_cast<unsigned char>(c)) ? c : '_');
  return o;
}

// ---- A small JSON reader for the run summaries (objects keep their order). ----
struct JsonLeaf {
  std::string name;  // dotted path
  enum class Type { number, null, string, other } type = Type::other;
  double number = 0;
  std::string text;
};

class JsonFlattener {
 public:
  JsonFlattener(const std::string& text, std::string source) : s_(text), source_(std::move(source)) {}
  std::vector<JsonLeaf> flatten() {
    skip();
    value("");
    skip();
    if (i_ != s_.size()) fail("trailing characters");
    return std::move(out_);
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(source_ + ": not a run summary (" + what + " at byte " + std::to_string(i_) + ")");
  }
  void skip() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  std::string string_token() {
    if (s_[i_] != '"') fail("expected a string");
    ++i_;
    std::string o;
    while (i_ < s_.size() && s_[i_] != '"') {
      if (s_[i_] == '\\' && i_ + 1 < s_.size()) {
        const char e = s_[++i_];
        o += e == 'n' ? '\n' : e == 't' ? '\t' : e;
      } else {
        o += s_[i_];
      }
      ++i_;
    }
    if (i_ >= s_.size()) fail("unterminated string");
    ++i_;
    return o;
  }
  void value(const std::string& name) {
    skip();
    if (i_ >= s_.size()) fail("unexpected end");
    const char c = s_[i_];
    JsonLeaf leaf;
    leaf.name = name;
    if (c == '{') {
      ++i_;
      skip();
      if (s_[i_] == '}') {
        ++i_;
        return;
      }
      for (;;) {
        skip();
        const std::string key = string_token();
        skip();
        if (s_[i_] != ':') fail("expected ':'");
        ++i_;
        value(name.empty() ? key : name + "." + key);
        skip();
        if (s_[i_] == ',') {
          ++i_;
          continue;
        }
        if (s_[i_] == '}') {
          ++i_;
          return;
        }
        fail("expected ',' or '}'");
      }
    }
    if (c == '[') {  // arrays (per-robot values) are not aggregated
      int depth = 0;
      do {
        if (s_[i_] == '[') ++depth;
        if (s_[i_] == ']') --depth;
        ++i_;
      } while (depth > 0 && i_ < s_.size());
      leaf.type = JsonLeaf::Type::other;
    } else if (c == '"') {
      leaf.type = JsonLeaf::Type::string;
      leaf.text = string_token();
    } else if (s_.compare(i_, 4, "null") == 0) {
      i_ += 4;
      leaf.type = JsonLeaf::Type::null;
    } else if (s_.compare(i_, 4, "true") == 0 || s_.compare(i_, 5, "false") == 0) {
      leaf.type = JsonLeaf::Type::number;
      leaf.number = s_[i_] == 't' ? 1 : 0;
      i_ += s_[i_] == 't' ? 4 : 5;
    } else {
      const char* b = s_.data() + i_;
      const auto r = std::from_chars(b, s_.data() + s_.size(), leaf.number);
      if (r.ec != std::errc()) fail("expected a value");
      i_ += static_cast<std::size_t>(r.ptr - b);
      leaf.type = JsonLeaf::Type::number;
    }
    out_.push_back(std::move(leaf));
  }
  const std::string& s_;
  std::string source_;
  std::size_t i_ = 0;
  std::vector<JsonLeaf> out_;
};

// Summary fields that are measured wall-clock times: not reproducible, so not aggregated.
const std::set<std::string> kWallClock{"wall_s", "solves.mean_s", "solves.p99_s", "solves.max_s"};
// Identification, not metrics.
const std::set<std::string> kNotMetrics{"scenario", "seed", "fingerprint", "angular_speed"};
// 0/1 metrics (rates): Wilson intervals.
const std::set<std::string> kBinary{"collided", "converged"};

// The metrics of one summary, in summary order (NaN for null), each derived 0/1 metric
// right after the field it derives from.
std::vector<std::pair<std::string, double>> summary_metrics(const std::string& json, const std::string& source,
                                                            std::string& fingerprint) {
  std::vector<std::pair<std::string, double>> m;
  for (const JsonLeaf& l : JsonFlattener(json, source).flatten()) {
    if (l.name == "fingerprint") fingerprint = l.text;
    if (kWallClock.count(l.name) || kNotMetrics.count(l.name)) continue;
    if (l.type != JsonLeaf::Type::number && l.type != JsonLeaf::Type::null) continue;
    const double v = l.type == JsonLeaf::Type::number ? l.number : std::nan("");
    m.emplace_back(l.name, v);
    if (l.name == "collisions") m.emplace_back("collided", v > 0 ? 1 : 0);
    if (l.name == "convergence_time_s") m.emplace_back("converged", std::isnan(v) ? 0 : 1);
  }
  return m;
}

std::string run_dir_name(std::size_t index) {
  char b[32];
  std::snprintf(b, sizeof b, "r%05zu", index);
  return b;
}


}  // namespace

const std::vector<std::string>& sweep_metric_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    std::string fingerprint;
    for (const auto& [name, value] : summary_metrics(summary_json(RunResult{}), "summary", fingerprint)) out.push_back(name);
    return out;
  }();
  return names;
}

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

namespace {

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

  // Axes.
  std::set<std::string> names;
  for (int i = 0; i < sw.axes_size(); ++i) {
    const sweep::Axis& a = sw.axes(i);
    const std::string at = "axes[" + std::to_string(i) + "]";
    SweepAxis ax;
    ax.field = a.field();
    if (ax.field.empty()) throw ScenarioError(L.at("axes", i) + at + ".field: missing (a scenario field path, e.g. network.loss.p)");
    const bool has_range = a.has_range();
    if (has_range && a.values_size() > 0)
      throw ScenarioError(L.at_axis(i, "range") + at + ": give values or range, not both");
    if (has_range) {
      const auto& r = a.range();
      if (!(r.step() > 0)) throw ScenarioError(L.at_axis(i, "range") + at + ".range.step: must be positive");
      if (!(r.to() >= r.from())) throw ScenarioError(L.at_axis(i, "range") + at + ".range: to must not be below from");
      const double n = std::floor((r.to() - r.from()) / r.step() * (1 + 1e-9) + 1e-9);
      if (n > 100000) throw ScenarioError(L.at_axis(i, "range") + at + ".range: more than 100000 values");
      for (int k = 0; k <= static_cast<int>(n); ++k) ax.values.push_back(format_number(r.from() + k * r.step()));
    } else {
      for (const auto& v : a.values()) ax.values.push_back(v);
    }
    if (ax.values.empty()) throw ScenarioError(L.at("axes", i) + at + ": no values (give values or range)");
    if (a.labels_size() > 0 && a.labels_size() != static_cast<int>(ax.values.size()))
      throw ScenarioError(L.at_axis(i, "labels") + at + ".labels: " + std::to_string(a.labels_size()) + " labels for " +
                          std::to_string(ax.values.size()) + " values");
    for (std::size_t k = 0; k < ax.values.size(); ++k)
      ax.labels.push_back(a.labels_size() > 0 ? a.labels(static_cast<int>(k)) : ax.values[k]);
    ax.name = a.name().empty() ? column_name(ax.field) : a.name();
    if (column_name(ax.name) != ax.name)
      throw ScenarioError(L.at_axis(i, "name") + at + ".name: '" + ax.name + "' is not a column name (letters, digits, _)");
    if (!names.insert(ax.name).second)
      throw ScenarioError(L.at_axis(i, "name") + at + ".name: '" + ax.name + "' is used by another axis; name one of them");
    ax.zip = a.zip();
    ax.unit = a.unit();
    plan.axes.push_back(std::move(ax));
  }
  for (const auto& m : sweep_metric_names())
    if (names.count(column_name(m))) throw ScenarioError(source + ": an axis is named '" + column_name(m) + "', like a metric; rename it");

  // Dimensions: a lone axis, or a zip group (in order of first appearance).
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

  // Seeds.
  if (sw.seed_list_size() > 0 && sw.has_seeds())
    throw ScenarioError(L.at("seeds") + "seeds: give seeds or seed_list, not both");
  std::vector<Override> fixed;
  for (int i = 0; i < sw.set_size(); ++i) {
    try {
      fixed.push_back(parse_override(sw.set(i)));
    } catch (const ScenarioError& e) {
      throw ScenarioError(L.at("set", i) + "set[" + std::to_string(i) + "]: " + e.what());
    }
  }
  // The base scenario's seed (after the fixed overrides) starts the seed sequence.
  std::uint64_t base_seed = 0;
  try {
    base_seed = load_scenario_text(base_text, base_source, fixed).seed;
  } catch (const ScenarioError& e) {
    throw ScenarioError(L.at("base") + "base: " + e.what());
  }
  if (sw.seed_list_size() > 0) {
    std::set<std::uint64_t> seen;
    for (int i = 0; i < sw.seed_list_size(); ++i) {
      if (!seen.insert(sw.seed_list(i)).second)
        throw ScenarioError(L.at("seed_list", i) + "seed_list[" + std::to_string(i) + "]: seed " + std::to_string(sw.seed_list(i)) +
                            " is listed twice");
      plan.seeds.push_back(sw.seed_list(i));
    }
  } else {
    const std::uint32_t n = sw.has_seeds() ? sw.seeds() : 1;
    if (n == 0) throw ScenarioError(L.at("seeds") + "seeds: must be at least 1");
    for (std::uint32_t k = 0; k < n; ++k) plan.seeds.push_back(base_seed + k);
  }

  // Metrics.
  const auto& known = sweep_metric_names();
  for (int i = 0; i < sw.metrics_size(); ++i) {
    const std::string& m = sw.metrics(i);
    if (std::find(known.begin(), known.end(), m) == known.end()) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      throw ScenarioError(L.at("metrics", i) + "metrics[" + std::to_string(i) + "]: unknown metric '" + m + "' (metrics: " + list + ")");
    }
    plan.metrics.push_back(m);
  }
  if (plan.metrics.empty()) plan.metrics = known;

  // Expansion: combinations in row-major order over the dimensions, seeds innermost.
  std::size_t combos = 1;
  for (const auto& d : dims) {
    combos *= plan.axes[d.front()].values.size();
    if (combos > 1000000) throw ScenarioError(source + ": more than a million combinations");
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
    for (std::size_t s = 0; s < plan.seeds.size(); ++s) {
      PlannedRun r;
      r.index = plan.runs.size();
      r.combination = c;
      r.seed = plan.seeds[s];
      r.value = value;
      try {
        r.scenario_text = load_scenario_text(base_text, base_source, ov, &r.seed).scenario_text;
      } catch (const ScenarioError& e) {
        // Point at the value of the axis that the scenario error blames, if one does.
        const std::string what = e.what();
        std::string at = source + ": ";
        for (std::size_t a = 0; a < plan.axes.size(); ++a)
          if (what.find("--set " + plan.axes[a].field + "=") != std::string::npos ||
              what.find("--set " + plan.axes[a].field + ":") != std::string::npos ||
              what.find("--set " + plan.axes[a].field + ",") != std::string::npos) {
            at = L.at_axis(static_cast<int>(a), plan.axes[a].values.size() == static_cast<std::size_t>(sw.axes(static_cast<int>(a)).values_size()) ? "values" : "range",
                           static_cast<int>(value[a]));
            break;
          }
        throw ScenarioError(at + "combination " + std::to_string(c) + " (" + (desc.empty() ? "no axes" : desc) + ", seed " +
                            std::to_string(r.seed) + "): " + what);
      }
      plan.runs.push_back(std::move(r));
    }
    for (std::size_t d = dims.size(); d-- > 0;) {  // the last dimension varies fastest
      if (++digit[d] < plan.axes[dims[d].front()].values.size()) break;
      digit[d] = 0;
    }
  }
  return plan;
}

}  // namespace

SweepPlan load_sweep_text(const std::string& sweep_text, const std::string& source, const std::string& base_text,
                          const std::string& base_source) {
  sweep::Sweep sw;
  pb::TextFormat::ParseInfoTree tree;
  parse_text_format(sweep_text, source, sw, tree);
  return build_plan(sw, tree, sweep_text, source, base_text, base_source);
}

SweepPlan load_sweep(const std::string& path) {
  const std::string text = read_text_file(path, "sweep file");
  sweep::Sweep sw;
  pb::TextFormat::ParseInfoTree tree;
  parse_text_format(text, path, sw, tree);
  if (sw.base().empty()) throw ScenarioError(path + ": base: missing (the base scenario file, relative to the sweep file)");
  const fs::path base = fs::path(path).parent_path() / sw.base();  // relative to the sweep file
  if (!fs::is_regular_file(base))
    throw ScenarioError(SweepLocator(path, &tree).at("base") + "base: cannot open the scenario file " + base.string());
  return build_plan(sw, tree, text, path, read_text_file(base.string(), "scenario file"), base.string());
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

// ---------------------------------------------------------------------------------------
// Running.

namespace {

void write_plan_files(const SweepPlan& plan, const std::string& dir) {
  fs::create_directories(fs::path(dir) / "runs");
  const std::string s = (fs::path(dir) / "sweep.textproto").string();
  const std::string b = (fs::path(dir) / "base.textproto").string();
  if (fs::exists(s) && fs::exists(b)) {
    const bool same = read_text_file(s, "sweep file") == plan.sweep_text && read_text_file(b, "scenario file") == plan.base_text;
    if (same) return;
    std::fprintf(stderr, "dmpcsim: %s holds another version of this sweep; runs whose scenario changed will run again\n",
                 dir.c_str());
  }
  write_file_atomic(s, plan.sweep_text);
  write_file_atomic(b, plan.base_text);
  write_file_atomic((fs::path(dir) / "sources.txt").string(), plan.source + "\n" + plan.base_source + "\n");
}

enum class RunState { ok, failed, none };

RunState run_state(const fs::path& rd, const std::string& scenario_text) {
  const fs::path sc = rd / "scenario.textproto";
  if (!fs::exists(sc)) return RunState::none;
  if (read_text_file(sc.string(), "run scenario") != scenario_text) return RunState::none;  // another version of the sweep
  if (fs::exists(rd / "summary.json")) return RunState::ok;
  if (fs::exists(rd / "error.txt")) return RunState::failed;
  return RunState::none;
}

std::string tail_lines(const fs::path& file, std::size_t n) {
  std::ifstream in(file);
  std::deque<std::string> lines;
  for (std::string l; std::getline(in, l);) {
    const auto cr = l.rfind('\r');  // progress bars rewrite a line
    if (cr != std::string::npos) l = l.substr(cr + 1);
    if (l.empty()) continue;
    lines.push_back(l);
    if (lines.size() > n) lines.pop_front();
  }
  std::string o;
  for (const auto& l : lines) o += l + "\n";
  return o;
}

class SweepProgress {
 public:
  SweepProgress(bool on, std::size_t total) : on_(on), total_(total), start_(std::chrono::steady_clock::now()) {}
  void show(std::size_t done, std::size_t running, std::size_t failed) {
    if (!on_) return;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const int width = 30;
    const int filled = total_ ? static_cast<int>(width * done / total_) : width;
    char eta[32] = "--";
    if (done > 0 && total_ > done) std::snprintf(eta, sizeof eta, "%.0f s", wall / static_cast<double>(done) * static_cast<double>(total_ - done));
    if (total_ == done) std::snprintf(eta, sizeof eta, "0 s");
    std::fprintf(stderr, "\r[%.*s%*s] %zu/%zu runs  %zu running  %zu failed  %.0f s elapsed  ETA %s   ", filled,
                 "##############################", width - filled, "", done, total_, running, failed, wall, eta);
    std::fflush(stderr);
  }
  void done() {
    if (on_) std::fprintf(stderr, "\n");
  }

 private:
  bool on_;
  std::size_t total_;
  std::chrono::steady_clock::time_point start_;
};

pid_t spawn_run(const std::string& binary, const fs::path& rd, bool keep_logs) {
  std::vector<std::string> args{binary, "run", (rd / "scenario.textproto").string(), "--quiet", "--summary",
                                (rd / "summary.json").string()};
  if (keep_logs) {
    args.push_back("--db");
    args.push_back((rd / "run.sqlite").string());
  }
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  const std::string out = (rd / "output.txt").string();
  posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, binary.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw std::runtime_error(binary + ": cannot start a run (" + std::string(std::strerror(rc)) + ")");
  return pid;
}

}  // namespace

SweepReport run_sweep(const SweepPlan& plan, const SweepOptions& opt) {
  if (opt.out_dir.empty()) throw std::invalid_argument("sweep: no output directory (--out DIR)");
  if (opt.jobs < 1) throw std::invalid_argument("sweep: -j must be at least 1");
  write_plan_files(plan, opt.out_dir);
  const fs::path runs = fs::path(opt.out_dir) / "runs";

  SweepReport rep;
  std::vector<const PlannedRun*> todo;
  for (const PlannedRun& r : plan.runs) {
    if (r.index % opt.shard.count != opt.shard.index - 1) continue;
    ++rep.planned;
    const RunState st = run_state(runs / run_dir_name(r.index), r.scenario_text);
    if (st == RunState::ok || (st == RunState::failed && !opt.retry_failed)) {
      ++rep.skipped;
      continue;
    }
    todo.push_back(&r);
  }

  SweepProgress bar(opt.progress, todo.size());
  std::map<pid_t, const PlannedRun*> running;  // ordered by pid; only looked up, never output in this order
  std::size_t next = 0, done = 0;
  bool stopping = false;
  auto stop_requested = [&] { return opt.should_stop && opt.should_stop(); };
  bar.show(0, 0, 0);
  while (next < todo.size() || !running.empty()) {
    if (!stopping && stop_requested()) {
      stopping = true;
      for (const auto& [pid, r] : running) ::kill(pid, SIGINT);
    }
    while (!stopping && next < todo.size() && running.size() < opt.jobs) {
      const PlannedRun& r = *todo[next++];
      const fs::path rd = runs / run_dir_name(r.index);
      fs::create_directories(rd);
      std::error_code ec;
      for (const char* f : {"summary.json", "error.txt", "run.sqlite", "run.sqlite-wal", "run.sqlite-shm"}) fs::remove(rd / f, ec);
      write_file_atomic((rd / "scenario.textproto").string(), r.scenario_text);
      running[spawn_run(opt.dmpcsim, rd, opt.keep_logs)] = &r;
      bar.show(done, running.size(), rep.failed);
    }
    if (running.empty()) break;
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;  // a signal (SIGINT): loop to notice it
      throw std::runtime_error(std::string("sweep: waitpid: ") + std::strerror(errno));
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const PlannedRun& r = *it->second;
    running.erase(it);
    const fs::path rd = runs / run_dir_name(r.index);
    const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0 && fs::exists(rd / "summary.json");
    const bool interrupted = (WIFEXITED(status) && WEXITSTATUS(status) == 130) || (WIFSIGNALED(status) && WTERMSIG(status) == SIGINT);
    if (ok) {
      ++rep.ran;
    } else if (interrupted && (stopping || stop_requested())) {
      ++rep.pending;  // not done: a resumed sweep runs it again
    } else {
      ++rep.ran;
      ++rep.failed;
      std::string why = WIFEXITED(status) ? "exit status " + std::to_string(WEXITSTATUS(status))
                                           : "killed by signal " + std::to_string(WTERMSIG(status)) + " (" + strsignal(WTERMSIG(status)) + ")";
      write_file_atomic((rd / "error.txt").string(), why + "\n" + tail_lines(rd / "output.txt", 20));
    }
    ++done;
    bar.show(done, running.size(), rep.failed);
  }
  rep.pending += todo.size() - next;
  rep.interrupted = stopping;
  bar.done();
  aggregate_sweep(plan, opt.out_dir);
  return rep;
}

// ---------------------------------------------------------------------------------------
// Aggregating.

namespace {

struct RunRow {
  const PlannedRun* run;
  bool ok = false;
  std::string error, fingerprint;
  std::map<std::string, double> metrics;
};

// An axis value: a number if its label is one, else the label.
void bind_axis_value(Statement& s, int i, const std::string& label) {
  double v = 0;
  if (parse_number(label, v)) {
    if (v == std::floor(v) && std::fabs(v) < 9e15 && label.find_first_of(".eE") == std::string::npos)
      s.bind(i, static_cast<std::int64_t>(v));
    else
      s.bind(i, v);
  } else {
    s.bind(i, label);
  }
}

std::string csv_escape(const std::string& v) {
  if (v.find_first_of(",\"\n") == std::string::npos) return v;
  std::string q = "\"";
  for (char c : v) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string csv_number(double v) {
  if (std::isnan(v)) return "";
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

}  // namespace

std::size_t aggregate_sweep(const SweepPlan& plan, const std::string& dir) {
  const fs::path runs = fs::path(dir) / "runs";
  std::vector<RunRow> rows;
  std::size_t missing = 0;
  for (const PlannedRun& r : plan.runs) {
    const fs::path rd = runs / run_dir_name(r.index);
    const RunState st = run_state(rd, r.scenario_text);
    if (st == RunState::none) {
      ++missing;
      continue;
    }
    RunRow row;
    row.run = &r;
    row.ok = st == RunState::ok;
    if (row.ok) {
      const std::string f = (rd / "summary.json").string();
      for (auto& [name, value] : summary_metrics(read_text_file(f, "run summary"), f, row.fingerprint)) row.metrics.emplace(name, value);
    } else {
      row.error = read_text_file((rd / "error.txt").string(), "error file");
      while (!row.error.empty() && row.error.back() == '\n') row.error.pop_back();
    }
    rows.push_back(std::move(row));
  }

  // results.sqlite, written beside and renamed into place: readers never see half of it.
  const std::string db_path = (fs::path(dir) / "results.sqlite").string();
  const std::string tmp = db_path + ".tmp";
  std::error_code ec;
  for (const char* s : {"", "-wal", "-shm", "-journal"}) fs::remove(tmp + s, ec);
  std::vector<std::string> axis_cols, metric_cols;
  for (const auto& a : plan.axes) axis_cols.push_back(a.name);
  for (const auto& m : plan.metrics) metric_cols.push_back(column_name(m));
  auto q = [](const std::string& c) { return "\"" + c + "\""; };

  // CSV rows, as column -> text, and the column order.
  std::vector<std::string> csv_columns{"row"};
  std::vector<std::map<std::string, std::string>> csv_rows;
  auto csv_column = [&](const std::string& c) {
    if (std::find(csv_columns.begin(), csv_columns.end(), c) == csv_columns.end()) csv_columns.push_back(c);
  };
  {
    Database db(tmp, Database::Mode::create);
    Transaction t(db);
    db.exec(
        "CREATE TABLE sweep (name TEXT, source TEXT, sweep_text TEXT, base_source TEXT, base_text TEXT, planned_runs INTEGER, "
        "combinations INTEGER, seeds INTEGER, runs_present INTEGER, dmpcsim_version TEXT);"
        "CREATE TABLE axes (position INTEGER PRIMARY KEY, name TEXT, field TEXT, zip TEXT, unit TEXT);"
        "CREATE TABLE axis_values (axis INTEGER, position INTEGER, label TEXT, value TEXT, PRIMARY KEY (axis, position));"
        "CREATE TABLE metrics (position INTEGER PRIMARY KEY, name TEXT, column_name TEXT, ci_method TEXT);");
    {
      Statement s(db, "INSERT INTO sweep VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
      s.bind(1, plan.name).bind(2, fs::path(plan.source).filename().string()).bind(3, plan.sweep_text);
      s.bind(4, fs::path(plan.base_source).filename().string()).bind(5, plan.base_text);
      s.bind(6, static_cast<std::int64_t>(plan.runs.size())).bind(7, static_cast<std::int64_t>(plan.combinations));
      s.bind(8, static_cast<std::int64_t>(plan.seeds.size())).bind(9, static_cast<std::int64_t>(rows.size()));
      s.bind(10, std::string_view(DMPC_VERSION)).run();
      Statement a(db, "INSERT INTO axes VALUES (?, ?, ?, ?, ?)");
      Statement v(db, "INSERT INTO axis_values VALUES (?, ?, ?, ?)");
      for (std::size_t i = 0; i < plan.axes.size(); ++i) {
        const auto& ax = plan.axes[i];
        a.bind(1, static_cast<std::int64_t>(i)).bind(2, ax.name).bind(3, ax.field).bind(4, ax.zip).bind(5, ax.unit).run();
        for (std::size_t k = 0; k < ax.values.size(); ++k)
          v.bind(1, static_cast<std::int64_t>(i)).bind(2, static_cast<std::int64_t>(k)).bind(3, ax.labels[k]).bind(4, ax.values[k]).run();
      }
      Statement m(db, "INSERT INTO metrics VALUES (?, ?, ?, ?)");
      for (std::size_t i = 0; i < plan.metrics.size(); ++i)
        m.bind(1, static_cast<std::int64_t>(i)).bind(2, plan.metrics[i]).bind(3, metric_cols[i])
            .bind(4, std::string_view(kBinary.count(plan.metrics[i]) ? "wilson" : "t")).run();
    }

    // runs: one row per run present.
    std::string cols = "run INTEGER PRIMARY KEY, combination INTEGER, seed INTEGER";
    for (const char* c : {"run", "combination", "seed"}) csv_column(c);
    for (const auto& c : axis_cols) {
      cols += ", " + q(c);
      csv_column(c);
    }
    cols += ", status TEXT, error TEXT, fingerprint TEXT";
    for (const char* c : {"status", "error", "fingerprint"}) csv_column(c);
    for (const auto& c : metric_cols) {
      cols += ", " + q(c) + " REAL";
      csv_column(c);
    }
    db.exec("CREATE TABLE runs (" + cols + ")");
    std::string ph = "?";
    const std::size_t ncols = 3 + axis_cols.size() + 3 + metric_cols.size();
    for (std::size_t i = 1; i < ncols; ++i) ph += ", ?";
    Statement ins(db, "INSERT INTO runs VALUES (" + ph + ")");
    for (const RunRow& row : rows) {
      const PlannedRun& r = *row.run;
      std::map<std::string, std::string> line{{"row", "run"}};
      int c = 1;
      ins.bind(c++, static_cast<std::int64_t>(r.index));
      ins.bind(c++, static_cast<std::int64_t>(r.combination));
      ins.bind(c++, static_cast<std::int64_t>(r.seed));
      line["run"] = std::to_string(r.index);
      line["combination"] = std::to_string(r.combination);
      line["seed"] = std::to_string(r.seed);
      for (std::size_t a = 0; a < plan.axes.size(); ++a) {
        const std::string& label = plan.axes[a].labels[r.value[a]];
        bind_axis_value(ins, c++, label);
        line[axis_cols[a]] = label;
      }
      ins.bind(c++, std::string_view(row.ok ? "ok" : "failed"));
      if (row.ok) ins.bind_null(c++); else ins.bind(c++, row.error);
      if (row.fingerprint.empty()) ins.bind_null(c++); else ins.bind(c++, row.fingerprint);
      line["status"] = row.ok ? "ok" : "failed";
      line["error"] = row.error;
      line["fingerprint"] = row.fingerprint;
      for (std::size_t k = 0; k < plan.metrics.size(); ++k) {
        const auto it = row.metrics.find(plan.metrics[k]);
        const double v = it == row.metrics.end() ? std::nan("") : it->second;
        if (std::isnan(v)) ins.bind_null(c++); else ins.bind(c++, v);
        line[metric_cols[k]] = csv_number(v);
      }
      ins.run();
      csv_rows.push_back(std::move(line));
    }

    // aggregates (long) and combinations (wide): one per combination with runs present.
    std::string acols = "combination INTEGER";
    for (const auto& c : axis_cols) acols += ", " + q(c);
    db.exec("CREATE TABLE aggregates (" + acols +
            ", metric TEXT, n INTEGER, mean REAL, sd REAL, ci95_low REAL, ci95_high REAL, ci_method TEXT)");
    std::string ccols = acols + ", runs INTEGER, failed INTEGER";
    csv_column("runs");
    csv_column("failed");
    for (const auto& c : metric_cols) {
      for (const char* suf : {"_n", "_mean", "_sd", "_ci95_low", "_ci95_high"}) {
        ccols += ", " + q(c + suf) + (std::string(suf) == "_n" ? " INTEGER" : " REAL");
        csv_column(c + suf);
      }
    }
    db.exec("CREATE TABLE combinations (" + ccols + ")");
    std::string aph = "?";
    for (std::size_t i = 0; i < axis_cols.size() + 7; ++i) aph += ", ?";
    Statement ag(db, "INSERT INTO aggregates VALUES (" + aph + ")");
    std::string cph = "?";
    for (std::size_t i = 0; i < axis_cols.size() + 2 + 5 * metric_cols.size(); ++i) cph += ", ?";
    Statement cb(db, "INSERT INTO combinations VALUES (" + cph + ")");
    std::size_t i = 0;
    while (i < rows.size()) {
      std::size_t j = i;
      while (j < rows.size() && rows[j].run->combination == rows[i].run->combination) ++j;
      const PlannedRun& first = *rows[i].run;
      std::size_t failed = 0;
      for (std::size_t k = i; k < j; ++k) failed += !rows[k].ok;
      int c = 1;
      cb.bind(c++, static_cast<std::int64_t>(first.combination));
      std::map<std::string, std::string> line{{"row", "combination"}, {"combination", std::to_string(first.combination)}};
      for (std::size_t a = 0; a < plan.axes.size(); ++a) {
        bind_axis_value(cb, c++, plan.axes[a].labels[first.value[a]]);
        line[axis_cols[a]] = plan.axes[a].labels[first.value[a]];
      }
      cb.bind(c++, static_cast<std::int64_t>(j - i));
      cb.bind(c++, static_cast<std::int64_t>(failed));
      line["runs"] = std::to_string(j - i);
      line["failed"] = std::to_string(failed);
      for (std::size_t mk = 0; mk < plan.metrics.size(); ++mk) {
        const std::string& m = plan.metrics[mk];
        const std::string& mc = metric_cols[mk];
        std::vector<double> vals;
        for (std::size_t k = i; k < j; ++k) {
          if (!rows[k].ok) continue;
          const auto it = rows[k].metrics.find(m);
          if (it != rows[k].metrics.end() && !std::isnan(it->second)) vals.push_back(it->second);
        }
        const Aggregate A = aggregate(vals, kBinary.count(m) > 0);
        const double mean = A.n ? A.mean : std::nan(""), sd = A.n ? A.sd : std::nan("");
        int g = 1;
        ag.bind(g++, static_cast<std::int64_t>(first.combination));
        for (std::size_t a = 0; a < plan.axes.size(); ++a) bind_axis_value(ag, g++, plan.axes[a].labels[first.value[a]]);
        ag.bind(g++, m);
        ag.bind(g++, static_cast<std::int64_t>(A.n));
        for (double v : {mean, sd, A.ci_low, A.ci_high}) {
          if (std::isnan(v)) ag.bind_null(g++); else ag.bind(g++, v);
        }
        if (A.method.empty()) ag.bind_null(g++); else ag.bind(g++, A.method);
        ag.run();
        cb.bind(c++, static_cast<std::int64_t>(A.n));
        line[mc + "_n"] = std::to_string(A.n);
        const char* suffix[] = {"_mean", "_sd", "_ci95_low", "_ci95_high"};
        int sfx = 0;
        for (double v : {mean, sd, A.ci_low, A.ci_high}) {
          if (std::isnan(v)) cb.bind_null(c++); else cb.bind(c++, v);
          line[mc + suffix[sfx++]] = csv_number(v);
        }
      }
      cb.run();
      csv_rows.push_back(std::move(line));
      i = j;
    }
    t.commit();
  }
  for (const char* s : {"-wal", "-shm", "-journal"}) fs::remove(tmp + s, ec);
  fs::rename(tmp, db_path);

  // results.csv: the run rows, then the combination rows (column `row` says which), with
  // the columns of results.sqlite's runs and combinations tables.
  std::ostringstream csv;
  for (std::size_t k = 0; k < csv_columns.size(); ++k) csv << (k ? "," : "") << csv_columns[k];
  csv << "\n";
  for (const auto& row : csv_rows) {
    for (std::size_t k = 0; k < csv_columns.size(); ++k) {
      const auto it = row.find(csv_columns[k]);
      csv << (k ? "," : "") << (it == row.end() ? "" : csv_escape(it->second));
    }
    csv << "\n";
  }
  write_file_atomic((fs::path(dir) / "results.csv").string(), csv.str());
  return missing;
}

std::size_t merge_sweeps(const std::vector<std::string>& dirs, const std::string& out) {
  if (dirs.empty()) throw std::invalid_argument("merge: no sweep directories given");
  const SweepPlan plan = stored_plan(dirs.front());
  for (std::size_t i = 1; i < dirs.size(); ++i) {
    const SweepPlan other = stored_plan(dirs[i]);
    if (other.sweep_text != plan.sweep_text || other.base_text != plan.base_text)
      throw ScenarioError(dirs[i] + ": holds another sweep than " + dirs.front() + " (sweep.textproto or base.textproto differ)");
  }
  for (const auto& d : dirs)
    if (fs::exists(out) && fs::equivalent(d, out)) throw std::invalid_argument("merge: --out must not be one of the inputs");
  write_plan_files(plan, out);
  const fs::path runs = fs::path(out) / "runs";
  for (const PlannedRun& r : plan.runs) {
    const std::string name = run_dir_name(r.index);
    for (const auto& d : dirs) {
      const fs::path src = fs::path(d) / "runs" / name;
      const RunState st = run_state(src, r.scenario_text);
      if (st == RunState::none) continue;
      const fs::path dst = runs / name;
      std::error_code ec;
      fs::remove_all(dst, ec);
      fs::copy(src, dst, fs::copy_options::recursive);
      if (st == RunState::ok) break;  // a finished run beats a failed one in a later input
    }
  }
  return aggregate_sweep(plan, out);
}

std::vector<std::string> write_slurm(const SweepPlan& plan, const std::string& sweep_file, const std::string& out_dir,
                                     std::size_t shards, const std::string& dmpcsim, unsigned jobs_per_task) {
  if (shards < 1) throw std::invalid_argument("--emit-slurm: at least 1 shard");
  fs::create_directories(out_dir);
  const std::string abs_out = fs::absolute(out_dir).string();
  const std::string abs_sweep = fs::absolute(sweep_file).string();
  const std::string abs_bin = fs::absolute(dmpcsim).string();
  std::ostringstream a;
  a << "#!/bin/bash\n"
    << "# Slurm job array for the sweep '" << plan.name << "' (" << plan.runs.size() << " runs in " << shards << " shards).\n"
    << "# Submit with the merge job after it:\n"
    << "#   jid=$(sbatch --parsable " << abs_out << "/sweep.slurm)\n"
    << "#   sbatch --dependency=afterok:$jid " << abs_out << "/merge.slurm\n"
    << "# Each task runs one deterministic shard; re-submitting resumes (finished runs are skipped).\n"
    << "#SBATCH --job-name=dmpc-" << plan.name << "\n"
    << "#SBATCH --array=1-" << shards << "\n"
    << "#SBATCH --cpus-per-task=" << jobs_per_task << "\n"
    << "#SBATCH --output=" << abs_out << "/slurm-%A_%a.out\n"
    << "set -euo pipefail\n"
    << "exec " << abs_bin << " sweep " << abs_sweep << " --shard ${SLURM_ARRAY_TASK_ID}/" << shards << " -j "
    << "${SLURM_CPUS_PER_TASK:-" << jobs_per_task << "} --out " << abs_out << "/shard-${SLURM_ARRAY_TASK_ID}\n";
  std::ostringstream m;
  m << "#!/bin/bash\n"
    << "# Merges the shards of the sweep '" << plan.name << "' into " << abs_out << "/merged.\n"
    << "#SBATCH --job-name=dmpc-" << plan.name << "-merge\n"
    << "#SBATCH --output=" << abs_out << "/slurm-merge-%j.out\n"
    << "set -euo pipefail\n"
    << "exec " << abs_bin << " merge";
  for (std::size_t i = 1; i <= shards; ++i) m << " " << abs_out << "/shard-" << i;
  m << " --out " << abs_out << "/merged\n";
  const std::string pa = (fs::path(out_dir) / "sweep.slurm").string(), pm = (fs::path(out_dir) / "merge.slurm").string();
  write_file_atomic(pa, a.str());
  write_file_atomic(pm, m.str());
  fs::permissions(pa, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  fs::permissions(pm, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  return {pa, pm};
}

}  // namespace dmpc::app

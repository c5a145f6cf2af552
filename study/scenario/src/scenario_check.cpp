#include "scenario_check.hpp"

#include "dmpc/scenario/format.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>

namespace dmpc::study::detail {

namespace pb = google::protobuf;

Path P(std::initializer_list<const char*> names) {
  Path p;
  for (const char* n : names) p.emplace_back(n, -1);
  return p;
}

Path at(Path p, const char* name, int index) {
  p.emplace_back(name, index);
  return p;
}

std::string dotted(const Path& p) {
  std::string s;
  for (const auto& [n, i] : p) s += (s.empty() ? "" : ".") + n + (i >= 0 ? "[" + std::to_string(i) + "]" : "");
  return s;
}

Limits limits(bool allow_large) {
  // Default limits: far above every study in the paper and in scenarios/, low enough that
  // a typo cannot start hours of work or exhaust memory. allow_large: what the integer
  // clock (int64 ns), int counters and memory permit.
  if (!allow_large) return {10'000, 1'000, 86'400, 1'000'000, 1'000, 1'000, 100'000, 1'000'000};
  return {1'000'000, 1'000'000, 1e9, 2'147'483'647, 100'000, 1'000'000, 10'000'000, 2'147'483'647};
}

std::string num(double v) { return format_number(v, kShortest); }

std::vector<std::string> Locator::blamed(const std::string& field) const {
  // The override of this field or of an enclosing one; else every override inside it (an
  // error about a message, e.g. network.loss, may come from any of its fields).
  std::vector<std::string> out;
  for (const auto& o : overrides_)
    if (field == o.path || field.rfind(o.path + ".", 0) == 0 || field.rfind(o.path + "[", 0) == 0) out = {o.path};
  if (!out.empty()) return out;
  for (const auto& o : overrides_)
    if (o.path.rfind(field + ".", 0) == 0 || o.path.rfind(field + "[", 0) == 0) out.push_back(o.path);
  return out;
}

bool Locator::file_location(const Path& path, bool whole, int& line, int& col) const {
  const pb::Descriptor* d = scenario::Scenario::descriptor();
  const pb::TextFormat::ParseInfoTree* t = tree_;
  line = col = -1;
  std::size_t depth = 0;
  for (const auto& [name, idx] : path) {
    const pb::FieldDescriptor* f = d ? d->FindFieldByName(name) : nullptr;
    if (!f || !t) break;
    const int i = f->is_repeated() ? std::max(idx, 0) : -1;
    const auto loc = t->GetLocation(f, i);
    if (loc.line < 0) break;
    line = loc.line;
    col = loc.column;
    ++depth;
    t = f->type() == pb::FieldDescriptor::TYPE_MESSAGE ? t->GetTreeForNested(f, i) : nullptr;
    d = f->message_type();
  }
  return whole ? depth == path.size() : line >= 0;
}

bool Locator::written(const Path& path) const {
  const std::string field = dotted(path);
  // In override order: an override of the field or of one inside it writes it; one of an
  // enclosing message replaces it (the file's text of this field is gone, and the field's
  // value, which the caller checks too, is all there is); PATH= with no value, of it or of
  // an enclosing message, clears it (as if never written).
  int line, col;
  bool written = file_location(path, true, line, col);
  for (const auto& o : overrides_) {
    const bool enclosing = field.rfind(o.path + ".", 0) == 0 || field.rfind(o.path + "[", 0) == 0;
    if (o.value.empty() && (field == o.path || enclosing)) written = false;
    else if (field == o.path || o.path.rfind(field + ".", 0) == 0 || o.path.rfind(field + "[", 0) == 0) written = true;
    else if (enclosing) written = false;
  }
  return written;
}

void Locator::fail(std::initializer_list<Path> paths, const std::string& msg) const {
  const Path& first = *paths.begin();
  const std::string field = dotted(first);
  // Every override that set one of the fields the value derives from is blamed, in the
  // order of `paths` (duration_s and timing.dt_s, both given with --set: both named).
  std::vector<std::string> sets;
  for (const Path& p : paths)
    for (const auto& s : blamed(dotted(p)))
      if (std::find(sets.begin(), sets.end(), s) == sets.end()) sets.push_back(s);
  if (!sets.empty()) {
    std::string where, cleared;
    for (const auto& s : sets) {
      for (const auto& o : overrides_)
        if (o.path == s) {
          where += (where.empty() ? "--set " : ", --set ") + o.path;
          break;
        }
      // PATH= clears a field back to its default; where the field has none that the
      // scenario can run with, the error says that the clearing caused it.
      for (auto o = overrides_.rbegin(); o != overrides_.rend(); ++o)
        if (o->path == s) {
          if (o->value.empty() && cleared.empty()) cleared = " (--set " + s + "= cleared it, and its default is not valid here)";
          break;
        }
    }
    throw ScenarioError(where + ": " + field + ": " + msg + cleared, field, sets);
  }
  int line, col;
  if (file_location(first, false, line, col))
    throw ScenarioError(source_ + ":" + std::to_string(line + 1) + ":" + std::to_string(col + 1) + ": " + field + ": " + msg, field);
  throw ScenarioError(source_ + ": " + field + ": " + msg, field);
}

double Check::real(const Path& p, double v, double lo, double hi, const char* unit, Bound lo_b, Bound hi_b) const {
  const std::string u = unit && *unit ? std::string(" ") + unit : "";
  const std::string range = " (valid: " + std::string(lo_b == open ? "(" : "[") + num(lo) + ", " + num(hi) + (hi_b == open ? ")" : "]") + u + ")";
  if (!std::isfinite(v)) L_.fail(p, "must be a finite number, got " + num(v) + range);
  if (lo_b == open ? !(v > lo) : !(v >= lo)) L_.fail(p, std::string("must be ") + (lo_b == open ? "> " : ">= ") + num(lo) + ", got " + num(v) + range);
  if (hi_b == open ? !(v < hi) : !(v <= hi)) L_.fail(p, std::string("must be ") + (hi_b == open ? "< " : "<= ") + num(hi) + ", got " + num(v) + range);
  return v;
}

std::int64_t Check::count(const Path& p, double v, double lo, double hi, const char* what, bool is_limit) const {
  if (!(v >= lo)) L_.fail(p, "must be >= " + num(lo) + ", got " + num(v));
  if (!(v <= hi)) {
    if (is_limit)
      L_.fail(p, num(v) + " " + what + " is above the limit of " + num(hi) +
                     " (docs/SCENARIOS.md, Limits); --allow-large lifts the limit");
    L_.fail(p, "must be <= " + num(hi) + ", got " + num(v));
  }
  return static_cast<std::int64_t>(v);
}

Duration Check::duration(const Path& p, double s, double lo, double hi, Bound lo_b) const {
  real(p, s, lo, hi, "s", lo_b);
  // Exactly representable: within a thousandth of a nanosecond (or four ulps) of a whole
  // number of nanoseconds. 1e-12 s is refused rather than rounded to 0.
  const double ns = s * 1e9;
  const double whole = std::round(ns);
  if (std::abs(ns - whole) > std::max(1e-3, 4 * std::numeric_limits<double>::epsilon() * std::abs(ns)))
    L_.fail(p, num(s) + " s is not a whole number of nanoseconds (the clock's resolution)");
  if (lo_b == open && whole == 0) L_.fail(p, num(s) + " s rounds to 0 ns; must be at least 1 ns");
  return Duration::from_seconds(s);
}

void Check::unused(const Path& p, bool set, const std::string& because, const std::string& hint) const {
  if (set) L_.fail(p, "is set but ignored " + because + (hint.empty() ? "" : "; " + hint));
}

void Check::unused(const Path& p, bool set, const std::string& because, const std::string& hint, const Path& cause) const {
  if (set) L_.fail({p, cause}, "is set but ignored " + because + (hint.empty() ? "" : "; " + hint));
}

}  // namespace dmpc::study::detail

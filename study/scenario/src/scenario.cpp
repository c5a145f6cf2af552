#include "dmpc/scenario/scenario.hpp"

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>

#include "dmpc/scenario/scenario_live.hpp"
#include "scenario_check.hpp"

namespace dmpc::study {

namespace pb = google::protobuf;
using scenario::Scenario;

namespace {

// "a, b, c": the fields of message type d, as an unknown field's error lists them.
std::string field_list(const pb::Descriptor* d) {
  std::string s;
  for (int i = 0; i < d->field_count(); ++i) s += (i ? ", " : "") + d->field(i)->name();
  return s;
}

// The fields of message type `name` ("dmpc.scenario.Controller"), or "" if unknown.
std::string fields_of(const std::string& name) {
  const pb::Descriptor* d = pb::DescriptorPool::generated_pool()->FindMessageTypeByName(name);
  return d ? field_list(d) : "";
}

// protobuf's message, and for an unknown field the fields there are (as --set lists them).
std::string explained(const std::string& msg) {
  static const std::string kType = "Message type \"", kNoField = "\" has no field named \"";
  const auto at = msg.find(kType), end = msg.find(kNoField);
  if (at != 0 || end == std::string::npos) return msg;
  const std::string fields = fields_of(msg.substr(kType.size(), end - kType.size()));
  if (fields.empty()) return msg;
  return (msg.back() == '.' ? msg.substr(0, msg.size() - 1) : msg) + " (fields: " + fields + ")";
}

class Collector final : public pb::io::ErrorCollector {
 public:
  explicit Collector(std::string source) : source_(std::move(source)) {}
  void AddError(int line, pb::io::ColumnNumber col, const std::string& msg) override {
    if (!first_.empty()) return;
    line_ = line;
    col_ = col;
    first_ = (source_.empty() ? "" : source_ + ":") + std::to_string(line + 1) + ":" + std::to_string(col + 1) + ": " + explained(msg);
  }
  void AddWarning(int, pb::io::ColumnNumber, const std::string&) override {}
  const std::string& first() const { return first_; }
  int line() const { return line_; }  // of the first error, 0-based
  int col() const { return col_; }

 private:
  std::string source_;
  std::string first_;
  int line_ = -1, col_ = -1;
};

// A message ('{' or '<') that the text opens and never closes: where it opens (0-based)
// and the dotted path of the fields it is in.
struct Unclosed {
  int line = -1, col = -1;
  std::string field;
  char brace = '{';
};

// The innermost message left open at the end of `text` (line -1 if none), and the 0-based
// position of the text's last non-blank character. Strings and # comments are skipped.
Unclosed unclosed_message(const std::string& text, int& last_line, int& last_col) {
  struct Open {
    int line, col;
    std::string name;
    char brace;
  };
  std::vector<Open> open;
  std::string word;  // the last field name seen, for the brace after it
  int line = 0, col = 0;
  last_line = last_col = -1;
  for (std::size_t i = 0; i < text.size(); ++i, ++col) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
      col = -1;
      continue;
    }
    if (c != ' ' && c != '\t' && c != '\r') last_line = line, last_col = col;
    if (c == '#') {
      while (i + 1 < text.size() && text[i + 1] != '\n') ++i, ++col;
    } else if (c == '"' || c == '\'') {
      for (++i, ++col; i < text.size() && text[i] != c && text[i] != '\n'; ++i, ++col)
        if (text[i] == '\\' && i + 1 < text.size()) ++i, ++col;
      if (i < text.size()) last_line = line, last_col = col;
      if (i < text.size() && text[i] == '\n') --i, --col;  // an unterminated string: the tokenizer's error, not ours
    } else if (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '[' || c == ']' || c == '.') {
      if (col == 0 || !(std::isalnum(static_cast<unsigned char>(text[i - 1])) || text[i - 1] == '_' || text[i - 1] == '.' ||
                        text[i - 1] == '[' || text[i - 1] == ']'))
        word.clear();
      word += c;
    } else if (c == '{' || c == '<') {
      open.push_back({line, col, word, c});
      word.clear();
    } else if ((c == '}' || c == '>') && !open.empty()) {
      open.pop_back();
    }
  }
  Unclosed u;
  if (open.empty()) return u;
  u.line = open.back().line;
  u.col = open.back().col;
  u.brace = open.back().brace;
  for (const auto& o : open) u.field += (u.field.empty() ? "" : ".") + o.name;
  return u;
}

}  // namespace

void parse_text_format(const std::string& text, const std::string& source, pb::Message& msg, pb::TextFormat::ParseInfoTree& tree) {
  pb::TextFormat::Parser parser;
  Collector errors(source);
  parser.RecordErrorsTo(&errors);
  parser.WriteLocationsTo(&tree);
  if (parser.ParseFromString(text, &msg)) return;
  // A file that ends inside a message (an unclosed `robots {`, a truncated copy) gets
  // protobuf's error at its end ("Expected identifier, got: "), which names neither the
  // brace nor its line: name them.
  int last_line = -1, last_col = -1;
  const Unclosed u = unclosed_message(text, last_line, last_col);
  const bool at_end = errors.line() > last_line || (errors.line() == last_line && errors.col() > last_col);
  if (u.line >= 0 && at_end) {
    const char close = u.brace == '{' ? '}' : '>';
    throw ScenarioError(source + ":" + std::to_string(u.line + 1) + ":" + std::to_string(u.col + 1) + ": " + u.field + ": '" + u.brace +
                            "' is never closed: the " + (source == "<stdin>" ? "input" : "file") + " ends before its '" + close + "'",
                        u.field);
  }
  throw ScenarioError(errors.first().empty() ? source + ": parse error" : errors.first());
}

namespace {

// One step of a field path: name, optional [index] or map key.
struct Step {
  std::string name;
  int index = -1;
};
std::vector<Step> split_path(const std::string& path) {
  std::vector<Step> out;
  std::string cur;
  auto flush = [&] {
    if (cur.empty()) throw ScenarioError("--set " + path + ": empty component in the field path", path, {path});
    Step s;
    const auto lb = cur.find('[');
    if (lb != std::string::npos) {
      if (cur.back() != ']') throw ScenarioError("--set " + path + ": bad index in the field path", path, {path});
      s.name = cur.substr(0, lb);
      const std::string digits = cur.substr(lb + 1, cur.size() - lb - 2);
      const auto r = std::from_chars(digits.data(), digits.data() + digits.size(), s.index);
      if (digits.empty() || r.ec != std::errc{} || r.ptr != digits.data() + digits.size() || s.index < 0)
        throw ScenarioError("--set " + path + ": bad index '[" + digits + "]' (a whole number from 0 to 2147483647)", path, {path});
    } else {
      s.name = cur;
    }
    out.push_back(s);
    cur.clear();
  };
  for (char ch : path) {
    if (ch == '.') flush();
    else cur += ch;
  }
  flush();
  return out;
}

// Sets one field from the text of an override. A string field takes a bare word
// (network.loss.model=bernoulli) as well as a quoted text-format string.
// `why`: the parser's reason when it returns false ("1:22: Message type ... has no field
// named ..."), or empty.
bool set_value(pb::Message* msg, const pb::FieldDescriptor* f, const std::string& value, std::string& why) {
  const bool quoted = !value.empty() && (value.front() == '"' || value.front() == '\'');
  if (f->type() == pb::FieldDescriptor::TYPE_STRING && !quoted) {
    if (f->is_repeated()) msg->GetReflection()->AddString(msg, f, value);
    else msg->GetReflection()->SetString(msg, f, value);
    return true;
  }
  pb::TextFormat::Parser parser;
  Collector errors("");
  parser.RecordErrorsTo(&errors);
  const bool ok = parser.ParseFieldValueFromString(value, f, msg);
  why = ok ? "" : errors.first();
  return ok;
}

// One --set applied to a scenario: its path walked step by step (a field, a list element,
// a map key), and its value set at the end (or, with an empty value, the field cleared).
class OverrideApplier {
 public:
  OverrideApplier(Scenario& sc, const Override& o) : o_(o), where_("--set " + o.path + "=" + o.value), msg_(&sc) {}

  void apply() {
    const auto steps = split_path(o_.path);
    for (std::size_t i = 0; i < steps.size(); ++i) {
      const bool last = i + 1 == steps.size();
      const pb::FieldDescriptor* f = field(steps[i]);
      if (f->is_map()) return set_map(f, steps, i);
      if (f->is_repeated()) {
        if (enter_list(f, steps[i], last)) return;
        continue;
      }
      if (last) {
        reflection()->ClearField(msg_, f);  // PATH= (no value) leaves it cleared: as if never written
        if (!o_.value.empty()) set(msg_, f);
        return;
      }
      enter(f, steps[i]);
    }
  }

 private:
  [[noreturn]] void fail(const std::string& msg) const { throw ScenarioError(where_ + ": " + msg, o_.path, {o_.path}); }
  // The value does not parse as field f's (why_: the parser's reason).
  std::string invalid(const pb::FieldDescriptor* f) const {
    return "'" + o_.value + "' is not a valid " + std::string(f->type_name()) + " for " + o_.path + (why_.empty() ? "" : " (" + why_ + ")");
  }
  void set(pb::Message* m, const pb::FieldDescriptor* f) {
    if (!set_value(m, f, o_.value, why_)) fail(invalid(f));
  }
  const pb::Reflection* reflection() const { return msg_->GetReflection(); }
  // A scratch message of field f's type, for the rest of a clearing path through a message
  // that is absent: the path is checked on it, and nothing of the scenario changes.
  pb::Message* absent(const pb::FieldDescriptor* f) {
    scratch_.reset(pb::MessageFactory::generated_factory()->GetPrototype(f->message_type())->New());
    return scratch_.get();
  }
  // The current message's field of this step, which must exist and take the step's index.
  const pb::FieldDescriptor* field(const Step& st) const {
    const pb::Descriptor* d = msg_->GetDescriptor();
    const pb::FieldDescriptor* f = d->FindFieldByName(st.name);
    if (!f) fail(d->full_name() + " has no field '" + st.name + "' (fields: " + field_list(d) + ")");
    if (st.index >= 0 && (!f->is_repeated() || f->is_map()))
      fail(st.name + " is not a list; it takes no index (write " + st.name + " without [" + std::to_string(st.index) + "])");
    return f;
  }
  // map<string, double>: path.to.map.KEY=value sets a key, path.to.map.KEY= removes it, and
  // path.to.map= (no value) clears the map.
  void set_map(const pb::FieldDescriptor* f, const std::vector<Step>& steps, std::size_t i) {
    const pb::Reflection* r = reflection();
    const std::string& name = steps[i].name;
    if (i + 1 == steps.size() && o_.value.empty()) {
      r->ClearField(msg_, f);
      return;
    }
    if (i + 2 != steps.size()) fail("a map field takes one key: " + name + ".KEY=VALUE (" + name + "= clears it)");
    if (steps[i + 1].index >= 0) fail("a map key takes no index");
    const std::string& key = steps[i + 1].name;
    const pb::FieldDescriptor* kf = f->message_type()->FindFieldByName("key");
    const pb::FieldDescriptor* vf = f->message_type()->FindFieldByName("value");
    pb::Message* entry = nullptr;
    int at = -1;
    for (int k = 0; k < r->FieldSize(*msg_, f); ++k) {
      pb::Message* e = r->MutableRepeatedMessage(msg_, f, k);
      if (e->GetReflection()->GetString(*e, kf) == key) entry = e, at = k;
    }
    if (o_.value.empty()) {  // PATH.KEY= removes the key
      if (at >= 0) {
        r->SwapElements(msg_, f, at, r->FieldSize(*msg_, f) - 1);
        r->RemoveLast(msg_, f);
      }
      return;
    }
    if (!entry) {
      entry = r->AddMessage(msg_, f);
      entry->GetReflection()->SetString(entry, kf, key);
    }
    set(entry, vf);
  }
  // A repeated field: list=value replaces the list by one element, list= empties it,
  // list[size]=value appends, list[i].field descends into element i (list[size].field into
  // a new one). True when the override is done.
  bool enter_list(const pb::FieldDescriptor* f, const Step& st, bool last) {
    const pb::Reflection* r = reflection();
    if (st.index < 0) {
      if (!last) fail(st.name + " is repeated; name an element, e.g. " + st.name + "[0]");
      r->ClearField(msg_, f);
      if (!o_.value.empty()) set(msg_, f);
      return true;
    }
    const int size = r->FieldSize(*msg_, f);
    if (last && st.index < size)
      fail(o_.value.empty() ? "an element of a list cannot be cleared alone; give the list again (" + st.name +
                                  "={...} replaces it by one element, " + st.name + "= empties it)"
                            : "replacing one element of a repeated field is not supported; set its fields");
    if (st.index > size || (st.index == size && last && o_.value.empty()))
      fail(st.name + " has " + std::to_string(size) + " elements; index " + std::to_string(st.index) + " is out of range (" + st.name +
           "[" + std::to_string(size) + "] appends one)");
    if (last) {  // one past the end: appends the value
      set(msg_, f);
      return true;
    }
    if (f->type() != pb::FieldDescriptor::TYPE_MESSAGE) fail(st.name + " is a list of " + f->type_name() + ", not of messages");
    if (st.index == size && o_.value.empty()) msg_ = absent(f);  // clearing inside an element that is not there
    else msg_ = st.index == size ? r->AddMessage(msg_, f) : r->MutableRepeatedMessage(msg_, f, st.index);
    return false;
  }
  // Descends into a singular message field.
  void enter(const pb::FieldDescriptor* f, const Step& st) {
    if (f->type() != pb::FieldDescriptor::TYPE_MESSAGE) fail(st.name + " is a " + f->type_name() + ", not a message");
    // Clearing inside a message that is not there: nothing to clear, and the message must
    // not come into being (it would count as written); the rest of the path is still checked.
    const pb::Reflection* r = reflection();
    msg_ = o_.value.empty() && !r->HasField(*msg_, f) ? absent(f) : r->MutableMessage(msg_, f);
  }

  const Override& o_;
  const std::string where_;
  pb::Message* msg_;                    // the message the walk has reached
  std::unique_ptr<pb::Message> scratch_;  // absent()'s
  std::string why_;                     // set_value's reason for its last failure
};

void apply_override(Scenario& sc, const Override& o) { OverrideApplier(sc, o).apply(); }

}  // namespace

Override parse_override(const std::string& arg) {
  const auto eq = arg.find('=');
  if (eq == std::string::npos || eq == 0) throw ScenarioError("--set " + arg + ": expected path.to.field=value");
  return {arg.substr(0, eq), arg.substr(eq + 1)};
}

std::string_view to_string(SolverBackend b) { return b == SolverBackend::ipopt ? "ipopt" : "newton"; }

std::string_view to_string(FaultKind k) {
  switch (k) {
    case FaultKind::link_down: return "link_down";
    case FaultKind::link_up: return "link_up";
    case FaultKind::node_crash: return "node_crash";
    case FaultKind::node_restart: return "node_restart";
    case FaultKind::partition: return "partition";
    case FaultKind::heal: return "heal";
  }
  return "?";
}

RunConfig load_scenario_text(const std::string& text, const std::string& source, const std::vector<Override>& overrides,
                             const std::uint64_t* seed_override, const LoadOptions& options) {
  if (text.size() > options.max_file_bytes)
    throw ScenarioError(source + ": the scenario is larger than " + std::to_string(options.max_file_bytes) + " bytes");
  Scenario sc;
  pb::TextFormat::ParseInfoTree tree;
  parse_text_format(text, source, sc, tree);
  for (const auto& o : overrides) apply_override(sc, o);
  if (seed_override) sc.set_seed(*seed_override);
  const detail::Locator L(source, &tree, overrides);
  RunConfig rc = detail::convert(sc, L, options);
  pb::TextFormat::PrintToString(sc, &rc.scenario_text);
  // The live section is read by dmpcsim live only, but range-checked whatever the command
  // (docs/SCENARIOS.md): a bad value is refused where it was written, or on its --set.
  if (sc.has_live()) {
    try {
      (void)live_section(rc, false);  // the team's ports: when live runs (a sweep may vary the count)
    } catch (const ScenarioError& e) {
      const std::string prefix = rc.source + ": " + e.field() + ": ", what = e.what();
      detail::Path path;
      for (std::size_t at = 0, dot; at <= e.field().size(); at = dot + 1) {
        dot = std::min(e.field().find('.', at), e.field().size());
        path.emplace_back(e.field().substr(at, dot - at), -1);
      }
      L.fail(path, what.rfind(prefix, 0) == 0 ? what.substr(prefix.size()) : what);
    }
  }
  return rc;
}

namespace {

// At most max_bytes + 1 of `in`, so that an endless input (/dev/zero, a pipe) ends.
std::string read_capped(std::istream& in, const std::string& name, const std::string& what, std::size_t max_bytes) {
  std::string out;
  char buf[65536];
  while (in && out.size() <= max_bytes) {
    in.read(buf, sizeof buf);
    out.append(buf, static_cast<std::size_t>(in.gcount()));
  }
  if (in.bad()) throw ScenarioError(name + ": cannot read the " + what);
  if (out.size() > max_bytes) throw ScenarioError(name + ": the " + what + " is larger than " + std::to_string(max_bytes) + " bytes");
  return out;
}

}  // namespace

std::string read_text_file(const std::string& path, const std::string& what, std::size_t max_bytes) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw ScenarioError(path + ": is a directory, not a " + what);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(path + ": cannot open the " + what);
  return read_capped(in, path, what, max_bytes);
}

std::string read_scenario_file(const std::string& path, const LoadOptions& options) {
  // "-" is standard input, named <stdin> in errors (as <stdin>:LINE:COL).
  const bool std_in = path == kStdinPath;
  const std::string source = scenario_source(path);
  std::string text =
      std_in ? read_capped(std::cin, source, "scenario", options.max_file_bytes) : read_text_file(path, "scenario file", options.max_file_bytes);
  if (text.find_first_not_of(" \t\r\n") == std::string::npos)
    throw ScenarioError(source + (std_in ? ": the scenario on standard input is empty" : ": the scenario file is empty"));
  return text;
}

std::string scenario_source(const std::string& path) { return path == kStdinPath ? "<stdin>" : path; }

RunConfig load_scenario(const std::string& path, const std::vector<Override>& overrides, const std::uint64_t* seed_override,
                        const LoadOptions& options) {
  return load_scenario_text(read_scenario_file(path, options), scenario_source(path), overrides, seed_override, options);
}

std::function<std::unique_ptr<agents::Solver>()> solver_factory(const RunConfig& rc) {
  const std::string name(to_string(rc.solver_backend));
  const agents::SolverOptions so = rc.solver_options;
  return [name, so] { return agents::make_solver(name, so); };
}

agents::TeamConfig team_config(const RunConfig& rc) {
  agents::TeamConfig t;
  t.controller = rc.controller;
  t.start = rc.start;
  t.range = rc.medium.range.range;
  t.dt = rc.timing.dt_s;
  t.cycles = rc.timing.cycles;
  t.plant_integrator = rc.timing.plant_integrator;
  t.plant_substeps = rc.timing.plant_substeps;
  t.solver = std::string(to_string(rc.solver_backend));
  t.solver_options = rc.solver_options;
  t.robot_radius = rc.robot_radius;
  return t;
}

}  // namespace dmpc::study

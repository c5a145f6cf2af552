#include "dmpc/app/scenario.hpp"

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace dmpc::app {

namespace pb = google::protobuf;
using scenario::Scenario;

namespace {

class Collector final : public pb::io::ErrorCollector {
 public:
  explicit Collector(std::string source) : source_(std::move(source)) {}
  void AddError(int line, pb::io::ColumnNumber col, const std::string& msg) override {
    if (first_.empty()) first_ = source_ + ":" + std::to_string(line + 1) + ":" + std::to_string(col + 1) + ": " + msg;
  }
  void AddWarning(int, pb::io::ColumnNumber, const std::string&) override {}
  const std::string& first() const { return first_; }

 private:
  std::string source_;
  std::string first_;
};

}  // namespace

void parse_text_format(const std::string& text, const std::string& source, pb::Message& msg, pb::TextFormat::ParseInfoTree& tree) {
  pb::TextFormat::Parser parser;
  Collector errors(source);
  parser.RecordErrorsTo(&errors);
  parser.WriteLocationsTo(&tree);
  if (!parser.ParseFromString(text, &msg)) throw ScenarioError(errors.first().empty() ? source + ": parse error" : errors.first());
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
    if (cur.empty()) throw ScenarioError("empty component in field path '" + path + "'");
    Step s;
    const auto lb = cur.find('[');
    if (lb != std::string::npos) {
      if (cur.back() != ']') throw ScenarioError("bad index in field path '" + path + "'");
      s.name = cur.substr(0, lb);
      s.index = std::stoi(cur.substr(lb + 1, cur.size() - lb - 2));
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

std::string field_list(const pb::Descriptor* d) {
  std::string s;
  for (int i = 0; i < d->field_count(); ++i) s += (i ? ", " : "") + d->field(i)->name();
  return s;
}

void apply_override(Scenario& sc, const Override& o) {
  const std::string where = "--set " + o.path + "=" + o.value;
  const auto steps = split_path(o.path);
  pb::Message* msg = &sc;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const Step& st = steps[i];
    const pb::Descriptor* d = msg->GetDescriptor();
    const pb::Reflection* r = msg->GetReflection();
    const pb::FieldDescriptor* f = d->FindFieldByName(st.name);
    const bool last = i + 1 == steps.size();
    if (!f) throw ScenarioError(where + ": " + d->full_name() + " has no field '" + st.name + "' (fields: " + field_list(d) + ")");
    if (f->is_map()) {
      // map<string, double>: path.to.map.KEY=value
      if (i + 2 != steps.size()) throw ScenarioError(where + ": a map field takes one key: " + st.name + ".KEY=VALUE");
      const std::string key = steps[i + 1].name;
      const pb::FieldDescriptor* kf = f->message_type()->FindFieldByName("key");
      const pb::FieldDescriptor* vf = f->message_type()->FindFieldByName("value");
      pb::Message* entry = nullptr;
      for (int k = 0; k < r->FieldSize(*msg, f); ++k) {
        pb::Message* e = r->MutableRepeatedMessage(msg, f, k);
        if (e->GetReflection()->GetString(*e, kf) == key) entry = e;
      }
      if (!entry) {
        entry = r->AddMessage(msg, f);
        entry->GetReflection()->SetString(entry, kf, key);
      }
      if (!pb::TextFormat::ParseFieldValueFromString(o.value, vf, entry))
        throw ScenarioError(where + ": '" + o.value + "' is not a valid " + vf->type_name() + " for " + o.path);
      return;
    }
    if (f->is_repeated()) {
      if (st.index < 0) {
        if (!last) throw ScenarioError(where + ": " + st.name + " is repeated; name an element, e.g. " + st.name + "[0]");
        r->ClearField(msg, f);  // --set list=value replaces the list by one element
        if (!pb::TextFormat::ParseFieldValueFromString(o.value, f, msg))
          throw ScenarioError(where + ": '" + o.value + "' is not a valid " + f->type_name() + " for " + o.path);
        return;
      }
      if (st.index >= r->FieldSize(*msg, f))
        throw ScenarioError(where + ": " + st.name + " has " + std::to_string(r->FieldSize(*msg, f)) + " elements; index " +
                            std::to_string(st.index) + " is out of range");
      if (last) {
        throw ScenarioError(where + ": replacing one element of a repeated field is not supported; set its fields");
      }
      msg = r->MutableRepeatedMessage(msg, f, st.index);
      continue;
    }
    if (last) {
      r->ClearField(msg, f);
      if (!pb::TextFormat::ParseFieldValueFromString(o.value, f, msg))
        throw ScenarioError(where + ": '" + o.value + "' is not a valid " + f->type_name() + " for " + o.path);
      return;
    }
    if (f->type() != pb::FieldDescriptor::TYPE_MESSAGE)
      throw ScenarioError(where + ": " + st.name + " is a " + f->type_name() + ", not a message");
    msg = r->MutableMessage(msg, f);
  }
}

// Maps a field path to where it was written, for error messages.
class Locator {
 public:
  Locator(std::string source, const pb::TextFormat::ParseInfoTree* tree, std::set<std::string> overridden)
      : source_(std::move(source)), tree_(tree), overridden_(std::move(overridden)) {}

  [[noreturn]] void fail(const std::vector<std::pair<std::string, int>>& path, const std::string& msg) const {
    std::string dotted;
    for (const auto& [n, i] : path) dotted += (dotted.empty() ? "" : ".") + n + (i >= 0 ? "[" + std::to_string(i) + "]" : "");
    // Blame the override of this field or of an enclosing one; else every override inside
    // it (an error about a message, e.g. network.loss, may come from any of its fields).
    for (const auto& o : overridden_)
      if (dotted == o || dotted.rfind(o + ".", 0) == 0) throw ScenarioError("--set " + o + ": " + dotted + ": " + msg);
    std::string inside;
    for (const auto& o : overridden_)
      if (o.rfind(dotted + ".", 0) == 0) inside += (inside.empty() ? "--set " : ", --set ") + o;
    if (!inside.empty()) throw ScenarioError(inside + ": " + dotted + ": " + msg);
    // Walk the parse-info tree as deep as the path was written.
    const pb::Descriptor* d = Scenario::descriptor();
    const pb::TextFormat::ParseInfoTree* t = tree_;
    int line = -1, col = -1;
    for (const auto& [name, idx] : path) {
      const pb::FieldDescriptor* f = d ? d->FindFieldByName(name) : nullptr;
      if (!f || !t) break;
      const int i = f->is_repeated() ? std::max(idx, 0) : -1;
      const auto loc = t->GetLocation(f, i);
      if (loc.line < 0) break;
      line = loc.line;
      col = loc.column;
      t = f->type() == pb::FieldDescriptor::TYPE_MESSAGE ? t->GetTreeForNested(f, i) : nullptr;
      d = f->message_type();
    }
    if (line >= 0)
      throw ScenarioError(source_ + ":" + std::to_string(line + 1) + ":" + std::to_string(col + 1) + ": " + dotted + ": " + msg);
    throw ScenarioError(source_ + ": " + dotted + ": " + msg);
  }

 private:
  std::string source_;
  const pb::TextFormat::ParseInfoTree* tree_;
  std::set<std::string> overridden_;
};

using Path = std::vector<std::pair<std::string, int>>;
Path P(std::initializer_list<const char*> names) {
  Path p;
  for (const char* n : names) p.emplace_back(n, -1);
  return p;
}

RunConfig convert(const Scenario& sc, const Locator& L, const std::string& source) {
  RunConfig rc;
  rc.source = source;
  rc.name = sc.name().empty() ? source : sc.name();
  rc.seed = sc.seed();
  rc.duration_s = sc.duration_s() > 0 ? sc.duration_s() : 60.0;
  if (sc.duration_s() < 0) L.fail(P({"duration_s"}), "must be > 0");

  // Curve
  rc.curve_name = sc.curve().name().empty() ? "quartic" : sc.curve().name();
  const auto* entry = agents::CurveRegistry::instance().find(rc.curve_name);
  if (!entry) {
    std::string known;
    for (const auto& n : agents::CurveRegistry::instance().names()) known += " " + n;
    L.fail(P({"curve", "name"}), "unknown curve '" + rc.curve_name + "' (known:" + known + ")");
  }
  std::map<std::string, double> params(sc.curve().params().begin(), sc.curve().params().end());
  for (const auto& [k, v] : params) {
    if (!entry->defaults.count(k)) L.fail(P({"curve", "params"}), "curve '" + rc.curve_name + "' has no parameter '" + k + "'");
    rc.curve_params[k] = v;
  }
  try {
    (void)agents::CurveRegistry::instance().make(rc.curve_name, rc.curve_params);
  } catch (const agents::CurveError& e) {
    L.fail(P({"curve", "params"}), e.what());
  }

  // Robots
  const auto& rb = sc.robots();
  rc.robot_radius = rb.has_radius_m() ? rb.radius_m() : 0.3;
  if (!(rc.robot_radius > 0)) L.fail(P({"robots", "radius_m"}), "must be > 0");
  for (const auto& s : rb.start()) rc.start.emplace_back(s.x(), s.y());
  if (rb.has_count()) {
    if (!rc.start.empty()) L.fail(P({"robots", "count"}), "give either start positions or count with line_from/line_step, not both");
    for (std::uint32_t k = 0; k < rb.count(); ++k)
      rc.start.emplace_back(rb.line_from().x() + k * rb.line_step().x(), rb.line_from().y() + k * rb.line_step().y());
  }
  if (rc.start.empty()) L.fail(P({"robots"}), "no robots: give start positions or count");
  for (std::size_t i = 0; i < rc.start.size(); ++i)
    for (std::size_t j = i + 1; j < rc.start.size(); ++j)
      if ((rc.start[i] - rc.start[j]).norm() < 1e-9)
        L.fail(P({"robots"}), "robots " + std::to_string(i) + " and " + std::to_string(j) + " start at the same position");

  // A number that is given or defaulted, finite, and > 0 (or >= 0), reported as section.name.
  auto checked = [&](const char* section, bool has, double v, double def, const char* name, bool allow_zero) {
    const double x = has ? v : def;
    if (!(allow_zero ? x >= 0 : x > 0) || !std::isfinite(x)) L.fail(P({section, name}), allow_zero ? "must be >= 0" : "must be > 0");
    return x;
  };

  // Controller
  const auto& c = sc.controller();
  auto& cc = rc.controller;
  auto pos = [&](bool has, double v, double def, const char* name, bool allow_zero) {
    return checked("controller", has, v, def, name, allow_zero);
  };
  cc.weights.eta1 = pos(c.has_eta1(), c.eta1(), 1, "eta1", true);
  cc.weights.eta2 = pos(c.has_eta2(), c.eta2(), 5, "eta2", true);
  cc.weights.eta3 = pos(c.has_eta3(), c.eta3(), 5, "eta3", true);
  cc.weights.zeta = pos(c.has_zeta(), c.zeta(), 10, "zeta", false);
  cc.weights.eps = pos(c.has_eps(), c.eps(), 4 * rc.robot_radius * rc.robot_radius, "eps", true);
  cc.weights.theta_d = {c.has_theta_d1() ? c.theta_d1() : 0.5, c.has_theta_d2() ? c.theta_d2() : 0.5};
  cc.theta_max = pos(c.has_theta_max(), c.theta_max(), 1, "theta_max", false);
  cc.rho = pos(c.has_rho(), c.rho(), 4, "rho", false);
  auto gain = [&](const scenario::Gain& g, bool present, agents::Gain def, const char* name) {
    if (!present) return def;
    try {
      return agents::Gain::parse(g.kind(), g.has_k() ? g.k() : 1.0);
    } catch (const std::exception& e) {
      L.fail(P({"controller", name, "kind"}), e.what());
    }
  };
  cc.field.G = gain(c.convergence_gain(), c.has_convergence_gain(), cc.field.G, "convergence_gain");
  cc.field.H = gain(c.circulation_gain(), c.has_circulation_gain(), cc.field.H, "circulation_gain");
  cc.field.grad_eps = pos(c.has_grad_eps(), c.grad_eps(), cc.field.grad_eps, "grad_eps", false);
  const double horizon = pos(c.has_horizon_s(), c.horizon_s(), 1.0, "horizon_s", false);
  cc.prediction.step = pos(c.has_prediction_step_s(), c.prediction_step_s(), 0.1, "prediction_step_s", false);
  const double steps = horizon / cc.prediction.step;
  if (std::abs(steps - std::round(steps)) > 1e-9 * steps)
    L.fail(P({"controller", "horizon_s"}), "must be a whole number of prediction steps");
  cc.prediction.steps = static_cast<int>(std::lround(steps));
  if (c.integrator().empty() || c.integrator() == "euler") cc.prediction.integrator = agents::Integrator::euler;
  else if (c.integrator() == "rk4") cc.prediction.integrator = agents::Integrator::rk4;
  else L.fail(P({"controller", "integrator"}), "'" + c.integrator() + "' is not one of euler, rk4");
  if (c.apply().empty() || c.apply() == "theta_self") cc.apply = agents::ApplyRule::theta_self;
  else if (c.apply() == "z_self") cc.apply = agents::ApplyRule::z_self;
  else L.fail(P({"controller", "apply"}), "'" + c.apply() + "' is not one of theta_self, z_self");
  cc.reset_duals_each_cycle = c.reset_duals_each_cycle();
  rc.timing.neighbor_hold_cycles = c.has_neighbor_hold_cycles() ? c.neighbor_hold_cycles() : 0;

  // Solver, ADMM
  rc.solver = sc.solver().backend().empty() ? "newton" : sc.solver().backend();
  if (rc.solver != "newton" && rc.solver != "ipopt") L.fail(P({"solver", "backend"}), "'" + rc.solver + "' is not one of newton, ipopt");
  if (sc.solver().has_tol()) rc.solver_options.tol = checked("solver", true, sc.solver().tol(), 0, "tol", false);
  if (sc.solver().has_max_iterations()) {
    if (sc.solver().max_iterations() < 1) L.fail(P({"solver", "max_iterations"}), "must be >= 1");
    rc.solver_options.max_iterations = sc.solver().max_iterations();
  }
  cc.n_max = sc.admm().has_n_max() ? static_cast<int>(sc.admm().n_max()) : 5;
  if (cc.n_max < 1) L.fail(P({"admm", "n_max"}), "must be >= 1");

  // Timing
  const auto& t = sc.timing();
  auto& tm = rc.timing;
  auto tpos = [&](bool has, double v, double def, const char* name, bool allow_zero) {
    return checked("timing", has, v, def, name, allow_zero);
  };
  tm.dt_s = tpos(t.has_dt_s(), t.dt_s(), 0.1, "dt_s", false);
  tm.dt = Duration::from_seconds(tm.dt_s);
  tm.beacon_window = Duration::from_seconds(tpos(t.has_beacon_window_s(), t.beacon_window_s(), 0, "beacon_window_s", true));
  tm.update_window = Duration::from_seconds(tpos(t.has_update_window_s(), t.update_window_s(), 0, "update_window_s", true));
  tm.z_window = Duration::from_seconds(tpos(t.has_z_window_s(), t.z_window_s(), 0, "z_window_s", true));
  if (t.compute_time().empty() || t.compute_time() == "zero") tm.compute = agents::ComputeTime::zero;
  else if (t.compute_time() == "fixed") tm.compute = agents::ComputeTime::fixed;
  else if (t.compute_time() == "measured") tm.compute = agents::ComputeTime::measured;
  else L.fail(P({"timing", "compute_time"}), "'" + t.compute_time() + "' is not one of zero, fixed, measured");
  tm.compute_fixed = Duration::from_seconds(tpos(t.has_compute_fixed_s(), t.compute_fixed_s(), 0, "compute_fixed_s", true));
  tm.compute_factor = tpos(t.has_compute_factor(), t.compute_factor(), 1, "compute_factor", false);
  if (t.plant_integrator().empty() || t.plant_integrator() == "rk4") tm.plant_integrator = agents::Integrator::rk4;
  else if (t.plant_integrator() == "euler") tm.plant_integrator = agents::Integrator::euler;
  else L.fail(P({"timing", "plant_integrator"}), "'" + t.plant_integrator() + "' is not one of rk4, euler");
  tm.plant_substeps = t.has_plant_substeps() ? static_cast<int>(t.plant_substeps()) : 4;
  if (tm.plant_substeps < 1) L.fail(P({"timing", "plant_substeps"}), "must be >= 1");
  const double cycles = rc.duration_s / tm.dt_s;
  if (std::abs(cycles - std::round(cycles)) > 1e-9 * cycles) L.fail(P({"duration_s"}), "must be a whole number of periods dt_s");
  tm.cycles = static_cast<int>(std::lround(cycles));

  // Network
  const auto& n = sc.network();
  auto& m = rc.medium;
  m.seed = rc.seed;
  m.range.range = n.has_range_m() ? n.range_m() : 1.0;
  if (!(m.range.range > 0)) L.fail(P({"network", "range_m"}), "must be > 0");
  m.range.kind = n.range_model().kind().empty() ? "unit_disk" : n.range_model().kind();
  m.range.full = n.range_model().full_m();
  m.range.edge_probability = n.range_model().edge_probability();
  try {
    (void)netsim::make_range_gate(m.range);
  } catch (const std::exception& e) {
    L.fail(P({"network", "range_model"}), e.what());
  }
  const auto& l = n.loss();
  m.loss.model = l.model().empty() ? "none" : l.model();
  m.loss.p = l.p();
  if (m.loss.model == "gilbert_elliott") {
    const bool by_mean = l.has_mean_loss() || l.has_mean_burst();
    const bool by_tr = l.has_p_good_to_bad() || l.has_p_bad_to_good();
    if (by_mean == by_tr) L.fail(P({"network", "loss"}), "gilbert_elliott needs either mean_loss and mean_burst, or p_good_to_bad and p_bad_to_good");
    if (by_mean) {
      try {
        m.loss = netsim::LossConfig::gilbert_elliott_from_mean(l.mean_loss(), l.mean_burst());
      } catch (const std::exception& e) {
        L.fail(P({"network", "loss", l.has_mean_loss() ? "mean_loss" : "mean_burst"}), e.what());
      }
    } else {
      m.loss.p_good_to_bad = l.p_good_to_bad();
      m.loss.p_bad_to_good = l.p_bad_to_good();
    }
    if (l.has_loss_in_good()) m.loss.loss_in_good = l.loss_in_good();
    if (l.has_loss_in_bad()) m.loss.loss_in_bad = l.loss_in_bad();
  }
  try {
    (void)netsim::make_loss_model(m.loss);
  } catch (const std::exception& e) {
    L.fail(P({"network", "loss"}), e.what());
  }
  m.latency.base_s = n.latency().base_s();
  m.latency.jitter = n.latency().jitter().empty() ? "none" : n.latency().jitter();
  m.latency.jitter_s = n.latency().jitter_s();
  try {
    (void)netsim::make_latency_model(m.latency);
  } catch (const std::exception& e) {
    L.fail(P({"network", "latency"}), e.what());
  }
  m.bandwidth_bps = n.bandwidth_bps();
  if (m.bandwidth_bps < 0) L.fail(P({"network", "bandwidth_bps"}), "must be >= 0");
  m.queue_limit = n.queue_limit();
  m.trace_radius = n.has_trace_radius_m() ? n.trace_radius_m() : 2 * m.range.range;
  if (m.trace_radius < m.range.range) L.fail(P({"network", "trace_radius_m"}), "must be >= range_m");

  // Faults
  const int nr = static_cast<int>(rc.start.size());
  for (int i = 0; i < sc.faults_size(); ++i) {
    const auto& f = sc.faults(i);
    auto fp = [&](const char* field) { return Path{{"faults", i}, {field, -1}}; };
    RunConfig::Fault F{f.t_s(), f.kind(), f.a(), f.b(), f.one_way(), {}};
    if (f.t_s() < 0 || f.t_s() > rc.duration_s) L.fail(fp("t_s"), "must lie in [0, duration_s]");
    auto robot = [&](int r, const char* field) {
      if (r < 0 || r >= nr) L.fail(fp(field), "robot " + std::to_string(r) + " does not exist (robots 0.." + std::to_string(nr - 1) + ")");
    };
    if (F.kind == "link_down" || F.kind == "link_up") {
      robot(F.a, "a");
      robot(F.b, "b");
      if (F.a == F.b) L.fail(fp("b"), "a link joins two different robots");
    } else if (F.kind == "node_crash" || F.kind == "node_restart") {
      robot(F.a, "a");
    } else if (F.kind == "partition") {
      if (f.groups_size() == 0) L.fail(fp("groups"), "a partition needs at least one group");
      F.group.assign(static_cast<std::size_t>(nr), f.groups_size());  // unlisted robots: one more group
      for (int g = 0; g < f.groups_size(); ++g)
        for (int r : f.groups(g).robots()) {
          robot(r, "groups");
          if (F.group[static_cast<std::size_t>(r)] != f.groups_size()) L.fail(fp("groups"), "robot " + std::to_string(r) + " is in two groups");
          F.group[static_cast<std::size_t>(r)] = g;
        }
    } else if (F.kind != "heal") {
      L.fail(fp("kind"), "'" + F.kind + "' is not one of link_down, link_up, node_crash, node_restart, partition, heal");
    }
    rc.faults.push_back(F);
  }
  return rc;
}

}  // namespace

Override parse_override(const std::string& arg) {
  const auto eq = arg.find('=');
  if (eq == std::string::npos || eq == 0) throw ScenarioError("--set " + arg + ": expected path.to.field=value");
  return {arg.substr(0, eq), arg.substr(eq + 1)};
}

RunConfig load_scenario_text(const std::string& text, const std::string& source, const std::vector<Override>& overrides,
                             const std::uint64_t* seed_override) {
  Scenario sc;
  pb::TextFormat::ParseInfoTree tree;
  parse_text_format(text, source, sc, tree);
  std::set<std::string> overridden;
  for (const auto& o : overrides) {
    apply_override(sc, o);
    overridden.insert(o.path);
  }
  if (seed_override) sc.set_seed(*seed_override);
  Locator L(source, &tree, overridden);
  RunConfig rc = convert(sc, L, source);
  pb::TextFormat::PrintToString(sc, &rc.scenario_text);
  return rc;
}

std::string read_text_file(const std::string& path, const std::string& what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(path + ": cannot open the " + what);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

RunConfig load_scenario(const std::string& path, const std::vector<Override>& overrides, const std::uint64_t* seed_override) {
  return load_scenario_text(read_text_file(path, "scenario file"), path, overrides, seed_override);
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
  t.solver = rc.solver;
  t.solver_options = rc.solver_options;
  t.robot_radius = rc.robot_radius;
  return t;
}

}  // namespace dmpc::app

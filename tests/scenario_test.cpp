// Tests of the scenario boundary: every validation rule through load_scenario /
// load_scenario_text (each refusal names its origin and its field), the typed configs,
// the warnings, placements, and the binary's exit status on bad input (nothing written).
#include <gtest/gtest.h>

#include <google/protobuf/descriptor.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "dmpc/run/runner.hpp"
#include "dmpc/scenario/scenario.hpp"
#include "dmpc/scenario/format.hpp"
#include "dmpc/sweep/sweep.hpp"

using namespace dmpc;
using namespace dmpc::study;

namespace {

std::string paper_path() { return std::string(DMPC_SOURCE_DIR) + "/scenarios/paper.textproto"; }
std::string paper_text() { return read_text_file(paper_path(), "scenario"); }

// The error of loading the paper scenario with these overrides ("" if it loads).
struct Refusal {
  std::string what, field;
  std::vector<std::string> sets;
  bool refused = false;
};
Refusal refusal(const std::string& text, const std::vector<Override>& o = {}, const LoadOptions& opt = {}) {
  Refusal r;
  try {
    load_scenario_text(text, "t.textproto", o, nullptr, opt);
  } catch (const ScenarioError& e) {
    r = {e.what(), e.field(), e.blamed_sets(), true};
  }
  return r;
}
Refusal paper_with(const std::vector<Override>& o, const LoadOptions& opt = {}) { return refusal(paper_text(), o, opt); }
// Loads `text` with `o`; throws a std::runtime_error with the refusal's text if refused.
void refusal_free(const std::string& text, const std::vector<Override>& o) {
  const Refusal r = refusal(text, o);
  if (r.refused) throw std::runtime_error(r.what);
}

constexpr const char* kTwo = "robots { count: 2 line_from { x: 3 } line_step { y: 1 } }\n";

}  // namespace

// ---- Numbers: finite, in range (issue 16, sections 1 and 2) ----

TEST(ScenarioValidation, NanAndInfinityAreRefusedInEveryNumericFieldThatTheProbeFound) {
  const std::vector<std::pair<Override, std::string>> cases = {
      {{"controller.theta_d1", "nan"}, "controller.theta_d1"},
      {{"robots.line_from.x", "nan"}, "robots.line_from.x"},
      {{"curve.params.a", "nan"}, "curve.params"},
      {{"controller.convergence_gain", "{kind: \"tanh\" k: nan}"}, "controller.convergence_gain.k"},
      {{"duration_s", "nan"}, "duration_s"},
      {{"duration_s", "inf"}, "duration_s"},
      {{"robots.radius_m", "inf"}, "robots.radius_m"},
      {{"network.trace_radius_m", "nan"}, "network.trace_radius_m"},
      {{"network.bandwidth_bps", "nan"}, "network.bandwidth_bps"},
      {{"network.latency", "{jitter: \"uniform\" jitter_s: inf}"}, "network.latency.jitter_s"},
      {{"controller.rho", "inf"}, "controller.rho"},
      {{"network.range_m", "nan"}, "network.range_m"},
  };
  for (const auto& [o, field] : cases) {
    const Refusal r = paper_with({o});
    ASSERT_TRUE(r.refused) << o.path << "=" << o.value;
    EXPECT_EQ(r.field, field) << r.what;
    EXPECT_EQ(r.sets, std::vector<std::string>{o.path}) << r.what;
    EXPECT_EQ(r.what.rfind("--set " + o.path + ": " + field + ": ", 0), 0u) << r.what;
  }
}

TEST(ScenarioValidation, NonsenseThatUsedToRunIsRefused) {
  const std::vector<std::pair<Override, std::string>> cases = {
      {{"duration_s", "0"}, "duration_s"},
      {{"duration_s", "1e300"}, "duration_s"},
      {{"timing.dt_s", "1e-12"}, "timing.dt_s"},
      {{"network.range_m", "1e-300"}, "network.range_m"},
      {{"controller.theta_d1", "1.5"}, "controller.theta_d1"},  // outside |theta| <= theta_max = 1
      {{"controller.neighbor_hold_cycles", "4294967295"}, "controller.neighbor_hold_cycles"},
      {{"timing.beacon_window_s", "0.5"}, "timing.beacon_window_s"},  // longer than dt = 0.1
      {{"timing.beacon_window_s", "0.1"}, "timing.beacon_window_s"},  // as long as dt: no time to iterate
      {{"timing.dt_s", "1e300"}, "timing.dt_s"},
      {{"timing.update_window_s", "1e20"}, "timing.update_window_s"},
      {{"controller.horizon_s", "1e9"}, "controller.horizon_s"},
      {{"network.loss", "{model: \"bernoulli\" p: 1.5}"}, "network.loss.p"},
      {{"solver.tol", "-1"}, "solver.tol"},
  };
  for (const auto& [o, field] : cases) {
    const Refusal r = paper_with({o});
    ASSERT_TRUE(r.refused) << o.path << "=" << o.value;
    EXPECT_EQ(r.field, field) << r.what;
  }
}

TEST(ScenarioValidation, RefusalsInTheFileNameLineColumnAndField) {
  const std::string t = std::string(kTwo) + "controller {\n  theta_d1: nan\n}\n";
  const Refusal r = refusal(t);
  EXPECT_EQ(r.what.rfind("t.textproto:3:3: controller.theta_d1: must be a finite number, got nan", 0), 0u) << r.what;
  EXPECT_EQ(r.field, "controller.theta_d1");
  EXPECT_TRUE(r.sets.empty());
  const Refusal d = refusal(std::string(kTwo) + "duration_s: 0\n");
  EXPECT_EQ(d.what.rfind("t.textproto:2:1: duration_s: must be a finite number > 0 s", 0), 0u) << d.what;
}

TEST(ScenarioValidation, DurationsThatAreNotWholeNanosecondsAreRefusedNotRounded) {
  // 0.1 s and 0.025 s are whole nanoseconds (within double rounding); 1.5 ns is not.
  EXPECT_FALSE(paper_with({{"timing.beacon_window_s", "0.025"}}).refused);
  const Refusal r = paper_with({{"timing.beacon_window_s", "1.5e-9"}});
  EXPECT_NE(r.what.find("not a whole number of nanoseconds"), std::string::npos) << r.what;
  const Refusal f = refusal(std::string(kTwo) + "faults { t_s: 0.0000000015 kind: \"heal\" }\n");
  EXPECT_EQ(f.field, "faults[0].t_s") << f.what;
}

TEST(ScenarioValidation, ADerivedCountThatIsNotWholeIsBlamedOnTheOverrideThatBrokeIt) {
  // duration 60 s with dt 0.07 s is not a whole number of periods; the file's duration is
  // fine, the --set of dt broke it, so the --set is blamed.
  const Refusal r = paper_with({{"timing.dt_s", "0.07"}});
  EXPECT_EQ(r.what.rfind("--set timing.dt_s: duration_s: must be a whole number of periods", 0), 0u) << r.what;
  EXPECT_EQ(r.sets, std::vector<std::string>{"timing.dt_s"});
  // Both given with --set: both are named (the trial's case: only duration_s was).
  const Refusal both = paper_with({{"duration_s", "1"}, {"timing.dt_s", "0.3"}});
  EXPECT_EQ(both.what.rfind("--set duration_s, --set timing.dt_s: duration_s: must be a whole number of periods", 0), 0u)
      << both.what;
  EXPECT_EQ(both.sets, (std::vector<std::string>{"duration_s", "timing.dt_s"}));
  // A fault after the end of a shortened run is the shortening's fault.
  const Refusal f = refusal(read_text_file(std::string(DMPC_SOURCE_DIR) + "/scenarios/paper_crash.textproto", "s"), {{"duration_s", "5"}});
  EXPECT_EQ(f.what.rfind("--set duration_s: faults[0].t_s:", 0), 0u) << f.what;
  EXPECT_EQ(f.field, "faults[0].t_s");
}

TEST(ScenarioValidation, FaultTimesMustBeFinite) {
  const Refusal r = refusal(std::string(kTwo) + "faults { t_s: nan kind: \"node_crash\" a: 1 }\n");
  EXPECT_EQ(r.what.rfind("t.textproto:2:10: faults[0].t_s: must be a finite number", 0), 0u) << r.what;
}

TEST(ScenarioValidation, InvalidUtf8InTheNameIsRefused) {
  const Refusal r = paper_with({{"name", "\"\\xff\\xfe\""}});
  EXPECT_EQ(r.field, "name") << r.what;
  EXPECT_FALSE(paper_with({{"name", "\"caf\\xc3\\xa9\""}}).refused) << "é in UTF-8 is fine";
}

// ---- Limits (issue 16, section 4) ----

TEST(ScenarioLimits, DocumentedLimitsAreRefusedAboveTheLimitUnlessAllowLarge) {
  const std::vector<Override> cases = {{"robots.count", "1000000"},
                                       {"admm.n_max", "1000000000"},
                                       {"timing.plant_substeps", "2000000000"},
                                       {"duration_s", "1e12"},
                                       {"controller.prediction_step_s", "0.0001"}};
  for (const auto& o : cases) {
    const Refusal r = paper_with({o});
    EXPECT_NE(r.what.find("above the limit"), std::string::npos) << o.path << ": " << r.what;
    EXPECT_NE(r.what.find("--allow-large"), std::string::npos) << r.what;
  }
  // dt 1e-7 s over 60 s is 6e8 cycles, above the 1e6 limit.
  EXPECT_NE(paper_with({{"timing.dt_s", "1e-7"}}).what.find("cycles is above the limit"), std::string::npos);
  LoadOptions large;
  large.allow_large = true;
  const RunConfig rc = load_scenario_text(paper_text(), "t", {{"robots.count", "20000"}, {"admm.n_max", "2000"}}, nullptr, large);
  EXPECT_EQ(rc.start.size(), 20000u);
  EXPECT_EQ(rc.controller.n_max, 2000);
  // Even allow_large keeps the limits of representation: 2e9 substeps, 1e12 s.
  EXPECT_TRUE(paper_with({{"timing.plant_substeps", "2000000000"}}, large).refused);
  EXPECT_TRUE(paper_with({{"duration_s", "1e12"}}, large).refused);
}

TEST(ScenarioLimits, AMillionRobotsAreRefusedBeforeAnyIsPlaced) {
  // The count is checked before the placement runs; the refusal names the limit.
  const Refusal r = paper_with({{"robots.count", "1000000"}});
  EXPECT_EQ(r.field, "robots.count");
}

// ---- --set (issue 16, sections 2, 3, 8; issue 12.2) ----

TEST(ScenarioOverrides, AnIndexOnAScalarAndAnOversizedIndexAreRefused) {
  Refusal r = paper_with({{"duration_s[7]", "1"}});
  EXPECT_NE(r.what.find("duration_s is not a list"), std::string::npos) << r.what;
  EXPECT_EQ(r.sets, std::vector<std::string>{"duration_s[7]"});
  r = paper_with({{"faults[99999999999].t_s", "1"}});
  EXPECT_NE(r.what.find("bad index"), std::string::npos) << r.what;
  r = paper_with({{"faults[-1].t_s", "1"}});
  EXPECT_NE(r.what.find("bad index"), std::string::npos) << r.what;
}

TEST(ScenarioOverrides, AnEmptyValueClearsAFieldAndAnIndexOnePastTheEndAppends) {
  // The paper's line placement switched to a ring: its line fields must go (they would be
  // set but ignored), and PATH= clears them as if never written.
  const Override ring{"robots.placement", "{kind: \"ring\" radius_m: 3}"};
  EXPECT_NE(paper_with({ring}).what.find("robots.line_from: is set but ignored"), std::string::npos);
  const RunConfig rc = load_scenario(paper_path(), {ring, {"robots.line_from", ""}, {"robots.line_step", ""}});
  ASSERT_EQ(rc.start.size(), 8u);
  for (const auto& x : rc.start) EXPECT_NEAR(std::hypot(x.x(), x.y()), 3.0, 1e-12);
  // A later --set writes a cleared field again.
  EXPECT_NE(paper_with({ring, {"robots.line_from", ""}, {"robots.line_step", ""}, {"robots.line_from", "{x: 1}"}})
                .what.find("robots.line_from: is set but ignored"),
            std::string::npos);
  // faults[N] with N the list's size appends an element; past that, or clearing one, is refused.
  const RunConfig f = load_scenario(paper_path(), {{"faults[0].t_s", "5"}, {"faults[0].kind", "node_crash"}, {"faults[0].a", "2"},
                                                   {"faults[1].t_s", "7"}, {"faults[1].kind", "node_restart"}, {"faults[1].a", "2"}});
  ASSERT_EQ(f.faults.size(), 2u);
  EXPECT_EQ(f.faults[1].kind, FaultKind::node_restart);
  const Refusal past = paper_with({{"faults[1].t_s", "5"}});
  EXPECT_NE(past.what.find("faults has 0 elements; index 1 is out of range (faults[0] appends one)"), std::string::npos) << past.what;
  EXPECT_NE(refusal(read_text_file(std::string(DMPC_SOURCE_DIR) + "/scenarios/paper_crash.textproto", "s"), {{"faults[0]", ""}})
                .what.find("an element of a list cannot be cleared"),
            std::string::npos);
  // faults= empties the list.
  EXPECT_TRUE(load_scenario(std::string(DMPC_SOURCE_DIR) + "/scenarios/paper_crash.textproto", {{"faults", ""}}).faults.empty());
  // Clearing inside a message or element that is not there changes nothing: it does not
  // bring the message into being (swarm_100 lists its start positions; a placement there,
  // even an empty one, is refused), and the path's names are still checked.
  const std::string swarm = std::string(DMPC_SOURCE_DIR) + "/scenarios/swarm_100.textproto";
  EXPECT_EQ(load_scenario(swarm, {{"robots.placement.radius_m", ""}}).start.size(), 100u);
  EXPECT_TRUE(load_scenario(paper_path(), {{"faults[0].t_s", ""}}).faults.empty());
  EXPECT_NE(paper_with({{"robots.placemnt.radius_m", ""}}).what.find("has no field 'placemnt'"), std::string::npos);
  // PATH.KEY= removes a map key: the curve's parameter goes back to its default.
  const RunConfig a = load_scenario(paper_path(), {{"curve.params.a", "0.3"}});
  const RunConfig back = load_scenario(paper_path(), {{"curve.params.a", "0.3"}, {"curve.params.a", ""}});
  EXPECT_EQ(back.scenario_text.find("\"a\""), std::string::npos) << back.scenario_text;
  EXPECT_NE(a.scenario_text.find("\"a\""), std::string::npos) << a.scenario_text;
}

TEST(ScenarioOverrides, AWholeMapClearsAndAChangeOfCurveNamesTheSetAndTheCurvesParameters) {
  // curve.params= was refused ("a map field takes one key"), and switching curves kept the
  // file's parameters, refused as the file's, not the --set's.
  const Refusal kept = paper_with({{"curve.name", "circle"}});
  EXPECT_EQ(kept.sets, std::vector<std::string>{"curve.name"}) << kept.what;
  EXPECT_NE(kept.what.find("has no parameter 'a' (its parameters: cx, cy, r;"), std::string::npos) << kept.what;
  const RunConfig c = load_scenario(paper_path(), {{"curve.name", "circle"}, {"curve.params", ""}});
  EXPECT_EQ(c.curve_name, "circle");
  EXPECT_TRUE(c.curve_params.empty());
}

TEST(ScenarioOverrides, AConflictAnOverrideCausedIsBlamedOnThatOverride) {
  // The file's field is refused because of what a --set changed: the --set is named.
  const std::pair<Override, std::string> cases[] = {
      {{"controller.theta_max", "0.3"}, "--set controller.theta_max: controller.theta_d1: |0.5| is above theta_max = 0.3"},
      {{"robots.start", "{x: 1 y: 1}"}, "--set robots.start: robots.count: is set but ignored when start positions are listed"},
      {{"robots.placement.kind", "ring"}, "--set robots.placement.kind: robots.line_from: is set but ignored by robots.placement.kind ring"},
  };
  for (const auto& [o, said] : cases) {
    const Refusal r = paper_with({o});
    EXPECT_EQ(r.what.rfind(said, 0), 0u) << r.what;
    EXPECT_EQ(r.sets, std::vector<std::string>{o.path}) << r.what;
  }
  const Refusal fixed = paper_with({{"timing.compute_time", "fixed"}, {"timing.compute_fixed_s", "0.01"}, {"timing.compute_time", "zero"}});
  EXPECT_NE(fixed.what.find("--set timing.compute_fixed_s, --set timing.compute_time: timing.compute_fixed_s: is set but ignored"),
            std::string::npos) << fixed.what;
}

TEST(ScenarioValidation, TheLiveSectionIsRangeCheckedByEveryCommandWhereItWasWritten) {
  // run and sweep ignore the section, but took any value there without a word.
  const Refusal file = refusal(paper_text() + "live { time_scale: 500 }\n");
  EXPECT_EQ(file.field, "live.time_scale");
  EXPECT_NE(file.what.find("t.textproto:37:8: live.time_scale: must be in [0.01, 100], got 500"), std::string::npos) << file.what;
  const Refusal set = paper_with({{"live", "{address: \"not-an-ip\"}"}});
  EXPECT_EQ(set.what.rfind("--set live: live.address: 'not-an-ip' is not an IPv4 address", 0), 0u) << set.what;
  EXPECT_NO_THROW(load_scenario(paper_path(), {{"live.time_scale", "4"}, {"live.base_port", "47000"}}));
}

// Each fault's own fields, by kind (FaultFields in scenario_network.cpp): every refusal
// names the fault and its field.
TEST(ScenarioFaults, AFaultsOwnFieldsAreCheckedForItsKind) {
  const std::pair<std::vector<Override>, std::string> cases[] = {
      {{{"faults[0].t_s", "1"}, {"faults[0].kind", "partition"}, {"faults[0].groups[0]", "{robots: [0, 1]}"}, {"faults[0].groups[1]", "{robots: [1]}"}},
       "faults[0].groups: robot 1 is in two groups"},
      {{{"faults[0].t_s", "1"}, {"faults[0].kind", "partition"}, {"faults[0].groups", "{robots: [0, 12]}"}},
       "faults[0].groups: robot 12 does not exist (robots 0..7)"},
      {{{"faults[0].t_s", "1"}, {"faults[0].kind", "partition"}}, "faults[0].groups: a partition needs at least one group"},
      {{{"faults[0].t_s", "1"}, {"faults[0].kind", "link_down"}, {"faults[0].a", "0"}, {"faults[0].b", "9"}},
       "faults[0].b: robot 9 does not exist (robots 0..7)"},
      {{{"faults[0].t_s", "1"}, {"faults[0].kind", "link_down"}, {"faults[0].a", "2"}, {"faults[0].b", "2"}},
       "faults[0].b: a link joins two different robots"},
      {{{"faults[0].t_s", "1"}, {"faults[0].kind", "node_crash"}, {"faults[0].a", "1"}, {"faults[0].b", "3"}},
       "faults[0].b: is set but ignored by a node_crash fault"},
      {{{"faults[0].t_s", "1"}, {"faults[0].kind", "heal"}, {"faults[0].groups", "{robots: 1}"}},
       "faults[0].groups: is set but ignored by a heal fault"},
      {{{"faults[0].t_s", "1"}, {"faults[0].kind", "bogus"}},
       "faults[0].kind: 'bogus' is not one of link_down, link_up, node_crash, node_restart, partition, heal"},
      {{{"faults[0].t_s", "100"}, {"faults[0].kind", "node_crash"}, {"faults[0].a", "1"}},
       "faults[0].t_s: at 100 s lies after the end of the run, duration_s = 60 s"},
  };
  for (const auto& [sets, msg] : cases) {
    const Refusal r = paper_with(sets);
    EXPECT_NE(r.what.find(msg), std::string::npos) << "want: " << msg << "\ngot:  " << r.what;
  }
}

TEST(ScenarioFaults, AScriptThatContradictsItselfIsRefusedInTheOrderTheEngineRunsIt) {
  // A restart of a robot that never went down was taken, and reset its running controller.
  const std::string crash = read_text_file(std::string(DMPC_SOURCE_DIR) + "/scenarios/paper_crash.textproto", "s");  // robot 3 at 15 s
  Refusal r = paper_with({{"faults[0].t_s", "0.5"}, {"faults[0].kind", "node_restart"}, {"faults[0].a", "1"}});
  EXPECT_NE(r.what.find("faults[0].kind: robot 1 is not down at 0.5 s"), std::string::npos) << r.what;
  r = paper_with({{"faults[0].t_s", "0.5"}, {"faults[0].kind", "heal"}});
  EXPECT_NE(r.what.find("there is no partition to heal at 0.5 s"), std::string::npos) << r.what;
  r = refusal(crash, {{"faults[1].t_s", "20"}, {"faults[1].kind", "node_crash"}, {"faults[1].a", "3"}});
  EXPECT_NE(r.what.find("faults[1].kind: robot 3 is already down at 20 s (crashed by faults[0] at 15 s"), std::string::npos) << r.what;
  // A --set that moved a fault into contradiction is named.
  r = refusal(crash, {{"faults[1].t_s", "20"}, {"faults[1].kind", "node_restart"}, {"faults[1].a", "3"}, {"faults[0].t_s", "21"}});
  EXPECT_EQ(r.what.rfind("--set faults[1].kind, --set faults[1].t_s, --set faults[1].a, --set faults[0].t_s: ", 0), 0u) << r.what;
  EXPECT_NE(r.what.find("robot 3 is not down at 20 s (no node_crash of it before; faults[0] at 21 s comes after)"), std::string::npos) << r.what;
  // A link fault that changes nothing: up when it is up, down when it is down.
  r = paper_with({{"faults[0].t_s", "1"}, {"faults[0].kind", "link_up"}, {"faults[0].a", "0"}, {"faults[0].b", "1"}});
  EXPECT_NE(r.what.find("the link 0 - 1 is not down at 1 s"), std::string::npos) << r.what;
  r = paper_with({{"faults[0].t_s", "1"}, {"faults[0].kind", "link_down"}, {"faults[0].a", "0"}, {"faults[0].b", "1"},
                  {"faults[1].t_s", "2"}, {"faults[1].kind", "link_down"}, {"faults[1].a", "1"}, {"faults[1].b", "0"}, {"faults[1].one_way", "true"}});
  EXPECT_NE(r.what.find("the link 1 -> 0 is already down at 2 s (faults[0] at 1 s)"), std::string::npos) << r.what;
  EXPECT_NO_THROW(refusal_free(paper_text(), {{"faults[0].t_s", "1"}, {"faults[0].kind", "link_down"}, {"faults[0].a", "0"}, {"faults[0].b", "1"},
                                              {"faults[0].one_way", "true"}, {"faults[1].t_s", "2"}, {"faults[1].kind", "link_down"},
                                              {"faults[1].a", "0"}, {"faults[1].b", "1"}}))
      << "one way down, then both: the other direction goes down";
  // Time order, not file order: a restart listed before its crash but later in time is fine,
  // and so are a crash, restart and crash again, and a partition healed.
  EXPECT_NO_THROW(refusal_free(crash, {{"faults[1].t_s", "18"}, {"faults[1].kind", "node_restart"}, {"faults[1].a", "3"},
                                       {"faults[2].t_s", "19"}, {"faults[2].kind", "node_crash"}, {"faults[2].a", "3"}}));
  EXPECT_NO_THROW(refusal_free(paper_text(), {{"faults[0].t_s", "9"}, {"faults[0].kind", "node_restart"}, {"faults[0].a", "2"},
                                              {"faults[1].t_s", "4"}, {"faults[1].kind", "node_crash"}, {"faults[1].a", "2"},
                                              {"faults[2].t_s", "5"}, {"faults[2].kind", "partition"}, {"faults[2].groups", "{robots: [0, 1]}"},
                                              {"faults[3].t_s", "6"}, {"faults[3].kind", "heal"}}));
}

TEST(ScenarioController, AGainsKAloneChangesTheDefaultFunction) {
  // convergence_gain { k: 2 } without a kind was refused as "unknown gain function ''".
  const RunConfig g = load_scenario(paper_path(), {{"controller.convergence_gain.k", "2"}});
  EXPECT_EQ(g.controller.field.G.kind, agents::Gain::Kind::tanh_neg);
  EXPECT_EQ(g.controller.field.G.k, 2.0);
  const RunConfig h = load_scenario(paper_path(), {{"controller.circulation_gain.k", "0.5"}});
  EXPECT_EQ(h.controller.field.H.kind, agents::Gain::Kind::constant);
  EXPECT_EQ(h.controller.field.H.k, 0.5);
  EXPECT_NE(paper_with({{"controller.convergence_gain.kind", "cosh"}}).what.find("unknown gain function 'cosh'"), std::string::npos);
}

TEST(ScenarioValidation, ASeedAboveTwoToTheSixtyThreeIsRefusedSinceTheLogsStoreItSigned) {
  // SQLite's integers are signed 64-bit: 2^64 - 1 would read back as -1 from run.seed.
  const Refusal r = paper_with({{"seed", "9223372036854775808"}});
  EXPECT_EQ(r.field, "seed");
  EXPECT_NE(r.what.find("must be at most 9223372036854775807"), std::string::npos) << r.what;
  EXPECT_EQ(load_scenario(paper_path(), {{"seed", "9223372036854775807"}}).seed, 9223372036854775807ull);
}

TEST(ScenarioOverrides, StringEnumsTakeBareWords) {
  const RunConfig rc = load_scenario(paper_path(), {{"network.loss.model", "bernoulli"}, {"network.loss.p", "0.2"}, {"solver.backend", "newton"}});
  EXPECT_EQ(rc.medium.loss.model, netsim::LossKind::bernoulli);
  EXPECT_EQ(rc.medium.loss.p, 0.2);
  const RunConfig q = load_scenario(paper_path(), {{"network.loss.model", "\"gilbert_elliott\""}, {"network.loss.mean_loss", "0.1"},
                                                   {"network.loss.mean_burst", "4"}});
  EXPECT_EQ(q.medium.loss.model, netsim::LossKind::gilbert_elliott);
  EXPECT_NEAR(q.medium.loss.p_bad_to_good, 0.25, 1e-15);
  EXPECT_NE(paper_with({{"network.loss.model", "bernouli"}}).what.find("'bernouli' is not one of none, bernoulli, gilbert_elliott"),
            std::string::npos);
}

// ---- No silent no-ops (issue 12.2) ----

TEST(ScenarioNoOps, ALossProbabilityWithoutALossModelIsRefusedWithAHint) {
  const Refusal r = paper_with({{"network.loss.p", "0.2"}});
  EXPECT_EQ(r.what.rfind("--set network.loss.p: network.loss.p: is set but ignored by network.loss.model none", 0), 0u) << r.what;
  EXPECT_NE(r.what.find("--set network.loss.model=bernoulli"), std::string::npos) << r.what;
}

TEST(ScenarioNoOps, EveryValueIsRangeCheckedWhateverTheModel) {
  // p = 1.5 is refused as out of range even though the model (none) would ignore it.
  const Refusal r = paper_with({{"network.loss.p", "1.5"}});
  EXPECT_NE(r.what.find("must be <= 1"), std::string::npos) << r.what;
  EXPECT_NE(paper_with({{"network.loss.model", "bernoulli"}, {"network.loss.mean_burst", "0.5"}}).what.find("must be >= 1"),
            std::string::npos);
}

TEST(ScenarioNoOps, FieldsThatTheSelectedModelIgnoresAreRefused) {
  const std::vector<std::pair<std::vector<Override>, std::string>> cases = {
      {{{"network.latency.jitter_s", "0.01"}}, "network.latency.jitter_s"},
      {{{"network.range_model.full_m", "0.5"}}, "network.range_model.full_m"},
      {{{"timing.compute_fixed_s", "0.01"}}, "timing.compute_fixed_s"},
      {{{"timing.compute_factor", "2"}}, "timing.compute_factor"},
      {{{"network.queue_limit", "3"}}, "network.queue_limit"},
      {{{"robots.placement.radius_m", "3"}}, "robots.placement.radius_m"},  // a ring field on a line
      {{{"robots.start", "{x: 1 y: 2}"}}, "robots.count"},                 // a list and a count
  };
  for (const auto& [o, field] : cases) {
    const Refusal r = paper_with(o);
    EXPECT_EQ(r.field, field) << r.what;
    EXPECT_NE(r.what.find("ignored"), std::string::npos) << r.what;
  }
  const Refusal f = refusal(std::string(kTwo) + "faults { t_s: 1 kind: \"heal\" a: 1 }\n");
  EXPECT_EQ(f.field, "faults[0].a") << f.what;
  const Refusal z = refusal(std::string(kTwo) + "faults { t_s: 1 kind: \"node_crash\" a: 1 b: 0 }\n");
  EXPECT_EQ(z.field, "faults[0].b") << "b: 0 is written, so it is set, although 0 is its default: " << z.what;
}

TEST(ScenarioNoOps, AFieldReplacedByAnOverrideOfItsMessageIsNotCountedAsWritten) {
  // paper_latency writes jitter_s; --set network.latency={base_s: 0} replaces the whole
  // message, so the file's jitter_s is gone and nothing is ignored.
  const std::string t = read_text_file(std::string(DMPC_SOURCE_DIR) + "/scenarios/paper_latency.textproto", "s");
  EXPECT_FALSE(refusal(t, {{"network.latency", "{base_s: 0}"}}).refused) << refusal(t, {{"network.latency", "{base_s: 0}"}}).what;
}

TEST(ScenarioWarnings, MeaninglessCombinationsAreCollectedAsWarnings) {
  RunConfig rc = load_scenario(paper_path(), {{"network.range_m", "0.5"}});
  ASSERT_EQ(rc.warnings.size(), 1u);
  EXPECT_EQ(rc.warnings[0].rfind("network.range_m: 0.5 m is smaller than 2 robots.radius_m", 0), 0u) << rc.warnings[0];
  rc = load_scenario(paper_path(), {{"network.latency.base_s", "0.03"}, {"timing.update_window_s", "0.02"}, {"timing.beacon_window_s", "0.04"},
                                    {"timing.z_window_s", "0.04"}});
  ASSERT_EQ(rc.warnings.size(), 1u);
  EXPECT_EQ(rc.warnings[0].rfind("timing.update_window_s: 0.02 s is shorter than network.latency.base_s", 0), 0u) << rc.warnings[0];
  EXPECT_TRUE(load_scenario(paper_path()).warnings.empty());
  rc = load_scenario(paper_path(), {{"robots.line_step.y", "0.5"}});
  ASSERT_EQ(rc.warnings.size(), 1u) << "robots 0.5 m apart with r = 0.3 start in collision";
  EXPECT_NE(rc.warnings[0].find("7 pair(s)"), std::string::npos) << rc.warnings[0];
  // Ipopt solves to 1e-12 whatever solver.tol says: a looser tol is said not to loosen it.
  rc = load_scenario(paper_path(), {{"solver.backend", "ipopt"}, {"solver.tol", "0.001"}});
  ASSERT_EQ(rc.warnings.size(), 1u);
  EXPECT_EQ(rc.warnings[0].rfind("solver.tol: 0.001 does not loosen the ipopt backend", 0), 0u) << rc.warnings[0];
  EXPECT_TRUE(load_scenario(paper_path(), {{"solver.backend", "ipopt"}}).warnings.empty()) << "the default tol is not the user's";
  EXPECT_TRUE(load_scenario(paper_path(), {{"solver.backend", "ipopt"}, {"solver.tol", "1e-12"}}).warnings.empty());
  EXPECT_TRUE(load_scenario(paper_path(), {{"solver.tol", "0.001"}}).warnings.empty()) << "the newton backend uses it";
}

TEST(ScenarioWarnings, MeasuredComputeTimeIsSaidToBeNotReproducible) {
  // compute_time measured turns wall-clock solve times into virtual delays: each run gets
  // another fingerprint, and replay --verify refuses the log; the run says so up front.
  const auto rc = load_scenario(paper_path(), {{"timing.compute_time", "measured"}});
  ASSERT_EQ(rc.warnings.size(), 1u);
  EXPECT_EQ(rc.warnings[0].rfind("timing.compute_time: \"measured\"", 0), 0u) << rc.warnings[0];
  EXPECT_NE(rc.warnings[0].find("not reproducible"), std::string::npos) << rc.warnings[0];
  EXPECT_TRUE(load_scenario(paper_path(), {{"timing.compute_time", "fixed"}}).warnings.empty());
}

// ---- Files (issue 16, sections 4 and 8) ----

TEST(ScenarioFiles, ADirectoryAnEmptyFileAndAnEndlessFileGetClearErrors) {
  auto err = [](const std::string& path, const LoadOptions& o = {}) {
    try {
      load_scenario(path, {}, nullptr, o);
    } catch (const ScenarioError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(err(DMPC_SOURCE_DIR), std::string(DMPC_SOURCE_DIR) + ": is a directory, not a scenario file");
  EXPECT_EQ(err("/dev/null"), "/dev/null: the scenario file is empty");
  LoadOptions small;
  small.max_file_bytes = 1000;
  EXPECT_EQ(err("/dev/zero", small), "/dev/zero: the scenario file is larger than 1000 bytes");
  EXPECT_EQ(err(paper_path(), small).find("is larger than 1000 bytes"), std::string::npos) << "paper.textproto is below 1000 bytes? "
                                                                                           << err(paper_path(), small);
}

TEST(ScenarioFiles, EveryScenarioInTheTreeLoadsWithoutWarnings) {
  for (const auto& e : std::filesystem::directory_iterator(std::string(DMPC_SOURCE_DIR) + "/scenarios")) {
    if (e.path().extension() != ".textproto" || e.path().stem().string().rfind("sweep", 0) == 0) continue;
    const RunConfig rc = load_scenario(e.path().string());
    EXPECT_TRUE(rc.warnings.empty()) << e.path() << ": " << (rc.warnings.empty() ? "" : rc.warnings[0]);
  }
}

// ---- Start positions ----

TEST(ScenarioRobots, IdenticalStartsAreRefusedWithBothRobotsNamed) {
  const Refusal r = refusal("robots { start { x: 1 y: 1 } start { x: 5 y: 5 } start { x: 1 y: 1 } }\n");
  EXPECT_NE(r.what.find("robots 0 and 2 start at the same position"), std::string::npos) << r.what;
  const Refusal s = refusal("robots { count: 3 line_from { x: 1 } }\n");
  EXPECT_NE(s.what.find("robots 0 and 1 start at the same position"), std::string::npos) << s.what;
}

// ---- Placements (issue 12.3) ----

namespace {
const char* kBox = "seed: 3\nrobots { count: 40 radius_m: 0.1 placement { kind: \"uniform_box\" box_min { x: 0 y: 0 } box_max { x: 4 y: 4 } "
                   "min_separation_m: 0.3 } }\n";
double min_pair_distance(const std::vector<agents::Vec2>& p) {
  double d = INFINITY;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) d = std::min(d, (p[i] - p[j]).norm());
  return d;
}
}  // namespace

TEST(Placement, RandomPlacementsAreDeterministicAndVaryWithTheSeed) {
  const RunConfig a = load_scenario_text(kBox, "t"), b = load_scenario_text(kBox, "t");
  EXPECT_EQ(a.start, b.start);
  const std::uint64_t four = 4;
  const RunConfig c = load_scenario_text(kBox, "t", {}, &four);
  EXPECT_NE(a.start, c.start);
}

TEST(Placement, PlacementSeedHoldsThePlacementFixedWhileTheNetworkSeedVaries) {
  const std::uint64_t s1 = 1, s2 = 2;
  const std::vector<Override> fixed{{"robots.placement.placement_seed", "7"}};
  const RunConfig a = load_scenario_text(kBox, "t", fixed, &s1), b = load_scenario_text(kBox, "t", fixed, &s2);
  EXPECT_EQ(a.start, b.start);
  EXPECT_NE(a.medium.seed, b.medium.seed) << "the network's draws still follow the seed";
  // The other way round: the network seed fixed, the placement seed varied.
  const RunConfig c = load_scenario_text(kBox, "t", {{"robots.placement.placement_seed", "8"}}, &s1);
  EXPECT_NE(a.start, c.start);
  EXPECT_EQ(a.medium.seed, c.medium.seed);
}

TEST(Placement, ThePlacementIsIndependentOfTheNetworksConfiguration) {
  // The placement's stream is keyed by "robots.placement" alone: changing every network
  // model (and so every network draw) leaves the positions bit-identical.
  const RunConfig a = load_scenario_text(kBox, "t");
  const RunConfig b = load_scenario_text(kBox, "t", {{"network.loss", "{model: \"gilbert_elliott\" mean_loss: 0.2 mean_burst: 3}"},
                                                     {"network.latency", "{base_s: 0.01 jitter: \"normal\" jitter_s: 0.002}"}});
  EXPECT_EQ(a.start, b.start);
}

TEST(Placement, MinimumSeparationIsHeldInTheBoxAndTheAnnulus) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const auto box = place(BoxPlacement{{0, 0}, {4, 4}, 0.5, seed}, 30);
    ASSERT_EQ(box.size(), 30u);
    EXPECT_GE(min_pair_distance(box), 0.5);
    for (const auto& p : box) EXPECT_TRUE(p.x() >= 0 && p.x() <= 4 && p.y() >= 0 && p.y() <= 4);
    const auto ann = place(AnnulusPlacement{{1, -1}, 2, 4, 0.6, seed}, 25);
    EXPECT_GE(min_pair_distance(ann), 0.6);
    for (const auto& p : ann) {
      const double r = (p - agents::Vec2(1, -1)).norm();
      EXPECT_TRUE(r >= 2 - 1e-12 && r <= 4 + 1e-12) << r;
    }
  }
}

TEST(Placement, AnUnreachableSeparationIsAClearError) {
  // 100 discs of diameter 1 need at least 100 * pi/4 / 0.9069 = 86.6 m^2 (plus the rim);
  // a 5 x 5 box has 36 m^2 with the rim.
  const Refusal r = refusal("robots { count: 100 radius_m: 0.1 placement { kind: \"uniform_box\" box_min { x: 0 y: 0 } box_max { x: 5 y: 5 } "
                            "min_separation_m: 1 } }\n");
  EXPECT_EQ(r.field, "robots.placement") << r.what;
  EXPECT_NE(r.what.find("cannot fit"), std::string::npos) << r.what;
  // Feasible by area but too dense for rejection sampling: refused after bounded work.
  EXPECT_THROW(place(BoxPlacement{{0, 0}, {10, 10}, 1.0, 1}, 100), PlacementError);
}

namespace {
// The fingerprints of the first combination's runs of a sweep file (loss 0 in the
// placement sweeps), each shortened to 2 s.
std::vector<std::string> first_combination_fingerprints(const std::string& sweep_file) {
  const SweepPlan plan = load_sweep(std::string(DMPC_SOURCE_DIR) + "/scenarios/" + sweep_file);
  std::vector<std::string> out;
  for (const auto& r : plan.runs)
    if (r.combination == 0) out.push_back(run_scenario(load_scenario_text(r.scenario_text, "run", {{"duration_s", "2"}})).fingerprint);
  return out;
}
}  // namespace

TEST(Placement, SeedsOfARandomPlacementAtLossZeroGiveDistinctRuns) {
  // Loss 0: the network draws nothing, so the runs of a combination differ only by their
  // placement. Five seeds: five placements, five fingerprints.
  const auto fp = first_combination_fingerprints("sweep_placement.textproto");
  ASSERT_EQ(fp.size(), 5u);
  EXPECT_EQ(std::set<std::string>(fp.begin(), fp.end()).size(), 5u);
}

TEST(Placement, WithThePlacementSeedHeldTheLossZeroRunsAreIdentical) {
  // The same placement and no random network: the five seeds give one run, five times.
  const auto fp = first_combination_fingerprints("sweep_placement_fixed.textproto");
  ASSERT_EQ(fp.size(), 5u);
  EXPECT_EQ(std::set<std::string>(fp.begin(), fp.end()).size(), 1u);
}

TEST(ScenarioFiles, EverySweepInTheTreePlans) {
  for (const auto& e : std::filesystem::directory_iterator(std::string(DMPC_SOURCE_DIR) + "/scenarios")) {
    if (e.path().extension() != ".textproto" || e.path().stem().string().rfind("sweep", 0) != 0) continue;
    EXPECT_NO_THROW(load_sweep(e.path().string())) << e.path();
  }
}

TEST(Placement, RingAndGridPutRobotsWhereTheirFormulasSay) {
  const RunConfig ring = load_scenario_text("robots { count: 4 placement { kind: \"ring\" center { x: 1 y: 2 } radius_m: 3 } }\n", "t");
  ASSERT_EQ(ring.start.size(), 4u);
  EXPECT_NEAR(ring.start[0].x(), 4, 1e-12);
  EXPECT_NEAR(ring.start[1].y(), 5, 1e-12);
  const RunConfig grid =
      load_scenario_text("robots { count: 5 placement { kind: \"grid\" origin { x: 1 } spacing { x: 1 y: 2 } columns: 2 } }\n", "t");
  ASSERT_EQ(grid.start.size(), 5u);
  EXPECT_EQ(grid.start[3], agents::Vec2(2, 2));
  EXPECT_EQ(grid.start[4], agents::Vec2(1, 4));
  EXPECT_TRUE(std::holds_alternative<GridPlacement>(grid.placement));
}

TEST(Placement, TheDefaultLineIsTheOldLine) {
  const RunConfig rc = load_scenario(paper_path());
  ASSERT_EQ(rc.start.size(), 8u);
  for (std::uint32_t k = 0; k < 8; ++k) EXPECT_EQ(rc.start[k], agents::Vec2(4.0 + k * 0.0, -2.45 + k * 0.7));
}

// ---- Typed configs (issue 11.5) ----

TEST(ScenarioTypes, ModelsSolverAndFaultsArriveAsEnums) {
  const RunConfig rc = load_scenario(std::string(DMPC_SOURCE_DIR) + "/scenarios/paper_linkfail.textproto",
                                     {{"network.range_model", "{kind: \"linear\" full_m: 0.5 edge_probability: 0.2}"},
                                      {"network.latency", "{base_s: 0.001 jitter: \"exponential\" jitter_s: 0.001}"}});
  EXPECT_EQ(rc.medium.range.kind, netsim::RangeKind::linear);
  EXPECT_EQ(rc.medium.latency.jitter, netsim::JitterKind::exponential);
  EXPECT_EQ(rc.solver_backend, SolverBackend::newton);
  ASSERT_EQ(rc.faults.size(), 2u);
  EXPECT_EQ(rc.faults[0].kind, FaultKind::partition);
  EXPECT_EQ(rc.faults[0].t, Duration::from_seconds(10));
  EXPECT_EQ(rc.faults[1].kind, FaultKind::heal);
}

// ---- docs/SCENARIOS.md documents every field ----

namespace {
void field_paths(const google::protobuf::Descriptor* d, const std::string& prefix, std::vector<std::string>& out) {
  for (int i = 0; i < d->field_count(); ++i) {
    const auto* f = d->field(i);
    const std::string path = prefix + f->name();
    out.push_back(path);
    if (f->type() == google::protobuf::FieldDescriptor::TYPE_MESSAGE && !f->is_map() && f->message_type()->name() != "Vec2")
      field_paths(f->message_type(), path + ".", out);
  }
}
}  // namespace

TEST(ScenarioDocs, EveryProtoFieldIsDocumentedWithItsFullPath) {
  std::ifstream in(std::string(DMPC_SOURCE_DIR) + "/docs/SCENARIOS.md");
  ASSERT_TRUE(in) << "docs/SCENARIOS.md is missing";
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string doc = ss.str();
  std::vector<std::string> paths;
  field_paths(scenario::Scenario::descriptor(), "", paths);
  ASSERT_GT(paths.size(), 60u);
  for (const auto& p : paths) EXPECT_NE(doc.find("`" + p + "`"), std::string::npos) << p << " is not in docs/SCENARIOS.md";
}

// ---- The binary: exit status 2, the location, nothing written ----

namespace {
int run_binary(const std::string& args, std::string& err) {
  const std::string errf = testing::TempDir() + "/scenario_test_err.txt";
  const int st = std::system((std::string(DMPCSIM_BIN) + " run " + args + " --quiet 2>" + errf + " >/dev/null").c_str());
  std::ifstream in(errf);
  std::stringstream ss;
  ss << in.rdbuf();
  err = ss.str();
  std::filesystem::remove(errf);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}
}  // namespace

TEST(ScenarioCli, BadInputsExitWithStatus2NameTheirOriginAndWriteNothing) {
  const std::string dir = testing::TempDir() + "/scenario_cli";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string bad = dir + "/bad.textproto";
  std::ofstream(bad) << "robots { count: 2 line_from { x: 3 } line_step { y: 1 } }\ncontroller {\n  theta_d1: nan\n}\n";
  const std::string paper = paper_path();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {bad, bad + ":3:3: controller.theta_d1:"},
      {paper + " --set network.loss.p=0.2", "--set network.loss.p: network.loss.p:"},
      {paper + " --set duration_s=nan", "--set duration_s: duration_s:"},
      {paper + " --set robots.count=1000000", "--set robots.count: robots.count:"},
      {paper + " --set 'duration_s[7]=1'", "--set duration_s[7]=1:"},
      {"/dev/zero", "/dev/zero: the scenario file is larger than"},
      {"/dev/null", "/dev/null: the scenario file is empty"},
      {dir, dir + ": is a directory"},
  };
  for (const auto& [args, where] : cases) {
    const std::string db = dir + "/run.sqlite", summary = dir + "/summary.json";
    std::string err;
    EXPECT_EQ(run_binary(args + " --db " + db + " --summary " + summary, err), 2) << args << ": " << err;
    EXPECT_NE(err.find(where), std::string::npos) << args << ": " << err;
    EXPECT_FALSE(std::filesystem::exists(db)) << args;
    EXPECT_FALSE(std::filesystem::exists(summary)) << args;
  }
  std::filesystem::remove_all(dir);
}

// ---- Issue #29, item 5: truncated files, cleared fields ----

TEST(ScenarioSyntax, AnUnclosedBraceIsNamedWithItsLine) {
  // protobuf says "3:1: Expected identifier, got: " at the end of the file, which names
  // neither the brace nor where it opened.
  Refusal r = refusal("name: \"t\"\nrobots {\n");
  ASSERT_TRUE(r.refused);
  EXPECT_EQ(r.what, "t.textproto:2:8: robots: '{' is never closed: the file ends before its '}'");
  EXPECT_EQ(r.field, "robots");
  // The innermost open message, by its path; braces in strings and comments do not count.
  r = refusal("name: \"a { b\"  # {\nnetwork {\n  loss <\n    p: 0.1\n");
  ASSERT_TRUE(r.refused);
  EXPECT_EQ(r.what, "t.textproto:3:8: network.loss: '<' is never closed: the file ends before its '>'");
  // An error before the end stays protobuf's own.
  r = refusal("robots {\n  no_such: 1\n");
  ASSERT_TRUE(r.refused);
  EXPECT_NE(r.what.find("t.textproto:2:10: Message type \"dmpc.scenario.Robots\" has no field named \"no_such\""), std::string::npos) << r.what;
}

TEST(ScenarioOverrides, ClearingAFieldWithoutAValidDefaultSaysTheClearingCausedIt) {
  // --set PATH= clears: duration_s takes its default (60 s) and runs; robots has none.
  EXPECT_EQ(load_scenario(paper_path(), {{"duration_s", ""}}).duration_s, 60.0);
  const Refusal r = paper_with({{"robots", ""}});
  ASSERT_TRUE(r.refused);
  EXPECT_EQ(r.what, "--set robots: robots: no robots: give start positions or count (--set robots= cleared it, and its default is not valid here)");
  // A value given after the clearing is not a clearing.
  const Refusal v = paper_with({{"robots", ""}, {"robots", "{ count: 0 }"}});
  ASSERT_TRUE(v.refused);
  EXPECT_EQ(v.what.find("cleared it"), std::string::npos) << v.what;
}

TEST(Format, OneHelperGivesEachPrecisionTheTextsUsed) {
  // The texts that had their own formatters: messages (shortest round trip, integers in
  // full), live notes (%g), the live overrides (%.17g), sweep ranges (%.12g), times (%.2f).
  EXPECT_EQ(format_number(0.1), "0.1");
  EXPECT_EQ(format_number(1e17), "100000000000000000");
  EXPECT_EQ(format_number(1e300), "1e+300");
  EXPECT_EQ(format_number(std::nan("")), "nan");
  EXPECT_EQ(format_number(1.0 / 3, 6), "0.333333");
  EXPECT_EQ(format_number(0.1 * 3, 12), "0.3");
  EXPECT_EQ(format_number(0.1 * 3, 17), "0.30000000000000004");
  EXPECT_EQ(format_fixed(29.8, 2), "29.80");
  EXPECT_EQ(format_fixed(1e300, 2).size(), 304u);
}

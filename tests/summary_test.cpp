// The run summary: its one declaration (proto/summary.proto), the JSON written and read
// with protobuf's utilities, the metrics a sweep reads from it by descriptor, and its
// documentation (docs/SUMMARY.md) checked against the descriptor.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "dmpc/run/summary.hpp"

namespace study = dmpc::study;
namespace pb = google::protobuf;

namespace {

std::string read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every field that is not a message (a leaf), by dotted path, with its descriptor.
void leaves(const pb::Descriptor& d, const std::string& prefix, std::vector<std::pair<std::string, const pb::FieldDescriptor*>>& out) {
  for (int i = 0; i < d.field_count(); ++i) {
    const pb::FieldDescriptor* f = d.field(i);
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) leaves(*f->message_type(), prefix + f->name() + ".", out);
    else out.emplace_back(prefix + f->name(), f);
  }
}

// The table row of docs/SUMMARY.md whose first cell names `path` (in backquotes).
std::string doc_row(const std::string& doc, const std::string& path) {
  std::istringstream in(doc);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("| ", 0) != 0) continue;
    const std::string first = line.substr(0, line.find(" | ", 1));
    if (first.find("`" + path + "`") != std::string::npos) return line;
  }
  return "";
}

study::RunResult sample_result() {
  study::RunResult r;
  r.scenario = "paper";
  r.seed = 7;
  r.robots = 2;
  r.sim_time_s = 60;
  r.metrics.min_distance = 0.5;
  r.metrics.collisions = 1;
  r.metrics.first_collision_t = 12.25;
  r.metrics.convergence_time = -1;  // never
  r.metrics.angular_speed = {0.1, -0.2};
  r.messages.sent = 10;
  r.messages.fate[2] = 3;  // random_loss
  r.events = (std::uint64_t{1} << 60) + 1;  // above 2^53: must survive JSON
  r.primal.mean = 0.1;
  r.fingerprint = "0123456789abcdef";
  r.warnings = {"a warning"};
  return r;
}

}  // namespace

TEST(SummaryDocs, EveryFieldOfTheProtoIsDocumentedWithItsUnit) {
  // Expectation: for every leaf field of dmpc.summary.Summary, docs/SUMMARY.md has a table
  // row naming it; a numeric field declares a unit in the proto and the row shows it as
  // "[unit]".
  const std::string doc = read(std::string(DMPC_SOURCE_DIR) + "/docs/SUMMARY.md");
  ASSERT_FALSE(doc.empty());
  std::vector<std::pair<std::string, const pb::FieldDescriptor*>> fields;
  leaves(*dmpc::summary::Summary::descriptor(), "", fields);
  ASSERT_GT(fields.size(), 30u);
  for (const auto& [path, f] : fields) {
    const std::string row = doc_row(doc, path);
    EXPECT_FALSE(row.empty()) << path << " is not documented in docs/SUMMARY.md";
    const std::string unit = f->options().GetExtension(dmpc::summary::unit);
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_STRING) continue;
    EXPECT_FALSE(unit.empty()) << path << " has no (dmpc.summary.unit) in proto/summary.proto";
    EXPECT_NE(row.find("[" + unit + "]"), std::string::npos) << path << ": docs/SUMMARY.md does not give its unit [" << unit << "]";
  }
}

TEST(Summary, JsonRoundTripsEveryValueExactly) {
  // Expectation: parse(write(s)) == s, including a uint64 above 2^53 and a double with 17
  // significant digits; an absent optional stays absent.
  study::RunResult r = sample_result();
  r.metrics.min_distance = 0.1 + 0.2;  // 0.30000000000000004
  const dmpc::summary::Summary s = study::to_summary(r);
  const dmpc::summary::Summary back = study::parse_summary_json(study::summary_json(s), "test");
  EXPECT_EQ(back.SerializeAsString(), s.SerializeAsString());
  EXPECT_EQ(back.events(), (std::uint64_t{1} << 60) + 1);
  EXPECT_EQ(back.min_distance_m(), 0.1 + 0.2);
  EXPECT_TRUE(back.has_first_collision_t_s());
  EXPECT_FALSE(back.has_convergence_time_s());
  ASSERT_EQ(back.warnings_size(), 1);
  EXPECT_EQ(back.warnings(0), "a warning");
}

TEST(Summary, EachRobotHasItsConvergenceTimeAbsentIfItNeverConverged) {
  study::RunResult r = sample_result();
  r.metrics.robot_convergence_time = {3.5, -1};
  const dmpc::summary::Summary s = study::parse_summary_json(study::summary_json(r), "test");
  ASSERT_EQ(s.per_robot_size(), 2);
  EXPECT_EQ(s.per_robot(0).robot(), 0);
  EXPECT_EQ(s.per_robot(0).convergence_time_s(), 3.5);
  EXPECT_EQ(s.per_robot(1).robot(), 1);
  EXPECT_FALSE(s.per_robot(1).has_convergence_time_s());
}

TEST(Summary, EachRobotAndTheTeamCountTheirCycleEndsByReason) {
  study::RunResult r = sample_result();
  r.metrics.robot_convergence_time = {3.5, -1};
  r.robot_cycle_ends = {{.n_max = 5, .solve_overrun = 2, .window_exhausted = 0, .crashed = 1},
                        {.n_max = 0, .solve_overrun = 0, .window_exhausted = 7, .crashed = 0}};
  r.cycle_ends = {.n_max = 5, .solve_overrun = 2, .window_exhausted = 7, .crashed = 1};
  const dmpc::summary::Summary s = study::parse_summary_json(study::summary_json(r), "test");
  ASSERT_EQ(s.per_robot_size(), 2);
  EXPECT_EQ(s.per_robot(0).cycle_ends().n_max(), 5u);
  EXPECT_EQ(s.per_robot(0).cycle_ends().solve_overrun(), 2u);
  EXPECT_EQ(s.per_robot(0).cycle_ends().crashed(), 1u);
  EXPECT_EQ(s.per_robot(1).cycle_ends().window_exhausted(), 7u);
  EXPECT_EQ(s.cycle_ends().solve_overrun(), 2u);
  EXPECT_EQ(s.cycle_ends().window_exhausted(), 7u);
  const std::string text = study::summary_text(r);
  EXPECT_NE(text.find("5 ended at n_max, 2 by a solve overrun, 7 by an exhausted window, 1 by a crash"), std::string::npos) << text;
}

TEST(Summary, SimTimeIsTheIntegerClocksSecondsExactly) {
  // Time::seconds() of 60 s of nanoseconds is 60.00000000000001; the summary says 60.
  study::RunResult r = sample_result();
  r.sim_time_s = static_cast<double>(60'000'000'000LL) * 1e-9;
  ASSERT_NE(r.sim_time_s, 60.0);
  EXPECT_EQ(study::to_summary(r).sim_time_s(), 60.0);
  r.sim_time_s = static_cast<double>(12'345'678'901LL) * 1e-9;
  EXPECT_EQ(study::to_summary(r).sim_time_s(), 12345678901.0 / 1e9);
}

TEST(SummaryText, SaysOutOfRangeApartFromLoss) {
  // On the ideal network every drop is out of range: that is "not a neighbour", not loss.
  study::RunResult r = sample_result();
  r.messages.fate = {};
  r.messages.fate[0] = 10;
  r.messages.fate[1] = 124190;
  std::string t = study::summary_text(r);
  EXPECT_NE(t.find("0 lost, 0 stale (arrived after their window), 124190 to receivers out of range (not neighbours)"), std::string::npos) << t;
  EXPECT_EQ(t.find("dropped"), std::string::npos) << t;
  EXPECT_EQ(study::to_summary(r).messages().lost(), 0u);
  EXPECT_EQ(study::to_summary(r).messages().dropped().out_of_range(), 124190u);
  r.messages.fate[2] = 7;
  r.messages.fate[5] = 2;
  EXPECT_EQ(study::to_summary(r).messages().lost(), 9u) << "random_loss + node_down";
  r.messages.fate[5] = 0;
  t = study::summary_text(r);
  EXPECT_NE(t.find("7 lost (random_loss=7), 0 stale (arrived after their window), 124190 to receivers out of range"), std::string::npos) << t;
}

TEST(SummaryText, SaysStaleDeliveriesBesideTheLosses) {
  // paper_latency: 26967 delivered, 0 lost, but 5484 of the deliveries arrived after their
  // window and were thrown away: to the controller those are losses, so the network line
  // shows them next to "lost", not only the JSON's messages.stale.
  study::RunResult r = sample_result();
  r.messages.fate = {};
  r.messages.fate[0] = 26967;
  r.stale_messages = 5484;
  const std::string t = study::summary_text(r);
  EXPECT_NE(t.find("26967 delivered, 0 lost, 5484 stale (arrived after their window)"), std::string::npos) << t;
  EXPECT_EQ(study::to_summary(r).messages().stale(), 5484u);
}

TEST(Summary, NonFiniteNumbersAreWrittenAsProtobufStringsAndReadBack) {
  // Expectation (docs/SUMMARY.md): protobuf's JSON mapping writes NaN and infinity as the
  // strings "NaN" and "Infinity", not null, and reads them back; a "none" is an absent key.
  study::RunResult r = sample_result();
  r.metrics.final_max_abs_phi = std::numeric_limits<double>::infinity();
  r.primal.p99 = std::nan("");
  const std::string json = study::summary_json(r);
  EXPECT_NE(json.find("\"final_max_abs_phi\": \"Infinity\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"p99\": \"NaN\""), std::string::npos) << json;
  EXPECT_EQ(json.find("convergence_time_s"), std::string::npos) << json;
  EXPECT_EQ(json.find("null"), std::string::npos) << json;
  const auto back = study::parse_summary_json(json, "test");
  EXPECT_TRUE(std::isinf(back.final_max_abs_phi()));
  EXPECT_TRUE(std::isnan(back.admm().primal_residual().p99()));
}

TEST(Summary, NullReadsAsAbsentAsTheOldWriterWroteIt) {
  // Expectation: a summary from before the proto ("convergence_time_s": null) still reads.
  const auto s = study::parse_summary_json(R"({"scenario": "x", "seed": 3, "convergence_time_s": null})", "old");
  EXPECT_EQ(s.seed(), 3u);
  EXPECT_FALSE(s.has_convergence_time_s());
}

TEST(Summary, MalformedJsonIsAnErrorNamingTheSource) {
  try {
    study::parse_summary_json(R"({"scenario": "x", "no_such_field": 1})", "runs/r00001/summary.json");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("runs/r00001/summary.json: not a run summary"), std::string::npos) << e.what();
  }
}

TEST(SummaryMetrics, AreTheNumericFieldsInOrderWithoutWallClockOrIdentification) {
  // Expectation: the sweep's metric names follow the proto's field order; wall-clock
  // fields (wall_s, solves.*_s), identification (scenario, seed, fingerprint) and lists
  // are left out; collided follows collisions and converged follows convergence_time_s.
  const auto& n = study::summary_metric_names();
  const std::vector<std::string> head{"robots", "sim_time_s", "min_distance_m", "collisions", "collided", "first_collision_t_s",
                                      "final_max_abs_phi", "convergence_time_s", "converged", "messages.sent"};
  ASSERT_GE(n.size(), head.size());
  EXPECT_EQ(std::vector<std::string>(n.begin(), n.begin() + static_cast<long>(head.size())), head);
  for (const char* gone : {"wall_s", "solves.mean_s", "solves.p99_s", "solves.max_s", "scenario", "seed", "fingerprint",
                           "angular_speed", "warnings", "per_robot", "per_robot.convergence_time_s", "per_robot.robot"})
    EXPECT_EQ(std::find(n.begin(), n.end(), gone), n.end()) << gone;
  EXPECT_NE(std::find(n.begin(), n.end(), "messages.dropped.random_loss"), n.end());
  // trace_records, then (per_robot is a list) the team's cycle ends, in their field order.
  const auto tr = std::find(n.begin(), n.end(), "trace_records");
  ASSERT_NE(tr, n.end());
  ASSERT_GE(n.end() - tr, 5);
  EXPECT_EQ(std::vector<std::string>(tr + 1, tr + 5), (std::vector<std::string>{"cycle_ends.n_max", "cycle_ends.solve_overrun",
                                                                                 "cycle_ends.window_exhausted", "cycle_ends.crashed"}));
}

TEST(SummaryMetrics, AbsentAndNonFiniteValuesAreMissing) {
  // Expectation: convergence_time_s absent -> NaN and converged 0; first_collision_t_s
  // present -> its value and collided 1; an infinite value -> NaN (missing).
  study::RunResult r = sample_result();
  r.metrics.final_max_abs_phi = std::numeric_limits<double>::infinity();
  std::map<std::string, double> m;
  for (const auto& [k, v] : study::summary_metrics(study::to_summary(r))) m[k] = v;
  EXPECT_TRUE(std::isnan(m.at("convergence_time_s")));
  EXPECT_EQ(m.at("converged"), 0);
  EXPECT_EQ(m.at("first_collision_t_s"), 12.25);
  EXPECT_EQ(m.at("collided"), 1);
  EXPECT_TRUE(std::isnan(m.at("final_max_abs_phi")));
  EXPECT_EQ(m.at("messages.dropped.random_loss"), 3);
}

TEST(Summary, ProvenanceKeepsASmallScenarioTextAndOnlyTheHashOfALargeOne) {
  dmpc::summary::Summary s = study::to_summary(sample_result());
  study::set_provenance(s, {.overrides = {"admm.n_max=1"}, .scenario_text = "name: \"x\"\n", .origin = "run", .version = "9.9", .revision = "abc"});
  EXPECT_EQ(s.provenance().scenario_text(), "name: \"x\"\n");
  EXPECT_EQ(s.provenance().scenario_fnv1a(), study::fnv1a_hex("name: \"x\"\n"));
  EXPECT_EQ(s.provenance().scenario_fnv1a().size(), 16u);
  EXPECT_EQ(study::fnv1a_hex(""), "cbf29ce484222325") << "FNV-1a's offset basis";
  const std::string big(study::kSummaryScenarioTextMax + 1, '#');
  study::set_provenance(s, {.scenario_text = big});
  EXPECT_TRUE(s.provenance().scenario_text().empty());
  EXPECT_EQ(s.provenance().scenario_fnv1a(), study::fnv1a_hex(big));
  EXPECT_EQ(s.provenance().overrides_size(), 0) << "set anew, not appended";
}

TEST(Summary, ReplayVerifyDoesNotCompareHowTheRunWasStarted) {
  // A re-execution runs the stored scenario, without the --set that made it, maybe with
  // another build: its provenance differs, what it did does not.
  const dmpc::summary::Summary a = study::to_summary(sample_result());
  dmpc::summary::Summary b = a;
  study::set_provenance(b, {.overrides = {"duration_s=1"}, .scenario_text = "t", .version = "1", .revision = "r"});
  EXPECT_EQ(study::reproducible_differences(a, b), "");
  b.set_drain_s(0.25);
  EXPECT_NE(study::reproducible_differences(a, b), "");
}

TEST(SummaryFates, TheDroppedFieldsAreTheFatesAfterDeliveredInOrder) {
  // One list of fates: netsim::kFateNames (C++) and summary.proto's Dropped (the JSON).
  // summary.cpp finds each Dropped field by the fate's name; this fails at test time on a
  // fate without a field, a field without a fate, or the two lists in another order.
  const pb::Descriptor& d = *dmpc::summary::Dropped::descriptor();
  ASSERT_EQ(dmpc::netsim::kFateNames[0], std::string_view("delivered"));
  ASSERT_EQ(static_cast<std::size_t>(d.field_count()), dmpc::netsim::kFateCount - 1)
      << "netsim::kFateNames has " << dmpc::netsim::kFateCount << " fates (delivered and the drops); Dropped has " << d.field_count()
      << " fields";
  for (std::size_t f = 1; f < dmpc::netsim::kFateCount; ++f) {
    const pb::FieldDescriptor& field = *d.field(static_cast<int>(f - 1));
    EXPECT_EQ(field.name(), std::string(dmpc::netsim::kFateNames[f])) << "Dropped's field " << f << " is not fate " << f;
    EXPECT_EQ(field.number(), static_cast<int>(f)) << field.name() << ": field numbers follow the fates";
    EXPECT_EQ(field.cpp_type(), pb::FieldDescriptor::CPPTYPE_UINT64) << field.name();
  }
  // And every fate's count reaches its field.
  study::RunResult r = sample_result();
  for (std::size_t f = 0; f < dmpc::netsim::kFateCount; ++f) r.messages.fate[f] = 100 + f;
  const dmpc::summary::Summary s = study::to_summary(r);
  const pb::Reflection& refl = *s.messages().dropped().GetReflection();
  for (std::size_t f = 1; f < dmpc::netsim::kFateCount; ++f)
    EXPECT_EQ(refl.GetUInt64(s.messages().dropped(), d.field(static_cast<int>(f - 1))), 100 + f) << dmpc::netsim::kFateNames[f];
}

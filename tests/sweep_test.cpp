// Sweeps: expansion (zipped axes, ranges, seeds), bad input, the CI formulas against hand
// computations, resume after an interruption, shard/merge equivalence, failing runs,
// the results against the per-run summaries, and the emitted Slurm scripts.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>

#include <algorithm>
#include <bit>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "dmpc/run/csv.hpp"
#include "dmpc/core/rng.hpp"
#include "dmpc/sweep/stats.hpp"
#include "dmpc/run/summary.hpp"
#include "dmpc/sweep/sweep.hpp"
#include "dmpc/eventlog/sqlite.hpp"

using namespace dmpc;
namespace fs = std::filesystem;
using eventlog::Database;
using eventlog::Statement;

namespace {

std::string temp_dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("dmpc-sweep-test-" + std::to_string(::getpid())) / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string base_path() { return std::string(DMPC_SOURCE_DIR) + "/scenarios/paper.textproto"; }

// A small sweep (runs of 2 s): loss x n_max x 2 seeds = 8 runs.
std::string small_sweep_text() {
  return "name: \"small\"\n"
         "base: \"" + base_path() + "\"\n"
         "set: \"duration_s=2\"\n"
         "set: \"network.loss.model=\\\"bernoulli\\\"\"\n"
         "axes { field: \"network.loss.p\" values: [\"0\", \"0.3\"] name: \"loss\" }\n"
         "axes { field: \"admm.n_max\" values: [\"1\", \"3\"] name: \"n_max\" }\n"
         "seeds: 2\n";
}

std::string write_sweep(const std::string& dir, const std::string& text) {
  const std::string p = dir + "/s.textproto";
  std::ofstream(p) << text;
  return p;
}

study::SweepOptions options(const std::string& out, unsigned jobs = 2) {
  study::SweepOptions o;
  o.out_dir = out;
  o.dmpcsim = DMPCSIM_BIN;
  o.jobs = jobs;
  return o;
}

std::int64_t count(Database& db, const std::string& sql) {
  Statement s(db, sql);
  EXPECT_TRUE(s.step()) << sql;
  return s.get_int(0);
}

std::string expect_error(const std::string& text) {
  const std::string dir = temp_dir("err");
  try {
    study::load_sweep(write_sweep(dir, text));
  } catch (const study::ScenarioError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no error for:\n" << text;
  return {};
}

}  // namespace

TEST(SweepStats, ConfidenceIntervalsMatchAHandComputation) {
  // {1, 2, 3, 4, 5}: mean 3, sd sqrt(10 / 4) = 1.58113883.
  const study::Aggregate a = study::aggregate({1, 2, 3, 4, 5}, false);
  EXPECT_EQ(a.n, 5u);
  EXPECT_DOUBLE_EQ(a.mean, 3);
  EXPECT_NEAR(a.sd, 1.58113883, 1e-8);
  EXPECT_EQ(a.method, "bootstrap");
  // The bootstrap distribution of the mean of {1, ..., 5} has sd sqrt(2 / 5) = 0.632 and
  // is nearly normal: the percentile interval is close to 3 -/+ 1.96 * 0.632 = [1.76, 4.24].
  // The seeded interval exactly: a resample's mean is S / 5 with S the integer sum of its
  // five draws (value floor(u * 5) + 1), so counting sums in integers, without the
  // program's floating-point code, gives the sorted means. The type-7 quantiles sit at
  // positions 0.025 * 3999 = 99.975 and 0.975 * 3999 = 3899.025; when positions 99 and 100
  // (3898 and 3899) hold the same mean, the interpolation returns it exactly. (A separate
  // Python reimplementation of the seeded stream and the resampling gave the same: 55
  // sums below 9 and 136 at most 9; the interval [1.8, 4.2].)
  {
    RngStream rng(study::kBootstrapSeed, stream_key("sweep.bootstrap", 5));
    std::vector<int> sums;
    for (std::size_t b = 0; b < study::kBootstrapResamples; ++b) {
      int sum = 0;
      for (int k = 0; k < 5; ++k) sum += 1 + static_cast<int>((rng.next_u64() >> 11) * 5 >> 53);
      sums.push_back(sum);
    }
    const auto below = [&](int s) { return std::count_if(sums.begin(), sums.end(), [s](int x) { return x < s; }); };
    ASSERT_LE(below(9), 99);     // positions 99 and 100 both hold S = 9, a mean of 1.8
    ASSERT_GE(below(10), 101);
    ASSERT_LE(below(21), 3898);  // positions 3898 and 3899 both hold S = 21, a mean of 4.2
    ASSERT_GE(below(22), 3900);
  }
  EXPECT_EQ(a.ci_low, 9.0 / 5);
  EXPECT_EQ(a.ci_high, 21.0 / 5);
  // Wilson, 2 of 5: z = 1.959963985, z^2 = 3.8414588207, z^2/n = 0.7682917641,
  // centre = (0.4 + 0.3841458821) / 1.7682917641 = 0.4434482465,
  // half = 1.959963985 / 1.7682917641 * sqrt(0.24 / 5 + 0.7682917641 / 20) = 0.3258274722.
  const study::Aggregate w = study::aggregate({0, 1, 0, 1, 0}, true);
  EXPECT_NEAR(w.mean, 0.4, 1e-15);
  EXPECT_NEAR(w.ci_low, 0.4434482465 - 0.3258274722, 1e-9);
  EXPECT_NEAR(w.ci_high, 0.4434482465 + 0.3258274722, 1e-9);
  EXPECT_EQ(w.method, "wilson");
  // All zeros: the Wilson interval still has width: [0, z^2 / (n + z^2)] = [0, 0.4344824648].
  const study::Aggregate z = study::aggregate({0, 0, 0, 0, 0}, true);
  EXPECT_EQ(z.ci_low, 0);
  EXPECT_NEAR(z.ci_high, 0.4344824648, 1e-9);
  // One value: no interval; equal values: the point.
  EXPECT_TRUE(std::isnan(study::aggregate({2.5}, false).ci_low));
  const study::Aggregate same = study::aggregate({0.1, 0.1, 0.1}, false);
  EXPECT_EQ(same.mean, 0.1) << "(0.1 + 0.1 + 0.1) / 3 is 0.10000000000000002: the mean is clamped into [min, max]";
  EXPECT_EQ(same.ci_low, 0.1);
  EXPECT_EQ(same.ci_high, 0.1);
}

TEST(SweepStats, BootstrapOfTwoValuesCountsTheResamplesByHand) {
  // {0, 1}: a resample's mean is 0, 0.5 or 1 (no 1, one 1, two 1s drawn), with
  // probabilities 1/4, 1/2, 1/4. Counting the seeded stream's resamples by hand: about
  // 1000 of the 4000 are all zeros and 1000 all ones, so the sorted means are 0 up to
  // position ~1000 and 1 from ~3000 on, and the type-7 quantiles at 2.5% (position
  // 0.025 * 3999 = 99.975) and 97.5% (3899.025) are exactly 0 and 1.
  const std::vector<double> v{0, 1};
  std::size_t zeros = 0, ones = 0;
  RngStream rng(study::kBootstrapSeed, stream_key("sweep.bootstrap", 2));
  for (std::size_t b = 0; b < study::kBootstrapResamples; ++b) {
    std::size_t k = 0;  // the number of 1s drawn: index = floor(u * 2) = the draw's top bit
    for (int i = 0; i < 2; ++i) k += static_cast<std::size_t>(rng.next_u64() >> 63);
    zeros += k == 0;
    ones += k == 2;
  }
  EXPECT_NEAR(static_cast<double>(zeros) / study::kBootstrapResamples, 0.25, 0.03);
  EXPECT_NEAR(static_cast<double>(ones) / study::kBootstrapResamples, 0.25, 0.03);
  ASSERT_GT(zeros, 101u);
  ASSERT_GT(ones, 101u);
  const auto [lo, hi] = study::bootstrap_interval(v, study::kBootstrapSeed, study::kBootstrapResamples);
  EXPECT_EQ(lo, 0.0);
  EXPECT_EQ(hi, 1.0);
  // With 3 resamples the quantiles interpolate between the sorted means: by hand.
  RngStream r3(study::kBootstrapSeed, stream_key("sweep.bootstrap", 2));
  std::vector<double> means;
  for (int b = 0; b < 3; ++b) {
    double k = 0;
    for (int i = 0; i < 2; ++i) k += static_cast<double>(r3.next_u64() >> 63);
    means.push_back(k / 2);
  }
  std::sort(means.begin(), means.end());
  const auto [lo3, hi3] = study::bootstrap_interval(v, study::kBootstrapSeed, 3);
  EXPECT_DOUBLE_EQ(lo3, means[0] + 0.05 * (means[1] - means[0])) << "position 0.025 * 2 = 0.05";
  EXPECT_DOUBLE_EQ(hi3, means[1] + 0.95 * (means[2] - means[1])) << "position 0.975 * 2 = 1.95";
}

TEST(SweepStats, BootstrapIntervalsStayWithinTheValuesAndAreReproducibleToTheBit) {
  // Skewed samples near a bound (a distance that is mostly near 0, one large value): the
  // t interval of these goes below 0; the bootstrap stays within [min, max].
  RngStream data(42, stream_key("test.data"));
  for (int trial = 0; trial < 200; ++trial) {
    const std::size_t n = 2 + trial % 9;
    std::vector<double> v;
    for (std::size_t i = 0; i < n; ++i) v.push_back(i == 0 ? data.uniform(0.3, 0.6) : data.uniform(0, 1e-3));
    const study::Aggregate a = study::aggregate(v, false);
    const double vmin = *std::min_element(v.begin(), v.end()), vmax = *std::max_element(v.begin(), v.end());
    EXPECT_GE(a.ci_low, vmin) << trial;
    EXPECT_LE(a.ci_high, vmax) << trial;
    EXPECT_LE(a.ci_low, a.ci_high) << trial;
    const study::Aggregate b = study::aggregate(v, false);
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a.ci_low), std::bit_cast<std::uint64_t>(b.ci_low)) << "same seed, same bits";
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a.ci_high), std::bit_cast<std::uint64_t>(b.ci_high));
  }
  // The example: min distances {0.57, 0.0, 0.25, ...} whose t interval is
  // "0.274 [-0.0213, 0.57]" style; here one near-zero run among five.
  const std::vector<double> md{0.57, 0.003, 0.41, 0.12, 0.27};
  constexpr double t975_dof4 = 2.776445105;  // Student's t(0.975, 4 degrees of freedom), from published tables
  const double half = t975_dof4 * study::aggregate(md, false).sd / std::sqrt(5.0);
  EXPECT_LT(study::aggregate(md, false).mean - half, 0) << "the t interval would leave [0, inf)";
  EXPECT_GE(study::aggregate(md, false).ci_low, 0.003);
  // Another seed gives other resamples (and still an interval within the values).
  const study::Aggregate s2 = study::aggregate(md, false, 2);
  EXPECT_TRUE(s2.ci_low != study::aggregate(md, false).ci_low || s2.ci_high != study::aggregate(md, false).ci_high);
  EXPECT_GE(s2.ci_low, 0.003);
}

TEST(SweepPlan, ExpandsTheProductWithZippedAxesRangesAndSeeds) {
  const std::string dir = temp_dir("expand");
  const std::string text =
      "base: \"" + base_path() + "\"\n"
      "set: \"duration_s=1\"\n"
      "axes { field: \"admm.n_max\" values: [\"1\", \"2\", \"3\"] name: \"n\" }\n"
      "axes { field: \"network.range_m\" range { from: 0.8 to: 1.0 step: 0.1 } zip: \"z\" }\n"
      "axes { field: \"network.trace_radius_m\" values: [\"1.6\", \"1.8\", \"2.0\"] zip: \"z\" labels: [\"a\", \"b\", \"c\"] }\n"
      "seed_list: [7, 9]\n"
      "metrics: [\"collided\", \"messages_dropped_random_loss\", \"admm.primal_residual.max\"]\n";
  const study::SweepPlan p = study::load_sweep(write_sweep(dir, text));
  // A metric by its column name is the metric of that field path.
  EXPECT_EQ(p.metrics, (std::vector<std::string>{"collided", "messages.dropped.random_loss", "admm.primal_residual.max"}));
  ASSERT_EQ(p.axes.size(), 3u);
  EXPECT_EQ(p.axes[1].name, "network_range_m");
  EXPECT_EQ(p.axes[1].values, (std::vector<std::string>{"0.8", "0.9", "1"})) << "range values without drift";
  EXPECT_EQ(p.combinations, 9u) << "3 n_max x 3 zipped (range, trace radius) pairs, not 3 x 3 x 3";
  ASSERT_EQ(p.runs.size(), 18u);
  EXPECT_EQ(p.seeds, (std::vector<std::uint64_t>{7, 9}));
  // Order: the first axis varies slowest, seeds fastest; zipped axes move together.
  const study::PlannedRun& r = p.runs[5];  // combination 2 (n = 1, third pair), seed 9
  EXPECT_EQ(r.combination, 2u);
  EXPECT_EQ(r.seed, 9u);
  EXPECT_EQ(r.value, (std::vector<std::size_t>{0, 2, 2}));
  EXPECT_NE(r.scenario_text.find("range_m: 1\n"), std::string::npos) << r.scenario_text;
  EXPECT_NE(r.scenario_text.find("trace_radius_m: 2\n"), std::string::npos);
  EXPECT_NE(r.scenario_text.find("seed: 9\n"), std::string::npos);
  EXPECT_NE(r.scenario_text.find("n_max: 1\n"), std::string::npos);
  const study::PlannedRun& last = p.runs.back();
  EXPECT_EQ(last.value, (std::vector<std::size_t>{2, 2, 2}));
  EXPECT_NE(last.scenario_text.find("n_max: 3\n"), std::string::npos);
  // Default seeds: base.seed, base.seed + 1, ...
  const study::SweepPlan q = study::load_sweep(write_sweep(dir, "base: \"" + base_path() + "\"\nseeds: 3\n"));
  EXPECT_EQ(q.seeds, (std::vector<std::uint64_t>{1, 2, 3})) << "paper.textproto has seed 1";
  EXPECT_EQ(q.combinations, 1u);
}

TEST(SweepPlan, BadInputNamesTheLineTheFieldAndTheCombination) {
  const std::string b = "base: \"" + base_path() + "\"\n";
  std::string e = expect_error(b + "axes { field: \"admm.n_max\" values: [\"1\", \"2\"] zip: \"g\" }\n"
                                   "axes { field: \"network.range_m\" values: [\"1\"] zip: \"g\" }\n");
  EXPECT_NE(e.find("s.textproto:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("zip group 'g'"), std::string::npos) << e;
  e = expect_error(b + "metrics: \"min_distance\"\n");
  EXPECT_NE(e.find("s.textproto:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown metric 'min_distance'"), std::string::npos) << e;
  EXPECT_NE(e.find("min_distance_m"), std::string::npos) << "it lists the metrics";
  e = expect_error(b + "seeds: 2\nmetrics: [\"collided\", \"bogus\"]\n");  // not the list's first: the list's line
  EXPECT_NE(e.find("s.textproto:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("metrics[1]: unknown metric 'bogus'"), std::string::npos) << e;
  e = expect_error(b + "set: \"seed=9223372036854775806\"\nseeds: 3\n");  // would pass 2^63 - 1
  EXPECT_NE(e.find("s.textproto:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("would pass 9223372036854775807"), std::string::npos) << e;
  // Listed before any run: 322 million seeds took 2.5 GB (a fuzz finding, regressions/sweep_file/).
  e = expect_error(b + "seeds: 322222222\n");
  EXPECT_NE(e.find("seeds: 322222222 is more than a million seeds"), std::string::npos) << e;
  e = expect_error(b + "seed_list: [1, 9223372036854775808]\n");
  EXPECT_NE(e.find("seed_list[1]: seed 9223372036854775808 is above"), std::string::npos) << e;
  e = expect_error(b + "metrics: [\"messages.lost\", \"messages_lost\"]\n");  // one metric by both names
  EXPECT_NE(e.find("metrics[1]: 'messages_lost' is listed twice"), std::string::npos) << e;
  e = expect_error(b + "axes { field: \"network.loss.p\" values: [\"0.1\", \"1.5\"] }\n"
                       "set: \"network.loss.model=\\\"bernoulli\\\"\"\n");
  EXPECT_NE(e.find("combination 1 (network_loss_p=1.5"), std::string::npos) << e;
  EXPECT_NE(e.find("s.textproto:2:"), std::string::npos) << "the axis value's line: " << e;
  EXPECT_NE(e.find("network.loss.p"), std::string::npos) << e;
  e = expect_error(b + "axes { field: \"admm.no_such\" values: [\"1\"] }\n");
  EXPECT_NE(e.find("has no field 'no_such'"), std::string::npos) << e;
  e = expect_error(b + "axes { field: \"admm.n_max\" values: [\"1\"] range { from: 1 to: 2 step: 1 } }\n");
  EXPECT_NE(e.find("s.textproto:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("not both"), std::string::npos) << e;
  e = expect_error(b + "axes { field: \"admm.n_max\" values: [\"1\"] }\naxes { field: \"admm.n_max\" values: [\"2\"] }\n");
  EXPECT_NE(e.find("used by another axis"), std::string::npos) << e;
  e = expect_error("base: \"nope.textproto\"\n");
  EXPECT_NE(e.find("s.textproto:1:"), std::string::npos) << e;
  EXPECT_NE(e.find("cannot open the scenario file"), std::string::npos) << e;
  e = expect_error(b + "axes { field: \"admm.n_max\" valuez: [\"1\"] }\n");
  EXPECT_NE(e.find("s.textproto:2:"), std::string::npos) << e;
  // An axis on the live section: every run would be the same (run ignores the section).
  e = expect_error(b + "axes { field: \"live.time_scale\" values: [\"1\", \"2\"] }\n");
  EXPECT_NE(e.find("s.textproto:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("axes[0].field: live.time_scale changes nothing in a sweep"), std::string::npos) << e;
}

TEST(Sweep, ResultsMatchThePerRunSummaries) {
  const std::string dir = temp_dir("results");
  const study::SweepPlan p = study::load_sweep(write_sweep(dir, small_sweep_text()));
  const study::SweepReport rep = study::run_sweep(p, options(dir + "/out"));
  EXPECT_EQ(rep.ran, 8u);
  EXPECT_EQ(rep.failed, 0u);
  Database db(dir + "/out/results.sqlite", Database::Mode::read_only);
  EXPECT_EQ(count(db, "SELECT count(*) FROM runs WHERE status = 'ok'"), 8);
  EXPECT_EQ(count(db, "SELECT count(*) FROM combinations"), 4);
  // pooled: the groupings by none, one and both dimensions; the full one is the combinations.
  EXPECT_EQ(count(db, "SELECT count(DISTINCT grouping) FROM pooled"), 4);
  EXPECT_EQ(count(db, "SELECT count(*) FROM pooled p JOIN aggregates a ON a.metric = p.metric AND a.loss = p.loss "
                      "AND a.n_max = p.n_max WHERE p.grouping = 'loss,n_max' AND p.n = a.n AND p.mean IS a.mean "
                      "AND p.ci95_low IS a.ci95_low AND p.ci95_high IS a.ci95_high"),
            count(db, "SELECT count(*) FROM aggregates"));
  EXPECT_EQ(count(db, "SELECT runs FROM pooled WHERE grouping = 'n_max' AND n_max = 3 AND metric = 'min_distance_m'"), 4);
  EXPECT_EQ(count(db, "SELECT count(*) FROM pooled WHERE grouping = 'loss' AND n_max IS NOT NULL"), 0);
  // Lossy runs with different seeds differ; loss-free runs of the paper scenario do not.
  EXPECT_EQ(count(db, "SELECT min(distinct_runs) FROM combinations WHERE loss = 0.3"), 2);
  EXPECT_EQ(count(db, "SELECT max(distinct_runs) FROM combinations WHERE loss = 0"), 1);
  // Each run row carries its summary's values exactly (the summary's doubles round-trip).
  for (int run = 0; run < 8; ++run) {
    char name[16];
    std::snprintf(name, sizeof name, "r%05d", run);
    const std::string f = (fs::path(dir) / "out/runs" / name / "summary.json").string();
    const dmpc::summary::Summary sum = study::parse_summary_json(read(f), f);
    const double md = sum.min_distance_m();
    const auto delivered = static_cast<std::int64_t>(sum.messages().delivered());
    ASSERT_EQ(sum.fingerprint().size(), 16u);
    Statement q(db, "SELECT min_distance_m, messages_delivered, fingerprint, seed, loss, n_max FROM runs WHERE run = ?");
    q.bind(1, static_cast<std::int64_t>(run));
    ASSERT_TRUE(q.step());
    EXPECT_EQ(q.get_double(0), md) << run;
    EXPECT_EQ(q.get_int(1), delivered) << run;
    EXPECT_EQ(q.get_text(2), sum.fingerprint()) << run;
    EXPECT_EQ(q.get_int(3), 1 + run % 2) << "seeds 1, 2 for each combination";
  }
  // A combination's aggregate is the aggregate of its runs.
  Statement c(db, "SELECT min_distance_m_mean, min_distance_m_ci95_low, messages_delivered_mean FROM combinations WHERE loss = 0.3 AND n_max = 3");
  ASSERT_TRUE(c.step());
  std::vector<double> v, d;
  Statement r(db, "SELECT min_distance_m, messages_delivered FROM runs WHERE loss = 0.3 AND n_max = 3 ORDER BY run");
  while (r.step()) {
    v.push_back(r.get_double(0));
    d.push_back(r.get_double(1));
  }
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(c.get_double(0), study::aggregate(v, false).mean);
  EXPECT_EQ(c.get_double(1), study::aggregate(v, false).ci_low);
  EXPECT_EQ(c.get_double(2), (d[0] + d[1]) / 2);
  EXPECT_GT(count(db, "SELECT count(*) FROM runs WHERE loss = 0.3 AND messages_dropped_random_loss > 0"), 0);
  EXPECT_EQ(count(db, "SELECT count(*) FROM runs WHERE loss = 0 AND messages_dropped_random_loss > 0"), 0);
  // results.csv: a header, 8 run rows, 4 combination rows.
  std::ifstream csv(dir + "/out/results.csv");
  std::string line;
  int runs = 0, combos = 0, lines = 0;
  while (std::getline(csv, line)) {
    ++lines;
    runs += line.rfind("run,", 0) == 0;
    combos += line.rfind("combination,", 0) == 0;
  }
  EXPECT_EQ(lines, 13);
  EXPECT_EQ(runs, 8);
  EXPECT_EQ(combos, 4);
}

// Through results.sqlite: the loss-0 placement sweep's seeds vary the placement (5 distinct
// runs); with the placement seed held they vary nothing (1 distinct run).
TEST(Sweep, EqualFingerprintsAreCountedAsOneDistinctRun) {
  for (const auto& [file, want] : {std::pair{"sweep_placement.textproto", 5}, std::pair{"sweep_placement_fixed.textproto", 1}}) {
    const std::string dir = temp_dir(std::string("distinct-") + file);
    // The scenario file as it is, but loss 0 only and 3 s per run.
    std::string text = read(std::string(DMPC_SOURCE_DIR) + "/scenarios/" + file);
    text = std::regex_replace(text, std::regex("base: \"random_box.textproto\""),
                              "base: \"" + std::string(DMPC_SOURCE_DIR) + "/scenarios/random_box.textproto\"\nset: \"duration_s=3\"");
    text = std::regex_replace(text, std::regex("values: \\[\"0\", \"0.1\", \"0.3\"\\]"), "values: [\"0\"]");
    ASSERT_NE(text.find("values: [\"0\"]"), std::string::npos) << text;
    const study::SweepPlan p = study::load_sweep(write_sweep(dir, text));
    ASSERT_EQ(p.runs.size(), 5u);
    const study::SweepReport rep = study::run_sweep(p, options(dir + "/out"));
    ASSERT_EQ(rep.failed, 0u);
    Database db(dir + "/out/results.sqlite", Database::Mode::read_only);
    EXPECT_EQ(count(db, "SELECT count(DISTINCT fingerprint) FROM runs"), want) << file;
    EXPECT_EQ(count(db, "SELECT distinct_runs FROM combinations"), want) << file;
    EXPECT_EQ(count(db, "SELECT runs FROM combinations"), 5) << file;
    EXPECT_NE(read(dir + "/out/results.csv").find("distinct_runs"), std::string::npos);
  }
}

TEST(Sweep, AnotherSweepIsRefusedInADirectoryOfOneAndAnEditedVersionOfItResumesThere) {
  // A sweep of another name wrote its plan over the first one's with a warning only: the
  // first study's results were lost, and its runs beyond the second's left orphaned.
  const std::string dir = temp_dir("other-sweep"), out = dir + "/out";
  std::string one = small_sweep_text();
  one.replace(one.find("seeds: 2"), 8, "seeds: 1");
  const study::SweepPlan p = study::load_sweep(write_sweep(dir, one));
  study::run_sweep(p, options(out));
  const std::string plan = read(out + "/sweep.textproto"), csv = read(out + "/results.csv");
  std::string other = one;
  other.replace(other.find("name: \"small\""), 14, "name: \"other\"");
  const study::SweepPlan q = study::load_sweep(write_sweep(dir, other));
  try {
    study::run_sweep(q, options(out));
    ADD_FAILURE() << "another sweep ran in the directory of 'small'";
  } catch (const study::ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("holds another sweep, 'small' (its sweep.textproto); this one is 'other'"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(read(out + "/sweep.textproto"), plan);
  EXPECT_EQ(read(out + "/results.csv"), csv);
  // A stored plan whose name cannot be read (damaged, or of another version) is no licence.
  const std::string damaged = dir + "/damaged";
  study::run_sweep(p, options(damaged));
  std::ofstream(damaged + "/sweep.textproto", std::ios::app) << "no_such_field: 1\n";
  try {
    study::run_sweep(q, options(damaged));
    ADD_FAILURE() << "a sweep ran over a plan it could not read";
  } catch (const study::ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("holds a sweep whose sweep.textproto cannot be read"), std::string::npos) << e.what();
  }
  // The same sweep, edited (another value of an axis): resumes, keeping the unchanged runs.
  std::string edited = one;
  edited.replace(edited.find("[\"0\", \"0.3\"]"), 12, "[\"0\", \"0.2\"]");
  const study::SweepReport r = study::run_sweep(study::load_sweep(write_sweep(dir, edited)), options(out));
  EXPECT_EQ(r.skipped, 2u) << "loss 0 with either n_max is unchanged";
  EXPECT_EQ(r.ran, 2u);
}

TEST(Sweep, AnInterruptedSweepResumesAndEndsWithTheSameResults) {
  const std::string dir = temp_dir("resume");
  const study::SweepPlan p = study::load_sweep(write_sweep(dir, small_sweep_text()));
  const std::string ref = dir + "/ref", out = dir + "/out";
  study::run_sweep(p, options(ref));
  // Stop once three runs have finished (the running ones are interrupted, not recorded).
  study::SweepOptions o = options(out);
  o.should_stop = [&] {
    int n = 0;
    for (const auto& e : fs::directory_iterator(out + "/runs")) n += fs::exists(e.path() / "summary.json");
    return n >= 3;
  };
  const study::SweepReport first = study::run_sweep(p, o);
  EXPECT_TRUE(first.interrupted);
  EXPECT_GT(first.pending, 0u);
  EXPECT_GE(first.ran, 3u);
  EXPECT_LT(first.ran, 8u);
  {
    Database db(out + "/results.sqlite", Database::Mode::read_only);
    EXPECT_EQ(count(db, "SELECT count(*) FROM runs"), static_cast<std::int64_t>(first.ran)) << "results of the runs done";
  }
  const study::SweepReport second = study::run_sweep(p, options(out));
  EXPECT_FALSE(second.interrupted);
  EXPECT_EQ(second.skipped, first.ran) << "done runs are not run again";
  EXPECT_EQ(second.ran, 8u - first.ran);
  EXPECT_EQ(read(out + "/results.csv"), read(ref + "/results.csv"));
  // A third time: nothing to do.
  const study::SweepReport third = study::run_sweep(p, options(out));
  EXPECT_EQ(third.skipped, 8u);
  EXPECT_EQ(third.ran, 0u);
  // A damaged summary (cut short) is no result: that run runs again, and the results are
  // those of the reference again.
  const std::string s1 = out + "/runs/r00001/summary.json";
  const std::string whole = read(s1);
  std::ofstream(s1, std::ios::trunc) << whole.substr(0, 100);
  const study::SweepReport fourth = study::run_sweep(p, options(out));
  EXPECT_EQ(fourth.skipped, 7u);
  EXPECT_EQ(fourth.ran, 1u);
  EXPECT_EQ(study::parse_summary_json(read(s1), s1).fingerprint(), study::parse_summary_json(whole, s1).fingerprint());
  EXPECT_EQ(read(out + "/results.csv"), read(ref + "/results.csv"));
}

TEST(Sweep, ShardsMergedGiveExactlyTheUnshardedResults) {
  const std::string dir = temp_dir("shards");
  const study::SweepPlan p = study::load_sweep(write_sweep(dir, small_sweep_text()));
  study::run_sweep(p, options(dir + "/all"));
  std::vector<std::string> shards;
  std::size_t total = 0;
  for (std::size_t i = 1; i <= 3; ++i) {
    study::SweepOptions o = options(dir + "/shard-" + std::to_string(i), 1);
    o.shard = {i, 3};
    const study::SweepReport r = study::run_sweep(p, o);
    EXPECT_EQ(r.planned, i == 3 ? 2u : 3u) << "runs 0,3,6 / 1,4,7 / 2,5";
    total += r.ran;
    shards.push_back(o.out_dir);
  }
  EXPECT_EQ(total, 8u);
  EXPECT_EQ(study::merge_sweeps(shards, dir + "/merged"), 0u);
  EXPECT_EQ(read(dir + "/merged/results.csv"), read(dir + "/all/results.csv"));
  Database db(dir + "/merged/results.sqlite", Database::Mode::read_write);
  db.exec("ATTACH DATABASE '" + dir + "/all/results.sqlite' AS a");
  for (const std::string t : {"runs", "combinations", "aggregates", "axes", "axis_values", "metrics", "sweep"}) {
    EXPECT_EQ(count(db, "SELECT count(*) FROM " + t), count(db, "SELECT count(*) FROM a." + t)) << t;
    EXPECT_EQ(count(db, "SELECT count(*) FROM (SELECT * FROM " + t + " EXCEPT SELECT * FROM a." + t + ")"), 0) << t;
  }
  // A missing shard is reported.
  EXPECT_EQ(study::merge_sweeps({shards[0], shards[1]}, dir + "/partial"), 2u);
  // Shards of another sweep are refused.
  const std::string other = dir + "/other";
  study::SweepOptions o = options(other, 1);
  o.shard = {3, 3};
  std::string text = small_sweep_text();
  text.replace(text.find("seeds: 2"), 8, "seeds: 1");
  study::run_sweep(study::load_sweep(write_sweep(dir, text)), o);
  EXPECT_THROW(study::merge_sweeps({shards[0], other}, dir + "/bad"), study::ScenarioError);
}

TEST(Sweep, AFailingRunIsRecordedAndTheSweepGoesOn) {
  // A wrapper binary that crashes (SIGSEGV) on the runs with n_max 3 and runs the others.
  const std::string dir = temp_dir("failing");
  const std::string wrapper = dir + "/dmpcsim-wrapper";
  std::ofstream(wrapper) << "#!/bin/sh\nif grep -q 'n_max: 3' \"$2\"; then echo 'about to crash' >&2; kill -SEGV $$; fi\nexec "
                         << DMPCSIM_BIN << " \"$@\"\n";
  fs::permissions(wrapper, fs::perms::owner_all);
  const study::SweepPlan p = study::load_sweep(write_sweep(dir, small_sweep_text()));
  study::SweepOptions o = options(dir + "/out");
  o.dmpcsim = wrapper;
  const study::SweepReport r = study::run_sweep(p, o);
  EXPECT_EQ(r.ran, 8u);
  EXPECT_EQ(r.failed, 4u);
  Database db(dir + "/out/results.sqlite", Database::Mode::read_only);
  EXPECT_EQ(count(db, "SELECT count(*) FROM runs WHERE status = 'failed' AND n_max = 3"), 4);
  EXPECT_EQ(count(db, "SELECT count(*) FROM runs WHERE status = 'ok' AND n_max = 1"), 4);
  Statement e(db, "SELECT error FROM runs WHERE status = 'failed' ORDER BY run LIMIT 1");
  ASSERT_TRUE(e.step());
  EXPECT_NE(e.get_text(0).find("Segmentation fault"), std::string::npos) << e.get_text(0);
  EXPECT_NE(e.get_text(0).find("about to crash"), std::string::npos) << "the run's last output lines";
  EXPECT_EQ(count(db, "SELECT failed FROM combinations WHERE n_max = 3 AND loss = 0"), 2);
  EXPECT_EQ(count(db, "SELECT min_distance_m_n FROM combinations WHERE n_max = 3 AND loss = 0"), 0);
  // Failed runs are kept on resume unless asked to retry them.
  o.dmpcsim = DMPCSIM_BIN;
  EXPECT_EQ(study::run_sweep(p, o).skipped, 8u);
  o.retry_failed = true;
  const study::SweepReport again = study::run_sweep(p, o);
  EXPECT_EQ(again.ran, 4u);
  EXPECT_EQ(again.failed, 0u);
}

TEST(Sweep, TheEmittedSlurmScriptsRunTheShardsAndTheMerge) {
  // Slurm is not here; the scripts are plain bash with #SBATCH comments, so run each array
  // task the way Slurm would (SLURM_ARRAY_TASK_ID set), then the merge script.
  const std::string dir = temp_dir("slurm");
  const std::string file = write_sweep(dir, small_sweep_text());
  const study::SweepPlan p = study::load_sweep(file);
  // An output path with a space, a quote and a $ in it: the scripts quote every path.
  const std::string out = dir + "/my out's $HOME";
  const auto scripts = study::write_slurm(p, file, out, 3, DMPCSIM_BIN, 1);
  const std::string a = read(scripts[0]);
  EXPECT_NE(a.find("#SBATCH --array=1-3"), std::string::npos) << a;
  EXPECT_NE(a.find("--shard ${SLURM_ARRAY_TASK_ID}/3"), std::string::npos) << a;
  for (int i = 1; i <= 3; ++i)
    ASSERT_EQ(std::system(("SLURM_ARRAY_TASK_ID=" + std::to_string(i) + " bash '" + dir + "/my out'\\''s $HOME/sweep.slurm' > /dev/null").c_str()), 0);
  ASSERT_EQ(std::system(("bash '" + dir + "/my out'\\''s $HOME/merge.slurm' > /dev/null").c_str()), 0);
  study::run_sweep(p, options(dir + "/all"));
  EXPECT_EQ(read(out + "/merged/results.csv"), read(dir + "/all/results.csv"));
}

TEST(Sweep, TheSlurmScriptOfAThreadedSweepAsksForJobsTimesThreadsCpusAndPassesTheThreadsOn) {
  const std::string dir = temp_dir("slurm_threads");
  const std::string file = write_sweep(dir, small_sweep_text());
  const study::SweepPlan p = study::load_sweep(file);
  const std::string a = read(study::write_slurm(p, file, dir + "/out", 2, DMPCSIM_BIN, 3, 2)[0]);
  EXPECT_NE(a.find("#SBATCH --cpus-per-task=6\n"), std::string::npos) << a;
  EXPECT_NE(a.find(" -j 3 --threads 2 --out "), std::string::npos) << a;
  const std::string one = read(study::write_slurm(p, file, dir + "/out1", 2, DMPCSIM_BIN, 3, 1)[0]);
  EXPECT_NE(one.find("#SBATCH --cpus-per-task=3\n"), std::string::npos) << one;
  EXPECT_EQ(one.find("--threads"), std::string::npos) << one;
  // Both scripts run, and the threaded shard has the rows of the unthreaded one.
  for (const char* out : {"/out", "/out1"})
    ASSERT_EQ(std::system(("SLURM_ARRAY_TASK_ID=1 bash " + dir + out + "/sweep.slurm > /dev/null").c_str()), 0) << out;
  EXPECT_EQ(read(dir + "/out/shard-1/results.csv"), read(dir + "/out1/shard-1/results.csv"));
}

TEST(Sweep, WithDbEveryRunKeepsItsEventLog) {
  const std::string dir = temp_dir("db");
  std::string text = small_sweep_text();
  text.replace(text.find("seeds: 2"), 8, "seeds: 1");
  const study::SweepPlan p = study::load_sweep(write_sweep(dir, text));
  study::SweepOptions o = options(dir + "/out");
  o.keep_logs = true;
  EXPECT_EQ(study::run_sweep(p, o).ran, 4u);
  Database results(dir + "/out/results.sqlite", Database::Mode::read_only);
  for (int run = 0; run < 4; ++run) {
    char name[16];
    std::snprintf(name, sizeof name, "r%05d", run);
    Database log((fs::path(dir) / "out/runs" / name / "run.sqlite").string(), Database::Mode::read_only);
    Statement a(log, "SELECT status, fingerprint, seed FROM run");
    ASSERT_TRUE(a.step()) << run;
    Statement b(results, "SELECT fingerprint, seed FROM runs WHERE run = ?");
    b.bind(1, static_cast<std::int64_t>(run));
    ASSERT_TRUE(b.step());
    EXPECT_EQ(a.get_text(0), "finished");
    EXPECT_EQ(a.get_text(1), b.get_text(0)) << "the log is of the same run as the results row";
    EXPECT_EQ(a.get_int(2), b.get_int(1));
  }
}

namespace {

// A stand-in for dmpcsim whose every run lasts 20 s (`sleep`, which SIGINT ends), so that
// a test can tell "the sweep waited for the run" from "the sweep stopped it".
std::string sleeping_wrapper(const std::string& dir) {
  const std::string w = dir + "/dmpcsim-sleeps";
  std::ofstream(w) << "#!/bin/sh\nexec sleep 20\n";
  fs::permissions(w, fs::perms::owner_all);
  return w;
}

// True when this process has no child left, running or unreaped.
bool no_child_left() {
  int status = 0;
  return ::waitpid(-1, &status, WNOHANG) < 0 && errno == ECHILD;
}

volatile std::sig_atomic_t g_sigterm = 0, g_sigint = 0;

// small_sweep_text() with one seed (4 runs), loaded from a sweep file in `dir`.
study::SweepPlan one_seed_plan(const std::string& dir) {
  std::string text = small_sweep_text();
  text.replace(text.find("seeds: 2"), 8, "seeds: 1");
  return study::load_sweep(write_sweep(dir, text));
}

// While alive, `sig` sets `flag` (cleared first); the old action is restored after.
class CaughtSignal {
 public:
  CaughtSignal(int sig, void (*handler)(int), volatile std::sig_atomic_t& flag) : sig_(sig) {
    struct sigaction sa {};
    sa.sa_handler = handler;
    sigemptyset(&sa.sa_mask);
    flag = 0;
    ok_ = sigaction(sig, &sa, &old_) == 0;
  }
  ~CaughtSignal() { sigaction(sig_, &old_, nullptr); }
  CaughtSignal(const CaughtSignal&) = delete;
  CaughtSignal& operator=(const CaughtSignal&) = delete;
  bool ok() const { return ok_; }

 private:
  int sig_;
  struct sigaction old_ {};
  bool ok_ = false;
};

}  // namespace

TEST(Sweep, ALaunchThatThrowsAfterTheFirstRunStartedLeavesNoChildBehind) {
  // Run 1's directory is taken by a regular file, so launching it throws (create_directories)
  // while run 0 (20 s of sleep) runs: the exception must not leave run 0 running.
  const std::string dir = temp_dir("throwing-launch");
  const study::SweepPlan p = study::load_sweep(write_sweep(dir, small_sweep_text()));
  study::SweepOptions o = options(dir + "/out", 2);
  o.dmpcsim = sleeping_wrapper(dir);
  fs::create_directories(dir + "/out/runs");
  std::ofstream(dir + "/out/runs/r00001") << "not a directory\n";
  ASSERT_TRUE(no_child_left());
  EXPECT_THROW(study::run_sweep(p, o), fs::filesystem_error);
  EXPECT_TRUE(no_child_left()) << "run 0 was killed and reaped when the launch of run 1 threw";
}

TEST(Sweep, ASigtermAfterTheStopCheckInterruptsTheRunningRunInsteadOfWaitingForIt) {
  // The signal arrives after should_stop() returned false, before the sweep waits: the
  // race that a blocking waitpid loses (it would sleep until the 20 s run ended, which
  // then counts as failed: exit 0 without a summary). The sweep must wake, stop and
  // interrupt the run: pending, not failed.
  const std::string dir = temp_dir("sigterm");
  const study::SweepPlan p = one_seed_plan(dir);
  study::SweepOptions o = options(dir + "/out", 1);
  o.dmpcsim = sleeping_wrapper(dir);
  const CaughtSignal caught(SIGTERM, [](int) { g_sigterm = 1; }, g_sigterm);
  ASSERT_TRUE(caught.ok());
  bool raised = false;
  o.should_stop = [&] {
    const bool stop = g_sigterm != 0;
    if (!raised) {
      raised = true;
      ::raise(SIGTERM);  // after the flag was read: this poll still says "go on"
    }
    return stop;
  };
  const study::SweepReport r = study::run_sweep(p, o);
  EXPECT_TRUE(r.interrupted);
  EXPECT_EQ(r.failed, 0u) << "the run was interrupted, not waited for";
  EXPECT_EQ(r.pending, 4u) << "the interrupted run and the three never launched";
  EXPECT_TRUE(no_child_left());
}

TEST(Sweep, ARunEndedByTheGroupsCtrlCBeforeTheSweepSawItsOwnIsPendingNotFailed) {
  // A terminal's Ctrl-C reaches the sweep and its runs at once. A run that ends of it (exit
  // status 130) before the sweep, whose SIGINT is blocked until it waits, has polled
  // should_stop, was recorded as failed (error.txt), and a resume skipped it. Here the run
  // exits 130 at once and the sweep's own SIGINT is raised (pending) between the run's end
  // and its reaping: the order that lost.
  const std::string dir = temp_dir("group-sigint");
  const study::SweepPlan p = one_seed_plan(dir);
  study::SweepOptions o = options(dir + "/out", 1);
  o.dmpcsim = dir + "/dmpcsim-interrupted";
  std::ofstream(o.dmpcsim) << "#!/bin/sh\nexit 130\n";
  fs::permissions(o.dmpcsim, fs::perms::owner_all);
  const CaughtSignal caught(SIGINT, [](int) { g_sigint = 1; }, g_sigint);
  ASSERT_TRUE(caught.ok());
  int polls = 0;
  o.should_stop = [&] {
    if (++polls == 2) ::raise(SIGINT);  // after the run ended (the first wait returned on it), before its reaping
    return g_sigint != 0;
  };
  const study::SweepReport r = study::run_sweep(p, o);
  EXPECT_TRUE(r.interrupted);
  EXPECT_EQ(r.failed, 0u) << "the run was interrupted with the sweep, not failed";
  EXPECT_EQ(r.pending, 4u) << "the interrupted run and the three never launched";
  EXPECT_FALSE(fs::exists(dir + "/out/runs/r00000/error.txt"));
  EXPECT_TRUE(no_child_left());
}

TEST(Csv, NumbersAreTheShortestDecimalThatReadsBackAsTheSameDouble) {
  // Expectation: 0.1 + 0.2 is 0.30000000000000004 (17 digits needed), 0.3 is "0.3", 1e21
  // stays exact, NaN is an empty field.
  EXPECT_EQ(dmpc::study::csv_number(0.1 + 0.2), "0.30000000000000004");
  EXPECT_EQ(dmpc::study::csv_number(0.3), "0.3");
  EXPECT_EQ(dmpc::study::csv_number(-2.45), "-2.45");
  EXPECT_EQ(std::stod(dmpc::study::csv_number(1e21)), 1e21);
  EXPECT_EQ(dmpc::study::csv_number(std::nan("")), "");
}

TEST(Csv, FieldsWithCommasQuotesOrLineBreaksAreQuotedAndRowsKeepTheHeaderWidth) {
  dmpc::study::CsvWriter w({"a", "b"});
  w.row({"plain", "with, comma"});
  w.row({"say \"hi\"", "two\nlines"});
  EXPECT_EQ(w.text(), "a,b\nplain,\"with, comma\"\n\"say \"\"hi\"\"\",\"two\nlines\"\n");
  EXPECT_EQ(w.rows(), 2u);
  EXPECT_THROW(w.row({"only one"}), std::logic_error);
}

TEST(SweepPlan, SetOnTheCommandLineMeansWhatASetLineMeans) {
  // `dmpcsim sweep FILE --set duration_s=1` is the file with `set: "duration_s=1"` after
  // its own set lines: the same runs, and the stored sweep text says so.
  const std::string dir = temp_dir("cli_set");
  const std::string file = write_sweep(dir, small_sweep_text());
  const study::SweepPlan cli = study::load_sweep(file, {"duration_s=1", "admm.n_max=7"});
  const std::string by_line = small_sweep_text() + "set: \"duration_s=1\"\nset: \"admm.n_max=7\"\n";
  const study::SweepPlan lines = study::load_sweep(write_sweep(temp_dir("cli_set_lines"), by_line));
  ASSERT_EQ(cli.runs.size(), lines.runs.size());
  for (std::size_t i = 0; i < cli.runs.size(); ++i) EXPECT_EQ(cli.runs[i].scenario_text, lines.runs[i].scenario_text) << i;
  EXPECT_NE(cli.runs[0].scenario_text.find("duration_s: 1"), std::string::npos);
  EXPECT_NE(cli.sweep_text.find("# dmpcsim sweep --set\nset: \"duration_s=1\"\nset: \"admm.n_max=7\"\n"), std::string::npos) << cli.sweep_text;
  // A value with quotes survives as a string literal.
  const study::SweepPlan q = study::load_sweep(file, {"network.loss.model=\"bernoulli\""});
  EXPECT_NE(q.sweep_text.find("set: \"network.loss.model=\\\"bernoulli\\\"\""), std::string::npos) << q.sweep_text;
  try {
    study::load_sweep(file, {"duration_s"});
    ADD_FAILURE() << "no error for a --set without =";
  } catch (const study::ScenarioError& e) {
    EXPECT_EQ(std::string(e.what()), "--set duration_s: expected path.to.field=value");
  }
}

TEST(SweepResults, AStringAxisValueIsStoredBare) {
  // values: ["\"bernoulli\"", ...] are text-format strings; the runs' axis column (and the
  // CSV, and axis_values.label) held them with their quotes: "\"bernoulli\"".
  const std::string dir = temp_dir("string_axis"), out = dir + "/out";
  const std::string text = "name: \"models\"\nbase: \"" + base_path() + "\"\nset: \"duration_s=0.5\"\n"
                           "axes { field: \"network.loss.model\" values: [\"\\\"none\\\"\", \"\\\"bernoulli\\\"\"] name: \"model\" }\n";
  const study::SweepPlan p = study::load_sweep(write_sweep(dir, text));
  ASSERT_EQ(p.axes.size(), 1u);
  EXPECT_EQ(p.axes[0].labels, (std::vector<std::string>{"none", "bernoulli"}));
  EXPECT_EQ(p.axes[0].values[1], "\"bernoulli\"") << "the value stays text format: it is what --set takes";
  study::run_sweep(p, options(out));
  Database db(out + "/results.sqlite", Database::Mode::read_only);
  Statement s(db, "SELECT model FROM runs ORDER BY run");
  ASSERT_TRUE(s.step());
  EXPECT_EQ(s.get_text(0), "none");
  ASSERT_TRUE(s.step());
  EXPECT_EQ(s.get_text(0), "bernoulli");
  const std::string csv = read(out + "/results.csv");
  EXPECT_NE(csv.find(",bernoulli,"), std::string::npos) << csv.substr(0, 400);
  EXPECT_EQ(csv.find("\"bernoulli"), std::string::npos);
}

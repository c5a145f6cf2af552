// A sweep's results: results.sqlite and results.csv from the run directories present
// (docs/SWEEPS.md): one row per run, one per combination with the aggregates of each
// metric and its number of distinct runs, and the pooled aggregates the sweep report
// plots (analysis/ reads them; it computes no interval itself).
#include <algorithm>
#include <bit>
#include <cmath>
#include <optional>
#include <filesystem>
#include <map>
#include <set>

#include "dmpc/run/csv.hpp"
#include "dmpc/run/runner.hpp"
#include "dmpc/sweep/stats.hpp"
#include "dmpc/run/summary.hpp"
#include "dmpc/sweep/sweep.hpp"
#include "dmpc/eventlog/sqlite.hpp"
#include "sweep_dir.hpp"

namespace dmpc::study {

namespace fs = std::filesystem;
using eventlog::Database;
using eventlog::Statement;
using eventlog::Transaction;
using sweep_dir::column_name;

namespace {

struct RunRow {
  const PlannedRun* run;
  bool ok = false;
  std::string error, fingerprint;
  std::map<std::string, double> metrics;
};

// A CSV row: column -> text; the columns of results.csv are the union, in first-use order.
using CsvRow = std::map<std::string, std::string>;
class CsvTable {
 public:
  void column(const std::string& c) {
    if (std::find(columns_.begin(), columns_.end(), c) == columns_.end()) columns_.push_back(c);
  }
  void add(CsvRow r) { rows_.push_back(std::move(r)); }
  std::string text() const {
    CsvWriter w(columns_);
    for (const CsvRow& r : rows_) {
      std::vector<std::string> fields;
      for (const auto& c : columns_) {
        const auto it = r.find(c);
        fields.push_back(it == r.end() ? "" : it->second);
      }
      w.row(fields);
    }
    return w.text();
  }

 private:
  std::vector<std::string> columns_{"row"};
  std::vector<CsvRow> rows_;
};

std::vector<RunRow> read_rows(const SweepPlan& plan, const std::string& dir, std::size_t& missing) {
  const fs::path runs = fs::path(dir) / "runs";
  std::vector<RunRow> rows;
  for (const PlannedRun& r : plan.runs) {
    const fs::path rd = runs / sweep_dir::run_dir_name(r.index);
    const sweep_dir::RunState st = sweep_dir::run_state(rd, r.scenario_text);
    if (st == sweep_dir::RunState::none || st == sweep_dir::RunState::damaged) {
      ++missing;
      continue;
    }
    RunRow row;
    row.run = &r;
    row.ok = st == sweep_dir::RunState::ok;
    if (row.ok) {
      const std::string f = (rd / "summary.json").string();
      const summary::Summary s = parse_summary_json(read_text_file(f, "run summary"), f);
      row.fingerprint = s.fingerprint();
      for (auto& [name, value] : summary_metrics(s)) row.metrics.emplace(name, value);
    } else {
      row.error = read_text_file((rd / "error.txt").string(), "error file");
      while (!row.error.empty() && row.error.back() == '\n') row.error.pop_back();
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

// An axis value: a number if its label is one, else the label.
void bind_axis_value(Statement& s, int i, const std::string& label) {
  double v = 0;
  if (sweep_dir::parse_number(label, v)) {
    if (v == std::floor(v) && std::fabs(v) < 9e15 && label.find_first_of(".eE") == std::string::npos)
      s.bind(i, static_cast<std::int64_t>(v));
    else
      s.bind(i, v);
  } else {
    s.bind(i, label);
  }
}

void bind_number(Statement& s, int i, double v) {
  if (std::isnan(v)) s.bind_null(i);
  else s.bind(i, v);
}

std::string placeholders(std::size_t n) {
  std::string ph = "?";
  for (std::size_t i = 1; i < n; ++i) ph += ", ?";
  return ph;
}

std::string quoted(const std::string& c) { return "\"" + c + "\""; }

// The tables that describe the sweep: sweep, axes, axis_values, metrics.
void write_plan_tables(Database& db, const SweepPlan& plan, std::size_t present) {
  db.exec(
      "CREATE TABLE sweep (name TEXT, source TEXT, sweep_text TEXT, base_source TEXT, base_text TEXT, planned_runs INTEGER, "
      "combinations INTEGER, seeds INTEGER, runs_present INTEGER, dmpcsim_version TEXT);"
      "CREATE TABLE axes (position INTEGER PRIMARY KEY, name TEXT, field TEXT, zip TEXT, unit TEXT);"
      "CREATE TABLE axis_values (axis INTEGER, position INTEGER, label TEXT, value TEXT, PRIMARY KEY (axis, position));"
      "CREATE TABLE metrics (position INTEGER PRIMARY KEY, name TEXT, column_name TEXT, ci_method TEXT);");
  Statement s(db, "INSERT INTO sweep VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  s.bind(1, plan.name).bind(2, fs::path(plan.source).filename().string()).bind(3, plan.sweep_text);
  s.bind(4, fs::path(plan.base_source).filename().string()).bind(5, plan.base_text);
  s.bind(6, static_cast<std::int64_t>(plan.runs.size())).bind(7, static_cast<std::int64_t>(plan.combinations));
  s.bind(8, static_cast<std::int64_t>(plan.seeds.size())).bind(9, static_cast<std::int64_t>(present));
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
    m.bind(1, static_cast<std::int64_t>(i)).bind(2, plan.metrics[i]).bind(3, column_name(plan.metrics[i]))
        .bind(4, std::string_view(is_rate_metric(plan.metrics[i]) ? "wilson" : "bootstrap")).run();
}

// runs: one row per run present.
void write_runs_table(Database& db, const SweepPlan& plan, const std::vector<RunRow>& rows, CsvTable& csv) {
  std::string cols = "run INTEGER PRIMARY KEY, combination INTEGER, seed INTEGER";
  for (const char* c : {"run", "combination", "seed"}) csv.column(c);
  for (const auto& a : plan.axes) {
    cols += ", " + quoted(a.name);
    csv.column(a.name);
  }
  cols += ", status TEXT, error TEXT, fingerprint TEXT";
  for (const char* c : {"status", "error", "fingerprint"}) csv.column(c);
  for (const auto& m : plan.metrics) {
    cols += ", " + quoted(column_name(m)) + " REAL";
    csv.column(column_name(m));
  }
  db.exec("CREATE TABLE runs (" + cols + ")");
  Statement ins(db, "INSERT INTO runs VALUES (" + placeholders(6 + plan.axes.size() + plan.metrics.size()) + ")");
  for (const RunRow& row : rows) {
    const PlannedRun& r = *row.run;
    CsvRow line{{"row", "run"}, {"run", std::to_string(r.index)}, {"combination", std::to_string(r.combination)},
                {"seed", std::to_string(r.seed)}};
    int c = 1;
    ins.bind(c++, static_cast<std::int64_t>(r.index));
    ins.bind(c++, static_cast<std::int64_t>(r.combination));
    ins.bind(c++, static_cast<std::int64_t>(r.seed));
    for (std::size_t a = 0; a < plan.axes.size(); ++a) {
      const std::string& label = plan.axes[a].labels[r.value[a]];
      bind_axis_value(ins, c++, label);
      line[plan.axes[a].name] = label;
    }
    ins.bind(c++, std::string_view(row.ok ? "ok" : "failed"));
    if (row.ok) ins.bind_null(c++); else ins.bind(c++, row.error);
    if (row.fingerprint.empty()) ins.bind_null(c++); else ins.bind(c++, row.fingerprint);
    line["status"] = row.ok ? "ok" : "failed";
    line["error"] = row.error;
    line["fingerprint"] = row.fingerprint;
    for (const auto& m : plan.metrics) {
      const auto it = row.metrics.find(m);
      const double v = it == row.metrics.end() ? std::nan("") : it->second;
      bind_number(ins, c++, v);
      line[column_name(m)] = csv_number(v);
    }
    ins.run();
    csv.add(std::move(line));
  }
}

// The ok values of metric m over rows [i, j), NaN (missing) left out, in run order.
std::vector<double> values_of(const std::vector<RunRow>& rows, std::size_t i, std::size_t j, const std::string& m) {
  std::vector<double> vals;
  for (std::size_t k = i; k < j; ++k) {
    if (!rows[k].ok) continue;
    const auto it = rows[k].metrics.find(m);
    if (it != rows[k].metrics.end() && !std::isnan(it->second)) vals.push_back(it->second);
  }
  return vals;
}

// The number of distinct fingerprints among the ok rows of `idx`: runs with equal
// fingerprints are the same run (the same record stream).
std::size_t distinct_runs(const std::vector<RunRow>& rows, const std::vector<std::size_t>& idx) {
  std::set<std::string> fps;
  for (std::size_t k : idx)
    if (rows[k].ok) fps.insert(rows[k].fingerprint);
  return fps.size();
}

// aggregates (long) and combinations (wide): the statements and one group's rows.
class CombinationWriter {
 public:
  CombinationWriter(Database& db, const SweepPlan& plan, CsvTable& csv) : plan_(plan), csv_(csv) {
    std::string acols = "combination INTEGER";
    for (const auto& a : plan.axes) acols += ", " + quoted(a.name);
    db.exec("CREATE TABLE aggregates (" + acols + ", metric TEXT, n INTEGER, mean REAL, sd REAL, ci95_low REAL, ci95_high REAL, ci_method TEXT)");
    std::string ccols = acols + ", runs INTEGER, failed INTEGER, distinct_runs INTEGER";
    csv.column("runs");
    csv.column("failed");
    csv.column("distinct_runs");
    for (const auto& m : plan.metrics)
      for (const char* suf : kSuffixes) {
        ccols += ", " + quoted(column_name(m) + suf) + (std::string(suf) == "_n" ? " INTEGER" : " REAL");
        csv.column(column_name(m) + suf);
      }
    db.exec("CREATE TABLE combinations (" + ccols + ")");
    ag_.emplace(db, "INSERT INTO aggregates VALUES (" + placeholders(plan.axes.size() + 8) + ")");
    cb_.emplace(db, "INSERT INTO combinations VALUES (" + placeholders(plan.axes.size() + 4 + 5 * plan.metrics.size()) + ")");
  }

  // The combination of rows [i, j) (all of one combination).
  void write(const std::vector<RunRow>& rows, std::size_t i, std::size_t j) {
    const PlannedRun& first = *rows[i].run;
    std::size_t failed = 0;
    std::vector<std::size_t> idx;
    for (std::size_t k = i; k < j; ++k) {
      failed += !rows[k].ok;
      idx.push_back(k);
    }
    const std::size_t distinct = distinct_runs(rows, idx);
    int c = 1;
    cb_->bind(c++, static_cast<std::int64_t>(first.combination));
    CsvRow line{{"row", "combination"}, {"combination", std::to_string(first.combination)}};
    for (std::size_t a = 0; a < plan_.axes.size(); ++a) {
      bind_axis_value(*cb_, c++, plan_.axes[a].labels[first.value[a]]);
      line[plan_.axes[a].name] = plan_.axes[a].labels[first.value[a]];
    }
    cb_->bind(c++, static_cast<std::int64_t>(j - i));
    cb_->bind(c++, static_cast<std::int64_t>(failed));
    cb_->bind(c++, static_cast<std::int64_t>(distinct));
    line["runs"] = std::to_string(j - i);
    line["failed"] = std::to_string(failed);
    line["distinct_runs"] = std::to_string(distinct);
    for (const auto& m : plan_.metrics) write_metric(first, m, aggregate(values_of(rows, i, j, m), is_rate_metric(m)), c, line);
    cb_->run();
    csv_.add(std::move(line));
  }

 private:
  static constexpr const char* kSuffixes[] = {"_n", "_mean", "_sd", "_ci95_low", "_ci95_high"};

  void write_metric(const PlannedRun& first, const std::string& m, const Aggregate& A, int& c, CsvRow& line) {
    const double mean = A.n ? A.mean : std::nan(""), sd = A.n ? A.sd : std::nan("");
    const double values[] = {mean, sd, A.ci_low, A.ci_high};
    int g = 1;
    ag_->bind(g++, static_cast<std::int64_t>(first.combination));
    for (std::size_t a = 0; a < plan_.axes.size(); ++a) bind_axis_value(*ag_, g++, plan_.axes[a].labels[first.value[a]]);
    ag_->bind(g++, m);
    ag_->bind(g++, static_cast<std::int64_t>(A.n));
    for (double v : values) bind_number(*ag_, g++, v);
    if (A.method.empty()) ag_->bind_null(g++); else ag_->bind(g++, A.method);
    ag_->run();
    cb_->bind(c++, static_cast<std::int64_t>(A.n));
    const std::string mc = column_name(m);
    line[mc + "_n"] = std::to_string(A.n);
    for (int k = 0; k < 4; ++k) {
      bind_number(*cb_, c++, values[k]);
      line[mc + kSuffixes[k + 1]] = csv_number(values[k]);
    }
  }

  const SweepPlan& plan_;
  CsvTable& csv_;
  std::optional<Statement> ag_, cb_;
};

// The sweep's dimensions: lone axes and zip groups (the axes of a group move together),
// each the list of its axes, in axis order.
std::vector<std::vector<std::size_t>> dimensions(const SweepPlan& plan) {
  std::vector<std::vector<std::size_t>> dims;
  std::map<std::string, std::size_t> group;
  for (std::size_t a = 0; a < plan.axes.size(); ++a) {
    const std::string& z = plan.axes[a].zip;
    if (!z.empty()) {
      const auto it = group.find(z);
      if (it != group.end()) {
        dims[it->second].push_back(a);
        continue;
      }
      group.emplace(z, dims.size());
    }
    dims.push_back({a});
  }
  return dims;
}

// pooled: the aggregates of the runs grouped by a set of dimensions (`grouping`: the
// names of their first axes, comma-separated, in axis order; "" pools every run), for
// the groupings by none, one or two dimensions, and by all (= the combinations). Axis
// columns of pooled dimensions are NULL. This is what analysis/ plots: it computes no
// statistic itself.
void write_pooled_table(Database& db, const SweepPlan& plan, const std::vector<RunRow>& rows) {
  std::string cols = "grouping TEXT";
  for (const auto& a : plan.axes) cols += ", " + quoted(a.name);
  db.exec("CREATE TABLE pooled (" + cols +
          ", metric TEXT, runs INTEGER, distinct_runs INTEGER, n INTEGER, mean REAL, sd REAL, ci95_low REAL, "
          "ci95_high REAL, ci_method TEXT)");
  Statement ins(db, "INSERT INTO pooled VALUES (" + placeholders(1 + plan.axes.size() + 9) + ")");
  const auto dims = dimensions(plan);
  const std::size_t d = dims.size();
  std::vector<std::vector<std::size_t>> groupings;  // sets of dimension indices
  for (std::size_t mask = 0; d < 63 && mask < (std::size_t{1} << d); ++mask) {
    const auto size = static_cast<std::size_t>(std::popcount(mask));
    if (size > 2 && size != d) continue;
    std::vector<std::size_t> g;
    for (std::size_t k = 0; k < d; ++k)
      if (mask >> k & 1) g.push_back(k);
    groupings.push_back(std::move(g));
  }
  if (d >= 63) groupings = {{}};
  std::stable_sort(groupings.begin(), groupings.end(),
                   [](const auto& x, const auto& y) { return x.size() < y.size(); });
  for (const auto& g : groupings) {
    std::string name;
    for (std::size_t k : g) name += (name.empty() ? "" : ",") + plan.axes[dims[k].front()].name;
    // Groups by the value indices of their dimensions, in value order; rows in run order.
    std::map<std::vector<std::size_t>, std::vector<std::size_t>> groups;
    for (std::size_t r = 0; r < rows.size(); ++r) {
      std::vector<std::size_t> key;
      for (std::size_t k : g) key.push_back(rows[r].run->value[dims[k].front()]);
      groups[key].push_back(r);
    }
    for (const auto& [key, idx] : groups) {
      const PlannedRun& first = *rows[idx.front()].run;
      const std::size_t distinct = distinct_runs(rows, idx);
      for (const auto& m : plan.metrics) {
        std::vector<double> vals;
        for (std::size_t r : idx) {
          if (!rows[r].ok) continue;
          const auto it = rows[r].metrics.find(m);
          if (it != rows[r].metrics.end() && !std::isnan(it->second)) vals.push_back(it->second);
        }
        const Aggregate A = aggregate(vals, is_rate_metric(m));
        int c = 1;
        ins.bind(c++, name);
        std::vector<bool> kept(plan.axes.size(), false);
        for (std::size_t k : g)
          for (std::size_t a : dims[k]) kept[a] = true;
        for (std::size_t a = 0; a < plan.axes.size(); ++a) {
          if (kept[a]) bind_axis_value(ins, c++, plan.axes[a].labels[first.value[a]]);
          else ins.bind_null(c++);
        }
        ins.bind(c++, m);
        ins.bind(c++, static_cast<std::int64_t>(idx.size()));
        ins.bind(c++, static_cast<std::int64_t>(distinct));
        ins.bind(c++, static_cast<std::int64_t>(A.n));
        for (double v : {A.n ? A.mean : std::nan(""), A.n ? A.sd : std::nan(""), A.ci_low, A.ci_high}) bind_number(ins, c++, v);
        if (A.method.empty()) ins.bind_null(c++); else ins.bind(c++, A.method);
        ins.run();
      }
    }
  }
}

// results.sqlite, written beside and renamed into place: readers never see half of it.
void write_results_db(const SweepPlan& plan, const std::vector<RunRow>& rows, const std::string& dir, CsvTable& csv) {
  const std::string db_path = (fs::path(dir) / "results.sqlite").string();
  const std::string tmp = db_path + ".tmp";
  std::error_code ec;
  for (const char* s : {"", "-wal", "-shm", "-journal"}) fs::remove(tmp + s, ec);
  {
    Database db(tmp, Database::Mode::create);
    Transaction t(db);
    write_plan_tables(db, plan, rows.size());
    write_runs_table(db, plan, rows, csv);
    CombinationWriter comb(db, plan, csv);
    for (std::size_t i = 0; i < rows.size();) {
      std::size_t j = i;
      while (j < rows.size() && rows[j].run->combination == rows[i].run->combination) ++j;
      comb.write(rows, i, j);
      i = j;
    }
    write_pooled_table(db, plan, rows);
    t.commit();
  }
  for (const char* s : {"-wal", "-shm", "-journal"}) fs::remove(tmp + s, ec);
  fs::rename(tmp, db_path);
}

}  // namespace

std::size_t aggregate_sweep(const SweepPlan& plan, const std::string& dir) {
  std::size_t missing = 0;
  const std::vector<RunRow> rows = read_rows(plan, dir, missing);
  CsvTable csv;
  write_results_db(plan, rows, dir, csv);
  // results.csv: the run rows, then the combination rows (column `row` says which), with
  // the columns of results.sqlite's runs and combinations tables.
  write_file_atomic((fs::path(dir) / "results.csv").string(), csv.text());
  return missing;
}

}  // namespace dmpc::study

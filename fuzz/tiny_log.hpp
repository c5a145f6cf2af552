#pragma once
// The small valid event log that the log fuzzers (eventlog_replay, log_open) mutate: a run
// of the fuzzer's tiny scenario, logged at level full, then rewritten with a rollback
// journal and 1 KiB pages, so that mutations reach every page of a small file.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "dmpc/eventlog/sqlite.hpp"
#include "dmpc/eventlog/writer.hpp"
#include "dmpc/replay/replay.hpp"
#include "dmpc/run/runner.hpp"
#include "dmpc/run/summary.hpp"

namespace dmpc::fuzz {

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Runs `scenario_text` (named `source` in errors), logs it at `path` and returns the file.
inline std::string write_tiny_log(const char* scenario_text, const std::string& source, const std::filesystem::path& path) {
  const study::RunConfig rc = study::load_scenario_text(scenario_text, source);
  {
    eventlog::EventLogWriter w(path.string(), study::run_info(rc), 50000, eventlog::EventLogWriter::Mode::inline_);
    study::RunOptions opt;
    opt.extra_sink = &w;
    const study::RunResult r = study::run_scenario(rc, opt);
    w.write_field(study::field_grid(rc, r, 5));
    w.finish("finished", "", r.fingerprint, r.events, study::summary_json(r));
  }
  {
    eventlog::Database db(path.string(), eventlog::Database::Mode::read_write);
    db.exec("PRAGMA journal_mode=DELETE; PRAGMA page_size=1024; VACUUM;");
  }
  return slurp(path);
}

}  // namespace dmpc::fuzz

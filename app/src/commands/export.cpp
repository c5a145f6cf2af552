// dmpcsim export: a run's event log as CSV files.
#include <cstdio>
#include <iostream>
#include <memory>

#include "command.hpp"
#include "dmpc/eventlog/sqlite.hpp"
#include "dmpc/replay/replay.hpp"

namespace dmpc::cli {

namespace {

constexpr const char* kExportHelp = R"(
Writes the event log LOG as CSV files with a header row into DIR (created if needed):
trajectories.csv, message_fates.csv and residuals.csv (views with units in the column
names), run.csv, robots.csv and topology.csv (tables) and events.csv (the view of every
record, in order). Numbers
are written in the shortest form that reads back as the same double.

A log of level states or summary (dmpcsim run --db-level) keeps no message records: it is
refused (exit status 2) unless --kept-only is given, which writes the tables it keeps
(states: trajectories, residuals, run, robots, topology, message_counts; summary: run,
robots; docs/EVENTLOG.md, "Log levels").

LOG is checked first as dmpcsim replay checks it (dmpcsim replay --help): a file that
is not a readable dmpcsim event log of this schema version gets exit status 2.

examples:
  dmpcsim run scenarios/paper.textproto --set duration_s=2 --db export.sqlite --quiet
  dmpcsim export export.sqlite --csv export_csv

Exit status: 0 ok, 1 a failure writing, 2 bad input or usage (LOG not a readable dmpcsim
log), 130 interrupted
(SIGINT or SIGTERM: nothing written, DIR as it was; every CSV is renamed into place at the end).
)";

struct ExportArgs {
  std::string log, dir;
  bool kept_only = false;
};

}  // namespace

Runner add_export_command(CLI::App& root) {
  auto a = std::make_shared<ExportArgs>();
  CLI::App* sub = root.add_subcommand("export", "write a run's event log as CSV files (--csv DIR)");
  sub->add_option("LOG", a->log, "the event log (dmpcsim run --db)")->required();
  sub->add_option("--csv", a->dir, "the output directory")->type_name("DIR")->required();
  sub->add_flag("--kept-only", a->kept_only, "of a log of level states or summary, write the tables it keeps");
  sub->footer(kExportHelp);
  return [a] {
    catch_interrupts(true);  // SIGINT/SIGTERM: the CSVs written so far are removed, DIR is as it was
    study::stop_log_reads_when([] { return interrupted(); });  // a query of the log answers within a second
    bool done = false;
    try {
      done = study::export_csv(a->log, a->dir, std::cout, a->kept_only, [] { return interrupted(); });
    } catch (const eventlog::ReadInterrupted&) {
    }
    if (!done) {
      std::fprintf(stderr, "dmpcsim export: error: interrupted; nothing written\n");
      return static_cast<int>(kInterrupted);
    }
    return static_cast<int>(kOk);
  };
}

}  // namespace dmpc::cli

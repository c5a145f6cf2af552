// dmpcsim live: one scenario in real time, every robot on its own UDP socket (docs/LIVE.md).
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include "command.hpp"
#include "dmpc/app/progress.hpp"
#include "dmpc/app/replay.hpp"
#include "dmpc/app/runner.hpp"
#include "dmpc/app/scenario_live.hpp"
#include "dmpc/app/summary.hpp"
#include "dmpc/eventlog/writer.hpp"
#include "dmpc/live/runtime.hpp"
#include "run_outputs.hpp"

namespace dmpc::cli {

namespace {

constexpr const char* kLiveHelp = R"(
Runs the scenario in real time: the same robots as `run`, each on its own UDP socket on
127.0.0.1, the event queue paced by the wall clock. Solves take the time they take. The
receiver emulates the scenario's range, loss and latency on top of the real network (the
sender's position travels with each datagram); real loss and latency are measured.

--time-scale K runs K times faster (K > 1) or slower (K < 1) than real time; it overrides
live.time_scale. Waiting windows that are 0 in the scenario (a live robot must wait for
real messages) take the live section's (docs/LIVE.md). The log (--db) has the schema of
`run`: event times are virtual; wall time of an event = started_at + t / K.

A live run is not reproducible: its fingerprint names this run only.

examples:
  dmpcsim live scenarios/paper.textproto --time-scale 4 --set duration_s=10
  dmpcsim live scenarios/paper_loss10.textproto --time-scale 4 --set duration_s=5 --db live.sqlite --summary live.json --quiet

Exit status: 0 ok, 1 the run failed, 2 bad scenario or usage, 130 interrupted.
)";

struct LiveArgs {
  std::string scenario, seed, time_scale;
  RunOutputs out;
};

// What the live runtime does not emulate: refused rather than silently ignored.
void refuse_unsupported(const app::RunConfig& rc) {
  for (std::size_t i = 0; i < rc.faults.size(); ++i) {
    const auto k = rc.faults[i].kind;
    if (k != app::FaultKind::node_crash && k != app::FaultKind::node_restart)
      throw app::ScenarioError(rc.source + ": faults[" + std::to_string(i) + "].kind: '" + std::string(app::to_string(k)) +
                                   "' is not emulated by live mode (only node_crash and node_restart; docs/LIVE.md)",
                               "faults[" + std::to_string(i) + "].kind");
  }
  if (rc.medium.bandwidth_bps > 0 || rc.medium.queue_limit > 0)
    throw app::ScenarioError(rc.source + ": network.bandwidth_bps: bandwidth and queue_limit are not emulated by live mode (docs/LIVE.md)",
                             "network.bandwidth_bps");
}

int live_main(LiveArgs a) {
  a.out.inputs = {a.scenario};
  check_db_path(a.out);  // before anything is written: --db replaces only a dmpcsim log
  std::uint64_t seed = 0;
  if (!a.seed.empty()) seed = parse_unsigned("--seed", a.seed, "a non-negative integer");
  app::RunConfig rc = app::load_scenario(a.scenario, a.out.overrides(), a.seed.empty() ? nullptr : &seed, a.out.load_options());
  app::LiveSection section = app::live_section(rc);
  if (!a.time_scale.empty()) {
    char* end = nullptr;
    const double k = std::strtod(a.time_scale.c_str(), &end);
    if (*end || !std::isfinite(k) || k < 0.01 || k > 100)
      throw UsageError("--time-scale: '" + a.time_scale + "' is not a number in [0.01, 100]");
    section.time_scale = k;
  }
  refuse_unsupported(rc);
  for (const auto& n : app::adapt_for_live(rc, section)) std::fprintf(stderr, "%s: note: %s\n", a.out.cmd.c_str(), n.c_str());
  for (const auto& w : rc.warnings) std::fprintf(stderr, "%s: warning: %s\n", a.out.cmd.c_str(), w.c_str());

  catch_interrupts(true);
  app::ProgressBar bar(!a.out.quiet && ::isatty(STDERR_FILENO));
  std::unique_ptr<eventlog::EventLogWriter> log;
  if (!a.out.db.empty()) log = std::make_unique<eventlog::EventLogWriter>(a.out.db, a.out.log_info(rc));
  live::LiveOptions opt;
  opt.time_scale = section.time_scale;
  opt.extra_sink = log.get();
  opt.each_second = [&bar, &log](double t, double T, live::UdpTransport&) {
    if (log) log->flush();
    char b[96];
    std::snprintf(b, sizeof b, "%6.1f / %.1f s (live)  %5.2fx real time", t, T, bar.elapsed_s() > 0 ? t / bar.elapsed_s() : 0.0);
    bar.show(t, T, b);
  };
  opt.should_stop = [] { return interrupted(); };
  live::LiveResult res;
  try {
    res = live::run_live(rc, section, opt);
  } catch (const std::exception& e) {
    bar.finish();
    if (log) {
      try {
        log->finish("failed", e.what());
      } catch (...) {  // NOTE: the run's own error is the one to report
      }
    }
    throw;
  }
  bar.finish();
  if (log) log->write_field(app::field_grid(rc, res.run));
  if (interrupted()) {
    if (log) log->finish("interrupted", "", res.run.fingerprint, res.run.events);
    std::fprintf(stderr, "%s: error: interrupted at t = %.1f s\n", a.out.cmd.c_str(), res.run.sim_time_s);
    return kInterrupted;
  }
  const std::string json = app::summary_json(res.run);
  if (log) log->finish("finished", "", res.run.fingerprint, res.run.events, json);
  if (!a.out.summary.empty()) app::write_file_atomic(a.out.summary, json);
  if (!a.out.quiet) {
    std::fputs(app::summary_text(res.run).c_str(), stdout);
    std::fputs(live::live_text(res.live).c_str(), stdout);
  }
  return kOk;
}

}  // namespace

Runner add_live_command(CLI::App& root) {
  auto a = std::make_shared<LiveArgs>();
  a->out.cmd = "dmpcsim live";
  CLI::App* sub = root.add_subcommand("live", "run one scenario in real time over UDP sockets on 127.0.0.1");
  sub->add_option("SCENARIO", a->scenario, "the scenario file")->required();
  sub->add_option("--seed", a->seed, "overrides the scenario's seed (the emulated loss and latency draws derive from it)")->type_name("N");
  sub->add_option("--time-scale", a->time_scale, "virtual seconds per wall second (default live.time_scale, 1)")->type_name("K");
  add_run_outputs(*sub, a->out);
  sub->footer(kLiveHelp);
  return [a] { return live_main(*a); };
}

}  // namespace dmpc::cli

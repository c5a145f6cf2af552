// dmpcsim live: one scenario in real time, every robot on its own UDP socket (docs/LIVE.md).
#include <cmath>
#include <cstdio>
#include <memory>
#include <utility>

#include "command.hpp"
#include "dmpc/eventlog/spool.hpp"
#include "dmpc/live/runtime.hpp"
#include "dmpc/live/summary.hpp"
#include "dmpc/live/team_part.hpp"
#include "live_command.hpp"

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

--spawn runs one process per robot (`--robot i` each, at live.base_port + i; a free
block of ports is chosen if live.base_port is 0) and merges their logs into one run log
(--db) and one summary. --robot I alone runs robot I, its peers at the scenario's
addresses (start them all with the same --start-at).

A live run is not reproducible: its fingerprint names this run only.

A live run must keep time, and says when it does not (docs/LIVE.md, "Limits and
warnings"). It warns (stderr and the summary's warnings) when the event loop lags more
than 10% of dt in a cycle, when the real latency p99 x K exceeds the shortest waiting
window, or when datagrams are lost for real (sent, never read). It fails (exit 1, its log
and summary written) when the loop lags more than dt (a whole period) in more than 25%
of the cycles (--allow-lag: a warning instead). The time scale this machine sustains for
a scenario is printed after the summary ("sustainable  about xS", from the loop's lag at
the scale run): to find it, run the scenario briefly at a low scale first, e.g.
--time-scale 1 --set duration_s=5.

examples:
  dmpcsim live scenarios/paper.textproto --time-scale 4 --set duration_s=10
  dmpcsim live scenarios/paper_loss10.textproto --time-scale 4 --set duration_s=5 --db live.sqlite --summary live.json --quiet
  dmpcsim live scenarios/paper.textproto --spawn --time-scale 4 --set duration_s=5 --db team.sqlite --quiet

Exit status: 0 ok, 1 the run failed or did not keep time (above), 2 bad scenario or usage, 130 interrupted.
)";

// What the live runtime does not emulate: refused rather than silently ignored.
void refuse_unsupported(const study::RunConfig& rc) {
  for (std::size_t i = 0; i < rc.faults.size(); ++i) {
    const auto k = rc.faults[i].kind;
    if (k != study::FaultKind::node_crash && k != study::FaultKind::node_restart)
      throw study::ScenarioError(rc.source + ": faults[" + std::to_string(i) + "].kind: '" + std::string(study::to_string(k)) +
                                   "' is not emulated by live mode (only node_crash and node_restart; docs/LIVE.md)",
                               "faults[" + std::to_string(i) + "].kind");
  }
  if (rc.medium.bandwidth_bps > 0 || rc.medium.queue_limit > 0)
    throw study::ScenarioError(rc.source + ": network.bandwidth_bps: bandwidth and queue_limit are not emulated by live mode (docs/LIVE.md)",
                             "network.bandwidth_bps");
}

std::int64_t parse_start_at(const std::string& v) {
  if (v.empty()) return 0;
  return static_cast<std::int64_t>(parse_unsigned("--start-at", v, "a steady-clock time in ns"));
}

// One process's run: the runtime's result as execute() takes it, and the part for --spawn.
RuntimeResult run_one(const LiveSetup& s, const LiveArgs& a, const study::RunOptions& o, LiveVerdict& verdict) {
  std::unique_ptr<eventlog::SpoolWriter> spool;
  if (!a.part.empty()) spool = std::make_unique<eventlog::SpoolWriter>(a.part + ".records");
  TeeSink tee;
  if (o.extra_sink) tee.add(*o.extra_sink);
  if (spool) tee.add(*spool);
  live::LiveOptions opt;
  opt.time_scale = s.section.time_scale;
  opt.extra_sink = &tee;
  opt.each_second = [p = o.progress](double t, double T, live::UdpTransport&) {
    if (p) p(t, T);
  };
  opt.should_stop = o.should_stop;
  opt.robot = a.robot;
  opt.start_at_ns = parse_start_at(a.start_at);
  const live::LiveResult res = live::run_live(s.rc, s.section, opt);
  verdict = {res.live.warnings, res.live.failure};
  if (spool) {
    spool->close();
    live::write_part(a.part + ".part", res);
  }
  return RuntimeResult{res.run, live::live_summary(res), live::live_text(res.live), res.live.clock_zero};
}

int live_main(const LiveArgs& a) {
  if (a.spawn) {
    if (a.robot >= 0 || !a.part.empty()) throw UsageError("--spawn starts the robots' processes itself: not with --robot or --part");
    return spawn_team(a);
  }
  if (!a.part.empty() && a.robot < 0) throw UsageError("--part needs --robot");
  LiveSetup s = load_live(a);
  if (!a.part.empty()) {  // a child of --spawn: the parent warns and says its notes, once
    s.rc.warnings.clear();
    s.notes.clear();
  }
  if (a.robot >= static_cast<int>(s.rc.start.size()))
    throw UsageError("--robot " + std::to_string(a.robot) + ": the scenario has " + std::to_string(s.rc.start.size()) + " robots");
  if (a.robot >= 0 && s.section.base_port == 0)
    throw UsageError("--robot needs a fixed live.base_port (e.g. --set live.base_port=47000): its peers are at base_port + j");
  RunOutputs out = a.out;
  out.say_interrupted = a.part.empty();  // a child of --spawn: the parent says it, once for the team
  LiveVerdict verdict;
  const int status = execute(s.rc, out, live_runtime(s, [&](const study::RunOptions& o) { return run_one(s, a, o, verdict); }));
  // A child of --spawn: the parent judges the team from every part, once.
  return a.part.empty() ? live_verdict(status, verdict, a.allow_lag) : status;
}

}  // namespace

LiveSetup load_live(const LiveArgs& a) {
  std::uint64_t seed = 0;
  if (!a.seed.empty()) seed = parse_unsigned("--seed", a.seed, "a non-negative integer");
  if (seed > study::kMaxSeed) throw UsageError("--seed: " + a.seed + " is above 9223372036854775807 (2^63 - 1: the logs store seeds as signed 64-bit integers)");
  std::vector<study::Override> sets = a.out.overrides();
  auto load = [&] { return study::load_scenario(a.scenario, sets, a.seed.empty() ? nullptr : &seed, a.out.load_options()); };
  LiveSetup s{load(), {}, {}};
  try {
    s.section = study::live_section(s.rc);
  } catch (const study::ScenarioError& e) {
    // The values were checked with the scenario; what is left is the team's ports
    // (base_port + the robots' count): blame the last --set that wrote the field (or a
    // message around it), or the robots, as the scenario's own checks do.
    const std::string prefix = s.rc.source + ": ";
    const std::string what = e.what();
    for (auto o = a.out.sets.size(); o-- > 0;) {
      const std::string path = study::parse_override(a.out.sets[o]).path;
      const bool robots = e.field() == "live.base_port" && (path == "robots" || path.rfind("robots.", 0) == 0);
      if ((e.field() == path || e.field().rfind(path + ".", 0) == 0 || robots) && what.rfind(prefix, 0) == 0)
        throw study::ScenarioError("--set " + path + ": " + what.substr(prefix.size()), e.field(), {path});
    }
    throw;
  }
  if (!a.time_scale.empty()) {
    char* end = nullptr;
    const double k = std::strtod(a.time_scale.c_str(), &end);
    if (*end || !std::isfinite(k) || k < 0.01 || k > 100)
      throw UsageError("--time-scale: '" + a.time_scale + "' is not a number in [0.01, 100]");
    s.section.time_scale = k;
  }
  refuse_unsupported(s.rc);
  // The live changes go into the scenario itself (and so into the log's scenario text).
  const auto changes = study::live_overrides(s.rc, s.section);
  for (const auto& c : changes) {
    sets.push_back(c.set);
    if (!c.note.empty()) s.notes.push_back(c.note);
  }
  if (!changes.empty()) s.rc = load();
  return s;
}

int live_verdict(int status, const LiveVerdict& v, bool allow_lag) {
  if (status != kOk) return status;
  for (const auto& w : v.warnings) std::fprintf(stderr, "dmpcsim live: warning: %s\n", w.c_str());
  if (v.failure.empty()) return status;
  if (allow_lag) {
    std::fprintf(stderr, "dmpcsim live: warning: %s (--allow-lag: not failed)\n", v.failure.c_str());
    return status;
  }
  std::fprintf(stderr, "dmpcsim live: error: %s\n", v.failure.c_str());
  return kFailed;
}

Runtime live_runtime(const LiveSetup& s, std::function<RuntimeResult(const study::RunOptions&)> run) {
  Runtime r;
  r.progress = "live";
  r.run = std::move(run);
  r.notes = s.notes;
  return r;
}

Runner add_live_command(CLI::App& root) {
  auto a = std::make_shared<LiveArgs>();
  a->out.cmd = "dmpcsim live";
  a->out.origin = "live";
  CLI::App* sub = root.add_subcommand("live", "run one scenario in real time over UDP sockets on 127.0.0.1");
  sub->add_option("SCENARIO", a->scenario, "the scenario file")->required();
  sub->add_option("--seed", a->seed, "overrides the scenario's seed (the emulated loss and latency draws derive from it)")->type_name("N");
  sub->add_option("--time-scale", a->time_scale, "virtual seconds per wall second (default live.time_scale, 1)")->type_name("K");
  sub->add_flag("--allow-lag", a->allow_lag,
               "a run whose loop lagged beyond the limit (below) is warned of and exits 0 instead of failing: "
               "for runs that test the machinery, not the machine");
  sub->add_flag("--spawn", a->spawn, "one process per robot; their logs are merged into one run log (--db) and summary");
  sub->add_option("--robot", a->robot, "runs robot I only, on its own socket; its peers at live.base_port + j")
      ->type_name("I")->check(CLI::NonNegativeNumber);
  sub->add_option("--start-at", a->start_at, "the steady-clock time (ns, CLOCK_MONOTONIC) of virtual time 0, shared by a team's processes")
      ->type_name("NS");
  sub->add_option("--part", a->part, "with --robot: writes PREFIX.records and PREFIX.part for a merge (--spawn uses it)")
      ->type_name("PREFIX");
  add_run_outputs(*sub, a->out);
  sub->footer(kLiveHelp);
  return [a] {
    LiveArgs x = *a;
    x.out.inputs = {x.scenario};
    return live_main(x);
  };
}

}  // namespace dmpc::cli

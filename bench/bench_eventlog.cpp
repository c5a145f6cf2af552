// The event-log writer on its own, fed a recorded record stream (the paper scenario's first
// 20 simulated seconds: every record with its payload), so that its cost is measured apart
// from the simulation it normally runs beside (bench/logging_overhead.sh measures that).
//
// BM_EventLogWriter/mode:0 (inline): record() writes on the calling thread: the writer's
//   whole cost per record, SQLite included. items_per_second = records per second.
// BM_EventLogWriter/mode:1 (background): the same stream through the writer thread; the
//   time until finish() returns, as a run sees it when records come faster than the
//   simulation would produce them.
// BM_RecordOnly: record() with the writer thread attached, for the cost the simulation
//   thread pays per record (encoding and handing over): the stream's first 40 000
//   records, few enough that the writer's queue never fills (the recording side never
//   waits). Timed per pass of record() calls only; finish() is outside the timing.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "dmpc/replay/replay.hpp"
#include "dmpc/run/runner.hpp"
#include "dmpc/scenario/scenario.hpp"
#include "dmpc/eventlog/writer.hpp"

using namespace dmpc;

namespace {

// Every record of a run, with its own copy of the bytes it points to.
class Recorded final : public TraceSink {
 public:
  std::vector<TraceRecord> records;

 private:
  void do_record(const TraceRecord& r) override {
    records.push_back(r);
    if (!r.blob.empty()) {
      blobs_.push_back(std::make_unique<std::string>(r.blob));
      records.back().blob = *blobs_.back();
    }
  }
  std::vector<std::unique_ptr<std::string>> blobs_;
};

struct Stream {
  study::RunConfig rc;
  Recorded rec;
};
const Stream& stream() {
  static const Stream s = [] {
    Stream st{study::load_scenario(std::string(DMPC_SOURCE_DIR) + "/scenarios/paper.textproto", {{"duration_s", "20"}}), {}};
    study::RunOptions o;
    o.extra_sink = &st.rec;
    study::run_scenario(st.rc, o);
    return st;
  }();
  return s;
}

std::string temp_db() {
  return (std::filesystem::temp_directory_path() / ("dmpc-bench-log-" + std::to_string(::getpid()) + ".sqlite")).string();
}

void BM_EventLogWriter(benchmark::State& state) {
  const Stream& s = stream();
  const auto mode = state.range(0) == 0 ? eventlog::EventLogWriter::Mode::inline_ : eventlog::EventLogWriter::Mode::background;
  const std::string path = temp_db();
  for (auto _ : state) {
    eventlog::EventLogWriter w(path, study::run_info(s.rc), 50000, mode);
    for (const TraceRecord& r : s.rec.records) w.record(r);
    w.finish("finished");
  }
  state.counters["records"] = static_cast<double>(s.rec.records.size());
  state.counters["bytes_per_record"] =
      static_cast<double>(std::filesystem::file_size(path)) / static_cast<double>(s.rec.records.size());
  std::filesystem::remove(path);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * s.rec.records.size()));
}
BENCHMARK(BM_EventLogWriter)->ArgName("mode")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

constexpr std::size_t kRecordOnly = 40000;

void BM_RecordOnly(benchmark::State& state) {
  const Stream& s = stream();
  if (s.rec.records.size() < kRecordOnly) state.SkipWithError("stream too short");
  const std::string path = temp_db();
  for (auto _ : state) {
    state.PauseTiming();
    auto w = std::make_unique<eventlog::EventLogWriter>(path, study::run_info(s.rc));
    state.ResumeTiming();
    for (std::size_t i = 0; i < kRecordOnly; ++i) w->record(s.rec.records[i]);
    state.PauseTiming();
    w->finish("finished");
    w.reset();
    state.ResumeTiming();
  }
  std::filesystem::remove(path);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kRecordOnly));
}
BENCHMARK(BM_RecordOnly)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();

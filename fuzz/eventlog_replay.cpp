// Fuzz target: a corrupted event log given to `dmpcsim replay --verify` and `dmpcsim
// export` (verify_log and export_csv). A small valid log is produced once per process (a
// two-robot run of two cycles, rewritten with 1 KiB pages and a rollback journal so that
// it is one dense file); the input is a list of patches written over a copy of it:
//
//   repeated { u32 offset (LE, modulo the file size + 1); u8 length; length bytes }
//
// and a patch of length 0 truncates the file at its offset. Contract: both commands
// either succeed or throw an exception whose message names the log file (dmpcsim prints
// it and exits 2 for a log it cannot read); the unpatched log (empty input) verifies. Anything else is a finding,
// as are the sanitizers' reports. SQLite itself is not instrumented (Debian's library),
// so coverage is of our reader code.
//
// NOTE: verify re-executes the stored scenario. A patch can make that scenario long (say
// duration_s: 9e9), and the time is then the simulator's, not the reader's; such inputs
// skip the verification (a bound on the stored scenario's size, below) and are exported
// only. The scenario target covers the limits themselves.
#include <stdlib.h>
#include <sys/types.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <ostream>
#include <string>

#include <google/protobuf/stubs/logging.h>

#include "dmpc/replay/replay.hpp"
#include "dmpc/run/runner.hpp"
#include "dmpc/run/summary.hpp"
#include "dmpc/eventlog/sqlite.hpp"
#include "fuzz_support.hpp"
#include "tiny_log.hpp"

namespace {

using namespace dmpc;
namespace fs = std::filesystem;

constexpr const char* kTiny = R"(
name: "log-fuzz"
seed: 3
duration_s: 0.2
curve { name: "quartic" params { key: "a" value: 0.0625 } params { key: "b" value: -0.4 } params { key: "c" value: 1 } }
robots { count: 2 line_from { x: 4.0 y: -0.35 } line_step { x: 0 y: 0.7 } radius_m: 0.3 }
controller { eta1: 1 eta2: 5 eta3: 5 zeta: 10 eps: 0.36 theta_d1: 0.5 theta_d2: 0.5 theta_max: 1 rho: 4
             horizon_s: 0.3 prediction_step_s: 0.1 }
admm { n_max: 2 }
timing { dt_s: 0.1 }
network { range_m: 1.0 }
faults { t_s: 0.1 kind: "link_down" a: 0 b: 1 }
)";

using fuzz::slurp;

struct Base {
  fs::path dir;
  std::string log;  // the valid log's bytes
};

const Base& base() {
  static const Base b = [] {
    google::protobuf::SetLogHandler(nullptr);
    // NOTE: on tmpfs when there is one (verify_log's temporary log follows TMPDIR): every
    // execution writes two small databases, and fsync on a disk would dominate.
    if (fs::is_directory("/dev/shm")) ::setenv("TMPDIR", "/dev/shm", 1);
    Base x;
    x.dir = fs::temp_directory_path() / ("dmpc-fuzz-eventlog-" + std::to_string(::getpid()));
    fs::create_directories(x.dir);
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(fs::temp_directory_path() / ("dmpc-fuzz-eventlog-" + std::to_string(::getpid())), ec);
    });
    x.log = fuzz::write_tiny_log(kTiny, "log-fuzz", x.dir / "base.sqlite");
    if (const char* out = std::getenv("DMPC_FUZZ_EVENTLOG_BASE")) {  // for making seeds (fuzz/README.md)
      std::ofstream o(out, std::ios::binary);
      o << x.log;
    }
    return x;
  }();
  return b;
}

// Verification re-runs the stored scenario: only when it is as small as the base run.
bool small_enough(const std::string& path) {
  const study::RunConfig rc = study::stored_scenario(path, {});
  return rc.timing.cycles <= 4 && rc.start.size() <= 3 && rc.controller.n_max <= 4 && rc.timing.plant_substeps <= 16 &&
         rc.controller.prediction.steps <= 10 && rc.solver_options.max_iterations <= 100 && rc.faults.size() <= 4 &&
         rc.solver_backend == study::SolverBackend::newton;
}

void expect_names_file(const std::exception& e, const std::string& path, const char* what) {
  if (std::string(e.what()).find(path) == std::string::npos)
    fuzz::finding("eventlog_replay", std::string(what) + ": an error that does not name the log: " + e.what());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const Base& b = base();
  std::string bytes = b.log;
  fuzz::Reader in(data, size);
  while (!in.empty()) {
    const std::size_t at = in.u32() % (bytes.size() + 1);
    const std::size_t n = in.u8();
    if (n == 0) {
      bytes.resize(at);
      continue;
    }
    const std::string_view patch = in.bytes(n);
    if (bytes.size() < at + patch.size()) bytes.resize(at + patch.size());
    bytes.replace(at, patch.size(), patch);
  }
  const std::string path = (b.dir / "log.sqlite").string();
  std::error_code ec;
  for (const char* s : {"-wal", "-shm", "-journal"}) fs::remove(path + s, ec);
  {
    std::ofstream o(path, std::ios::binary | std::ios::trunc);
    o << bytes;
  }
  std::ostream null(nullptr);
  try {
    if (small_enough(path)) {
      const int rc = study::verify_log(path, null);
      if (size == 0 && rc != 0) fuzz::finding("eventlog_replay", "the unpatched log does not verify");
    }
  } catch (const std::exception& e) {
    if (size == 0) fuzz::finding("eventlog_replay", std::string("the unpatched log: ") + e.what());
    expect_names_file(e, path, "verify");
  }
  try {
    study::export_csv(path, (b.dir / "csv").string(), null);
  } catch (const std::exception& e) {
    if (size == 0) fuzz::finding("eventlog_replay", std::string("the unpatched log: ") + e.what());
    expect_names_file(e, path, "export");
  }
  return 0;
}

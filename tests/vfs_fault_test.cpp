// I/O fault injection for the event log, in the style of SQLite's own tests (its
// test_vfs.c and the "ioerr" loops of tester.tcl): a VFS that wraps the default one and
// fails the Nth xOpen, xWrite, xSync or xTruncate (once, or from then on), registered as
// the process's default VFS so that the log writer's sqlite3_open_v2 uses it unchanged.
// For every N up to the number of such operations in a short run with a log (what
// `dmpcsim run --db` does, through the app library), the run must
//   - stop with an error that names the log file (dmpcsim prints it and exits 1), or, if
//     SQLite absorbed the fault, finish with a complete log;
//   - leave the status 'failed' or 'running', or 'finished' if the fault came after that
//     status was committed (the indexes, the final checkpoint), and then a log that
//     verifies in full;
//   - leave a database that passes PRAGMA integrity_check;
//   - leave a committed prefix that `replay --verify` (verify_log) accepts: the log is a
//     prefix of the re-execution, or, if the fault came before anything was committed, a
//     file with no tables (or none at all).
#include <sqlite3.h>

#include <stdlib.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "dmpc/replay/replay.hpp"
#include "dmpc/run/runner.hpp"
#include "dmpc/run/summary.hpp"
#include "dmpc/scenario/scenario.hpp"
#include "dmpc/eventlog/writer.hpp"

namespace {

namespace fs = std::filesystem;

enum Op { kOpen, kWrite, kSync, kTruncate, kOps };
const char* const kOpNames[kOps] = {"open", "write", "sync", "truncate"};

// The fault VFS: every call goes to the default VFS, but the armed operation's Nth call
// (counted from arm()) fails, and with `persistent` every later call of that kind too.
struct FaultVfs {
  sqlite3_vfs vfs{};
  sqlite3_vfs* real = nullptr;
  std::atomic<long> count[kOps]{};
  std::atomic<int> armed{-1};
  std::atomic<long> fail_at{0};
  std::atomic<bool> persistent{false};
  std::atomic<long> fired{0};

  bool fail(Op op) {
    const long n = ++count[op];
    if (armed.load() != op) return false;
    if (n == fail_at.load() || (persistent.load() && n > fail_at.load())) {
      ++fired;
      return true;
    }
    return false;
  }
  void arm(Op op, long n, bool persist) {
    for (auto& c : count) c = 0;
    fired = 0;
    fail_at = n;
    persistent = persist;
    armed = op;
  }
  void disarm() { armed = -1; }
};
FaultVfs g_vfs;

struct FaultFile {
  sqlite3_file base;
  sqlite3_file* real;  // the wrapped file, allocated right after this struct
};
sqlite3_file* real_of(sqlite3_file* f) { return reinterpret_cast<FaultFile*>(f)->real; }

int f_close(sqlite3_file* f) { return real_of(f)->pMethods->xClose(real_of(f)); }
int f_read(sqlite3_file* f, void* p, int n, sqlite3_int64 off) { return real_of(f)->pMethods->xRead(real_of(f), p, n, off); }
int f_write(sqlite3_file* f, const void* p, int n, sqlite3_int64 off) {
  if (g_vfs.fail(kWrite)) return SQLITE_IOERR_WRITE;
  return real_of(f)->pMethods->xWrite(real_of(f), p, n, off);
}
int f_truncate(sqlite3_file* f, sqlite3_int64 size) {
  if (g_vfs.fail(kTruncate)) return SQLITE_IOERR_TRUNCATE;
  return real_of(f)->pMethods->xTruncate(real_of(f), size);
}
int f_sync(sqlite3_file* f, int flags) {
  if (g_vfs.fail(kSync)) return SQLITE_IOERR_FSYNC;
  return real_of(f)->pMethods->xSync(real_of(f), flags);
}
int f_size(sqlite3_file* f, sqlite3_int64* s) { return real_of(f)->pMethods->xFileSize(real_of(f), s); }
int f_lock(sqlite3_file* f, int l) { return real_of(f)->pMethods->xLock(real_of(f), l); }
int f_unlock(sqlite3_file* f, int l) { return real_of(f)->pMethods->xUnlock(real_of(f), l); }
int f_check(sqlite3_file* f, int* out) { return real_of(f)->pMethods->xCheckReservedLock(real_of(f), out); }
int f_control(sqlite3_file* f, int op, void* arg) { return real_of(f)->pMethods->xFileControl(real_of(f), op, arg); }
int f_sector(sqlite3_file* f) { return real_of(f)->pMethods->xSectorSize(real_of(f)); }
int f_chars(sqlite3_file* f) { return real_of(f)->pMethods->xDeviceCharacteristics(real_of(f)); }
int f_shm_map(sqlite3_file* f, int pg, int sz, int extend, void volatile** pp) {
  return real_of(f)->pMethods->xShmMap(real_of(f), pg, sz, extend, pp);
}
int f_shm_lock(sqlite3_file* f, int off, int n, int flags) { return real_of(f)->pMethods->xShmLock(real_of(f), off, n, flags); }
void f_shm_barrier(sqlite3_file* f) { real_of(f)->pMethods->xShmBarrier(real_of(f)); }
int f_shm_unmap(sqlite3_file* f, int del) { return real_of(f)->pMethods->xShmUnmap(real_of(f), del); }
int f_fetch(sqlite3_file* f, sqlite3_int64 off, int n, void** pp) { return real_of(f)->pMethods->xFetch(real_of(f), off, n, pp); }
int f_unfetch(sqlite3_file* f, sqlite3_int64 off, void* p) { return real_of(f)->pMethods->xUnfetch(real_of(f), off, p); }

const sqlite3_io_methods kMethods = [] {
  sqlite3_io_methods m{};
  m.iVersion = 3;
  m.xClose = f_close;
  m.xRead = f_read;
  m.xWrite = f_write;
  m.xTruncate = f_truncate;
  m.xSync = f_sync;
  m.xFileSize = f_size;
  m.xLock = f_lock;
  m.xUnlock = f_unlock;
  m.xCheckReservedLock = f_check;
  m.xFileControl = f_control;
  m.xSectorSize = f_sector;
  m.xDeviceCharacteristics = f_chars;
  m.xShmMap = f_shm_map;
  m.xShmLock = f_shm_lock;
  m.xShmBarrier = f_shm_barrier;
  m.xShmUnmap = f_shm_unmap;
  m.xFetch = f_fetch;
  m.xUnfetch = f_unfetch;
  return m;
}();

int v_open(sqlite3_vfs*, sqlite3_filename name, sqlite3_file* f, int flags, int* out_flags) {
  auto* ff = reinterpret_cast<FaultFile*>(f);
  ff->base.pMethods = nullptr;
  if (g_vfs.fail(kOpen)) return SQLITE_CANTOPEN;
  ff->real = reinterpret_cast<sqlite3_file*>(ff + 1);
  const int rc = g_vfs.real->xOpen(g_vfs.real, name, ff->real, flags, out_flags);
  // The wrapped file has methods (and must be closed) even if the open failed.
  if (ff->real->pMethods) ff->base.pMethods = &kMethods;
  return rc;
}
int v_delete(sqlite3_vfs*, const char* name, int sync) { return g_vfs.real->xDelete(g_vfs.real, name, sync); }
int v_access(sqlite3_vfs*, const char* name, int flags, int* out) { return g_vfs.real->xAccess(g_vfs.real, name, flags, out); }
int v_full(sqlite3_vfs*, const char* name, int n, char* out) { return g_vfs.real->xFullPathname(g_vfs.real, name, n, out); }
void* v_dlopen(sqlite3_vfs*, const char* name) { return g_vfs.real->xDlOpen(g_vfs.real, name); }
void v_dlerror(sqlite3_vfs*, int n, char* out) { g_vfs.real->xDlError(g_vfs.real, n, out); }
void (*v_dlsym(sqlite3_vfs*, void* h, const char* sym))(void) { return g_vfs.real->xDlSym(g_vfs.real, h, sym); }
void v_dlclose(sqlite3_vfs*, void* h) { g_vfs.real->xDlClose(g_vfs.real, h); }
int v_random(sqlite3_vfs*, int n, char* out) { return g_vfs.real->xRandomness(g_vfs.real, n, out); }
int v_sleep(sqlite3_vfs*, int us) { return g_vfs.real->xSleep(g_vfs.real, us); }
int v_time(sqlite3_vfs*, double* out) { return g_vfs.real->xCurrentTime(g_vfs.real, out); }
int v_error(sqlite3_vfs*, int n, char* out) { return g_vfs.real->xGetLastError ? g_vfs.real->xGetLastError(g_vfs.real, n, out) : 0; }
int v_time64(sqlite3_vfs*, sqlite3_int64* out) { return g_vfs.real->xCurrentTimeInt64(g_vfs.real, out); }

// Registers the fault VFS as the default, once per process (passing everything through
// until armed).
void install_fault_vfs() {
  static const bool done = [] {
    g_vfs.real = sqlite3_vfs_find(nullptr);
    sqlite3_vfs& v = g_vfs.vfs;
    v.iVersion = 2;
    v.szOsFile = static_cast<int>(sizeof(FaultFile)) + g_vfs.real->szOsFile;
    v.mxPathname = g_vfs.real->mxPathname;
    v.zName = "dmpc-fault";
    v.xOpen = v_open;
    v.xDelete = v_delete;
    v.xAccess = v_access;
    v.xFullPathname = v_full;
    v.xDlOpen = v_dlopen;
    v.xDlError = v_dlerror;
    v.xDlSym = v_dlsym;
    v.xDlClose = v_dlclose;
    v.xRandomness = v_random;
    v.xSleep = v_sleep;
    v.xCurrentTime = v_time;
    v.xGetLastError = v_error;
    v.xCurrentTimeInt64 = v_time64;
    return sqlite3_vfs_register(&v, 1) == SQLITE_OK;
  }();
  ASSERT_TRUE(done) << "cannot register the fault VFS";
}

// A short paper run: two robots, one second (ten MPC cycles), flushed as dmpcsim
// flushes: about every simulated second, so here once at the end.
dmpc::study::RunConfig short_run() {
  return dmpc::study::load_scenario(std::string(DMPC_SOURCE_DIR) + "/scenarios/paper.textproto",
                                  {{"duration_s", "1"}, {"robots.count", "2"}});
}

// What `dmpcsim run --db PATH` does with its log (app/src/main.cpp, execute()): a writer
// error comes out of flush() or finish() as an exception, after which the run is
// recorded as failed if that is still possible. One difference: a commit every
// kBatchRows rows instead of 50000, so that this short run commits several times and a
// fault can fall between commits (a committed prefix, then the failure).
constexpr std::size_t kBatchRows = 250;
void run_with_log(const dmpc::study::RunConfig& rc, const std::string& path) {
  auto log = std::make_unique<dmpc::eventlog::EventLogWriter>(path, dmpc::study::run_info(rc), kBatchRows);
  dmpc::study::RunOptions opt;
  opt.extra_sink = log.get();
  opt.progress = [&log](double, double) { log->flush(); };
  dmpc::study::RunResult res;
  try {
    res = dmpc::study::run_scenario(rc, opt);
    log->write_field(dmpc::study::field_grid(rc, res, 9));
    log->finish("finished", "", res.fingerprint, res.events, dmpc::study::summary_json(res));
  } catch (const std::exception& e) {
    try {
      log->finish("failed", e.what());
    } catch (...) {
    }
    throw;
  }
}

struct Sqlite {
  sqlite3* db = nullptr;
  explicit Sqlite(const std::string& path) { sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr); }
  ~Sqlite() { sqlite3_close(db); }
  std::string text(const char* sql) const {
    sqlite3_stmt* st = nullptr;
    std::string out;
    if (sqlite3_prepare_v2(db, sql, -1, &st, nullptr) != SQLITE_OK) return std::string("error: ") + sqlite3_errmsg(db);
    if (sqlite3_step(st) == SQLITE_ROW && sqlite3_column_text(st, 0))
      out = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
    return out;
  }
};

struct LoopStats {
  long faults = 0, errors = 0, absorbed = 0, empty = 0, after_finished = 0;
};

// One run with the Nth operation `op` failing; checks the outcome as the file comment says.
void run_with_fault(const dmpc::study::RunConfig& rc, const std::string& path, Op op, long n, bool persistent, LoopStats& s) {
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm", "-journal", ".replaced"}) fs::remove(path + suffix, ec);
  const std::string what = std::string(kOpNames[op]) + " #" + std::to_string(n) + (persistent ? " and after" : "");
  std::string error;
  bool threw = false;
  g_vfs.arm(op, n, persistent);
  try {
    run_with_log(rc, path);
  } catch (const std::exception& e) {
    threw = true;
    error = e.what();
  }
  g_vfs.disarm();
  if (g_vfs.fired == 0) return;  // past the run's last operation of this kind
  ++s.faults;
  SCOPED_TRACE("failing " + what + (threw ? ", error: " + error : ", no error"));
  if (threw) {
    ++s.errors;
    EXPECT_NE(error.find(path), std::string::npos) << "the error does not name the log file";
  }
  if (!fs::exists(path)) {
    EXPECT_TRUE(threw) << "no log and no error";
    ++s.empty;
    return;
  }
  std::string tables, status;
  {
    Sqlite db(path);
    ASSERT_NE(db.db, nullptr);
    EXPECT_EQ(db.text("PRAGMA integrity_check"), "ok");
    tables = db.text("SELECT count(*) FROM sqlite_master WHERE type = 'table'");
    if (tables != "0") status = db.text("SELECT status FROM run WHERE id = 1");
  }
  if (tables == "0") {  // nothing was committed
    EXPECT_TRUE(threw) << "an empty log and no error";
    ++s.empty;
    return;
  }
  if (!threw) {
    ++s.absorbed;
    EXPECT_EQ(status, "finished") << "no error, but the log is not of a finished run";
  } else if (status == "finished") {
    // The fault came after the status was committed (building the indexes, or the final
    // checkpoint): the log is complete, so it must verify in full, not as a prefix.
    ++s.after_finished;
  } else {
    EXPECT_TRUE(status == "failed" || status == "running") << "status '" << status << "' after an error";
  }
  std::ostringstream out;
  int verified = -1;
  try {
    verified = dmpc::study::verify_log(path, out);
  } catch (const std::exception& e) {
    out << e.what();
  }
  EXPECT_EQ(verified, 0) << "replay --verify: " << out.str();
}

// Every N from 1 until the fault no longer fires, once (transient) and from N on
// (persistent); returns the counts. The clean run's count of `op` bounds the loop.
LoopStats fault_loop(Op op) {
  install_fault_vfs();
  const dmpc::study::RunConfig rc = short_run();
  // NOTE: on tmpfs when there is one: the loop's hundreds of runs and verifications would
  // otherwise spend most of their time in fsync. verify_log's own temporary log follows
  // TMPDIR.
  if (fs::is_directory("/dev/shm")) ::setenv("TMPDIR", "/dev/shm", 1);
  const std::string path = (fs::temp_directory_path() / ("dmpc-vfs-fault-" + std::to_string(::getpid()) + ".sqlite")).string();
  g_vfs.arm(op, 0, false);  // count only
  run_with_log(rc, path);
  g_vfs.disarm();
  const long total = g_vfs.count[op];
  LoopStats s;
  for (bool persistent : {false, true})
    for (long n = 1; n <= total; ++n) run_with_fault(rc, path, op, n, persistent, s);
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm", "-journal", ".replaced"}) fs::remove(path + suffix, ec);
  std::printf("%s: %ld operations in the clean run; %ld faults injected: %ld errors (%ld before anything was committed, "
              "%ld after the log was complete), %ld absorbed by SQLite with a complete log\n",
              kOpNames[op], total, s.faults, s.errors, s.empty, s.after_finished, s.absorbed);
  return s;
}

}  // namespace

TEST(EventLogIoFaults, EveryFailedOpenStopsTheRunWithAnErrorOrLeavesACompleteLog) {
  const LoopStats s = fault_loop(kOpen);
  EXPECT_GT(s.faults, 0) << "no open in the run: the loop tested nothing";
  EXPECT_GT(s.errors, 0);
}

TEST(EventLogIoFaults, EveryFailedWriteStopsTheRunWithAnErrorAndAVerifiablePrefix) {
  const LoopStats s = fault_loop(kWrite);
  EXPECT_GT(s.faults, 0) << "no write in the run: the loop tested nothing";
  EXPECT_GT(s.errors, 0);
}

TEST(EventLogIoFaults, EveryFailedSyncStopsTheRunWithAnErrorAndAVerifiablePrefix) {
  const LoopStats s = fault_loop(kSync);
  EXPECT_GT(s.faults, 0) << "no sync in the run: the loop tested nothing";
  EXPECT_GT(s.errors, 0);
}

TEST(EventLogIoFaults, EveryFailedTruncateStopsTheRunWithAnErrorAndAVerifiablePrefix) {
  const LoopStats s = fault_loop(kTruncate);
  EXPECT_GT(s.faults, 0) << "no truncate in the run: the loop tested nothing";
  EXPECT_GT(s.errors, 0);
}

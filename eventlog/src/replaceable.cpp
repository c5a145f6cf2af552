// check_replaceable: what --db may replace (docs/EVENTLOG.md, "What --db replaces").
#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <fstream>

#include "dmpc/eventlog/sqlite.hpp"
#include "dmpc/eventlog/writer.hpp"

namespace dmpc::eventlog {

namespace {

// Empty if the regular file at `path` is a dmpcsim log; otherwise why it is not.
std::string not_a_log(const std::string& path) {
  char h[100] = {};
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::string("cannot be read (") + std::strerror(errno) + ")";
  in.read(h, sizeof h);
  if (in.gcount() == 0) return {};  // empty: holds nothing (a log whose writer never got to its schema)
  if (in.gcount() < static_cast<std::streamsize>(sizeof h) || std::memcmp(h, "SQLite format 3", 16) != 0)
    return "is not a dmpcsim log (not an SQLite database)";
  const auto* u = reinterpret_cast<const unsigned char*>(h);
  const std::uint32_t app = std::uint32_t{u[68]} << 24 | std::uint32_t{u[69]} << 16 | std::uint32_t{u[70]} << 8 | u[71];
  if (app == kApplicationId) return {};
  if (app != 0) return "is an SQLite database of another application (application_id " + std::to_string(app) + "), not a dmpcsim log";
  // A log written before the application_id was set: known by its run table's schema marker.
  std::int64_t version = -1;
  try {
    Database db(path, Database::Mode::read_only);
    Statement q(db, "SELECT schema_version AS schema_version, typeof(schema_version) = 'integer' AS is_integer FROM run");
    if (q.step() && q.get_int("is_integer") == 1) version = q.get_int("schema_version");
  } catch (const SqliteError&) {
    // no run table, or not readable at all: not a log (said below)
  }
  if (version >= 1 && version <= kSchemaVersion) return {};
  return "is an SQLite database but not a dmpcsim log (no application_id " + std::to_string(kApplicationId) +
         ", no run table with a schema_version)";
}

}  // namespace

void check_replaceable(const std::string& path, bool force) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return;  // nothing there: a new log
    throw NotReplaceable(path + ": cannot check what is there (" + std::strerror(errno) + "); not replaced");
  }
  if (S_ISLNK(st.st_mode))
    throw NotReplaceable(path + ": is a symbolic link; not replaced, even with --force (give the path of the file itself)");
  if (S_ISDIR(st.st_mode)) throw NotReplaceable(path + ": is a directory; not replaced, even with --force");
  if (!S_ISREG(st.st_mode))
    throw NotReplaceable(path + ": is not a regular file (a device, FIFO or socket); not replaced, even with --force");
  if (force) return;
  const std::string why = not_a_log(path);
  if (!why.empty()) throw NotReplaceable(path + ": " + why + "; not replaced (--force replaces a regular file)");
}

}  // namespace dmpc::eventlog

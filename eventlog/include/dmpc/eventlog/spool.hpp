#pragma once
// The record spool: a run's trace records in a plain binary file, written by a process of
// a live team (one process per robot, docs/LIVE.md) and merged by the parent into one
// record stream, which goes into one event log (EventLogWriter) as if one process had
// emitted it. Lossless (every slot, the wall time and the blob); the format is private to
// one build: a header "DMPCSPL1", then per record its fields (no size prefix), native
// byte order.
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "dmpc/core/trace.hpp"

namespace dmpc::eventlog {

class SpoolWriter final : public TraceSink {
 public:
  // Creates (truncates) `path`; throws std::runtime_error naming it.
  explicit SpoolWriter(const std::string& path);
  // Writes what is buffered; throws std::runtime_error naming the file if it failed.
  void close();

 private:
  void do_record(const TraceRecord& r) override;
  std::string path_;
  std::ofstream out_;
  std::string buf_;
};

// Merges the spools into one stream to `out`, in the order (time, spool index, record
// index), except that a msg.rx record never precedes the msg.tx of its message: it waits
// for it. The spools' message ids must be unique over all spools (live: robot << 40 | n);
// the merged stream numbers the messages 1, 2, ... in send order, as one process does,
// in msg.tx and msg.rx alike (the log's broadcasts table wants increasing ids). An id
// without a msg.tx (a hostile datagram's) is kept. Returns the records written. Throws
// std::runtime_error naming the file and byte offset of a truncated or foreign spool.
std::uint64_t merge_spools(const std::vector<std::string>& paths, TraceSink& out);

}  // namespace dmpc::eventlog

#pragma once
// One process of a live team (one process per robot, `dmpcsim live --robot i`): what it
// measured, written to a part file for the parent (`--spawn`), and the team's result put
// back together from every part. The records go separately, as a record spool
// (dmpc/eventlog/spool.hpp), and are merged into the one run log.
//
// A part is text, one "key value..." line per quantity (doubles with 17 digits: exact);
// it is private to one build, as the spool.
#include <string>
#include <vector>

#include "dmpc/live/runtime.hpp"

namespace dmpc::live {

// Writes `r` (the run of one process) to `path` atomically; throws naming the file.
void write_part(const std::string& path, const LiveResult& r);

// The team's result from its parts (robot order): states, robot statistics and message
// counts joined, the live figures summed (latency quantiles over every sample, the largest
// lag), the metrics computed over the whole team. The fingerprint and the trace record
// count are the merged stream's: the caller sets them. Throws naming a malformed part.
LiveResult merge_parts(const std::vector<std::string>& paths, const study::RunConfig& rc);

}  // namespace dmpc::live

#pragma once
// A live run's figures in the run summary (proto/summary.proto, message Live): the
// summary of `run` plus the `live` object (docs/SUMMARY.md).
#include <string>

#include "dmpc/run/summary.hpp"
#include "dmpc/live/runtime.hpp"

namespace dmpc::live {

// The figures as the summary's Live message.
void to_summary(const LiveFigures& f, summary::Live& out);
// The run's summary with its `live` object.
summary::Summary live_summary(const LiveResult& r);

}  // namespace dmpc::live

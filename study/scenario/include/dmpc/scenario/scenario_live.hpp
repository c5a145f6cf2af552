#pragma once
// The `live` section of a scenario (proto/scenario.proto, message Live): how `dmpcsim
// live` puts the robots on UDP sockets. Validated here, in one pass, like the rest of the
// scenario; `run` ignores the section. Std-only types, so that the live runtime
// (dmpc::live, which sees Asio) and the command share them.
#include <cstdint>
#include <string>

#include "dmpc/scenario/scenario.hpp"

namespace dmpc::study {

struct LiveSection {
  std::string address = "127.0.0.1";  // IPv4, dotted quad
  std::uint16_t base_port = 0;        // 0: ephemeral ports
  double time_scale = 1;
  double beacon_window_s = 0.01, update_window_s = 0.005, z_window_s = 0.005;
  std::uint32_t max_datagram_bytes = 8192;
  std::uint32_t max_cycles_ahead = 2;
};

// The live section of `rc`'s effective scenario (rc.scenario_text), validated; throws
// ScenarioError "SOURCE: live.FIELD: message". An address outside 127.0.0.0/8 needs
// allow_non_loopback; base_port + robots - 1 must be a port (with `team`).
// `team` false: the values alone, without what depends on the team (base_port + the
// robots' count within the ports), which only a live run needs (load_scenario's check).
LiveSection live_section(const RunConfig& rc, bool team = true);

// What a live run changes in `rc`, as scenario overrides (so that the log's scenario text,
// which `replay --network-from-log` re-runs, is the scenario as the live run ran it):
// compute time measured with factor = time scale, and the zero waiting windows replaced
// by the section's. Each with the note to print ("" for one that goes with the previous).
struct LiveOverride {
  Override set;
  std::string note;
};
std::vector<LiveOverride> live_overrides(const RunConfig& rc, const LiveSection& s);

// `rc` as a live run drives it: `rc` reloaded from its scenario text with
// live_overrides (the one statement of the live rules), so rc.scenario_text says what
// live runs. Returns the notes to print (what was replaced).
std::vector<std::string> adapt_for_live(RunConfig& rc, const LiveSection& s, const LoadOptions& options = {});

}  // namespace dmpc::study

// Fuzz target: a traffic workload file, as `dmpcsim traffic FILE` reads it (format:
// netsim/include/dmpc/netsim/traffic.hpp and bench/peers/ns3_wifi.cc's header).
// Contract: every input is either refused by parse_workload with std::invalid_argument
// (exit status 2, "FILE:LINE: what"), or accepted and then run through the shared radio
// channel (PHY, DCF, interference) to the end without any other exception. The run is
// capped so that an input stays well inside libFuzzer's time limit: at most 16 nodes,
// duration and period as given but at most 0.2 s of sends and at least 1 ms between a
// node's sends (a workload beyond the cap is still parsed, only not run).
#include <cstdint>
#include <stdexcept>
#include <string>

#include "dmpc/netsim/traffic.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  dmpc::netsim::Workload w;
  try {
    w = dmpc::netsim::parse_workload(text, "fuzz.txt");
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    if (what.rfind("fuzz.txt", 0) != 0) dmpc::fuzz::finding("traffic_workload", "error does not name the file: " + what);
    return 0;
  } catch (const std::exception& e) {
    dmpc::fuzz::finding("traffic_workload", std::string("not an invalid_argument: ") + e.what());
  }
  if (w.nodes.size() > 16 || w.duration > dmpc::Time::from_ns(200'000'000)) return 0;
  for (const auto& n : w.nodes)
    if (n.period.ns() != 0 && n.period.ns() < 1'000'000) return 0;
  try {
    dmpc::netsim::TrafficOptions o;
    o.drain = dmpc::Duration::from_seconds(0.05);
    const dmpc::netsim::TrafficResult r = dmpc::netsim::run_traffic(w, o);
    if (r.delivered > r.expected) dmpc::fuzz::finding("traffic_workload", "more deliveries than expected receptions");
  } catch (const std::exception& e) {
    dmpc::fuzz::finding("traffic_workload", std::string("an accepted workload failed to run: ") + e.what());
  }
  return 0;
}

// Fuzz target: sweep files (dmpc.sweep.Sweep in text format, proto/sweep.proto) over the
// paper scenario as base, as `dmpcsim sweep` plans them (every run's scenario validated up
// front). Contract: the plan is made or the sweep is refused with a ScenarioError; any
// other exception is a finding.
#include <cstdint>
#include <string>

#include <google/protobuf/stubs/logging.h>

#include "dmpc/sweep/sweep.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string base = [] {
    google::protobuf::SetLogHandler(nullptr);
    return dmpc::fuzz::read_source_file("scenarios/paper.textproto");
  }();
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    (void)dmpc::study::load_sweep_text(text, "fuzz.sweep.textproto", base, "paper.textproto");
  } catch (const dmpc::study::ScenarioError&) {
  } catch (const std::exception& e) {
    dmpc::fuzz::finding("sweep_file", std::string("not a ScenarioError: ") + e.what());
  }
  return 0;
}

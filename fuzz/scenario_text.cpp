// Fuzz target: scenario text (dmpc.scenario.Scenario in text format), as `dmpcsim run`
// reads it. Contract (docs/SCENARIO.md, issue 16): every input is either accepted or
// refused with a ScenarioError (exit status 2, file:line:col: field: message). Any other
// exception is a finding: it would reach the user as a late "error:" with exit status 1.
#include <cstdint>
#include <string>

#include <google/protobuf/stubs/logging.h>

#include "dmpc/scenario/scenario.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool quiet = [] {
    google::protobuf::SetLogHandler(nullptr);  // as dmpcsim's main: our errors say it all
    return true;
  }();
  (void)quiet;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    (void)dmpc::study::load_scenario_text(text, "fuzz.textproto");
  } catch (const dmpc::study::ScenarioError&) {
  } catch (const std::exception& e) {
    dmpc::fuzz::finding("scenario_text", std::string("not a ScenarioError: ") + e.what());
  }
  return 0;
}

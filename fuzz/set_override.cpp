// Fuzz target: `--set PATH=VALUE` overrides on the paper scenario, as `dmpcsim run
// scenarios/paper.textproto --set ... --set ...` applies them. The input is one override
// per line. Contract: parse_override and load_scenario_text accept the overrides or
// refuse them with a ScenarioError; any other exception is a finding.
#include <cstdint>
#include <string>
#include <vector>

#include <google/protobuf/stubs/logging.h>

#include "dmpc/scenario/scenario.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string base = [] {
    google::protobuf::SetLogHandler(nullptr);
    return dmpc::fuzz::read_source_file("scenarios/paper.textproto");
  }();
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    std::vector<dmpc::study::Override> overrides;
    std::size_t at = 0;
    while (at <= text.size() && overrides.size() < 64) {
      const std::size_t nl = std::min(text.find('\n', at), text.size());
      overrides.push_back(dmpc::study::parse_override(text.substr(at, nl - at)));
      at = nl + 1;
    }
    (void)dmpc::study::load_scenario_text(base, "scenarios/paper.textproto", overrides);
  } catch (const dmpc::study::ScenarioError&) {
  } catch (const std::exception& e) {
    dmpc::fuzz::finding("set_override", std::string("not a ScenarioError: ") + e.what());
  }
  return 0;
}

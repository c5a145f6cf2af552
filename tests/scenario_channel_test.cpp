// network.channel in the scenario loader (study/scenario/src/scenario_channel.cpp): every
// impossible radio parameter is refused naming its field (exit 2 in the command), and the
// combinations that make a study meaningless are warned about (docs/CHANNEL.md, "Bad input").
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "dmpc/scenario/scenario.hpp"

using namespace dmpc;

namespace {

const std::string kWifi = std::string(DMPC_SOURCE_DIR) + "/scenarios/paper_wifi.textproto";

// The refusal's text, or "" if the scenario loaded.
std::string refusal(const std::vector<study::Override>& sets) {
  try {
    (void)study::load_scenario(kWifi, sets);
  } catch (const study::ScenarioError& e) {
    return e.what();
  }
  return "";
}

bool warned(const study::RunConfig& rc, const std::string& what) {
  for (const auto& w : rc.warnings)
    if (w.find(what) != std::string::npos) return true;
  return false;
}

TEST(ScenarioChannel, EachImpossibleRadioParameterIsRefusedNamingItsField) {
  struct Case {
    study::Override set;
    const char* expected;
  };
  for (const Case& c : {Case{{"network.channel.tx_power_dbm", "50"}, "network.channel.tx_power_dbm: must be <= 40"},
                        Case{{"network.channel.tx_power_dbm", "nan"}, "network.channel.tx_power_dbm"},
                        Case{{"network.channel.path_loss.exponent", "0.5"}, "network.channel.path_loss.exponent: must be >= 1"},
                        Case{{"network.channel.rate_mbps", "7"}, "7 Mb/s is not a rate of 802.11p (3, 4.5, 6, 9, 12, 18, 24, 27)"},
                        Case{{"network.channel.dcf.cw", "20"}, "network.channel.dcf.cw: 20 is not of the form 2^k - 1"},
                        Case{{"network.channel.mac", "csma"}, "network.channel.mac: 'csma' is not one of ideal, dcf, tdma"},
                        Case{{"network.latency.base_s", "0.01"}, "network.latency: is set but ignored with network.channel.mac dcf"},
                        Case{{"network.channel.tdma.slot_bytes", "300"}, "network.channel.tdma.slot_bytes: is set but ignored"}}) {
    const std::string why = refusal({c.set});
    EXPECT_NE(why.find(c.expected), std::string::npos) << c.set.path << "=" << c.set.value << ": " << why;
  }
  // A channel field with the ideal channel would be ignored: refused too.
  const std::string why = refusal({{"network.channel.mac", "ideal"}});
  EXPECT_NE(why.find("with network.channel.mac ideal"), std::string::npos) << why;
  EXPECT_EQ(refusal({}), "");  // paper_wifi itself loads
}

TEST(ScenarioChannel, CombinationsThatMakeAStudyMeaninglessAreWarned) {
  // paper_wifi's windows fit one phase's airtime: no warning.
  const study::RunConfig ok = study::load_scenario(kWifi);
  EXPECT_TRUE(ok.warnings.empty()) << ok.warnings.front();
  // Windows of 1 ms cannot hold 8 robots' frames of one phase (~0.5 ms each with backoff).
  EXPECT_TRUE(warned(study::load_scenario(kWifi, {{"timing.update_window_s", "0.001"}}),
                     "timing.update_window_s 1 ms is shorter than the airtime"));
  // -40 dBm reaches nowhere near range_m = 1 m.
  EXPECT_TRUE(warned(study::load_scenario(kWifi, {{"network.channel.tx_power_dbm", "-40"}}), "less than range_m 1 m"));
  // TDMA with 4000-byte slots: 8 slots of 5.43 ms make a 43 ms frame, longer than dt = 20 ms.
  EXPECT_TRUE(warned(study::load_scenario(kWifi, {{"network.channel.mac", "tdma"}, {"network.channel.tdma.slot_bytes", "4000"},
                                                  {"timing.dt_s", "0.02"}, {"timing.beacon_window_s", "0.001"},
                                                  {"timing.update_window_s", "0.001"}, {"timing.z_window_s", "0.001"}}),
                     "is longer than dt"));
}

}  // namespace

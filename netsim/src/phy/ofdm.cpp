#include "dmpc/netsim/phy/ofdm.hpp"

namespace dmpc::netsim::phy {

using namespace dmpc::literals;

std::string_view to_string(Modulation m) {
  switch (m) {
    case Modulation::bpsk: return "bpsk";
    case Modulation::qpsk: return "qpsk";
    case Modulation::qam16: return "qam16";
    case Modulation::qam64: return "qam64";
  }
  return "?";
}

unsigned constellation_size(Modulation m) {
  switch (m) {
    case Modulation::bpsk: return 2;
    case Modulation::qpsk: return 4;
    case Modulation::qam16: return 16;
    case Modulation::qam64: return 64;
  }
  return 0;
}

std::optional<OfdmMode> OfdmStandard::mode_for_rate(std::uint64_t data_rate_bps) const {
  for (const auto& m : modes)
    if (m.data_rate_bps == data_rate_bps) return m;
  return std::nullopt;
}

// Table 17-4: the same N_DBPS, modulation and coding at every channel width; halving the
// clock (10 MHz) doubles the symbol and halves the rate.
const OfdmStandard& standard_80211a() {
  static const OfdmStandard s{
      "802.11a",
      {20e6, 16_us, 4_us, 4_us, 9_us, 16_us},
      {{{"OfdmRate6Mbps", 6'000'000, Modulation::bpsk, 1, 2, 24},
        {"OfdmRate9Mbps", 9'000'000, Modulation::bpsk, 3, 4, 36},
        {"OfdmRate12Mbps", 12'000'000, Modulation::qpsk, 1, 2, 48},
        {"OfdmRate18Mbps", 18'000'000, Modulation::qpsk, 3, 4, 72},
        {"OfdmRate24Mbps", 24'000'000, Modulation::qam16, 1, 2, 96},
        {"OfdmRate36Mbps", 36'000'000, Modulation::qam16, 3, 4, 144},
        {"OfdmRate48Mbps", 48'000'000, Modulation::qam64, 2, 3, 192},
        {"OfdmRate54Mbps", 54'000'000, Modulation::qam64, 3, 4, 216}}}};
  return s;
}

const OfdmStandard& standard_80211p() {
  static const OfdmStandard s{
      "802.11p",
      {10e6, 32_us, 8_us, 8_us, 13_us, 32_us},
      {{{"OfdmRate3MbpsBW10MHz", 3'000'000, Modulation::bpsk, 1, 2, 24},
        {"OfdmRate4_5MbpsBW10MHz", 4'500'000, Modulation::bpsk, 3, 4, 36},
        {"OfdmRate6MbpsBW10MHz", 6'000'000, Modulation::qpsk, 1, 2, 48},
        {"OfdmRate9MbpsBW10MHz", 9'000'000, Modulation::qpsk, 3, 4, 72},
        {"OfdmRate12MbpsBW10MHz", 12'000'000, Modulation::qam16, 1, 2, 96},
        {"OfdmRate18MbpsBW10MHz", 18'000'000, Modulation::qam16, 3, 4, 144},
        {"OfdmRate24MbpsBW10MHz", 24'000'000, Modulation::qam64, 2, 3, 192},
        {"OfdmRate27MbpsBW10MHz", 27'000'000, Modulation::qam64, 3, 4, 216}}}};
  return s;
}

Duration airtime(const OfdmMode& mode, const OfdmTiming& timing, std::uint64_t bytes_on_air) {
  const std::uint64_t bits = 16 + 6 + 8 * bytes_on_air;
  const std::uint64_t symbols = (bits + mode.n_dbps - 1) / mode.n_dbps;
  return timing.preamble + timing.signal + timing.symbol * static_cast<std::int64_t>(symbols);
}

Duration difs(const OfdmTiming& t) { return aifs(t, 2); }
Duration aifs(const OfdmTiming& t, std::uint32_t aifsn) { return t.sifs + t.slot * static_cast<std::int64_t>(aifsn); }

Duration eifs(const OfdmStandard& s, std::uint32_t aifsn) {
  return s.timing.sifs + aifs(s.timing, aifsn) + airtime(s.header_mode(), s.timing, kAckBytes);
}

}  // namespace dmpc::netsim::phy

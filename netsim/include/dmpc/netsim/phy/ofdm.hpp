#pragma once
// The 802.11 OFDM PHY's modes and timing: IEEE 802.11-2016 clause 17 (Table 17-4 "Modulation-
// dependent parameters", Table 17-21 "OFDM PHY characteristics"), for 20 MHz (802.11a)
// and 10 MHz (802.11p, clause 17 with half-clocked timing), as ns-3's OfdmPhy and
// WifiPhy::Configure80211a / Configure80211p set them.
//
// Airtime of a PPDU carrying `bytes` of PSDU (17.3.2.3, 17.4.3 TXTIME):
//   T = preamble + SIGNAL + ceil((16 + 6 + 8 bytes) / N_DBPS) * symbol
// (16 SERVICE bits, 6 tail bits). The IFS of 10.3.2.3 / 10.3.7:
//   DIFS = SIFS + 2 slot, AIFS[n] = SIFS + n slot,
//   EIFS = SIFS + DIFS + AckTxTime,
// with AckTxTime the airtime of a 14-byte ACK at the lowest mandatory rate (6 Mb/s for
// 802.11a: 44 us; 3 Mb/s for 802.11p: 88 us). ns-3 does the same: WifiPhy hard-codes
// m_ackTxTime = 44 us for 11a (Table 10-5, "EstimatedAckTxTime") and ChannelAccessManager
// waits SIFS + AckTxTime ("EifsNoDifs") + AIFS, i.e. EIFS = SIFS + AckTxTime + AIFS[AIFSN]
// (= DIFS for DCF, AIFSN = 2): 802.11a 94 us, 802.11p 178 us.
//
// Invariant: a mode's data_rate_bps == n_dbps / symbol duration exactly (checked by the
// tests for every preset mode).
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

#include "dmpc/core/time.hpp"

namespace dmpc::netsim::phy {

enum class Modulation : std::uint8_t { bpsk, qpsk, qam16, qam64 };
std::string_view to_string(Modulation m);
// 2, 4, 16, 64.
unsigned constellation_size(Modulation m);

struct OfdmMode {
  std::string_view name;        // e.g. "OfdmRate6Mbps" (ns-3's name) or "OfdmRate3MbpsBW10MHz"
  std::uint64_t data_rate_bps;  // 6'000'000 ... 54'000'000
  Modulation modulation;
  std::uint8_t code_rate_num, code_rate_den;  // 1/2, 2/3, 3/4
  std::uint32_t n_dbps;         // data bits per OFDM symbol
  friend bool operator==(const OfdmMode&, const OfdmMode&) = default;
};

struct OfdmTiming {
  double channel_width_hz;
  Duration preamble;  // PLCP preamble (short + long training)
  Duration signal;    // SIGNAL field, one symbol, BPSK 1/2
  Duration symbol;
  Duration slot;
  Duration sifs;
};

// One OFDM PHY: its timing and its eight rates, lowest first. modes[0] is the mode of the
// SIGNAL field (BPSK 1/2) and the lowest mandatory rate.
struct OfdmStandard {
  std::string_view name;
  OfdmTiming timing;
  std::array<OfdmMode, 8> modes;
  const OfdmMode& header_mode() const { return modes[0]; }
  // The mode of exactly this rate, or nullopt if the standard has no such rate.
  std::optional<OfdmMode> mode_for_rate(std::uint64_t data_rate_bps) const;
};

// 20 MHz: 6, 9, 12, 18, 24, 36, 48, 54 Mb/s; preamble 16 us, SIGNAL 4 us, symbol 4 us,
// slot 9 us, SIFS 16 us.
const OfdmStandard& standard_80211a();
// 10 MHz: 3, 4.5, 6, 9, 12, 18, 24, 27 Mb/s; preamble 32 us, SIGNAL 8 us, symbol 8 us,
// slot 13 us, SIFS 32 us.
const OfdmStandard& standard_80211p();

// The PPDU's airtime (formula above). bytes_on_air is the PSDU (MAC header + body + FCS).
Duration airtime(const OfdmMode& mode, const OfdmTiming& timing, std::uint64_t bytes_on_air);
// Preamble + SIGNAL: where the payload (DATA field) starts.
inline Duration phy_header_duration(const OfdmTiming& t) { return t.preamble + t.signal; }
Duration difs(const OfdmTiming& t);
Duration aifs(const OfdmTiming& t, std::uint32_t aifsn);
inline constexpr std::uint64_t kAckBytes = 14;
// SIFS + AIFS[aifsn] + airtime(14-byte ACK, lowest rate); aifsn = 2 gives the DCF's EIFS.
Duration eifs(const OfdmStandard& s, std::uint32_t aifsn = 2);

}  // namespace dmpc::netsim::phy

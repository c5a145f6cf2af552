#pragma once
// The live datagram: a fixed header, then the protobuf Envelope bytes exactly as the
// simulated path carries them. The header carries what the simulated medium knows by
// itself: the sender's position (for the range stage at the receiver), its message id
// and sequence number (the key of the emulated loss and latency draws), the virtual and
// wall-clock send times. Little-endian, no padding, 72 bytes:
//
//   0 magic "DMPL"       4 framing version (u16) 6 reserved (u16, 0)   8 sender (u32)
//  12 message id (u64)  20 sender's seq (u64)   28 t_sent virtual ns (i64)
//  36 wall sent ns (i64, steady clock)          44 x, 52 y (f64 bits)
//  60 label (i64, MessageLabel::packed)         68 payload size (u32)  72 payload
//
// decode() is defensive: any size, any bytes; it never reads past `n`.
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>

#include "dmpc/core/trace.hpp"

namespace dmpc::live {

inline constexpr std::uint16_t kFramingVersion = 1;
inline constexpr std::size_t kHeaderBytes = 72;

struct Header {
  std::uint32_t sender = 0;
  std::uint64_t message_id = 0, seq = 0;
  std::int64_t t_sent_ns = 0, wall_sent_ns = 0;
  double x = 0, y = 0;
  MessageLabel label;
  std::uint32_t payload_bytes = 0;
};

// Why a datagram was refused; every one is a decode_error at the receiver.
enum class DecodeFailure : std::uint8_t {
  none,
  size,             // shorter than a header, larger than the bound, or payload size mismatch
  framing,          // bad magic or framing version
  sender_address,   // the header's sender is not the robot that owns the sending address
  envelope,         // the payload is not a wire Envelope
  schema_version,   // the Envelope's schema version is not ours
  inconsistent,     // Envelope sender/kind/cycle/iteration disagree with the header
  future_cycle,     // a cycle too far ahead of the receiver's
};
inline constexpr std::size_t kDecodeFailureCount = 8;
inline constexpr const char* kDecodeFailureNames[kDecodeFailureCount] = {
    "none", "size", "framing", "sender_address", "envelope", "schema_version", "inconsistent", "future_cycle"};

namespace detail {
template <class T>
void put_le(std::string& out, T v) {
  std::uint64_t u = 0;
  std::memcpy(&u, &v, sizeof(T));
  for (std::size_t i = 0; i < sizeof(T); ++i) out.push_back(static_cast<char>((u >> (8 * i)) & 0xff));
}
template <class T>
T get_le(const unsigned char* p) {
  std::uint64_t u = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) u |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  T v;
  std::memcpy(&v, &u, sizeof(T));
  return v;
}
}  // namespace detail

inline std::string encode(const Header& h, std::string_view payload, std::uint16_t version = kFramingVersion) {
  std::string out;
  out.reserve(kHeaderBytes + payload.size());
  out.append("DMPL", 4);
  detail::put_le<std::uint16_t>(out, version);
  detail::put_le<std::uint16_t>(out, 0);
  detail::put_le(out, h.sender);
  detail::put_le(out, h.message_id);
  detail::put_le(out, h.seq);
  detail::put_le(out, h.t_sent_ns);
  detail::put_le(out, h.wall_sent_ns);
  detail::put_le(out, h.x);
  detail::put_le(out, h.y);
  detail::put_le(out, h.label.packed());
  detail::put_le(out, static_cast<std::uint32_t>(payload.size()));
  out.append(payload);
  return out;
}

// The header of `n` bytes at `p`, or the reason it is refused (size or framing).
inline std::optional<Header> decode(const unsigned char* p, std::size_t n, DecodeFailure& why) {
  why = DecodeFailure::size;
  if (n < kHeaderBytes) return std::nullopt;
  why = DecodeFailure::framing;
  if (std::memcmp(p, "DMPL", 4) != 0 || detail::get_le<std::uint16_t>(p + 4) != kFramingVersion) return std::nullopt;
  Header h;
  h.sender = detail::get_le<std::uint32_t>(p + 8);
  h.message_id = detail::get_le<std::uint64_t>(p + 12);
  h.seq = detail::get_le<std::uint64_t>(p + 20);
  h.t_sent_ns = detail::get_le<std::int64_t>(p + 28);
  h.wall_sent_ns = detail::get_le<std::int64_t>(p + 36);
  h.x = detail::get_le<double>(p + 44);
  h.y = detail::get_le<double>(p + 52);
  h.label = MessageLabel::unpack(detail::get_le<std::int64_t>(p + 60));
  h.payload_bytes = detail::get_le<std::uint32_t>(p + 68);
  why = DecodeFailure::size;
  if (h.payload_bytes != n - kHeaderBytes) return std::nullopt;
  why = DecodeFailure::framing;
  if (h.t_sent_ns < 0 || !(h.x == h.x) || !(h.y == h.y)) return std::nullopt;  // NaN positions, negative times
  why = DecodeFailure::none;
  return h;
}

}  // namespace dmpc::live

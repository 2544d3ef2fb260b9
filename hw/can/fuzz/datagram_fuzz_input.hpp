#pragma once
// The datagram fuzzer's input format, shared by the target and the seed generator: records, each
// an op byte and its operands, until the input ends.
//   op bit 0 = 0: a datagram as received: length (u16 LE, taken mod kMaxDatagramLen + 2, so one
//                 past the largest valid length is reachable), then that many bytes (fewer if the
//                 input ends); it is parsed, and an accepted one goes through the replay window
//   op bit 0 = 1: a (nonce, sequence) the window is offered directly, so that sessions collide:
//                 nonce byte (nonce = byte * kNonceStride + 1), then by op bits 1-2:
//                 0: seq = next byte; 1: seq = the window's highest + signed i16 LE delta;
//                 2: seq = kLastSeq - next byte; 3: seq = u64 LE
#include <cstddef>
#include <cstdint>

#include "tbt/can/udp_datagram.hpp"

namespace tbt::can::udp::fuzz {

inline constexpr std::uint64_t kNonceStride = 0x9E3779B97F4A7C15ull;

inline std::uint64_t nonce_of(std::uint8_t b) {
  return std::uint64_t{b} * kNonceStride + 1;
}

// Appends a received-datagram record (the seed generator's std::vector<std::uint8_t>).
template <class Sink>
void write_datagram(Sink& out, const std::uint8_t* bytes, std::size_t n) {
  out.push_back(0);
  out.push_back(static_cast<std::uint8_t>(n));
  out.push_back(static_cast<std::uint8_t>(n >> 8));
  for (std::size_t i = 0; i < n; ++i) out.push_back(bytes[i]);
}

// Appends a window record with a small absolute sequence number.
template <class Sink>
void write_offer(Sink& out, std::uint8_t nonce, std::uint8_t seq) {
  out.push_back(1);
  out.push_back(nonce);
  out.push_back(seq);
}

}  // namespace tbt::can::udp::fuzz

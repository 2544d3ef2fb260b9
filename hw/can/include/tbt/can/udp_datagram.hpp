#pragma once
// CAN over UDP: the datagram format (version 2) and its anti-replay window. One datagram carries
// one or more frames exactly as they would be on the bus, so the codec and the decoder cannot tell
// UDP from SocketCAN. hw/PROTOCOL.md §9 is the reference.
//
//   byte 0-1    magic 'T' 'C' (0x54 0x43)
//   byte 2      format version: 2
//   byte 3      frame count n, 1 .. kMaxFramesPerDatagram
//   byte 4-11   session nonce, u64 little-endian: random, drawn by the sender when it opens its
//               transport; a new nonce is a new session (the peer restarted)
//   byte 12-19  sequence number, u64 little-endian: 0 for a session's first datagram, +1 per
//               datagram, never wraps
//   n times:
//     byte 0-3  CAN id, u32 little-endian (<= 0x7FF, or <= 0x1FFFFFFF when extended)
//     byte 4    flags: bit 0 extended id, bit 1 CAN FD, bit 2 bit-rate switch (set exactly when
//               bit 1 is: the protocol's FD frames always switch); others must be 0
//     byte 5    payload length: <= 8 classic, a valid FD length (0..8,12,16,20,24,32,48,64) FD
//     byte 6..  payload, exactly that many bytes
//   nothing after the last frame.
// Anything else is rejected whole (no frame of a malformed datagram is delivered) with a reason.
//
// The nonce and the sequence number let a receiver refuse a datagram it has delivered before
// (ReplayWindow). They authenticate nothing: anyone on the path can forge a datagram with a fresh
// nonce (PROTOCOL.md §9 says what would).
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "tbt/can/frame.hpp"

namespace tbt::can::udp {

inline constexpr std::uint8_t kMagic0 = 'T';
inline constexpr std::uint8_t kMagic1 = 'C';
inline constexpr std::uint8_t kVersion = 2;
inline constexpr std::size_t kHeaderLen = 20;
inline constexpr std::size_t kFrameHeaderLen = 6;
inline constexpr std::size_t kMaxFramesPerDatagram = 32;  // a whole segmented cycle
inline constexpr std::size_t kMaxDatagramLen =
    kHeaderLen + kMaxFramesPerDatagram * (kFrameHeaderLen + kFdMaxLen);
// A session's last sequence number: a sender stops there rather than wrap (2^64 - 1 datagrams,
// 584 000 years at a million a second).
inline constexpr std::uint64_t kLastSeq = ~std::uint64_t{0};

inline constexpr std::uint8_t kFlagExtended = 1u << 0;
inline constexpr std::uint8_t kFlagFd = 1u << 1;
inline constexpr std::uint8_t kFlagBrs = 1u << 2;

enum class DatagramError : std::uint8_t {
  kNone = 0,
  kTooShort,    // shorter than the header (a version 1 header included: it is 8 bytes)
  kBadMagic,    // not this protocol
  kBadVersion,  // another version of the format (checked before the length, so an old peer is
                // named as such)
  kBadCount,    // 0 frames, or more than kMaxFramesPerDatagram
  kTruncated,   // a frame header or payload runs past the end
  kBadId,       // id beyond 11 (29) bits
  kBadFlags,    // reserved flag bits set, BRS without FD, or FD without BRS
  kBadLength,   // payload length impossible for the frame's format
  kTrailing,    // bytes after the last frame
};
inline constexpr std::size_t kDatagramErrorCount = 10;
const char* to_string(DatagramError error);

struct Datagram {
  std::uint8_t version = 0;  // set as soon as the version byte is read (for kBadVersion)
  std::uint64_t nonce = 0;
  std::uint64_t seq = 0;
  std::size_t count = 0;
  std::array<Frame, kMaxFramesPerDatagram> frames{};
};

// Writes frames into `out` (at least kMaxDatagramLen bytes); returns the length, or 0 when there
// are no frames, too many, or one that is invalid (the same checks the parser makes).
std::size_t encode_datagram(std::uint64_t nonce, std::uint64_t seq, std::span<const Frame> frames,
                            std::span<std::uint8_t> out);

// Parses a datagram; on any error `out.count` is 0 and no frame is usable.
DatagramError parse_datagram(std::span<const std::uint8_t> bytes, Datagram& out);

// ---- anti-replay ------------------------------------------------------------------------------

enum class ReplayVerdict : std::uint8_t {
  kAccepted = 0,  // newer than any seen, or a reordered one filling a gap in the window
  kNewSession,    // accepted: the first datagram of a session (the first ever, or a restart)
  kDuplicate,     // refused: this (nonce, sequence) was accepted before
  kTooOld,        // refused: older than the window, or than the session's first datagram seen
  kStaleSession,  // refused: the nonce of a session the peer has left
};
inline constexpr std::size_t kReplayVerdictCount = 5;
const char* to_string(ReplayVerdict verdict);
inline bool accepted(ReplayVerdict v) {
  return v == ReplayVerdict::kAccepted || v == ReplayVerdict::kNewSession;
}

// The receiver's memory of one peer, as IPsec's and DTLS's anti-replay: the highest sequence
// number accepted in the current session and a bitmap of the kSize numbers up to it. Pure (no
// clock, no allocation); one thread.
class ReplayWindow {
 public:
  static constexpr std::uint64_t kSize = 64;
  // Sessions remembered after the peer left them, so their datagrams cannot come back.
  static constexpr std::size_t kRetiredSessions = 16;
  // At most this many sequence numbers skipped past the window count as lost per datagram: one
  // jump (a corrupt or forged sequence number) must not add 2^63 to the loss counter.
  static constexpr std::uint64_t kMaxCountedGap = 1u << 16;

  struct Outcome {
    ReplayVerdict verdict = ReplayVerdict::kAccepted;
    // Sequence numbers of this peer that can no longer be accepted and never were: they left the
    // window unseen (or their session ended). Counted once each, when they leave.
    std::uint64_t lost = 0;
  };

  // Accepts (and remembers) or refuses one datagram's (nonce, seq). A refusal changes nothing.
  Outcome accept(std::uint64_t nonce, std::uint64_t seq);

  bool has_session() const { return active_; }
  std::uint64_t nonce() const { return nonce_; }
  std::uint64_t highest() const { return highest_; }
  std::uint64_t sessions() const { return sessions_; }

 private:
  bool retired(std::uint64_t nonce) const;

  bool active_ = false;
  std::uint64_t nonce_ = 0;
  std::uint64_t first_ = 0;    // the session's first sequence number seen
  std::uint64_t highest_ = 0;  // the highest accepted
  std::uint64_t seen_ = 0;     // bit i: highest_ - i accepted (or before first_)
  std::uint64_t sessions_ = 0;
  std::array<std::uint64_t, kRetiredSessions> retired_{};
  std::size_t retired_count_ = 0;
  std::size_t retired_next_ = 0;
};

}  // namespace tbt::can::udp

#include "tbt/can/udp_datagram.hpp"

#include <bit>
#include <cstring>

namespace tbt::can::udp {

namespace {

void put_u32(std::uint8_t* p, std::uint32_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
  p[2] = static_cast<std::uint8_t>(v >> 16);
  p[3] = static_cast<std::uint8_t>(v >> 24);
}

void put_u64(std::uint8_t* p, std::uint64_t v) {
  put_u32(p, static_cast<std::uint32_t>(v));
  put_u32(p + 4, static_cast<std::uint32_t>(v >> 32));
}

std::uint32_t get_u32(const std::uint8_t* p) {
  return std::uint32_t{p[0]} | std::uint32_t{p[1]} << 8 | std::uint32_t{p[2]} << 16 |
         std::uint32_t{p[3]} << 24;
}

std::uint64_t get_u64(const std::uint8_t* p) {
  return std::uint64_t{get_u32(p)} | std::uint64_t{get_u32(p + 4)} << 32;
}

// Numbers in the window never accepted (a bit of seen_ that is 0).
std::uint64_t unseen(std::uint64_t bits) {
  return static_cast<std::uint64_t>(std::popcount(~bits));
}

// The checks a frame must pass in either direction.
DatagramError check_frame(std::uint32_t id, std::uint8_t flags, std::size_t len) {
  if ((flags & ~(kFlagExtended | kFlagFd | kFlagBrs)) != 0) return DatagramError::kBadFlags;
  const bool fd = (flags & kFlagFd) != 0;
  // BRS exactly with FD: the protocol's FD mode always switches, and a Frame has no bit for it,
  // so an FD frame without BRS could not be written back as it came.
  if (((flags & kFlagBrs) != 0) != fd) return DatagramError::kBadFlags;
  const std::uint32_t max_id = (flags & kFlagExtended) != 0 ? 0x1FFFFFFFu : kMaxStandardId;
  if (id > max_id) return DatagramError::kBadId;
  if (fd ? !is_valid_fd_len(len) : len > kClassicMaxLen) return DatagramError::kBadLength;
  return DatagramError::kNone;
}

}  // namespace

const char* to_string(DatagramError error) {
  switch (error) {
    case DatagramError::kNone:
      return "none";
    case DatagramError::kTooShort:
      return "too_short";
    case DatagramError::kBadMagic:
      return "bad_magic";
    case DatagramError::kBadVersion:
      return "bad_version";
    case DatagramError::kBadCount:
      return "bad_count";
    case DatagramError::kTruncated:
      return "truncated";
    case DatagramError::kBadId:
      return "bad_id";
    case DatagramError::kBadFlags:
      return "bad_flags";
    case DatagramError::kBadLength:
      return "bad_length";
    case DatagramError::kTrailing:
      return "trailing";
  }
  return "unknown";
}

std::size_t encode_datagram(std::uint64_t nonce, std::uint64_t seq, std::span<const Frame> frames,
                            std::span<std::uint8_t> out) {
  if (frames.empty() || frames.size() > kMaxFramesPerDatagram || out.size() < kMaxDatagramLen)
    return 0;
  std::uint8_t* p = out.data();
  p[0] = kMagic0;
  p[1] = kMagic1;
  p[2] = kVersion;
  p[3] = static_cast<std::uint8_t>(frames.size());
  put_u64(p + 4, nonce);
  put_u64(p + 12, seq);
  std::size_t at = kHeaderLen;
  for (const Frame& f : frames) {
    // Every FD frame is sent with the bit-rate switch (the protocol's FD mode).
    const std::uint8_t flags = static_cast<std::uint8_t>((f.extended ? kFlagExtended : 0) |
                                                         (f.fd ? kFlagFd | kFlagBrs : 0));
    if (check_frame(f.id, flags, f.len) != DatagramError::kNone) return 0;
    put_u32(p + at, f.id);
    p[at + 4] = flags;
    p[at + 5] = f.len;
    std::memcpy(p + at + kFrameHeaderLen, f.data.data(), f.len);
    at += kFrameHeaderLen + f.len;
  }
  return at;
}

DatagramError parse_datagram(std::span<const std::uint8_t> bytes, Datagram& out) {
  out.count = 0;
  out.version = 0;
  // Magic and version first: a peer of another version is named as such, whatever its length.
  if (bytes.size() < 3) return DatagramError::kTooShort;
  const std::uint8_t* p = bytes.data();
  if (p[0] != kMagic0 || p[1] != kMagic1) return DatagramError::kBadMagic;
  out.version = p[2];
  if (p[2] != kVersion) return DatagramError::kBadVersion;
  if (bytes.size() < kHeaderLen) return DatagramError::kTooShort;
  const std::size_t count = p[3];
  if (count == 0 || count > kMaxFramesPerDatagram) return DatagramError::kBadCount;
  out.nonce = get_u64(p + 4);
  out.seq = get_u64(p + 12);
  std::size_t at = kHeaderLen;
  for (std::size_t i = 0; i < count; ++i) {
    if (bytes.size() - at < kFrameHeaderLen) return DatagramError::kTruncated;
    const std::uint32_t id = get_u32(p + at);
    const std::uint8_t flags = p[at + 4];
    const std::uint8_t len = p[at + 5];
    if (auto e = check_frame(id, flags, len); e != DatagramError::kNone) return e;
    if (bytes.size() - at - kFrameHeaderLen < len) return DatagramError::kTruncated;
    Frame& f = out.frames[i];
    f.id = id;
    f.extended = (flags & kFlagExtended) != 0;
    f.fd = (flags & kFlagFd) != 0;
    f.len = len;
    std::memcpy(f.data.data(), p + at + kFrameHeaderLen, len);
    std::memset(f.data.data() + len, 0, f.data.size() - len);
    at += kFrameHeaderLen + len;
  }
  if (at != bytes.size()) return DatagramError::kTrailing;
  out.count = count;
  return DatagramError::kNone;
}

const char* to_string(ReplayVerdict verdict) {
  switch (verdict) {
    case ReplayVerdict::kAccepted:
      return "accepted";
    case ReplayVerdict::kNewSession:
      return "new_session";
    case ReplayVerdict::kDuplicate:
      return "duplicate";
    case ReplayVerdict::kTooOld:
      return "too_old";
    case ReplayVerdict::kStaleSession:
      return "stale_session";
  }
  return "unknown";
}

bool ReplayWindow::retired(std::uint64_t nonce) const {
  for (std::size_t i = 0; i < retired_count_; ++i) {
    if (retired_[i] == nonce) return true;
  }
  return false;
}

ReplayWindow::Outcome ReplayWindow::accept(std::uint64_t nonce, std::uint64_t seq) {
  if (!active_ || nonce != nonce_) {
    // A nonce the peer used before and left: its datagrams are old by definition.
    if (retired(nonce)) return {ReplayVerdict::kStaleSession, 0};
    // A new session: the peer restarted (or this is the first we hear of it). What the old
    // session's window never saw will not come now.
    Outcome out{ReplayVerdict::kNewSession, 0};
    if (active_) {
      out.lost = unseen(seen_);
      retired_[retired_next_] = nonce_;
      retired_next_ = (retired_next_ + 1) % kRetiredSessions;
      if (retired_count_ < kRetiredSessions) ++retired_count_;
    }
    active_ = true;
    nonce_ = nonce;
    first_ = seq;
    highest_ = seq;
    // Everything before the first datagram seen counts as seen: unknown, so neither accepted
    // later nor counted as lost when it leaves the window.
    seen_ = ~std::uint64_t{0};
    ++sessions_;
    return out;
  }
  if (seq > highest_) {
    const std::uint64_t shift = seq - highest_;
    Outcome out{ReplayVerdict::kAccepted, 0};
    if (shift >= kSize) {
      const std::uint64_t skipped = shift - kSize;  // never entered the window
      out.lost = unseen(seen_) + (skipped < kMaxCountedGap ? skipped : kMaxCountedGap);
      seen_ = 1;
    } else {
      // The top `shift` bits leave the window (1 <= shift <= 63: both shifts are defined).
      const std::uint64_t leaving = seen_ >> (kSize - shift);
      out.lost = shift - static_cast<std::uint64_t>(std::popcount(leaving));
      seen_ = (seen_ << shift) | 1u;
    }
    highest_ = seq;
    return out;
  }
  if (seq < first_) return {ReplayVerdict::kTooOld, 0};
  const std::uint64_t back = highest_ - seq;
  if (back >= kSize) return {ReplayVerdict::kTooOld, 0};
  const std::uint64_t bit = std::uint64_t{1} << back;
  if ((seen_ & bit) != 0) return {ReplayVerdict::kDuplicate, 0};
  seen_ |= bit;
  return {ReplayVerdict::kAccepted, 0};
}

}  // namespace tbt::can::udp

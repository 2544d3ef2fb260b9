#pragma once
// Moving frames: one interface, two implementations, chosen by a URI.
//   socketcan://can0          SocketCAN raw socket (classic frames)
//   socketcan://vcan0?fd=1    the same with CAN FD frames enabled
//   udp://127.0.0.1:47001?peer=127.0.0.1:47002[&fd=1]
//                             the same frames in datagrams (tbt/can/udp_datagram.hpp), for
//                             machines whose kernel has no CAN; a datagram received twice is
//                             delivered once (the anti-replay window)
// Errors are values: opening returns tbt::Result, send/receive an IoStatus (no allocation, no
// exceptions on the frame path). Receive runs on one thread; send may be called from any thread
// (each send is one system call per datagram or frame).
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "tbt/can/frame.hpp"
#include "tbt/core/error.hpp"

namespace tbt::can {

enum class IoStatus : std::uint8_t {
  kOk = 0,
  kTimeout,       // receive: nothing arrived in time
  kWouldBlock,    // send: the socket buffer is full (the frame is dropped, counted)
  kInvalidFrame,  // send: a frame the transport cannot carry (FD frame on a classic socket, bad
                  // len)
  kError,         // a system call failed; last_errno() says why
};
const char* to_string(IoStatus status);

// Counters, read as one snapshot. "Datagram" counters stay 0 for SocketCAN.
struct TransportStats {
  std::uint64_t frames_sent = 0;
  std::uint64_t frames_received = 0;
  std::uint64_t send_errors = 0;     // frames not sent (buffer full, invalid, system error)
  std::uint64_t receive_errors = 0;  // failed reads, short or oversized SocketCAN frames
  // SocketCAN: frames the kernel dropped for this socket because its receive queue was full (a
  // reader that fell behind), as the kernel reports it with the next frame read (SO_RXQ_OVFL):
  // drops after the last frame read show with the next one. 0 for UDP (datagrams_lost counts).
  std::uint64_t frames_dropped = 0;
  std::uint64_t datagrams_sent = 0;
  std::uint64_t datagrams_received = 0;       // delivered: well-formed, from the peer, fresh
  std::uint64_t datagrams_malformed = 0;      // rejected by the datagram parser (never delivered)
  std::uint64_t datagrams_wrong_version = 0;  // another version of the datagram format
  std::uint64_t datagrams_foreign = 0;        // well-formed, but not from the configured peer
  // Refused by the anti-replay window (udp::ReplayWindow): accepted once already; older than the
  // window (or than the session's first datagram seen); from a session the peer has left.
  std::uint64_t datagrams_duplicate = 0;
  std::uint64_t datagrams_too_old = 0;
  std::uint64_t datagrams_stale_session = 0;
  std::uint64_t datagrams_replayed = 0;  // the sum of those three
  // The peer's sequence numbers that left the window unseen: lost (or later than the window).
  // At most udp::ReplayWindow::kMaxCountedGap + 64 per datagram, however far a sequence jumps.
  std::uint64_t datagrams_lost = 0;
  std::uint64_t peer_sessions = 0;      // sessions of the peer seen: 1, then +1 per restart
  std::uint8_t last_wrong_version = 0;  // the version byte of the last wrong-version datagram
};

// What a URI says, parsed (exposed for tests and error messages).
struct TransportUri {
  enum class Kind : std::uint8_t { kSocketCan, kUdp };
  Kind kind = Kind::kUdp;
  bool fd = false;
  std::string interface;         // socketcan: the network interface
  std::string local_host;        // udp: IPv4 address to bind
  std::uint16_t local_port = 0;  // udp: 0 lets the kernel choose
  std::string peer_host;         // udp: where frames go (and the only accepted source)
  std::uint16_t peer_port = 0;
};
Result<TransportUri> parse_transport_uri(std::string_view uri);

class Transport {
 public:
  virtual ~Transport() = default;
  Transport(const Transport&) = delete;
  Transport& operator=(const Transport&) = delete;

  // Sends frames back to back: UDP puts them in one datagram (all or none), SocketCAN writes them
  // one by one and stops at the first failure.
  virtual IoStatus send(std::span<const Frame> frames) = 0;
  IoStatus send(const Frame& frame) { return send(std::span<const Frame>(&frame, 1)); }
  // Waits up to `timeout` (0: just polls) for one frame. Malformed input is counted and skipped,
  // never returned.
  virtual IoStatus receive(Frame& out, std::chrono::microseconds timeout) = 0;

  // The socket, for a caller that polls it together with other descriptors.
  virtual int native_handle() const = 0;
  // "udp 127.0.0.1:47001 -> 127.0.0.1:47002", "socketcan vcan0 (FD)".
  virtual std::string describe() const = 0;
  // True when FD frames may be sent and are received (CAN FD enabled).
  bool fd_enabled() const { return fd_; }
  // False for UDP: there is no physical bus whose load a sender must respect.
  virtual bool is_bus() const = 0;
  int last_errno() const { return last_errno_.load(std::memory_order_relaxed); }
  TransportStats stats() const;

 protected:
  explicit Transport(bool fd) : fd_(fd) {}
  static void add(std::atomic<std::uint64_t>& counter, std::uint64_t n = 1) {
    counter.fetch_add(n, std::memory_order_relaxed);
  }
  const bool fd_;
  std::atomic<int> last_errno_{0};
  std::atomic<std::uint64_t> frames_sent_{0}, frames_received_{0}, send_errors_{0},
      receive_errors_{0}, frames_dropped_{0}, datagrams_sent_{0}, datagrams_received_{0},
      datagrams_malformed_{0}, datagrams_wrong_version_{0}, datagrams_foreign_{0},
      datagrams_duplicate_{0}, datagrams_too_old_{0}, datagrams_stale_session_{0},
      datagrams_lost_{0}, peer_sessions_{0};
  std::atomic<std::uint8_t> last_wrong_version_{0};
};

// Opens the transport a URI names. Errors name the URI part that is wrong, or the system call
// that failed and why (e.g. "socketcan://vcan0: this kernel has no AF_CAN (socket: Address family
// not supported by protocol)").
// A kernel without SocketCAN gives ErrorCode::kUnsupported (tests skip on it); an interface that
// is missing or cannot be bound, kUnavailable; a malformed URI, kInvalidArgument.
Result<std::unique_ptr<Transport>> open_transport(std::string_view uri);

}  // namespace tbt::can

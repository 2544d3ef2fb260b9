// CAN frames over UDP (tbt/can/udp_datagram.hpp), for machines whose kernel has no CAN. The
// socket is not connect()ed, so datagrams from anyone reach us and are counted (malformed ones
// and foreign ones separately) instead of silently vanishing in the kernel. Every datagram of
// ours carries this transport's session nonce and the next sequence number; every datagram from
// the peer passes its anti-replay window before a frame of it is delivered.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/random.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <random>

#include "tbt/can/udp_datagram.hpp"
#include "transports.hpp"

namespace tbt::can::detail {

namespace {

using Clock = std::chrono::steady_clock;

// A session nonce: from the kernel's random source; should that fail (it does not block once the
// pool is initialised), from std::random_device mixed with the clock and the process id, which
// still differs between two runs.
std::uint64_t draw_nonce() {
  std::uint64_t n = 0;
  if (::getrandom(&n, sizeof(n), GRND_NONBLOCK) == static_cast<ssize_t>(sizeof(n))) return n;
  std::random_device rd;
  n = (std::uint64_t{rd()} << 32) ^ rd();
  n ^= static_cast<std::uint64_t>(Clock::now().time_since_epoch().count()) * 0x9E3779B97F4A7C15ull;
  return n ^ static_cast<std::uint64_t>(::getpid());
}

class UdpTransport final : public Transport {
 public:
  UdpTransport(bool fd, int sock, sockaddr_in local, sockaddr_in peer)
      : Transport(fd), sock_(sock), local_(local), peer_(peer), nonce_(draw_nonce()) {}
  ~UdpTransport() override { ::close(sock_); }

  IoStatus send(std::span<const Frame> frames) override {
    for (const Frame& f : frames) {
      if (f.fd && !fd_) {
        add(send_errors_, frames.size());
        return IoStatus::kInvalidFrame;
      }
    }
    std::array<std::uint8_t, udp::kMaxDatagramLen> buffer;
    // The next sequence number, never wrapping: a session that used them all (584 000 years at
    // a million datagrams a second) sends nothing more rather than repeat one.
    std::uint64_t seq = seq_.load(std::memory_order_relaxed);
    do {
      if (seq == udp::kLastSeq) {
        add(send_errors_, frames.size());
        return IoStatus::kError;
      }
    } while (!seq_.compare_exchange_weak(seq, seq + 1, std::memory_order_relaxed));
    const std::size_t n = udp::encode_datagram(nonce_, seq, frames, buffer);
    if (n == 0) {
      add(send_errors_, frames.size());
      return IoStatus::kInvalidFrame;
    }
    const ssize_t r = ::sendto(sock_, buffer.data(), n, MSG_DONTWAIT,
                               reinterpret_cast<const sockaddr*>(&peer_), sizeof(peer_));
    if (r != static_cast<ssize_t>(n)) {
      const int err = r < 0 ? errno : EMSGSIZE;
      last_errno_.store(err, std::memory_order_relaxed);
      add(send_errors_, frames.size());
      return (err == EAGAIN || err == EWOULDBLOCK || err == ENOBUFS) ? IoStatus::kWouldBlock
                                                                     : IoStatus::kError;
    }
    add(datagrams_sent_);
    add(frames_sent_, frames.size());
    return IoStatus::kOk;
  }

  IoStatus receive(Frame& out, std::chrono::microseconds timeout) override {
    if (next_ < pending_.count) {
      out = pending_.frames[next_++];
      add(frames_received_);
      return IoStatus::kOk;
    }
    const auto deadline = Clock::now() + timeout;
    for (;;) {
      IoStatus s = read_one();
      if (s == IoStatus::kOk) {
        out = pending_.frames[next_++];
        add(frames_received_);
        return IoStatus::kOk;
      }
      if (s == IoStatus::kError) return s;
      if (s == IoStatus::kTimeout) {
        // Nothing (usable) queued: wait for the socket until the deadline.
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
            deadline - Clock::now() + std::chrono::microseconds(999));
        if (left.count() <= 0) return IoStatus::kTimeout;
        pollfd p{sock_, POLLIN, 0};
        const int r = ::poll(&p, 1, static_cast<int>(left.count()));
        if (r < 0 && errno != EINTR) {
          last_errno_.store(errno, std::memory_order_relaxed);
          add(receive_errors_);
          return IoStatus::kError;
        }
        if (r == 0 && Clock::now() >= deadline) return IoStatus::kTimeout;
      }
      // kWouldBlock here means "a datagram was read and refused": read the next one.
    }
  }

  int native_handle() const override { return sock_; }
  bool is_bus() const override { return false; }
  std::string describe() const override {
    return "udp " + address(local_) + " -> " + address(peer_) + (fd_ ? " (FD)" : " (classic)");
  }

 private:
  static std::string address(const sockaddr_in& a) {
    char text[INET_ADDRSTRLEN] = {0};
    ::inet_ntop(AF_INET, &a.sin_addr, text, sizeof(text));
    return std::string(text) + ":" + std::to_string(ntohs(a.sin_port));
  }

  // One non-blocking read: kOk (frames queued in pending_), kTimeout (nothing to read),
  // kWouldBlock (a datagram was read and refused), kError.
  IoStatus read_one() {
    sockaddr_in from{};
    socklen_t from_len = sizeof(from);
    // MSG_TRUNC: the real length comes back, so an oversized datagram is seen as such.
    const ssize_t n = ::recvfrom(sock_, buffer_.data(), buffer_.size(), MSG_DONTWAIT | MSG_TRUNC,
                                 reinterpret_cast<sockaddr*>(&from), &from_len);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return IoStatus::kTimeout;
      // ECONNREFUSED & co. are ICMP reports about an earlier send; not fatal for a datagram
      // socket.
      if (errno == ECONNREFUSED || errno == EHOSTUNREACH || errno == ENETUNREACH)
        return IoStatus::kWouldBlock;
      last_errno_.store(errno, std::memory_order_relaxed);
      add(receive_errors_);
      return IoStatus::kError;
    }
    pending_.count = 0;
    next_ = 0;
    const auto e = static_cast<std::size_t>(n) > buffer_.size()
                       ? udp::DatagramError::kTrailing
                       : udp::parse_datagram(std::span<const std::uint8_t>(
                                                 buffer_.data(), static_cast<std::size_t>(n)),
                                             pending_);
    if (e == udp::DatagramError::kBadVersion) {
      // Most likely a peer built before (or after) this format: say so apart from garbage.
      last_wrong_version_.store(pending_.version, std::memory_order_relaxed);
      add(datagrams_wrong_version_);
      return IoStatus::kWouldBlock;
    }
    if (e != udp::DatagramError::kNone) {
      add(datagrams_malformed_);
      return IoStatus::kWouldBlock;
    }
    if (from.sin_addr.s_addr != peer_.sin_addr.s_addr || from.sin_port != peer_.sin_port) {
      pending_.count = 0;
      add(datagrams_foreign_);
      return IoStatus::kWouldBlock;
    }
    // A classic socket never sees FD frames (as with SocketCAN without CAN_RAW_FD_FRAMES).
    if (!fd_) {
      for (std::size_t i = 0; i < pending_.count; ++i) {
        if (pending_.frames[i].fd) {
          pending_.count = 0;
          add(datagrams_malformed_);
          return IoStatus::kWouldBlock;
        }
      }
    }
    // Last, so that only a datagram that would otherwise be delivered enters the window.
    const udp::ReplayWindow::Outcome o = window_.accept(pending_.nonce, pending_.seq);
    add(datagrams_lost_, o.lost);
    switch (o.verdict) {
      case udp::ReplayVerdict::kAccepted:
        break;
      case udp::ReplayVerdict::kNewSession:
        add(peer_sessions_);
        break;
      case udp::ReplayVerdict::kDuplicate:
        pending_.count = 0;
        add(datagrams_duplicate_);
        return IoStatus::kWouldBlock;
      case udp::ReplayVerdict::kTooOld:
        pending_.count = 0;
        add(datagrams_too_old_);
        return IoStatus::kWouldBlock;
      case udp::ReplayVerdict::kStaleSession:
        pending_.count = 0;
        add(datagrams_stale_session_);
        return IoStatus::kWouldBlock;
    }
    add(datagrams_received_);
    return IoStatus::kOk;
  }

  int sock_;
  sockaddr_in local_;
  sockaddr_in peer_;
  const std::uint64_t nonce_;
  std::atomic<std::uint64_t> seq_{0};
  // Receive side (one thread).
  std::array<std::uint8_t, udp::kMaxDatagramLen + 1> buffer_{};
  udp::Datagram pending_{};
  std::size_t next_ = 0;
  udp::ReplayWindow window_;
};

sockaddr_in make_address(const std::string& host, std::uint16_t port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  ::inet_pton(AF_INET, host.c_str(), &a.sin_addr);
  return a;
}

}  // namespace

Result<std::unique_ptr<Transport>> open_udp(const TransportUri& uri, const std::string& text) {
  const int sock = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (sock < 0) return make_error(text + ": " + errno_message("socket", errno));
  // Room for bursts: a lock-stepped simulator sends state cycles as fast as it steps, and a
  // receiver descheduled for a while must not lose them. SO_RCVBUF is capped at rmem_max; with
  // CAP_NET_ADMIN the FORCE variant is not.
  const int rcvbuf = 4 << 20;
  if (::setsockopt(sock, SOL_SOCKET, SO_RCVBUFFORCE, &rcvbuf, sizeof(rcvbuf)) != 0)
    ::setsockopt(sock, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof(rcvbuf));
  sockaddr_in local = make_address(uri.local_host, uri.local_port);
  if (::bind(sock, reinterpret_cast<const sockaddr*>(&local), sizeof(local)) != 0) {
    const int err = errno;
    ::close(sock);
    return make_error(
        text + ": " +
        errno_message(("bind " + uri.local_host + ":" + std::to_string(uri.local_port)).c_str(),
                      err));
  }
  socklen_t len = sizeof(local);
  ::getsockname(sock, reinterpret_cast<sockaddr*>(&local), &len);  // the chosen port, for port 0
  return std::unique_ptr<Transport>(
      new UdpTransport(uri.fd, sock, local, make_address(uri.peer_host, uri.peer_port)));
}

}  // namespace tbt::can::detail

// SocketCAN raw socket, classic or with CAN FD frames enabled (CAN_RAW_FD_FRAMES). FD frames are
// sent with the bit-rate switch, as the protocol's FD mode requires.
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>

#include "transports.hpp"

namespace tbt::can::detail {

namespace {

using Clock = std::chrono::steady_clock;

class SocketCanTransport final : public Transport {
 public:
  SocketCanTransport(bool fd, int sock, std::string interface)
      : Transport(fd), sock_(sock), interface_(std::move(interface)) {}
  ~SocketCanTransport() override { ::close(sock_); }

  IoStatus send(std::span<const Frame> frames) override {
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const Frame& f = frames[i];
      const bool valid = f.fd ? (fd_ && is_valid_fd_len(f.len)) : f.len <= kClassicMaxLen;
      if (!valid || f.id > (f.extended ? CAN_EFF_MASK : CAN_SFF_MASK)) {
        add(send_errors_, frames.size() - i);
        return IoStatus::kInvalidFrame;
      }
      canfd_frame out{};
      out.can_id = f.extended ? (f.id | CAN_EFF_FLAG) : f.id;
      out.len = f.len;
      out.flags = f.fd ? CANFD_BRS : 0;
      std::memcpy(out.data, f.data.data(), f.len);
      const std::size_t size = f.fd ? CANFD_MTU : CAN_MTU;
      const ssize_t r = ::send(sock_, &out, size, MSG_DONTWAIT);
      if (r != static_cast<ssize_t>(size)) {
        const int err = r < 0 ? errno : EIO;
        last_errno_.store(err, std::memory_order_relaxed);
        add(send_errors_, frames.size() - i);
        // ENOBUFS: the interface's transmit queue is full (a busy or bus-off controller).
        return (err == EAGAIN || err == EWOULDBLOCK || err == ENOBUFS) ? IoStatus::kWouldBlock
                                                                       : IoStatus::kError;
      }
      add(frames_sent_);
    }
    return IoStatus::kOk;
  }

  IoStatus receive(Frame& out, std::chrono::microseconds timeout) override {
    const auto deadline = Clock::now() + timeout;
    for (;;) {
      canfd_frame in{};
      iovec io{&in, sizeof(in)};
      msghdr msg{};
      msg.msg_iov = &io;
      msg.msg_iovlen = 1;
      msg.msg_control = control_;
      msg.msg_controllen = sizeof(control_);
      const ssize_t n = ::recvmsg(sock_, &msg, MSG_DONTWAIT);
      if (n < 0) {
        if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
          last_errno_.store(errno, std::memory_order_relaxed);
          add(receive_errors_);
          return IoStatus::kError;
        }
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
            deadline - Clock::now() + std::chrono::microseconds(999));
        if (left.count() <= 0) return IoStatus::kTimeout;
        pollfd p{sock_, POLLIN, 0};
        if (::poll(&p, 1, static_cast<int>(left.count())) < 0 && errno != EINTR) {
          last_errno_.store(errno, std::memory_order_relaxed);
          add(receive_errors_);
          return IoStatus::kError;
        }
        continue;
      }
      note_drops(msg);
      const bool is_fd = n == static_cast<ssize_t>(CANFD_MTU);
      // Error frames and remote frames are not part of the protocol; a short read is a bug.
      if ((!is_fd && n != static_cast<ssize_t>(CAN_MTU)) || (in.can_id & CAN_ERR_FLAG) != 0 ||
          (in.can_id & CAN_RTR_FLAG) != 0 || in.len > (is_fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN)) {
        add(receive_errors_);
        continue;
      }
      out.extended = (in.can_id & CAN_EFF_FLAG) != 0;
      out.id = in.can_id & (out.extended ? CAN_EFF_MASK : CAN_SFF_MASK);
      out.fd = is_fd;
      out.len = in.len;
      std::memcpy(out.data.data(), in.data, in.len);
      std::memset(out.data.data() + in.len, 0, out.data.size() - in.len);
      add(frames_received_);
      return IoStatus::kOk;
    }
  }

  int native_handle() const override { return sock_; }
  bool is_bus() const override { return true; }
  std::string describe() const override {
    return "socketcan " + interface_ + (fd_ ? " (FD)" : " (classic)");
  }

 private:
  // The kernel's count of this socket's dropped frames (a 32-bit counter that wraps), attached to
  // a frame read when it is not 0.
  void note_drops(msghdr& msg) {
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level != SOL_SOCKET || c->cmsg_type != SO_RXQ_OVFL ||
          c->cmsg_len < CMSG_LEN(sizeof(std::uint32_t))) {
        continue;
      }
      std::uint32_t now = 0;
      std::memcpy(&now, CMSG_DATA(c), sizeof(now));
      add(frames_dropped_, static_cast<std::uint32_t>(now - kernel_drops_));
      kernel_drops_ = now;
    }
  }

  int sock_;
  std::string interface_;
  std::uint32_t kernel_drops_ = 0;  // receive runs on one thread
  alignas(cmsghdr) unsigned char control_[CMSG_SPACE(sizeof(std::uint32_t))] = {};
};

}  // namespace

Result<std::unique_ptr<Transport>> open_socketcan(const TransportUri& uri,
                                                  const std::string& text) {
  const int sock = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (sock < 0) {
    const int err = errno;
    if (err == EAFNOSUPPORT || err == EPROTONOSUPPORT || err == ESOCKTNOSUPPORT) {
      return make_error(ErrorCode::kUnsupported,
                        text + ": this kernel has no AF_CAN (" +
                            errno_message("socket(PF_CAN, SOCK_RAW, CAN_RAW)", err) +
                            "); use udp://... instead");
    }
    return make_error(ErrorCode::kUnavailable, text + ": " + errno_message("socket(PF_CAN)", err));
  }
  auto fail = [&](const std::string& what, int err) -> Result<std::unique_ptr<Transport>> {
    ::close(sock);
    return make_error(ErrorCode::kUnavailable, text + ": " + errno_message(what.c_str(), err));
  };
  const unsigned index = ::if_nametoindex(uri.interface.c_str());
  if (index == 0) return fail("no CAN interface '" + uri.interface + "'", errno);
  if (uri.fd) {
    // An FD socket on a classic interface opens, but then every FD frame fails to send (EINVAL):
    // refused here, where the cause can be named.
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, uri.interface.c_str(), IFNAMSIZ - 1);
    if (::ioctl(sock, SIOCGIFMTU, &ifr) != 0) return fail("the MTU of " + uri.interface, errno);
    if (ifr.ifr_mtu != static_cast<int>(CANFD_MTU)) {
      ::close(sock);
      return make_error(ErrorCode::kInvalidArgument,
                        text + ": " + uri.interface + " is not a CAN FD interface (MTU " +
                            std::to_string(ifr.ifr_mtu) + ", FD needs " +
                            std::to_string(CANFD_MTU) + ": 'ip link set " + uri.interface +
                            " type can ... fd on', or 'mtu 72' for vcan); without ?fd=1 it " +
                            "carries classic frames");
    }
    const int on = 1;
    if (::setsockopt(sock, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof(on)) != 0)
      return fail("CAN FD frames (CAN_RAW_FD_FRAMES)", errno);
  }
  // Counting what the kernel drops for a reader that falls behind (Linux 2.6.33 and later).
  const int on = 1;
  if (::setsockopt(sock, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof(on)) != 0)
    return fail("counting dropped frames (SO_RXQ_OVFL)", errno);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  if (::bind(sock, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0)
    return fail("bind " + uri.interface, errno);
  return std::unique_ptr<Transport>(new SocketCanTransport(uri.fd, sock, uri.interface));
}

}  // namespace tbt::can::detail

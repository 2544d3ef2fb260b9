// The transports: URIs, the UDP datagram format and its anti-replay window, UDP round trips,
// malformed, foreign and replayed datagrams, loss counting, timeouts; SocketCAN where the kernel
// has it (skipped, saying why, where not; tests/vm runs them on a real kernel).
#include <arpa/inet.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>
#include <vector>

#include "tbt/can/codec.hpp"
#include "tbt/can/transport.hpp"
#include "tbt/can/udp_datagram.hpp"

namespace {

using namespace tbt::can;
using std::chrono::milliseconds;

// A UDP socket bound to a free loopback port: the test's own end (a raw peer, or a probe).
class RawSocket {
 public:
  RawSocket() {
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a));
    socklen_t len = sizeof(a);
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
  }
  ~RawSocket() { ::close(fd_); }
  std::uint16_t port() const { return port_; }
  void send_to(std::uint16_t port, const std::vector<std::uint8_t>& bytes) const {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(port);
    ASSERT_EQ(
        ::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof(a)),
        static_cast<ssize_t>(bytes.size()));
  }
  // Receives one datagram (blocking, with a 5 s bound).
  std::vector<std::uint8_t> receive() const {
    timeval tv{5, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
    std::vector<std::uint8_t> b(udp::kMaxDatagramLen);
    const ssize_t n = ::recv(fd_, b.data(), b.size(), 0);
    b.resize(n < 0 ? 0 : static_cast<std::size_t>(n));
    return b;
  }

 private:
  int fd_ = -1;
  std::uint16_t port_ = 0;
};

// A free port: bound and released (the kernel does not hand it out again at once).
std::uint16_t free_port() {
  RawSocket s;
  return s.port();
}

std::string udp_uri(std::uint16_t local, std::uint16_t peer, bool fd = false) {
  return "udp://127.0.0.1:" + std::to_string(local) + "?peer=127.0.0.1:" + std::to_string(peer) +
         (fd ? "&fd=1" : "");
}

Frame frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes, bool fd = false) {
  Frame f;
  f.id = id;
  f.fd = fd;
  f.len = static_cast<std::uint8_t>(bytes.size());
  std::copy(bytes.begin(), bytes.end(), f.data.begin());
  return f;
}

void expect_same(const Frame& a, const Frame& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.extended, b.extended);
  EXPECT_EQ(a.fd, b.fd);
  ASSERT_EQ(a.len, b.len);
  EXPECT_EQ(0, std::memcmp(a.data.data(), b.data.data(), a.len));
}

constexpr std::uint64_t kNonce = 0x1122334455667788ull;

std::vector<std::uint8_t> datagram(std::uint64_t seq, const std::vector<Frame>& frames,
                                   std::uint64_t nonce = kNonce) {
  std::vector<std::uint8_t> b(udp::kMaxDatagramLen);
  b.resize(udp::encode_datagram(nonce, seq, frames, b));
  return b;
}

// ---- URIs ----------------------------------------------------------------------------------

TEST(TransportUri, ParsesBothSchemes) {
  auto s = parse_transport_uri("socketcan://can0");
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(s->kind, TransportUri::Kind::kSocketCan);
  EXPECT_EQ(s->interface, "can0");
  EXPECT_FALSE(s->fd);
  auto f = parse_transport_uri("socketcan://vcan0?fd=1");
  ASSERT_TRUE(f);
  EXPECT_TRUE(f->fd);
  auto u = parse_transport_uri("udp://127.0.0.1:47001?peer=127.0.0.1:47002&fd=1");
  ASSERT_TRUE(u) << u.error().message;
  EXPECT_EQ(u->kind, TransportUri::Kind::kUdp);
  EXPECT_EQ(u->local_host, "127.0.0.1");
  EXPECT_EQ(u->local_port, 47001);
  EXPECT_EQ(u->peer_host, "127.0.0.1");
  EXPECT_EQ(u->peer_port, 47002);
  EXPECT_TRUE(u->fd);
}

TEST(TransportUri, RefusesWhatItCannotUseNamingThePart) {
  struct Case {
    const char* uri;
    const char* says;
  } cases[] = {
      {"can0", "expected socketcan://"},
      {"tcp://127.0.0.1:1?peer=127.0.0.1:2", "expected socketcan://"},
      {"socketcan://", "network interface"},
      {"socketcan://can0?fd=2", "fd must be 0 or 1"},
      {"socketcan://can0?bitrate=1000000", "unknown parameter 'bitrate'"},
      {"socketcan://can0?peer=127.0.0.1:1", "unknown parameter 'peer'"},
      {"udp://127.0.0.1:47001", "needs ?peer="},
      {"udp://127.0.0.1?peer=127.0.0.1:2", "needs HOST:PORT"},
      {"udp://127.0.0.1:99999?peer=127.0.0.1:2", "port '99999'"},
      {"udp://localhost:1?peer=127.0.0.1:2", "not an IPv4 address"},
      {"udp://127.0.0.1:1?peer=127.0.0.1:0", "peer port cannot be 0"},
      {"udp://127.0.0.1:1?peer", "needs a value"},
  };
  for (const auto& c : cases) {
    auto r = parse_transport_uri(c.uri);
    ASSERT_FALSE(r) << c.uri;
    EXPECT_NE(r.error().message.find(c.says), std::string::npos)
        << c.uri << ": " << r.error().message;
  }
}

// ---- the datagram format -------------------------------------------------------------------

TEST(UdpDatagram, RoundTripsClassicFdAndExtendedFrames) {
  Frame ext = frame(0x1ABCDEF, {1, 2, 3});
  ext.extended = true;
  Frame fd = frame(0x201, {}, true);
  fd.len = 64;
  for (int i = 0; i < 64; ++i) fd.data[i] = static_cast<std::uint8_t>(i * 7);
  const std::vector<Frame> frames{frame(0x008, {0x54, 0x62, 1, 0, 0, 22, 90, 20}), ext, fd,
                                  frame(0x010, {})};
  auto bytes = datagram(0xFFFFFFFFFFFFFFFEull, frames, 0xF00DFACECAFEBEEFull);
  ASSERT_EQ(bytes.size(), udp::kHeaderLen + 4 * udp::kFrameHeaderLen + 8 + 3 + 64 + 0);
  udp::Datagram d;
  ASSERT_EQ(udp::parse_datagram(bytes, d), udp::DatagramError::kNone);
  EXPECT_EQ(d.version, udp::kVersion);
  EXPECT_EQ(d.nonce, 0xF00DFACECAFEBEEFull);
  EXPECT_EQ(d.seq, 0xFFFFFFFFFFFFFFFEull);
  ASSERT_EQ(d.count, frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) expect_same(d.frames[i], frames[i]);
}

TEST(UdpDatagram, EveryMalformedDatagramIsRejectedWithItsReason) {
  const auto good = datagram(7, {frame(0x011, {1, 2, 3, 4, 5, 6, 7, 8})});
  using E = udp::DatagramError;
  auto with = [&](std::size_t at, std::uint8_t v) {
    auto b = good;
    b[at] = v;
    return b;
  };
  auto cut = [&](std::size_t n) {
    return std::vector<std::uint8_t>(good.begin(), good.begin() + n);
  };
  auto longer = good;
  longer.push_back(0);
  struct Case {
    std::vector<std::uint8_t> bytes;
    E error;
  } cases[] = {
      {{}, E::kTooShort},
      {{'T', 'C'}, E::kTooShort},
      {cut(udp::kHeaderLen - 1), E::kTooShort},
      {with(0, 'X'), E::kBadMagic},
      {with(2, 1), E::kBadVersion},
      {with(2, 3), E::kBadVersion},
      // A version 1 datagram (8-byte header, 32-bit sequence) is named as such, not "too short".
      {{'T', 'C', 1, 1, 7, 0, 0, 0, 0x11, 0, 0, 0, 0, 0}, E::kBadVersion},
      {with(3, 0), E::kBadCount},
      {with(3, 33), E::kBadCount},
      {with(3, 2), E::kTruncated},  // says two frames, holds one
      {cut(udp::kHeaderLen + 3), E::kTruncated},
      {cut(good.size() - 1), E::kTruncated},
      {with(udp::kHeaderLen + 1, 0x08), E::kBadId},  // id 0x811 > 11 bits
      {with(udp::kHeaderLen + 4, 0x08), E::kBadFlags},
      {with(udp::kHeaderLen + 4, udp::kFlagBrs), E::kBadFlags},  // BRS without FD
      // FD without BRS (found by the datagram fuzzer): accepted, it could not be re-encoded as
      // it came (a Frame has no BRS bit), so one frame had two encodings.
      {with(udp::kHeaderLen + 4, udp::kFlagFd), E::kBadFlags},
      {with(udp::kHeaderLen + 5, 9), E::kBadLength},
      {longer, E::kTrailing},
  };
  for (const auto& c : cases) {
    udp::Datagram d;
    EXPECT_EQ(udp::parse_datagram(c.bytes, d), c.error) << udp::to_string(c.error);
    EXPECT_EQ(d.count, 0u);
  }
  // FD lengths must be DLC lengths.
  Frame fd = frame(0x200, {}, true);
  fd.len = 13;
  std::vector<std::uint8_t> b(udp::kMaxDatagramLen);
  EXPECT_EQ(udp::encode_datagram(1, 0, std::vector<Frame>{fd}, b), 0u);
  EXPECT_EQ(udp::encode_datagram(1, 0, std::vector<Frame>{}, b), 0u);
  // The wrong version is reported with what it was, for the message that names it.
  udp::Datagram d;
  EXPECT_EQ(udp::parse_datagram(std::vector<std::uint8_t>{'T', 'C', 1}, d), E::kBadVersion);
  EXPECT_EQ(d.version, 1);
}

// ---- the anti-replay window ------------------------------------------------------------------

using udp::ReplayVerdict;
using udp::ReplayWindow;

ReplayVerdict offer(ReplayWindow& w, std::uint64_t seq, std::uint64_t nonce = kNonce) {
  return w.accept(nonce, seq).verdict;
}

TEST(ReplayWindow, AcceptsInOrderAndCountsNothingLost) {
  ReplayWindow w;
  EXPECT_FALSE(w.has_session());
  EXPECT_EQ(offer(w, 0), ReplayVerdict::kNewSession);
  for (std::uint64_t s = 1; s < 1000; ++s) {
    const auto o = w.accept(kNonce, s);
    ASSERT_EQ(o.verdict, ReplayVerdict::kAccepted) << s;
    ASSERT_EQ(o.lost, 0u) << s;
  }
  EXPECT_EQ(w.highest(), 999u);
  EXPECT_EQ(w.sessions(), 1u);
}

TEST(ReplayWindow, AcceptsReorderedWithinTheWindowOnceAndCountsOnlyWhatNeverCame) {
  ReplayWindow w;
  ASSERT_EQ(offer(w, 100), ReplayVerdict::kNewSession);
  // 101..110 arrive as 110, 105, 101 .. : gaps are not losses while they are in the window.
  EXPECT_EQ(w.accept(kNonce, 110).lost, 0u);
  EXPECT_EQ(offer(w, 105), ReplayVerdict::kAccepted);
  EXPECT_EQ(offer(w, 101), ReplayVerdict::kAccepted);
  EXPECT_EQ(offer(w, 110 - 63), ReplayVerdict::kTooOld);  // before the session's first datagram
  // The window moves on by 64 + 10: 102..104 and 106..109 left it unseen, 7 lost; the 63 numbers
  // in the new window below 174 may still come.
  const auto o = w.accept(kNonce, 174);
  EXPECT_EQ(o.verdict, ReplayVerdict::kAccepted);
  EXPECT_EQ(o.lost, 7u);
  EXPECT_EQ(offer(w, 174 - 63), ReplayVerdict::kAccepted);  // the oldest the window holds
  EXPECT_EQ(offer(w, 174 - 64), ReplayVerdict::kTooOld);    // the first one past it
  EXPECT_EQ(offer(w, 105), ReplayVerdict::kTooOld);         // seen, and out of the window now
}

TEST(ReplayWindow, RefusesADuplicateAndTheRefusalChangesNothing) {
  ReplayWindow w;
  ASSERT_EQ(offer(w, 0), ReplayVerdict::kNewSession);
  ASSERT_EQ(offer(w, 1), ReplayVerdict::kAccepted);
  ASSERT_EQ(offer(w, 3), ReplayVerdict::kAccepted);
  EXPECT_EQ(offer(w, 3), ReplayVerdict::kDuplicate);  // the newest, again
  EXPECT_EQ(offer(w, 1), ReplayVerdict::kDuplicate);  // an older one, again
  EXPECT_EQ(offer(w, 0), ReplayVerdict::kDuplicate);  // the first, again
  EXPECT_EQ(w.highest(), 3u);
  EXPECT_EQ(offer(w, 2), ReplayVerdict::kAccepted);  // the gap is still open
  EXPECT_EQ(offer(w, 2), ReplayVerdict::kDuplicate);
}

TEST(ReplayWindow, RefusesWhatIsOlderThanTheWindow) {
  ReplayWindow w;
  ASSERT_EQ(offer(w, 0), ReplayVerdict::kNewSession);
  for (std::uint64_t s = 1; s <= 200; ++s) ASSERT_EQ(offer(w, s), ReplayVerdict::kAccepted);
  EXPECT_EQ(offer(w, 200 - ReplayWindow::kSize), ReplayVerdict::kTooOld);
  EXPECT_EQ(offer(w, 5), ReplayVerdict::kTooOld);
  EXPECT_EQ(offer(w, 200 - ReplayWindow::kSize + 1), ReplayVerdict::kDuplicate);  // still held
}

TEST(ReplayWindow, ANewNonceIsANewSessionAndTheOldOneCannotComeBack) {
  ReplayWindow w;
  constexpr std::uint64_t kOld = 1, kNew = 2, kThird = 3;
  ASSERT_EQ(offer(w, 0, kOld), ReplayVerdict::kNewSession);
  ASSERT_EQ(offer(w, 1, kOld), ReplayVerdict::kAccepted);
  ASSERT_EQ(offer(w, 3, kOld), ReplayVerdict::kAccepted);  // 2 still open in the window
  // The peer restarted: its sequence starts again at 0, which is no replay in the new session.
  const auto o = w.accept(kNew, 0);
  EXPECT_EQ(o.verdict, ReplayVerdict::kNewSession);
  EXPECT_EQ(o.lost, 1u) << "the old session's 2 never came and never will";
  EXPECT_EQ(offer(w, 1, kNew), ReplayVerdict::kAccepted);
  EXPECT_EQ(offer(w, 0, kNew), ReplayVerdict::kDuplicate);
  // Anything of the session the peer left, even numbers it never used, is refused.
  EXPECT_EQ(offer(w, 2, kOld), ReplayVerdict::kStaleSession);
  EXPECT_EQ(offer(w, 4, kOld), ReplayVerdict::kStaleSession);
  EXPECT_EQ(w.nonce(), kNew);
  EXPECT_EQ(offer(w, 0, kThird), ReplayVerdict::kNewSession);
  EXPECT_EQ(offer(w, 2, kNew), ReplayVerdict::kStaleSession);
  EXPECT_EQ(offer(w, 2, kOld), ReplayVerdict::kStaleSession);
  EXPECT_EQ(w.sessions(), 3u);
  // The first session seen may start anywhere (a receiver that starts after its peer).
  ReplayWindow late;
  EXPECT_EQ(offer(late, 123456, kOld), ReplayVerdict::kNewSession);
  EXPECT_EQ(offer(late, 123457, kOld), ReplayVerdict::kAccepted);
}

TEST(ReplayWindow, RemembersOnlyTheLastSessionsItLeft) {
  ReplayWindow w;
  for (std::uint64_t n = 1; n <= ReplayWindow::kRetiredSessions + 2; ++n)
    ASSERT_EQ(offer(w, 0, n), ReplayVerdict::kNewSession);
  // Sessions 2 .. 17 are remembered; session 1 was forgotten (documented in PROTOCOL.md §9).
  for (std::uint64_t n = 2; n <= ReplayWindow::kRetiredSessions + 1; ++n)
    EXPECT_EQ(offer(w, 1, n), ReplayVerdict::kStaleSession) << n;
  EXPECT_EQ(offer(w, 1, 1), ReplayVerdict::kNewSession);
}

TEST(ReplayWindow, SequenceNumbersNearTheTopNeitherOverflowNorWrap) {
  ReplayWindow w;
  const std::uint64_t top = udp::kLastSeq;
  ASSERT_EQ(offer(w, top - 100), ReplayVerdict::kNewSession);
  EXPECT_EQ(offer(w, top - 1), ReplayVerdict::kAccepted);
  EXPECT_EQ(offer(w, top - 50), ReplayVerdict::kAccepted);
  EXPECT_EQ(offer(w, top), ReplayVerdict::kAccepted);
  EXPECT_EQ(offer(w, top), ReplayVerdict::kDuplicate);
  // Past the last number comes no "next" one: 0 and 1 of the same session are ancient, not new.
  EXPECT_EQ(offer(w, 0), ReplayVerdict::kTooOld);
  EXPECT_EQ(offer(w, 1), ReplayVerdict::kTooOld);
  EXPECT_EQ(offer(w, top - 63), ReplayVerdict::kAccepted);
  EXPECT_EQ(offer(w, top - 64), ReplayVerdict::kTooOld);
  // Only a new session starts again from 0.
  EXPECT_EQ(offer(w, 0, kNonce + 1), ReplayVerdict::kNewSession);
}

TEST(ReplayWindow, AHugeJumpCountsABoundedLossAndMovesTheWindow) {
  ReplayWindow w;
  ASSERT_EQ(offer(w, 0), ReplayVerdict::kNewSession);
  ASSERT_EQ(offer(w, 1), ReplayVerdict::kAccepted);
  // 1 -> 2^63: one jump, of which at most kMaxCountedGap (+ the window) count as lost.
  const auto o = w.accept(kNonce, std::uint64_t{1} << 63);
  EXPECT_EQ(o.verdict, ReplayVerdict::kAccepted);
  EXPECT_LE(o.lost, ReplayWindow::kMaxCountedGap + ReplayWindow::kSize);
  EXPECT_GE(o.lost, ReplayWindow::kMaxCountedGap);
  EXPECT_EQ(offer(w, 2), ReplayVerdict::kTooOld);
  // A jump of exactly the window: the one number between leaves unseen, nothing is skipped.
  ReplayWindow v;
  ASSERT_EQ(offer(v, 10), ReplayVerdict::kNewSession);
  EXPECT_EQ(v.accept(kNonce, 10 + ReplayWindow::kSize).lost, 0u);  // 11..73 still in the window
  EXPECT_EQ(v.accept(kNonce, 11 + 2 * ReplayWindow::kSize).lost, 63u + 1u);
}

// ---- the UDP transport ---------------------------------------------------------------------

TEST(UdpTransport, RoundTripsSingleFramesAndWholeCycles) {
  const std::uint16_t pa = free_port(), pb = free_port();
  auto a = open_transport(udp_uri(pa, pb));
  auto b = open_transport(udp_uri(pb, pa));
  ASSERT_TRUE(a) << a.error().message;
  ASSERT_TRUE(b) << b.error().message;
  EXPECT_FALSE((*a)->fd_enabled());
  EXPECT_FALSE((*a)->is_bus());

  Frame hb = frame(0x010, {1, 0, 0, 0, 0x10, 0x27, 0, 0});
  ASSERT_EQ((*a)->send(hb), IoStatus::kOk);
  Frame got;
  ASSERT_EQ((*b)->receive(got, milliseconds(2000)), IoStatus::kOk);
  expect_same(got, hb);

  // A whole classic state cycle (27 segments) goes as one datagram and arrives in order.
  FullState state;
  state.servos[3].position = 0.5f;
  state.tactile.pressure[10] = 0.25f;
  FrameBatch batch;
  const Layout layout = m3neony_layout(BusMode::kClassic);
  ASSERT_EQ(encode_state(layout, state, 5, batch), Status::kOk);
  ASSERT_EQ((*b)->send(std::span<const Frame>(batch.frames.data(), batch.size)), IoStatus::kOk);
  for (std::size_t i = 0; i < batch.size; ++i) {
    ASSERT_EQ((*a)->receive(got, milliseconds(2000)), IoStatus::kOk) << i;
    expect_same(got, batch.frames[i]);
  }
  EXPECT_EQ((*a)->stats().frames_received, batch.size);
  EXPECT_EQ((*a)->stats().datagrams_received, 1u);
  EXPECT_EQ((*b)->stats().frames_sent, batch.size);
  EXPECT_EQ((*b)->stats().datagrams_lost, 0u);
}

TEST(UdpTransport, CarriesFdFramesOnlyWhenFdIsEnabled) {
  const std::uint16_t pa = free_port(), pb = free_port();
  auto a = open_transport(udp_uri(pa, pb, true));
  auto b = open_transport(udp_uri(pb, pa, true));
  ASSERT_TRUE(a && b);
  EXPECT_TRUE((*a)->fd_enabled());
  FullState state;
  FrameBatch batch;
  ASSERT_EQ(encode_state(m3neony_layout(BusMode::kFd), state, 1, batch), Status::kOk);
  ASSERT_EQ(batch.size, 4u);
  ASSERT_EQ((*a)->send(std::span<const Frame>(batch.frames.data(), batch.size)), IoStatus::kOk);
  Frame got;
  for (std::size_t i = 0; i < batch.size; ++i) {
    ASSERT_EQ((*b)->receive(got, milliseconds(2000)), IoStatus::kOk);
    expect_same(got, batch.frames[i]);
  }
  // A classic transport neither sends FD frames nor delivers them (as SocketCAN without
  // CAN_RAW_FD_FRAMES): the datagram is counted as malformed.
  const std::uint16_t pc = free_port(), pd = free_port();
  auto c = open_transport(udp_uri(pc, pd));
  auto d = open_transport(udp_uri(pd, pc, true));
  ASSERT_TRUE(c && d);
  EXPECT_EQ((*c)->send(batch.frames[0]), IoStatus::kInvalidFrame);
  EXPECT_EQ((*c)->stats().send_errors, 1u);
  ASSERT_EQ((*d)->send(batch.frames[0]), IoStatus::kOk);
  const Frame classic = frame(0x011, {1});
  ASSERT_EQ((*d)->send(classic), IoStatus::kOk);
  ASSERT_EQ((*c)->receive(got, milliseconds(2000)), IoStatus::kOk);
  expect_same(got, classic);
  EXPECT_EQ((*c)->stats().datagrams_malformed, 1u);
}

TEST(UdpTransport, MalformedDatagramsAreCountedAndNeverDelivered) {
  RawSocket peer;  // the test plays the peer, so it can send anything from the right address
  const std::uint16_t local = free_port();
  auto t = open_transport(udp_uri(local, peer.port()));
  ASSERT_TRUE(t) << t.error().message;
  const std::vector<std::vector<std::uint8_t>> garbage{
      {},
      {0x54},
      {'X', 'C', 1, 1, 0, 0, 0, 0, 0x10, 0, 0, 0, 0, 0},
      {'T', 'C', 2, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0},
      {'T', 'C', 2, 1, 1, 0, 0,    0, 0, 0, 0, 0, 0, 0,
       0,   0,   0, 0, 0, 0, 0x10, 0, 0, 0, 0, 8, 1, 2},  // payload cut short
      std::vector<std::uint8_t>(5000, 0x54),              // oversized
  };
  for (const auto& g : garbage) peer.send_to(local, g);
  // Well-formed in other versions of the format: counted apart, with the version seen.
  peer.send_to(local, {'T', 'C', 1, 1, 0, 0, 0, 0, 0x10, 0, 0, 0, 0, 0});
  peer.send_to(local, {'T', 'C', 9, 1, 0, 0, 0, 0, 0x10, 0, 0, 0, 0, 0});
  const Frame good = frame(0x011, {9, 8, 7, 6, 5, 4, 3, 2});
  peer.send_to(local, datagram(0, {good}));
  Frame got;
  ASSERT_EQ((*t)->receive(got, milliseconds(2000)), IoStatus::kOk);
  expect_same(got, good);
  const TransportStats s = (*t)->stats();
  EXPECT_EQ(s.datagrams_malformed, garbage.size());
  EXPECT_EQ(s.datagrams_wrong_version, 2u);
  EXPECT_EQ(s.last_wrong_version, 9);
  EXPECT_EQ(s.datagrams_received, 1u);
  EXPECT_EQ(s.frames_received, 1u);
  EXPECT_EQ(s.peer_sessions, 1u) << "no refused datagram opened a session";
}

TEST(UdpTransport, DatagramsFromAnyoneButThePeerAreCountedAsForeign) {
  RawSocket peer, stranger;
  const std::uint16_t local = free_port();
  auto t = open_transport(udp_uri(local, peer.port()));
  ASSERT_TRUE(t);
  stranger.send_to(local, datagram(0, {frame(0x000, {1, 0, 0, 0})}));
  peer.send_to(local, datagram(0, {frame(0x011, {1})}));
  Frame got;
  ASSERT_EQ((*t)->receive(got, milliseconds(2000)), IoStatus::kOk);
  EXPECT_EQ(got.id, 0x011u);
  EXPECT_EQ((*t)->stats().datagrams_foreign, 1u);
}

TEST(UdpTransport, CountsGapsInThePeersSequenceButNotARestart) {
  RawSocket peer;
  const std::uint16_t local = free_port();
  auto t = open_transport(udp_uri(local, peer.port()));
  ASSERT_TRUE(t);
  // 12..14 never come; then the peer restarts (a new nonce) and counts from 0 again.
  const std::pair<std::uint64_t, std::uint64_t> sent[] = {{kNonce, 10}, {kNonce, 11}, {kNonce, 15},
                                                          {kNonce, 16}, {7, 0},       {7, 1}};
  for (const auto& [nonce, seq] : sent) {
    peer.send_to(local, datagram(seq, {frame(0x011, {static_cast<std::uint8_t>(seq)})}, nonce));
  }
  Frame got;
  for (int i = 0; i < 6; ++i) ASSERT_EQ((*t)->receive(got, milliseconds(2000)), IoStatus::kOk);
  EXPECT_EQ((*t)->stats().datagrams_lost, 3u);  // 12, 13, 14 (when the old session ended)
  EXPECT_EQ((*t)->stats().peer_sessions, 2u);
  EXPECT_EQ((*t)->stats().datagrams_replayed, 0u);
}

TEST(UdpTransport, AOneSequenceJumpDoesNotAddBillionsToTheLossCounter) {
  RawSocket peer;
  const std::uint16_t local = free_port();
  auto t = open_transport(udp_uri(local, peer.port()));
  ASSERT_TRUE(t);
  peer.send_to(local, datagram(1, {frame(0x011, {1})}));
  peer.send_to(local, datagram(std::uint64_t{1} << 40, {frame(0x011, {2})}));
  Frame got;
  for (int i = 0; i < 2; ++i) ASSERT_EQ((*t)->receive(got, milliseconds(2000)), IoStatus::kOk);
  EXPECT_LE((*t)->stats().datagrams_lost, ReplayWindow::kMaxCountedGap + ReplayWindow::kSize);
}

// The case replay protection exists for: the peer's own datagram, sent again from the peer's
// address (someone on the path), is refused and counted, and nothing of it is delivered; the
// same datagram from anyone else is foreign, as before.
TEST(UdpTransport, AReplayedDatagramIsCountedAndNeverDeliveredTwice) {
  RawSocket peer, stranger;
  const std::uint16_t local = free_port();
  auto t = open_transport(udp_uri(local, peer.port()));
  ASSERT_TRUE(t);
  const auto first = datagram(0, {frame(0x100, {1, 2, 3})});
  peer.send_to(local, first);
  for (std::uint64_t s = 1; s <= 100; ++s) peer.send_to(local, datagram(s, {frame(0x011, {})}));
  peer.send_to(local, datagram(100, {frame(0x011, {})}));           // the newest, again
  peer.send_to(local, datagram(80, {frame(0x011, {})}));            // within the window, again
  peer.send_to(local, first);                                       // older than the window
  peer.send_to(local, datagram(0, {frame(0x100, {1, 2, 3})}, 99));  // the peer "restarted"
  peer.send_to(local, datagram(50, {frame(0x011, {})}));            // the session it left
  stranger.send_to(local, first);
  const Frame last = frame(0x012, {0xEE});
  peer.send_to(local, datagram(1, {last}, 99));
  Frame got;
  std::vector<Frame> delivered;
  while (delivered.empty() || delivered.back().id != last.id) {
    ASSERT_EQ((*t)->receive(got, milliseconds(2000)), IoStatus::kOk);
    delivered.push_back(got);
  }
  ASSERT_EQ(delivered.size(), 1u + 100u + 1u + 1u);
  EXPECT_EQ(std::count_if(delivered.begin(), delivered.end(),
                          [](const Frame& f) { return f.id == 0x100; }),
            2)
      << "once in each session";
  const TransportStats s = (*t)->stats();
  EXPECT_EQ(s.datagrams_duplicate, 2u);
  EXPECT_EQ(s.datagrams_too_old, 1u);
  EXPECT_EQ(s.datagrams_stale_session, 1u);
  EXPECT_EQ(s.datagrams_replayed, 4u);
  EXPECT_EQ(s.datagrams_foreign, 1u);
  EXPECT_EQ(s.peer_sessions, 2u);
  EXPECT_EQ(s.datagrams_lost, 0u);
}

TEST(UdpTransport, TwoTransportsAreTwoSessionsAndEachCountsFromZero) {
  RawSocket peer;
  auto a = open_transport(udp_uri(free_port(), peer.port()));
  auto b = open_transport(udp_uri(free_port(), peer.port()));
  ASSERT_TRUE(a && b);
  ASSERT_EQ((*a)->send(frame(0x011, {})), IoStatus::kOk);
  ASSERT_EQ((*b)->send(frame(0x011, {})), IoStatus::kOk);
  udp::Datagram da, db;
  ASSERT_EQ(udp::parse_datagram(peer.receive(), da), udp::DatagramError::kNone);
  ASSERT_EQ(udp::parse_datagram(peer.receive(), db), udp::DatagramError::kNone);
  EXPECT_EQ(da.seq, 0u);
  EXPECT_EQ(db.seq, 0u);
  EXPECT_NE(da.nonce, db.nonce) << "a restarted sender must be told apart from a replay";
}

TEST(UdpTransport, SendsToThePeerInTheDocumentedFormat) {
  RawSocket peer;
  auto t = open_transport(udp_uri(free_port(), peer.port()));
  ASSERT_TRUE(t);
  ASSERT_EQ((*t)->send(frame(0x123, {0xAA, 0xBB})), IoStatus::kOk);
  ASSERT_EQ((*t)->send(frame(0x124, {})), IoStatus::kOk);
  const auto first = peer.receive();
  ASSERT_EQ(first.size(), udp::kHeaderLen + udp::kFrameHeaderLen + 2);
  const std::vector<std::uint8_t> head{'T', 'C', 2, 1};
  EXPECT_EQ(std::vector<std::uint8_t>(first.begin(), first.begin() + 4), head);
  const std::vector<std::uint8_t> seq0{0, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(std::vector<std::uint8_t>(first.begin() + 12, first.begin() + 20), seq0);
  const std::vector<std::uint8_t> body{0x23, 0x01, 0, 0, 0, 2, 0xAA, 0xBB};
  EXPECT_EQ(std::vector<std::uint8_t>(first.begin() + 20, first.end()), body);
  const auto second = peer.receive();
  ASSERT_GE(second.size(), udp::kHeaderLen);
  // The same session (nonce, bytes 4-11) and the next sequence number (bytes 12-19).
  EXPECT_TRUE(std::equal(first.begin() + 4, first.begin() + 12, second.begin() + 4));
  EXPECT_EQ(second[12], 1);
  EXPECT_TRUE(std::all_of(second.begin() + 13, second.begin() + 20, [](auto b) { return b == 0; }));
}

TEST(UdpTransport, ReceiveTimesOutWhenNothingComes) {
  auto t = open_transport(udp_uri(free_port(), free_port()));
  ASSERT_TRUE(t);
  Frame got;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ((*t)->receive(got, milliseconds(50)), IoStatus::kTimeout);
  EXPECT_GE(std::chrono::steady_clock::now() - t0, milliseconds(49));  // not before its time
  EXPECT_EQ((*t)->receive(got, milliseconds(0)), IoStatus::kTimeout);  // a poll
}

TEST(UdpTransport, ABusyPortIsAnErrorNamingIt) {
  RawSocket taken;
  auto t = open_transport(udp_uri(taken.port(), 5000));
  ASSERT_FALSE(t);
  EXPECT_NE(t.error().message.find("bind 127.0.0.1:" + std::to_string(taken.port())),
            std::string::npos)
      << t.error().message;
}

// ---- SocketCAN -------------------------------------------------------------------------------
// On a kernel with AF_CAN and two virtual buses (tests/vm brings them up inside a VM):
//   ip link add dev vcan0 type vcan && ip link set vcan0 mtu 16 up   # classic
//   ip link add dev vcan1 type vcan && ip link set vcan1 mtu 72 up   # CAN FD
// TBT_TEST_SOCKETCAN / TBT_TEST_SOCKETCAN_FD name others. Elsewhere these tests skip, saying why.

std::string classic_bus() {
  const char* v = std::getenv("TBT_TEST_SOCKETCAN");
  return v != nullptr ? v : "vcan0";
}
std::string fd_bus() {
  const char* v = std::getenv("TBT_TEST_SOCKETCAN_FD");
  return v != nullptr ? v : "vcan1";
}

// Opens `interface` (FD frames enabled or not), or says why the test cannot run here.
std::unique_ptr<Transport> open_bus(const std::string& interface, bool fd, std::string& why) {
  auto t = open_transport("socketcan://" + interface + (fd ? "?fd=1" : ""));
  if (t) return std::move(*t);
  if (t.error().code == tbt::ErrorCode::kUnsupported) {
    why = t.error().message;
  } else {
    why = "no usable " + interface + " (" + t.error().message +
          "); create it with: ip link add dev " + interface + " type vcan && ip link set " +
          interface + " mtu " + (fd ? "72" : "16") + " up";
  }
  return nullptr;
}

// The MTU of a network interface (16: classic CAN, 72: CAN FD), 0 if unknown.
int mtu_of(const std::string& interface) {
  std::FILE* f = std::fopen(("/sys/class/net/" + interface + "/mtu").c_str(), "r");
  if (f == nullptr) return 0;
  int mtu = 0;
  if (std::fscanf(f, "%d", &mtu) != 1) mtu = 0;
  std::fclose(f);
  return mtu;
}

#define OPEN_BUS_OR_SKIP(var, interface, fd)     \
  std::string why_##var;                         \
  auto var = open_bus(interface, fd, why_##var); \
  if (!var) GTEST_SKIP() << "SKIPPED: " << why_##var;

TEST(SocketCan, RoundTripOnAClassicBus) {
  OPEN_BUS_OR_SKIP(a, classic_bus(), false);
  OPEN_BUS_OR_SKIP(b, classic_bus(), false);
  EXPECT_TRUE(a->is_bus());
  EXPECT_EQ(a->describe(), "socketcan " + classic_bus() + " (classic)");
  Frame ext = frame(0x1ABCDEF, {9, 8, 7});
  ext.extended = true;
  const std::vector<Frame> frames{frame(0x011, {1, 2, 3, 4, 5, 6, 7, 8}), frame(0x000, {}), ext};
  ASSERT_EQ(a->send(frames), IoStatus::kOk);
  Frame got;
  for (const Frame& f : frames) {
    ASSERT_EQ(b->receive(got, milliseconds(2000)), IoStatus::kOk);
    expect_same(got, f);
  }
  EXPECT_EQ(a->stats().frames_sent, frames.size());
  EXPECT_EQ(b->stats().frames_received, frames.size());
  Frame fd = frame(0x200, {}, true);
  EXPECT_EQ(a->send(fd), IoStatus::kInvalidFrame);  // FD is not enabled on this socket
  EXPECT_EQ(a->stats().send_errors, 1u);
  Frame too_long = frame(0x7FF, {});
  too_long.id = 0x800;  // not an 11-bit id
  EXPECT_EQ(a->send(too_long), IoStatus::kInvalidFrame);
}

// The bridge and the simulator share one bus: neither may read its own frames back (a host
// reading its own HELLO would count it as a wrong direction).
TEST(SocketCan, ASocketDoesNotReceiveItsOwnFrames) {
  OPEN_BUS_OR_SKIP(a, classic_bus(), false);
  OPEN_BUS_OR_SKIP(b, classic_bus(), false);
  const Frame f = frame(0x008, {0x54, 0x62, 1, 0, 0, 22, 90, 0});
  ASSERT_EQ(a->send(f), IoStatus::kOk);
  Frame got;
  ASSERT_EQ(b->receive(got, milliseconds(2000)), IoStatus::kOk);
  expect_same(got, f);
  EXPECT_EQ(a->receive(got, milliseconds(100)), IoStatus::kTimeout);
}

TEST(SocketCan, FdRoundTripOnAnFdBus) {
  OPEN_BUS_OR_SKIP(a, fd_bus(), true);
  OPEN_BUS_OR_SKIP(b, fd_bus(), true);
  ASSERT_EQ(mtu_of(fd_bus()), 72) << fd_bus() << " is not a CAN FD interface";
  EXPECT_TRUE(a->fd_enabled());
  FrameBatch batch;
  ASSERT_EQ(encode_state(m3neony_layout(BusMode::kFd), FullState{}, 3, batch), Status::kOk);
  ASSERT_EQ(batch.size, 4u);
  ASSERT_EQ(a->send(std::span<const Frame>(batch.frames.data(), batch.size)), IoStatus::kOk);
  Frame got;
  for (std::size_t i = 0; i < batch.size; ++i) {
    ASSERT_EQ(b->receive(got, milliseconds(2000)), IoStatus::kOk);
    expect_same(got, batch.frames[i]);
  }
  // Classic frames travel on an FD bus too (the protocol's single-frame messages are classic).
  const Frame hb = frame(0x011, {1, 0, 0, 0, 0x10, 0, 0, 0});
  ASSERT_EQ(a->send(hb), IoStatus::kOk);
  ASSERT_EQ(b->receive(got, milliseconds(2000)), IoStatus::kOk);
  expect_same(got, hb);
  EXPECT_FALSE(got.fd);
}

// The kernel sends FD frames with the bit-rate switch, as the protocol's FD mode requires: read
// back with a raw socket of the test's own.
TEST(SocketCan, FdFramesAreSentWithTheBitRateSwitch) {
  OPEN_BUS_OR_SKIP(a, fd_bus(), true);
  const int raw = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  ASSERT_GE(raw, 0);
  const int on = 1;
  ASSERT_EQ(::setsockopt(raw, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof(on)), 0);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(::if_nametoindex(fd_bus().c_str()));
  ASSERT_EQ(::bind(raw, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  Frame f = frame(0x203, {}, true);
  f.len = 12;
  for (int i = 0; i < 12; ++i) f.data[i] = static_cast<std::uint8_t>(0xA0 + i);
  ASSERT_EQ(a->send(f), IoStatus::kOk);
  pollfd p{raw, POLLIN, 0};
  ASSERT_EQ(::poll(&p, 1, 2000), 1);
  canfd_frame in{};
  ASSERT_EQ(::read(raw, &in, sizeof(in)), static_cast<ssize_t>(CANFD_MTU));
  ::close(raw);
  EXPECT_EQ(in.can_id, 0x203u);
  EXPECT_EQ(in.len, 12);
  EXPECT_NE(in.flags & CANFD_BRS, 0) << "sent without the bit-rate switch";
  EXPECT_EQ(0, std::memcmp(in.data, f.data.data(), 12));
}

// A classic socket on an FD bus sees the classic frames and never an FD one (the kernel keeps
// them from it); an FD socket on a classic bus cannot send FD frames: refused and counted, never
// reported sent.
TEST(SocketCan, ClassicAndFdMeetOnlyWhereBothCan) {
  OPEN_BUS_OR_SKIP(fd_sender, fd_bus(), true);
  OPEN_BUS_OR_SKIP(classic_reader, fd_bus(), false);
  Frame big = frame(0x200, {}, true);
  big.len = 64;
  const Frame small = frame(0x011, {1, 2, 3, 4, 5, 6, 7, 8});
  ASSERT_EQ(fd_sender->send(big), IoStatus::kOk);
  ASSERT_EQ(fd_sender->send(small), IoStatus::kOk);
  Frame got;
  ASSERT_EQ(classic_reader->receive(got, milliseconds(2000)), IoStatus::kOk);
  expect_same(got, small);

  // FD asked for on a classic interface: refused at open, naming the interface and its MTU (it
  // would open, and then every FD frame would fail to send).
  ASSERT_EQ(mtu_of(classic_bus()), 16) << classic_bus() << " is not a classic CAN interface";
  auto fd_on_classic = open_transport("socketcan://" + classic_bus() + "?fd=1");
  ASSERT_FALSE(fd_on_classic);
  EXPECT_EQ(fd_on_classic.error().code, tbt::ErrorCode::kInvalidArgument);
  EXPECT_NE(
      fd_on_classic.error().message.find(classic_bus() + " is not a CAN FD interface (MTU 16"),
      std::string::npos)
      << fd_on_classic.error().message;
}

// Remote and error frames are not part of the protocol: skipped and counted, never delivered.
TEST(SocketCan, RemoteFramesAreCountedAndSkipped) {
  OPEN_BUS_OR_SKIP(t, classic_bus(), false);
  const int raw = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  ASSERT_GE(raw, 0);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(::if_nametoindex(classic_bus().c_str()));
  ASSERT_EQ(::bind(raw, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  can_frame rtr{};
  rtr.can_id = 0x011 | CAN_RTR_FLAG;
  rtr.len = 8;
  ASSERT_EQ(::write(raw, &rtr, sizeof(rtr)), static_cast<ssize_t>(sizeof(rtr)));
  can_frame data{};
  data.can_id = 0x300;
  data.len = 8;
  data.data[0] = 1;
  ASSERT_EQ(::write(raw, &data, sizeof(data)), static_cast<ssize_t>(sizeof(data)));
  ::close(raw);
  Frame got;
  ASSERT_EQ(t->receive(got, milliseconds(2000)), IoStatus::kOk);
  EXPECT_EQ(got.id, 0x300u);
  EXPECT_EQ(got.data[0], 1);
  EXPECT_EQ(t->stats().receive_errors, 1u);
  EXPECT_EQ(t->stats().frames_received, 1u);
}

// A reader that falls behind loses frames in the kernel: each one is counted, none goes unnoticed.
// The reader's receive queue is made as small as the kernel allows; the flood is sent without
// reading, then drained, then one more frame tells the count (the kernel attaches it to a frame).
TEST(SocketCan, FramesTheKernelDropsForASlowReaderAreCounted) {
  OPEN_BUS_OR_SKIP(reader, classic_bus(), false);
  OPEN_BUS_OR_SKIP(writer, classic_bus(), false);
  const int small = 1;  // the kernel raises it to its minimum
  ASSERT_EQ(::setsockopt(reader->native_handle(), SOL_SOCKET, SO_RCVBUF, &small, sizeof(small)), 0);
  constexpr int kFlood = 500;
  std::size_t sent = 0;
  for (int i = 0; i < kFlood; ++i) {
    const Frame f = frame(0x300, {static_cast<std::uint8_t>(i), static_cast<std::uint8_t>(i >> 8)});
    // vcan hands each frame to the readers as it is sent; a full transmit queue refuses it.
    if (writer->send(f) == IoStatus::kOk) ++sent;
  }
  ASSERT_GT(sent, 100u);
  Frame got;
  std::size_t read = 0;
  int last = -1;
  while (reader->receive(got, milliseconds(200)) == IoStatus::kOk) {
    const int index = got.data[0] | (got.data[1] << 8);
    EXPECT_GT(index, last) << "frames come in order, whatever was lost between them";
    last = index;
    ++read;
  }
  EXPECT_LT(read, sent) << "the queue was too large to overflow";
  std::printf("slow reader: %zu frames sent, %zu read before the queue drained\n", sent, read);
  ASSERT_EQ(writer->send(frame(0x301, {0xAA})), IoStatus::kOk);
  ASSERT_EQ(reader->receive(got, milliseconds(2000)), IoStatus::kOk);
  EXPECT_EQ(got.id, 0x301u);
  EXPECT_EQ(reader->stats().frames_received, read + 1);
  EXPECT_EQ(reader->stats().frames_dropped, sent - read)
      << "every frame sent was either read or counted as dropped";
  // Drained, nothing more is lost: the count stays.
  ASSERT_EQ(writer->send(frame(0x302, {})), IoStatus::kOk);
  ASSERT_EQ(reader->receive(got, milliseconds(2000)), IoStatus::kOk);
  EXPECT_EQ(reader->stats().frames_dropped, sent - read);
  EXPECT_EQ(writer->stats().frames_dropped, 0u);
}

// Back-to-back ping-pong through the kernel: every frame arrives, whole and in order. The rate is
// printed (a measurement, not a bound).
TEST(SocketCan, ManyRoundTripsArriveWholeAndInOrder) {
  OPEN_BUS_OR_SKIP(a, fd_bus(), true);
  OPEN_BUS_OR_SKIP(b, fd_bus(), true);
  constexpr int kRounds = 2000;
  std::atomic<bool> echo_ok{true};
  std::thread echo([&] {
    Frame in;
    for (int i = 0; i < kRounds; ++i) {
      if (b->receive(in, milliseconds(5000)) != IoStatus::kOk) {
        echo_ok = false;
        return;
      }
      in.id = 0x011;
      if (b->send(in) != IoStatus::kOk) {
        echo_ok = false;
        return;
      }
    }
  });
  Frame ping = frame(0x010, {}, true);
  ping.len = 64;
  const auto t0 = std::chrono::steady_clock::now();
  int good = 0;
  for (int i = 0; i < kRounds; ++i) {
    std::memcpy(ping.data.data(), &i, sizeof(i));
    ping.data[63] = static_cast<std::uint8_t>(i * 7);
    if (a->send(ping) != IoStatus::kOk) break;
    Frame pong;
    if (a->receive(pong, milliseconds(5000)) != IoStatus::kOk) break;
    int n = -1;
    std::memcpy(&n, pong.data.data(), sizeof(n));
    if (pong.id != 0x011 || !pong.fd || pong.len != 64 || n != i ||
        pong.data[63] != static_cast<std::uint8_t>(i * 7)) {
      ADD_FAILURE() << "round trip " << i << " came back as number " << n;
      break;
    }
    ++good;
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  echo.join();
  EXPECT_TRUE(echo_ok);
  ASSERT_EQ(good, kRounds);
  std::printf(
      "SocketCAN FD round trips (64 B, bit-rate switch, two sockets, two threads): %d in "
      "%.3f s = %.0f/s\n",
      kRounds, s, kRounds / s);
}

TEST(SocketCan, AKernelWithoutCanIsNamedAsSuch) {
  auto t = open_transport("socketcan://" + classic_bus());
  if (t) GTEST_SKIP() << "this kernel has AF_CAN and " << classic_bus();
  // Either the kernel has no CAN, or it has but no such interface; the message says which.
  EXPECT_TRUE(
      t.error().code == tbt::ErrorCode::kUnsupported ||
      (t.error().code == tbt::ErrorCode::kUnavailable &&
       t.error().message.find("no CAN interface '" + classic_bus() + "'") != std::string::npos))
      << t.error().message;
}

}  // namespace

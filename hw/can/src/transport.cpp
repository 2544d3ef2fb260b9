#include "tbt/can/transport.hpp"

#include <arpa/inet.h>

#include <charconv>
#include <cstring>

#include "transports.hpp"

namespace tbt::can {

namespace {

constexpr std::string_view kSocketCanScheme = "socketcan://";
constexpr std::string_view kUdpScheme = "udp://";

bool is_ipv4(const std::string& host) {
  in_addr a{};
  return ::inet_pton(AF_INET, host.c_str(), &a) == 1;
}

// "HOST:PORT" with an IPv4 literal host.
Result<std::pair<std::string, std::uint16_t>> parse_host_port(std::string_view text,
                                                              std::string_view what) {
  const auto colon = text.rfind(':');
  if (colon == std::string_view::npos) {
    return make_error(std::string(what) + " '" + std::string(text) + "' needs HOST:PORT");
  }
  std::string host(text.substr(0, colon));
  const auto port_text = text.substr(colon + 1);
  unsigned port = 0;
  auto [end, ec] = std::from_chars(port_text.data(), port_text.data() + port_text.size(), port);
  if (ec != std::errc() || end != port_text.data() + port_text.size() || port > 65535) {
    return make_error(std::string(what) + " '" + std::string(text) + "': port '" +
                      std::string(port_text) + "' is not a number in 0..65535");
  }
  if (!is_ipv4(host)) {
    return make_error(std::string(what) + " '" + std::string(text) + "': host '" + host +
                      "' is not an IPv4 address (e.g. 127.0.0.1)");
  }
  return std::pair{host, static_cast<std::uint16_t>(port)};
}

}  // namespace

const char* to_string(IoStatus status) {
  switch (status) {
    case IoStatus::kOk:
      return "ok";
    case IoStatus::kTimeout:
      return "timeout";
    case IoStatus::kWouldBlock:
      return "would_block";
    case IoStatus::kInvalidFrame:
      return "invalid_frame";
    case IoStatus::kError:
      return "error";
  }
  return "unknown";
}

TransportStats Transport::stats() const {
  auto get = [](const std::atomic<std::uint64_t>& c) { return c.load(std::memory_order_relaxed); };
  TransportStats s;
  s.frames_sent = get(frames_sent_);
  s.frames_received = get(frames_received_);
  s.send_errors = get(send_errors_);
  s.receive_errors = get(receive_errors_);
  s.frames_dropped = get(frames_dropped_);
  s.datagrams_sent = get(datagrams_sent_);
  s.datagrams_received = get(datagrams_received_);
  s.datagrams_malformed = get(datagrams_malformed_);
  s.datagrams_wrong_version = get(datagrams_wrong_version_);
  s.datagrams_foreign = get(datagrams_foreign_);
  s.datagrams_duplicate = get(datagrams_duplicate_);
  s.datagrams_too_old = get(datagrams_too_old_);
  s.datagrams_stale_session = get(datagrams_stale_session_);
  s.datagrams_replayed = s.datagrams_duplicate + s.datagrams_too_old + s.datagrams_stale_session;
  s.datagrams_lost = get(datagrams_lost_);
  s.peer_sessions = get(peer_sessions_);
  s.last_wrong_version = last_wrong_version_.load(std::memory_order_relaxed);
  return s;
}

Result<TransportUri> parse_transport_uri(std::string_view uri) {
  TransportUri u;
  std::string_view rest;
  if (uri.starts_with(kSocketCanScheme)) {
    u.kind = TransportUri::Kind::kSocketCan;
    rest = uri.substr(kSocketCanScheme.size());
  } else if (uri.starts_with(kUdpScheme)) {
    u.kind = TransportUri::Kind::kUdp;
    rest = uri.substr(kUdpScheme.size());
  } else {
    return make_error("transport '" + std::string(uri) +
                      "': expected socketcan://IFACE[?fd=1] or "
                      "udp://HOST:PORT?peer=HOST:PORT[&fd=1]");
  }
  std::string_view query;
  if (auto q = rest.find('?'); q != std::string_view::npos) {
    query = rest.substr(q + 1);
    rest = rest.substr(0, q);
  }
  bool have_peer = false;
  while (!query.empty()) {
    auto amp = query.find('&');
    auto item = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view{} : query.substr(amp + 1);
    auto eq = item.find('=');
    if (eq == std::string_view::npos) {
      return make_error("transport '" + std::string(uri) + "': parameter '" + std::string(item) +
                        "' needs a value (NAME=VALUE)");
    }
    auto name = item.substr(0, eq);
    auto value = item.substr(eq + 1);
    if (name == "fd") {
      if (value != "0" && value != "1") {
        return make_error("transport '" + std::string(uri) + "': fd must be 0 or 1, not '" +
                          std::string(value) + "'");
      }
      u.fd = value == "1";
    } else if (name == "peer" && u.kind == TransportUri::Kind::kUdp) {
      auto hp = parse_host_port(value, "peer");
      if (!hp) return make_error("transport '" + std::string(uri) + "': " + hp.error().message);
      u.peer_host = hp->first;
      u.peer_port = hp->second;
      if (u.peer_port == 0) {
        return make_error("transport '" + std::string(uri) + "': the peer port cannot be 0");
      }
      have_peer = true;
    } else {
      return make_error("transport '" + std::string(uri) + "': unknown parameter '" +
                        std::string(name) + "'");
    }
  }
  if (u.kind == TransportUri::Kind::kSocketCan) {
    if (rest.empty() || rest.size() > 15 || rest.find('/') != std::string_view::npos) {
      return make_error("transport '" + std::string(uri) +
                        "': needs a network interface name, e.g. socketcan://can0");
    }
    u.interface = std::string(rest);
    return u;
  }
  auto hp = parse_host_port(rest, "local address");
  if (!hp) return make_error("transport '" + std::string(uri) + "': " + hp.error().message);
  u.local_host = hp->first;
  u.local_port = hp->second;
  if (!have_peer) {
    return make_error("transport '" + std::string(uri) +
                      "': needs ?peer=HOST:PORT (where frames are sent)");
  }
  return u;
}

Result<std::unique_ptr<Transport>> open_transport(std::string_view uri) {
  auto parsed = parse_transport_uri(uri);
  if (!parsed) return std::unexpected(parsed.error());
  const std::string text(uri);
  if (parsed->kind == TransportUri::Kind::kSocketCan) return detail::open_socketcan(*parsed, text);
  return detail::open_udp(*parsed, text);
}

namespace detail {
std::string errno_message(const char* what, int err) {
  return std::string(what) + ": " + std::strerror(err);
}
}  // namespace detail

}  // namespace tbt::can

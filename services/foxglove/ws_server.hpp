#pragma once
// The WebSocket side: websocketpp (Debian's libwebsocketpp-dev) on standalone asio, behind an
// interface that names neither. websocketpp 0.8.2 does not compile as C++20 or later (GCC 12
// refuses its constructors and destructors written with template arguments), so ws_server.cpp is
// built as C++17 and this header keeps to C++17 too.
//
// Every handler runs on the server's one thread (run()); post() runs work there from any thread,
// which is how samples from the bus reach the sockets.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace tbt::foxglove {

using ConnectionId = std::uint64_t;

struct Handshake {
  std::string host;         // the Host header
  std::string origin;       // the Origin header; empty when the client sent none
  std::string resource;     // the request path and query
  bool offers_subprotocol;  // the client asked for foxglove.websocket.v1
  std::string remote;       // the peer's address, for the log
};

struct WsHandlers {
  // Empty: accept (the subprotocol is then selected); otherwise the reason, answered 403.
  std::function<std::string(const Handshake&)> validate;
  std::function<void(ConnectionId, const Handshake&)> on_open;
  std::function<void(ConnectionId)> on_close;
  std::function<void(ConnectionId, bool binary, const std::string& payload)> on_message;
};

class WsServer {
 public:
  WsServer(WsHandlers handlers, std::size_t max_message_bytes);
  ~WsServer();
  WsServer(const WsServer&) = delete;
  WsServer& operator=(const WsServer&) = delete;

  // Binds and listens; false with `error` set when it cannot.
  bool listen(const std::string& address, std::uint16_t port, std::string& error);
  std::uint16_t port() const;
  // Runs the handlers until stop(); call from one thread.
  void run();
  // Closes every connection and makes run() return; from any thread.
  void stop();
  void post(std::function<void()> work);

  // On the server's thread only. False when the connection is gone or refused the frame.
  bool send(ConnectionId id, const std::string& payload, bool binary);
  // Bytes queued for the connection and not yet written to its socket.
  std::size_t buffered(ConnectionId id) const;
  void close(ConnectionId id, std::uint16_t code, const std::string& reason);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tbt::foxglove

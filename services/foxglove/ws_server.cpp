// Built as C++17 with ASIO_STANDALONE and _WEBSOCKETPP_CPP11_STL_ (see ws_server.hpp and
// CMakeLists.txt): websocketpp on standalone asio and the standard library, no Boost.
#include "ws_server.hpp"

#include <map>
#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

namespace tbt::foxglove {

using Endpoint = websocketpp::server<websocketpp::config::asio>;
using Hdl = websocketpp::connection_hdl;

struct WsServer::Impl {
  WsHandlers handlers;
  Endpoint endpoint;
  std::map<ConnectionId, Hdl> by_id;
  std::map<Hdl, ConnectionId, std::owner_less<Hdl>> ids;
  ConnectionId next_id = 1;

  Handshake handshake(Endpoint::connection_ptr con) {
    Handshake h;
    h.host = con->get_request_header("Host");
    h.origin = con->get_request_header("Origin");
    h.resource = con->get_resource();
    h.offers_subprotocol = false;
    for (const auto& p : con->get_requested_subprotocols()) {
      if (p == "foxglove.websocket.v1") h.offers_subprotocol = true;
    }
    std::error_code ec;
    const auto remote = con->get_raw_socket().remote_endpoint(ec);
    if (!ec) h.remote = remote.address().to_string() + ":" + std::to_string(remote.port());
    return h;
  }

  Endpoint::connection_ptr connection(ConnectionId id) const {
    const auto it = by_id.find(id);
    if (it == by_id.end()) return nullptr;
    std::error_code ec;
    auto con = const_cast<Endpoint&>(endpoint).get_con_from_hdl(it->second, ec);
    return ec ? nullptr : con;
  }
};

WsServer::WsServer(WsHandlers handlers, std::size_t max_message_bytes) : impl_(new Impl) {
  impl_->handlers = std::move(handlers);
  auto& ep = impl_->endpoint;
  ep.clear_access_channels(websocketpp::log::alevel::all);
  ep.clear_error_channels(websocketpp::log::elevel::all);
  ep.set_error_channels(websocketpp::log::elevel::fatal);
  ep.init_asio();
  ep.set_reuse_addr(true);
  // A frame past the bound closes its connection with 1009 (message too big) before it is
  // buffered whole.
  ep.set_max_message_size(max_message_bytes);
  ep.set_max_http_body_size(64 * 1024);
  ep.set_open_handshake_timeout(5000);
  ep.set_close_handshake_timeout(2000);

  ep.set_validate_handler([this](Hdl hdl) {
    auto con = impl_->endpoint.get_con_from_hdl(hdl);
    const Handshake h = impl_->handshake(con);
    std::string refusal = impl_->handlers.validate ? impl_->handlers.validate(h) : std::string();
    if (refusal.empty() && !h.offers_subprotocol) {
      refusal =
          "this is a Foxglove WebSocket server: ask for the subprotocol foxglove.websocket.v1";
    }
    if (!refusal.empty()) {
      con->set_status(websocketpp::http::status_code::forbidden);
      con->set_body("tbt-foxglove: " + refusal + "\n");
      return false;
    }
    con->select_subprotocol("foxglove.websocket.v1");
    return true;
  });
  ep.set_http_handler([this](Hdl hdl) {
    auto con = impl_->endpoint.get_con_from_hdl(hdl);
    con->set_status(websocketpp::http::status_code::upgrade_required);
    con->set_body(
        "tbt-foxglove: a Foxglove WebSocket server (foxglove.websocket.v1); open it in Foxglove "
        "or Lichtblick as ws://<this address>\n");
  });
  ep.set_open_handler([this](Hdl hdl) {
    const ConnectionId id = impl_->next_id++;
    impl_->by_id[id] = hdl;
    impl_->ids[hdl] = id;
    if (impl_->handlers.on_open) {
      impl_->handlers.on_open(id, impl_->handshake(impl_->endpoint.get_con_from_hdl(hdl)));
    }
  });
  auto closed = [this](Hdl hdl) {
    const auto it = impl_->ids.find(hdl);
    if (it == impl_->ids.end()) return;
    const ConnectionId id = it->second;
    impl_->ids.erase(it);
    impl_->by_id.erase(id);
    if (impl_->handlers.on_close) impl_->handlers.on_close(id);
  };
  ep.set_close_handler(closed);
  ep.set_fail_handler(closed);
  ep.set_message_handler([this](Hdl hdl, Endpoint::message_ptr msg) {
    const auto it = impl_->ids.find(hdl);
    if (it == impl_->ids.end() || !impl_->handlers.on_message) return;
    impl_->handlers.on_message(it->second, msg->get_opcode() == websocketpp::frame::opcode::binary,
                               msg->get_payload());
  });
}

WsServer::~WsServer() = default;

bool WsServer::listen(const std::string& address, std::uint16_t port, std::string& error) {
  std::error_code ec;
  const auto addr = asio::ip::make_address(address, ec);
  if (ec) {
    error = "'" + address + "' is not an IP address";
    return false;
  }
  impl_->endpoint.listen(asio::ip::tcp::endpoint(addr, port), ec);
  if (ec) {
    error = "cannot listen on " + address + ":" + std::to_string(port) + ": " + ec.message();
    return false;
  }
  impl_->endpoint.start_accept(ec);
  if (ec) {
    error = "cannot accept on " + address + ":" + std::to_string(port) + ": " + ec.message();
    return false;
  }
  return true;
}

std::uint16_t WsServer::port() const {
  asio::error_code ec;
  const auto ep = impl_->endpoint.get_local_endpoint(ec);
  return ec ? 0 : ep.port();
}

void WsServer::run() {
  impl_->endpoint.run();
}

void WsServer::stop() {
  post([this] {
    std::error_code ec;
    impl_->endpoint.stop_listening(ec);
    const auto open = impl_->by_id;
    for (const auto& [id, hdl] : open) {
      impl_->endpoint.close(hdl, websocketpp::close::status::going_away, "server stopping", ec);
    }
    // The close handshakes get a moment; then the loop ends whatever is still pending.
    auto timer = std::make_shared<asio::steady_timer>(impl_->endpoint.get_io_service(),
                                                      std::chrono::milliseconds(300));
    timer->async_wait([this, timer](const asio::error_code&) { impl_->endpoint.stop(); });
  });
}

void WsServer::post(std::function<void()> work) {
  asio::post(impl_->endpoint.get_io_service(), std::move(work));
}

bool WsServer::send(ConnectionId id, const std::string& payload, bool binary) {
  auto con = impl_->connection(id);
  if (!con) return false;
  const auto ec = con->send(
      payload, binary ? websocketpp::frame::opcode::binary : websocketpp::frame::opcode::text);
  return !ec;
}

std::size_t WsServer::buffered(ConnectionId id) const {
  auto con = impl_->connection(id);
  return con ? con->get_buffered_amount() : 0;
}

void WsServer::close(ConnectionId id, std::uint16_t code, const std::string& reason) {
  auto con = impl_->connection(id);
  if (!con) return;
  std::error_code ec;
  con->close(code, reason, ec);
}

}  // namespace tbt::foxglove

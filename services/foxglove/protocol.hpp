#pragma once
// The Foxglove WebSocket protocol (ws-protocol v1, subprotocol "foxglove.websocket.v1") as pure
// functions on bytes: what a client may send, parsed and checked whole (every field typed and
// bounded; an error says what and where), and what the server sends. No sockets, no DDS: the
// parser is fuzzed on its own (fuzz/protocol_fuzz.cpp).
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "tbt/core/error.hpp"

namespace tbt::foxglove {

inline constexpr const char* kSubprotocol = "foxglove.websocket.v1";

// Bounds on what one client message may hold (the socket bounds the frame itself).
inline constexpr std::size_t kMaxFrameBytes = 1 << 20;
inline constexpr std::size_t kMaxEntriesPerMessage = 256;
inline constexpr std::size_t kMaxNameBytes = 256;
inline constexpr std::size_t kMaxSchemaBytes = 256 * 1024;
inline constexpr int kMaxJsonDepth = 8;

enum class StatusLevel : int { kInfo = 0, kWarning = 1, kError = 2 };

struct Subscription {
  std::uint32_t id = 0;
  std::uint32_t channel_id = 0;
};
struct SubscribeOp {
  std::vector<Subscription> subscriptions;
};
struct UnsubscribeOp {
  std::vector<std::uint32_t> subscription_ids;
};
// A channel the client offers to publish on (capability clientPublish).
struct ClientChannel {
  std::uint32_t id = 0;
  std::string topic;
  std::string encoding;
  std::string schema_name;
};
struct AdvertiseOp {
  std::vector<ClientChannel> channels;
};
struct UnadvertiseOp {
  std::vector<std::uint32_t> channel_ids;
};
// An op of the protocol this server does not offer (parameters, services, assets, ...): answered
// with a status, not treated as garbage.
struct UnsupportedOp {
  std::string op;
};
using ClientOp =
    std::variant<SubscribeOp, UnsubscribeOp, AdvertiseOp, UnadvertiseOp, UnsupportedOp>;

// A JSON text frame from a client.
Result<ClientOp> parse_client_text(std::string_view text);

// A binary frame from a client: opcode 1, a client channel id, the message (valid while `frame`
// is). Opcode 2 (a service call) is kUnsupported; anything else kInvalidArgument.
struct ClientData {
  std::uint32_t channel_id = 0;
  std::span<const std::uint8_t> payload;
};
Result<ClientData> parse_client_binary(std::span<const std::uint8_t> frame);

// ---- what the server sends --------------------------------------------------------------------

struct Channel {
  std::uint32_t id = 0;
  std::string topic;
  std::string encoding;         // "cdr", "json"
  std::string schema_name;      // the root type
  std::string schema;           // its text
  std::string schema_encoding;  // "omgidl", "ros2msg", "jsonschema"
};

// `metadata`: key/value pairs; `capabilities`: e.g. {"clientPublish"}.
std::string server_info(std::string_view name, const std::vector<std::string>& capabilities,
                        const std::vector<std::string>& supported_encodings,
                        const std::vector<std::pair<std::string, std::string>>& metadata,
                        std::string_view session_id);
std::string advertise(const std::vector<Channel>& channels);
std::string status(StatusLevel level, std::string_view message);

// A messageData frame: opcode 1, subscription id, timestamp (ns), payload; little endian.
void message_data(std::uint32_t subscription_id, std::uint64_t timestamp_ns,
                  std::span<const std::uint8_t> payload, std::string& frame);

}  // namespace tbt::foxglove

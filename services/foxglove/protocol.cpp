#include "protocol.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstring>
#include <limits>

namespace tbt::foxglove {
namespace {

using Json = nlohmann::json;

// A short quote of a bad value for the message.
std::string quote(const Json& j) {
  std::string s = j.dump(-1, ' ', true, Json::error_handler_t::replace);
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return s;
}

// Nesting deeper than any message of the protocol: refused before parsing, so no input can make
// the parser or the document deep.
bool too_deep(std::string_view text) {
  int depth = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth) return true;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return false;
}

Result<std::uint32_t> read_id(const Json& obj, const char* key, const std::string& where) {
  const auto it = obj.find(key);
  if (it == obj.end()) return make_error(where + "." + key + ": missing");
  const bool integer = it->is_number_unsigned() || it->is_number_integer();
  if (!integer || (it->is_number_integer() && it->get<std::int64_t>() < 0) ||
      it->get<std::uint64_t>() > std::numeric_limits<std::uint32_t>::max()) {
    return make_error(where + "." + key + ": must be an integer in [0, 4294967295], not " +
                      quote(*it));
  }
  return static_cast<std::uint32_t>(it->get<std::uint64_t>());
}

Result<std::string> read_string(const Json& obj, const char* key, const std::string& where,
                                std::size_t max_bytes, bool required = true) {
  const auto it = obj.find(key);
  if (it == obj.end()) {
    if (required) return make_error(where + "." + key + ": missing");
    return std::string();
  }
  if (!it->is_string())
    return make_error(where + "." + key + ": must be a string, not " + quote(*it));
  const auto& s = it->get_ref<const std::string&>();
  if (s.size() > max_bytes) {
    return make_error(where + "." + key + ": longer than " + std::to_string(max_bytes) + " bytes");
  }
  return s;
}

// `obj[key]` as an array of 1..kMaxEntriesPerMessage entries.
Result<const Json*> read_array(const Json& obj, const char* key, const std::string& op) {
  const auto it = obj.find(key);
  if (it == obj.end()) return make_error(op + ": " + key + ": missing");
  if (!it->is_array()) return make_error(op + ": " + key + ": must be an array, not " + quote(*it));
  if (it->empty()) return make_error(op + ": " + key + ": empty");
  if (it->size() > kMaxEntriesPerMessage) {
    return make_error(op + ": " + key + ": more than " + std::to_string(kMaxEntriesPerMessage) +
                      " entries");
  }
  return &*it;
}

Result<std::vector<std::uint32_t>> read_ids(const Json& obj, const char* key,
                                            const std::string& op) {
  TBT_TRY(array, read_array(obj, key, op));
  std::vector<std::uint32_t> ids;
  for (std::size_t i = 0; i < array->size(); ++i) {
    const Json& v = (*array)[i];
    const std::string where = op + ": " + key + "[" + std::to_string(i) + "]";
    if (!(v.is_number_unsigned() || (v.is_number_integer() && v.get<std::int64_t>() >= 0)) ||
        v.get<std::uint64_t>() > std::numeric_limits<std::uint32_t>::max()) {
      return make_error(where + ": must be an integer in [0, 4294967295], not " + quote(v));
    }
    ids.push_back(static_cast<std::uint32_t>(v.get<std::uint64_t>()));
  }
  return ids;
}

Result<ClientOp> parse_subscribe(const Json& doc) {
  TBT_TRY(array, read_array(doc, "subscriptions", "subscribe"));
  SubscribeOp op;
  for (std::size_t i = 0; i < array->size(); ++i) {
    const Json& e = (*array)[i];
    const std::string where = "subscribe: subscriptions[" + std::to_string(i) + "]";
    if (!e.is_object()) return make_error(where + ": must be an object, not " + quote(e));
    TBT_TRY(id, read_id(e, "id", where));
    TBT_TRY(channel, read_id(e, "channelId", where));
    op.subscriptions.push_back({id, channel});
  }
  return op;
}

Result<ClientOp> parse_advertise(const Json& doc) {
  TBT_TRY(array, read_array(doc, "channels", "advertise"));
  AdvertiseOp op;
  for (std::size_t i = 0; i < array->size(); ++i) {
    const Json& e = (*array)[i];
    const std::string where = "advertise: channels[" + std::to_string(i) + "]";
    if (!e.is_object()) return make_error(where + ": must be an object, not " + quote(e));
    ClientChannel c;
    TBT_TRY(id, read_id(e, "id", where));
    TBT_TRY(topic, read_string(e, "topic", where, kMaxNameBytes));
    TBT_TRY(encoding, read_string(e, "encoding", where, kMaxNameBytes));
    TBT_TRY(schema_name, read_string(e, "schemaName", where, kMaxNameBytes));
    // Read for its bounds only: the server uses its own schema for a topic of the bus.
    TBT_TRY(schema, read_string(e, "schema", where, kMaxSchemaBytes, false));
    TBT_TRY(schema_encoding, read_string(e, "schemaEncoding", where, kMaxNameBytes, false));
    (void)schema;
    (void)schema_encoding;
    c.id = id;
    c.topic = std::move(topic);
    c.encoding = std::move(encoding);
    c.schema_name = std::move(schema_name);
    op.channels.push_back(std::move(c));
  }
  return op;
}

}  // namespace

Result<ClientOp> parse_client_text(std::string_view text) {
  if (text.size() > kMaxFrameBytes) {
    return make_error("message longer than " + std::to_string(kMaxFrameBytes) + " bytes");
  }
  if (too_deep(text)) {
    return make_error("JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
  }
  const Json doc = Json::parse(text, nullptr, false);
  if (doc.is_discarded()) return make_error("not JSON");
  if (!doc.is_object()) return make_error("must be a JSON object, not " + quote(doc));
  const auto op_it = doc.find("op");
  if (op_it == doc.end()) return make_error("op: missing");
  if (!op_it->is_string()) return make_error("op: must be a string, not " + quote(*op_it));
  const std::string& op = op_it->get_ref<const std::string&>();
  if (op == "subscribe") return parse_subscribe(doc);
  if (op == "unsubscribe") {
    TBT_TRY(ids, read_ids(doc, "subscriptionIds", "unsubscribe"));
    return UnsubscribeOp{std::move(ids)};
  }
  if (op == "advertise") return parse_advertise(doc);
  if (op == "unadvertise") {
    TBT_TRY(ids, read_ids(doc, "channelIds", "unadvertise"));
    return UnadvertiseOp{std::move(ids)};
  }
  static constexpr std::string_view kUnsupported[] = {"getParameters",
                                                      "setParameters",
                                                      "subscribeParameterUpdates",
                                                      "unsubscribeParameterUpdates",
                                                      "subscribeConnectionGraph",
                                                      "unsubscribeConnectionGraph",
                                                      "fetchAsset"};
  if (std::find(std::begin(kUnsupported), std::end(kUnsupported), op) != std::end(kUnsupported)) {
    return UnsupportedOp{op};
  }
  return make_error("op: unknown op " + quote(*op_it));
}

Result<ClientData> parse_client_binary(std::span<const std::uint8_t> frame) {
  if (frame.empty()) return make_error("empty binary message");
  if (frame.size() > kMaxFrameBytes) {
    return make_error("binary message longer than " + std::to_string(kMaxFrameBytes) + " bytes");
  }
  if (frame[0] == 2) {
    return make_error(ErrorCode::kUnsupported, "service calls are not offered by this server");
  }
  if (frame[0] != 1) {
    return make_error("binary message: unknown opcode " + std::to_string(frame[0]));
  }
  if (frame.size() < 5) return make_error("binary message: shorter than its channel id");
  ClientData d;
  d.channel_id = static_cast<std::uint32_t>(frame[1]) | static_cast<std::uint32_t>(frame[2]) << 8 |
                 static_cast<std::uint32_t>(frame[3]) << 16 |
                 static_cast<std::uint32_t>(frame[4]) << 24;
  d.payload = frame.subspan(5);
  return d;
}

std::string server_info(std::string_view name, const std::vector<std::string>& capabilities,
                        const std::vector<std::string>& supported_encodings,
                        const std::vector<std::pair<std::string, std::string>>& metadata,
                        std::string_view session_id) {
  Json j;
  j["op"] = "serverInfo";
  j["name"] = name;
  j["capabilities"] = capabilities;
  if (!supported_encodings.empty()) j["supportedEncodings"] = supported_encodings;
  Json meta = Json::object();
  for (const auto& [k, v] : metadata) meta[k] = v;
  j["metadata"] = std::move(meta);
  j["sessionId"] = session_id;
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

std::string advertise(const std::vector<Channel>& channels) {
  Json list = Json::array();
  for (const auto& c : channels) {
    list.push_back({{"id", c.id},
                    {"topic", c.topic},
                    {"encoding", c.encoding},
                    {"schemaName", c.schema_name},
                    {"schema", c.schema},
                    {"schemaEncoding", c.schema_encoding}});
  }
  return Json{{"op", "advertise"}, {"channels", std::move(list)}}.dump(
      -1, ' ', false, Json::error_handler_t::replace);
}

std::string status(StatusLevel level, std::string_view message) {
  return Json{{"op", "status"}, {"level", static_cast<int>(level)}, {"message", message}}.dump(
      -1, ' ', false, Json::error_handler_t::replace);
}

void message_data(std::uint32_t subscription_id, std::uint64_t timestamp_ns,
                  std::span<const std::uint8_t> payload, std::string& frame) {
  frame.resize(13 + payload.size());
  auto* out = reinterpret_cast<unsigned char*>(frame.data());
  out[0] = 1;
  for (int i = 0; i < 4; ++i) out[1 + i] = static_cast<unsigned char>(subscription_id >> (8 * i));
  for (int i = 0; i < 8; ++i) out[5 + i] = static_cast<unsigned char>(timestamp_ns >> (8 * i));
  if (!payload.empty()) std::memcpy(out + 13, payload.data(), payload.size());
}

}  // namespace tbt::foxglove

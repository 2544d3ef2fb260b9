#include "bridge.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <set>
#include <thread>
#include <variant>

#include "protocol.hpp"
#include "robot_channels.hpp"
#include "tbt/core/text.hpp"
#include "tbt/robot_io/joint_command.hpp"
#include "topic_registry.hpp"
#include "ws_server.hpp"

namespace tbt::foxglove {
namespace {

using Clock = std::chrono::steady_clock;

std::uint64_t now_ns() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::system_clock::now().time_since_epoch())
                                        .count());
}

// The host part of a Host header ("localhost:8765" -> "localhost", "[::1]:8765" -> "::1"), as the
// editor reads it.
std::string host_of(const std::string& header) {
  if (!header.empty() && header[0] == '[') {
    const auto end = header.find(']');
    return end == std::string::npos ? header : header.substr(1, end - 1);
  }
  return header.substr(0, header.find(':'));
}

enum class Kind {
  kBus,         // a topic of the table, its samples forwarded as they are
  kStatic,      // one message, sent to each subscriber when it subscribes
  kTransforms,  // derived from rt/joint_states
  kSkinScene,   // derived from rt/tbt/tactile
};

struct ChannelEntry {
  Channel channel;
  Kind kind = Kind::kBus;
  const recorder::TopicInfo* topic = nullptr;
  std::string encoding_name;  // of the static payload
  std::string payload;        // kStatic: the message; kBus: the latest sample when cached
  std::uint64_t payload_ns = 0;
  bool cache_latest = false;  // a state topic (keep last 1): a late subscriber gets the latest
  std::atomic<int> subscribers{0};
};

struct ClientChannelState {
  std::string topic;
  recorder::RawPublisher* publisher = nullptr;
};

struct Client {
  Handshake handshake;
  std::map<std::uint32_t, std::uint32_t> subscriptions;  // subscription id -> channel id
  std::map<std::uint32_t, ClientChannelState> channels;  // client channel id -> its topic
  bool backed_up = false;
  std::uint64_t dropped = 0;
};

constexpr std::size_t kMaxSubscriptionsPerClient = 1024;
constexpr std::size_t kMaxClientChannels = 32;

}  // namespace

const std::vector<std::string>& publishable_topics() {
  static const std::vector<std::string> names = {topics::kJointCommand.name, topics::kPedal.name,
                                                 topics::kSimTouch.name, topics::kSimControl.name};
  return names;
}

struct Bridge::Impl {
  dds::Participant& participant;
  const robot::Description& robot;
  BridgeOptions options;
  robot_io::JointTable joints;
  std::string session;

  std::vector<std::unique_ptr<ChannelEntry>> channels;  // channel id = index + 1
  int joint_states_channel = -1, tactile_channel = -1, transforms_channel = -1, skin_channel = -1;
  std::map<std::string, std::unique_ptr<recorder::RawPublisher>> publishers;

  std::unique_ptr<WsServer> ws;
  std::thread thread;
  std::vector<std::unique_ptr<recorder::Subscription>> subscriptions;

  // The server thread's own (no lock): clients and their state.
  std::map<ConnectionId, Client> clients;
  Clock::time_point last_transforms{}, last_skin{};
  std::string frame;  // reused for every messageData frame

  std::atomic<std::uint64_t> n_clients{0}, forwarded{0}, dropped{0}, published{0}, refused{0};

  Impl(dds::Participant& p, const robot::Description& r, BridgeOptions o)
      : participant(p), robot(r), options(std::move(o)), joints(robot_io::joint_table(r)) {}

  ChannelEntry& entry(std::uint32_t id) { return *channels[id - 1]; }
  bool has_channel(std::uint32_t id) const { return id >= 1 && id <= channels.size(); }

  std::uint32_t add_channel(Channel c, Kind kind) {
    auto e = std::make_unique<ChannelEntry>();
    c.id = static_cast<std::uint32_t>(channels.size() + 1);
    e->channel = std::move(c);
    e->kind = kind;
    channels.push_back(std::move(e));
    return static_cast<std::uint32_t>(channels.size());
  }

  void build_channels() {
    for (const auto& t : recorder::all_topics()) {
      const auto id =
          add_channel({0, t.name, "cdr", t.type_name, recorder::idl_text(), "omgidl"}, Kind::kBus);
      entry(id).topic = &t;
      entry(id).cache_latest = t.profile == "state";
      if (t.name == topics::kJointStates.name) joint_states_channel = static_cast<int>(id);
      if (t.name == topics::kTactile.name) tactile_channel = static_cast<int>(id);
    }
    std::string urdf;
    if (auto f = std::fopen(robot.urdf_path().c_str(), "rb")) {
      char buf[4096];
      for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) urdf.append(buf, n);
      std::fclose(f);
    }
    auto id = add_channel(
        {0, "/robot_description", "cdr", "std_msgs/msg/String", kStringSchema, "ros2msg"},
        Kind::kStatic);
    entry(id).payload = string_cdr(urdf);
    id = add_channel({0, "/tbt/skin_map", "json", "tbt.SkinMap", skin_map_schema(), "jsonschema"},
                     Kind::kStatic);
    entry(id).payload = skin_map_json(robot);
    transforms_channel = static_cast<int>(add_channel(
        {0, "/tf", "json", "foxglove.FrameTransforms", frame_transforms_schema(), "jsonschema"},
        Kind::kTransforms));
    skin_channel = static_cast<int>(add_channel(
        {0, "/tbt/skin", "json", "foxglove.SceneUpdate", skin_scene_schema(), "jsonschema"},
        Kind::kSkinScene));
  }

  // ---- the handshake: who may connect ------------------------------------------------------

  std::string validate(const Handshake& h) {
    const std::string host = host_of(h.host);
    std::vector<std::string> hosts = {"127.0.0.1", "localhost", "::1"};
    if (options.bind != "0.0.0.0" && options.bind != "::") hosts.push_back(options.bind);
    hosts.insert(hosts.end(), options.allow_hosts.begin(), options.allow_hosts.end());
    std::string refusal;
    if (std::find(hosts.begin(), hosts.end(), host) == hosts.end()) {
      refusal = "the connection is addressed to host '" + to_valid_utf8(h.host) +
                "', not to this server (start it with --allow-host NAME to connect under NAME)";
    } else if (!h.origin.empty() &&
               std::find(options.allow_origins.begin(), options.allow_origins.end(), h.origin) ==
                   options.allow_origins.end()) {
      refusal = "a page at '" + to_valid_utf8(h.origin) +
                "' may not connect (start tbt-foxglove with --allow-origin " +
                to_valid_utf8(h.origin) + " to let it)";
    } else if (clients.size() >= options.max_clients) {
      refusal = "already " + std::to_string(clients.size()) + " clients (the most it serves)";
    }
    if (!refusal.empty()) {
      std::fprintf(stderr, "tbt-foxglove: refused a connection from %s: %s\n", h.remote.c_str(),
                   refusal.c_str());
      std::fflush(stderr);
    }
    return refusal;
  }

  void on_open(ConnectionId id, const Handshake& h) {
    clients[id].handshake = h;
    n_clients = clients.size();
    std::vector<std::string> caps, encodings;
    if (options.allow_publish) {
      caps.push_back("clientPublish");
      encodings.push_back("cdr");
    }
    ws->send(id,
             server_info("tbt-foxglove", caps, encodings,
                         {{"robot", robot.name()},
                          {"robot_fingerprint", std::to_string(robot.fingerprint())},
                          {"idl_version", std::to_string(tbt_msgs::msg::IDL_VERSION)},
                          {"dds_domain", std::to_string(participant.domain_id())},
                          {"client_publish", options.allow_publish ? "on" : "off"}},
                         session),
             false);
    std::vector<Channel> list;
    for (const auto& c : channels) list.push_back(c->channel);
    ws->send(id, advertise(list), false);
    std::fprintf(stderr, "tbt-foxglove: client %s connected (%zu now)\n", h.remote.c_str(),
                 clients.size());
    std::fflush(stderr);
  }

  void on_close(ConnectionId id) {
    const auto it = clients.find(id);
    if (it == clients.end()) return;
    for (const auto& [sub, channel] : it->second.subscriptions) --entry(channel).subscribers;
    std::fprintf(stderr, "tbt-foxglove: client %s left (%llu messages dropped for it)\n",
                 it->second.handshake.remote.c_str(),
                 static_cast<unsigned long long>(it->second.dropped));
    std::fflush(stderr);
    clients.erase(it);
    n_clients = clients.size();
  }

  void refuse(ConnectionId id, const std::string& why, StatusLevel level = StatusLevel::kError) {
    ++refused;
    ws->send(id, status(level, to_valid_utf8(why)), false);
  }

  // ---- what clients send -------------------------------------------------------------------

  void on_message(ConnectionId id, bool binary, const std::string& payload) {
    const auto it = clients.find(id);
    if (it == clients.end()) return;
    Client& client = it->second;
    if (binary) {
      const std::span<const std::uint8_t> bytes(
          reinterpret_cast<const std::uint8_t*>(payload.data()), payload.size());
      auto data = parse_client_binary(bytes);
      if (!data) return refuse(id, data.error().message);
      return on_client_data(id, client, *data);
    }
    auto op = parse_client_text(payload);
    if (!op) return refuse(id, op.error().message);
    std::visit([&](const auto& o) { handle(id, client, o); }, *op);
  }

  void send_to(ConnectionId id, Client& client, std::uint32_t subscription, std::uint64_t ns,
               std::span<const std::uint8_t> bytes) {
    if (ws->buffered(id) > options.max_buffered_bytes) {
      ++client.dropped;
      ++dropped;
      if (!client.backed_up) {
        client.backed_up = true;
        ws->send(id,
                 status(StatusLevel::kWarning,
                        "this client reads slower than the bus publishes: messages are dropped "
                        "until it catches up"),
                 false);
      }
      return;
    }
    client.backed_up = false;
    message_data(subscription, ns, bytes, frame);
    if (ws->send(id, frame, true)) ++forwarded;
  }

  static std::span<const std::uint8_t> bytes_of(const std::string& s) {
    return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
  }

  void handle(ConnectionId id, Client& client, const SubscribeOp& op) {
    // Checked whole first: a message with one bad entry subscribes to nothing.
    std::set<std::uint32_t> ids;
    for (const auto& s : op.subscriptions) {
      if (!has_channel(s.channel_id)) {
        return refuse(id, "subscribe: channel " + std::to_string(s.channel_id) +
                              " is not advertised (nothing subscribed)");
      }
      if (client.subscriptions.count(s.id) || !ids.insert(s.id).second) {
        return refuse(id, "subscribe: subscription id " + std::to_string(s.id) +
                              " is already in use (nothing subscribed)");
      }
    }
    if (client.subscriptions.size() + op.subscriptions.size() > kMaxSubscriptionsPerClient) {
      return refuse(id, "subscribe: more than " + std::to_string(kMaxSubscriptionsPerClient) +
                            " subscriptions (nothing subscribed)");
    }
    for (const auto& s : op.subscriptions) {
      client.subscriptions[s.id] = s.channel_id;
      ChannelEntry& e = entry(s.channel_id);
      ++e.subscribers;
      if (!e.payload.empty()) {
        send_to(id, client, s.id, e.kind == Kind::kStatic ? now_ns() : e.payload_ns,
                bytes_of(e.payload));
      }
    }
  }

  void handle(ConnectionId id, Client& client, const UnsubscribeOp& op) {
    for (const auto sub : op.subscription_ids) {
      const auto it = client.subscriptions.find(sub);
      if (it == client.subscriptions.end()) {
        refuse(id, "unsubscribe: no subscription " + std::to_string(sub), StatusLevel::kWarning);
        continue;
      }
      --entry(it->second).subscribers;
      client.subscriptions.erase(it);
    }
  }

  void handle(ConnectionId id, Client& client, const AdvertiseOp& op) {
    if (!options.allow_publish) {
      return refuse(id,
                    "advertise: client publishing is off (tbt-foxglove --allow-publish turns it "
                    "on); nothing advertised");
    }
    std::set<std::uint32_t> ids;
    for (const auto& c : op.channels) {
      const auto& allowed = publishable_topics();
      if (std::find(allowed.begin(), allowed.end(), c.topic) == allowed.end()) {
        std::string list;
        for (const auto& t : allowed) list += (list.empty() ? "" : ", ") + t;
        return refuse(id, "advertise: clients may not publish on '" + c.topic + "' (only on " +
                              list + "); nothing advertised");
      }
      const auto* t = recorder::find_topic(c.topic);
      if (c.encoding != "cdr") {
        return refuse(id, "advertise: " + c.topic + ": encoding must be cdr, not '" + c.encoding +
                              "'; nothing advertised");
      }
      if (c.schema_name != t->type_name) {
        return refuse(id, "advertise: " + c.topic + ": schemaName must be " + t->type_name +
                              ", not '" + c.schema_name + "'; nothing advertised");
      }
      if (client.channels.count(c.id) || !ids.insert(c.id).second) {
        return refuse(id, "advertise: client channel " + std::to_string(c.id) +
                              " is already advertised; nothing advertised");
      }
    }
    if (client.channels.size() + op.channels.size() > kMaxClientChannels) {
      return refuse(id, "advertise: more than " + std::to_string(kMaxClientChannels) +
                            " client channels; nothing advertised");
    }
    for (const auto& c : op.channels) {
      client.channels[c.id] = {c.topic, publishers.at(c.topic).get()};
    }
  }

  void handle(ConnectionId id, Client& client, const UnadvertiseOp& op) {
    for (const auto c : op.channel_ids) {
      if (client.channels.erase(c) == 0) {
        refuse(id, "unadvertise: no client channel " + std::to_string(c), StatusLevel::kWarning);
      }
    }
  }

  void handle(ConnectionId id, Client&, const UnsupportedOp& op) {
    refuse(id, op.op +
                   ": not offered by this server (it advertises topics and, when started "
                   "with --allow-publish, takes messages; no parameters, services or assets)");
  }

  void on_client_data(ConnectionId id, Client& client, const ClientData& data) {
    if (!options.allow_publish) {
      return refuse(id,
                    "message: client publishing is off (tbt-foxglove --allow-publish turns "
                    "it on); not published");
    }
    const auto it = client.channels.find(data.channel_id);
    if (it == client.channels.end()) {
      return refuse(id, "message: client channel " + std::to_string(data.channel_id) +
                            " is not advertised; not published");
    }
    const std::string& topic = it->second.topic;
    if (topic == topics::kJointCommand.name) {
      // The robot side's own check against this robot's joints, before the bus sees it.
      tbt_msgs::msg::dds_::JointCommand_ command;
      auto decoded =
          recorder::decode_cdr<tbt_msgs::msg::dds_::JointCommand_PubSubType>(data.payload, command);
      if (!decoded) return refuse(id, topic + ": " + decoded.error().message + "; not published");
      if (auto r = robot_io::parse_command(command, joints); !r) {
        return refuse(id, topic + ": " + r.error().message + "; not published");
      }
    }
    if (auto r = it->second.publisher->publish(data.payload); !r) {
      return refuse(id, topic + ": " + r.error().message + "; not published");
    }
    ++published;
  }

  // ---- what the bus publishes --------------------------------------------------------------

  // On a middleware thread: copied and handed to the server's thread, unless nobody wants it.
  void on_bus_sample(std::uint32_t channel, const recorder::RawSample& s) {
    ChannelEntry& e = entry(channel);
    const bool derived = (static_cast<int>(channel) == joint_states_channel &&
                          entry(static_cast<std::uint32_t>(transforms_channel)).subscribers > 0) ||
                         (static_cast<int>(channel) == tactile_channel &&
                          entry(static_cast<std::uint32_t>(skin_channel)).subscribers > 0);
    if (e.subscribers == 0 && !e.cache_latest && !derived) return;
    auto bytes =
        std::make_shared<std::string>(reinterpret_cast<const char*>(s.cdr.data()), s.cdr.size());
    const std::uint64_t ns = s.source_time_ns;
    ws->post([this, channel, ns, bytes] { forward(channel, ns, *bytes); });
  }

  void forward(std::uint32_t channel, std::uint64_t ns, const std::string& bytes) {
    ChannelEntry& e = entry(channel);
    if (e.cache_latest) {
      e.payload = bytes;
      e.payload_ns = ns;
    }
    if (e.subscribers > 0) send_all(channel, ns, bytes_of(bytes));
    const auto now = Clock::now();
    const auto period = std::chrono::duration<double>(1.0 / options.derived_rate_hz);
    if (static_cast<int>(channel) == joint_states_channel) {
      const auto tf = static_cast<std::uint32_t>(transforms_channel);
      if (entry(tf).subscribers > 0 && now - last_transforms >= period) {
        sensor_msgs::msg::dds_::JointState_ m;
        if (recorder::decode_cdr<sensor_msgs::msg::dds_::JointState_PubSubType>(bytes_of(bytes),
                                                                                m)) {
          last_transforms = now;
          send_all(tf, ns, bytes_of(frame_transforms_json(robot, m.name(), m.position(), ns)));
        }
      }
    } else if (static_cast<int>(channel) == tactile_channel) {
      const auto sk = static_cast<std::uint32_t>(skin_channel);
      if (entry(sk).subscribers > 0 && now - last_skin >= period) {
        tbt_msgs::msg::dds_::TactileFrame_ m;
        if (recorder::decode_cdr<tbt_msgs::msg::dds_::TactileFrame_PubSubType>(bytes_of(bytes),
                                                                               m)) {
          last_skin = now;
          send_all(sk, ns, bytes_of(skin_scene_json(robot, m.pressure(), ns)));
        }
      }
    }
  }

  void send_all(std::uint32_t channel, std::uint64_t ns, std::span<const std::uint8_t> bytes) {
    for (auto& [id, client] : clients) {
      for (const auto& [sub, ch] : client.subscriptions) {
        if (ch == channel) send_to(id, client, sub, ns, bytes);
      }
    }
  }
};

Bridge::Bridge(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Result<std::unique_ptr<Bridge>> Bridge::start(dds::Participant& participant,
                                              const robot::Description& robot,
                                              BridgeOptions options) {
  auto impl = std::make_unique<Impl>(participant, robot, std::move(options));
  Impl* self = impl.get();
  self->session = std::to_string(now_ns());
  self->build_channels();
  if (self->options.allow_publish) {
    for (const auto& name : publishable_topics()) {
      auto p = recorder::find_topic(name)->publisher(participant);
      if (!p) return std::unexpected(p.error());
      self->publishers[name] = std::move(*p);
    }
  }
  WsHandlers h;
  h.validate = [self](const Handshake& hs) { return self->validate(hs); };
  h.on_open = [self](ConnectionId id, const Handshake& hs) { self->on_open(id, hs); };
  h.on_close = [self](ConnectionId id) { self->on_close(id); };
  h.on_message = [self](ConnectionId id, bool binary, const std::string& payload) {
    self->on_message(id, binary, payload);
  };
  self->ws = std::make_unique<WsServer>(std::move(h), kMaxFrameBytes);
  std::string error;
  if (!self->ws->listen(self->options.bind, self->options.port, error)) {
    return make_error(ErrorCode::kUnavailable, error);
  }
  for (std::uint32_t id = 1; id <= self->channels.size(); ++id) {
    const auto* topic = self->entry(id).topic;
    if (topic == nullptr) continue;
    auto s = topic->subscribe(
        participant, [self, id](const recorder::RawSample& raw) { self->on_bus_sample(id, raw); });
    if (!s) return std::unexpected(s.error());
    self->subscriptions.push_back(std::move(*s));
  }
  self->thread = std::thread([self] { self->ws->run(); });
  return std::unique_ptr<Bridge>(new Bridge(std::move(impl)));
}

Bridge::~Bridge() {
  if (!impl_) return;
  impl_->subscriptions.clear();  // no more samples posted
  impl_->ws->stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

std::uint16_t Bridge::port() const {
  return impl_->ws->port();
}

Bridge::Counters Bridge::counters() const {
  return {impl_->n_clients.load(), impl_->forwarded.load(), impl_->dropped.load(),
          impl_->published.load(), impl_->refused.load()};
}

}  // namespace tbt::foxglove

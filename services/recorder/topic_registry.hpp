#pragma once
// Every topic of the table (common/dds topics.hpp) as raw CDR bytes: the recorder subscribes to
// each and stores the serialized sample exactly as Fast DDS encodes it (encapsulation header
// included), and replays bytes back as typed samples. One template instead of a copy per type.
#include <chrono>
#include <cstring>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "message_check.hpp"
#include "tbt/dds/participant.hpp"
#include "tbt/dds/topics.hpp"

namespace tbt::recorder {

struct RawSample {
  std::span<const std::uint8_t> cdr;  // valid during the callback only
  std::uint64_t source_time_ns;
  std::array<std::uint8_t, 16> writer;  // GUID of the writer that sent it
  std::uint64_t sequence;               // that writer's sequence number: gaps are lost samples
};
using RawCallback = std::function<void(const RawSample&)>;

// Type-erased handles, kept alive by the caller.
struct Subscription {
  virtual ~Subscription() = default;
};
struct RawPublisher {
  virtual ~RawPublisher() = default;
  // Publishes `cdr` as a typed sample once it has passed check_message (message_check.hpp):
  // kInvalidArgument (nothing published) when it does not decode as this topic's type or holds
  // implausible values, kUnavailable when the middleware refused it.
  virtual Result<void> publish(std::span<const std::uint8_t> cdr) = 0;
  virtual std::size_t matched() const = 0;
  // Waits, up to `timeout`, until every reliable reader has acknowledged what was published.
  virtual void wait_for_acknowledgments(std::chrono::milliseconds timeout) = 0;
};

struct TopicInfo {
  std::string name;       // e.g. rt/tbt/tactile
  std::string type_name;  // fully qualified IDL name, e.g. tbt_msgs::msg::dds_::TactileFrame_
  std::string profile;
  std::function<Result<std::unique_ptr<Subscription>>(dds::Participant&, RawCallback)> subscribe;
  std::function<Result<std::unique_ptr<RawPublisher>>(dds::Participant&)> publisher;
  // check_message on this topic's type: what play asks of a message, without publishing it.
  std::function<Result<void>(std::span<const std::uint8_t>)> check;
};

const std::vector<TopicInfo>& all_topics();
const TopicInfo* find_topic(const std::string& name);

// All of TbT's IDL, one text (preprocessor lines removed) holding every type: the schema data
// MCAP readers parse with their OMG IDL parser, the root type named by the schema.
const std::string& idl_text();

namespace detail {

template <class Spec>
struct TypedSubscription : Subscription {
  std::unique_ptr<dds::Reader<Spec>> reader;
};

template <class Spec>
struct TypedPublisher : RawPublisher {
  std::unique_ptr<dds::Writer<Spec>> writer;
  typename Spec::Type sample;
  Result<void> publish(std::span<const std::uint8_t> cdr) override {
    if (auto r = check_message<typename Spec::PubSubType>(cdr, sample); !r) return r;
    if (!writer->write(sample))
      return make_error(ErrorCode::kUnavailable, "the middleware refused the sample");
    return {};
  }
  std::size_t matched() const override { return writer->matched(); }
  void wait_for_acknowledgments(std::chrono::milliseconds timeout) override {
    const auto ms = timeout.count();
    (void)writer->raw()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(
        static_cast<std::int32_t>(ms / 1000), static_cast<std::uint32_t>(ms % 1000) * 1000000U));
  }
};

template <class Spec>
TopicInfo make_info(const Spec& spec) {
  TopicInfo t;
  t.name = spec.name;
  t.type_name = typename Spec::PubSubType().getName();
  t.profile = spec.profile;
  t.subscribe = [&spec](dds::Participant& p,
                        RawCallback cb) -> Result<std::unique_ptr<Subscription>> {
    auto s = std::make_unique<TypedSubscription<Spec>>();
    // The serializer and its buffer are reused: no allocation per sample once it is big enough.
    auto ps = std::make_shared<typename Spec::PubSubType>();
    auto payload = std::make_shared<eprosima::fastrtps::rtps::SerializedPayload_t>(4096);
    auto r = p.make_reader(spec, [cb, ps, payload](const typename Spec::Type& sample,
                                                   const eprosima::fastdds::dds::SampleInfo& info) {
      auto* data = const_cast<typename Spec::Type*>(&sample);
      const auto need = ps->getSerializedSizeProvider(data)();
      if (payload->max_size < need) payload->reserve(need);
      payload->length = 0;
      payload->pos = 0;
      if (!ps->serialize(data, payload.get())) return;
      RawSample raw;
      raw.cdr = {payload->data, payload->length};
      raw.source_time_ns =
          static_cast<std::uint64_t>(info.source_timestamp.seconds()) * 1000000000ULL +
          info.source_timestamp.nanosec();
      const auto& g = info.sample_identity.writer_guid();
      std::memcpy(raw.writer.data(), g.guidPrefix.value, 12);
      std::memcpy(raw.writer.data() + 12, g.entityId.value, 4);
      raw.sequence = info.sample_identity.sequence_number().to64long();
      cb(raw);
    });
    if (!r) return std::unexpected(r.error());
    s->reader = std::move(*r);
    return std::unique_ptr<Subscription>(std::move(s));
  };
  t.publisher = [&spec](dds::Participant& p) -> Result<std::unique_ptr<RawPublisher>> {
    auto w = p.make_writer(spec);
    if (!w) return std::unexpected(w.error());
    auto pub = std::make_unique<TypedPublisher<Spec>>();
    pub->writer = std::move(*w);
    return std::unique_ptr<RawPublisher>(std::move(pub));
  };
  t.check = [](std::span<const std::uint8_t> cdr) -> Result<void> {
    typename Spec::Type sample;
    return check_message<typename Spec::PubSubType>(cdr, sample);
  };
  return t;
}

}  // namespace detail
}  // namespace tbt::recorder

#pragma once
// The small DDS layer every TbT process uses: one participant per process, typed writers and
// readers, QoS by profile name from the one Fast DDS XML file (deploy/dds/profiles.xml).
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>

#include "tbt/core/error.hpp"
#include "tbt/dds/security.hpp"
#include "tbt/dds/topics.hpp"

namespace tbt::dds {

struct ParticipantOptions {
  // -1: from $TBT_DOMAIN_ID, else 0.
  int domain_id = -1;
  // Empty: from $TBT_DDS_PROFILES, else the build's deploy/dds/profiles.xml.
  std::string profiles_file;
  // Participant name shown by discovery tools, e.g. "tbt-sim".
  std::string name = "tbt";
  // DDS Security (deploy/README.md, "DDS security"). Empty: from $TBT_SECURITY_KEYSTORE when
  // `security_from_environment`; still empty: an unsecured participant. A secure participant
  // that cannot use its enclave is refused, naming the file.
  std::string security_keystore;
  // Empty: $TBT_SECURITY_ENCLAVE (when `security_from_environment`), else `name`.
  std::string security_enclave;
  // False: only the fields above count (tests making unsecured participants beside secure ones).
  bool security_from_environment = true;
};

// The domain id a process uses when not told otherwise: $TBT_DOMAIN_ID or 0.
Result<int> default_domain_id();
// The profiles file a process loads when not told otherwise.
std::string default_profiles_file();
// The security the options ask for (keystore and enclave), from the options and the
// environment; nullopt: none.
std::optional<SecuritySettings> security_settings(const ParticipantOptions& options);

// Loads a profiles file and checks that every QoS profile TbT's topics name is in it, for both
// writers and readers. Returns the list of profile names found.
Result<std::vector<std::string>> load_profiles(const std::string& path);

class Participant;

// Which participant (process) an endpoint belongs to: the 12-byte prefix of its GUID.
using ParticipantKey = std::array<std::uint8_t, 12>;
// The participant of the writer that sent a sample.
ParticipantKey participant_of(const eprosima::fastdds::dds::SampleInfo& info);
ParticipantKey participant_of(const eprosima::fastdds::dds::InstanceHandle_t& endpoint);

namespace detail {
// The readers a writer is matched with, by GUID, kept from the matched events. (Fast DDS 2.9
// answers DataWriter::get_matched_subscriptions with "unsupported".)
class MatchedReaders : public eprosima::fastdds::dds::DataWriterListener {
 public:
  void on_publication_matched(eprosima::fastdds::dds::DataWriter*,
                              const eprosima::fastdds::dds::PublicationMatchedStatus& s) override;
  bool any_of(const ParticipantKey& participant) const;

 private:
  mutable std::mutex mutex_;
  std::multiset<ParticipantKey> readers_;  // the participant of each matched reader
};
}  // namespace detail

template <class Spec>
class Writer {
 public:
  using Type = typename Spec::Type;
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;
  ~Writer();

  // Returns false when the middleware refused the sample (e.g. resources exhausted).
  // A reader of the topic in this process gets the sample inside write(), on the caller's
  // thread (Fast DDS's intraprocess delivery): never write while holding a lock that one of this
  // process's reader callbacks takes, or the two wait for each other.
  bool write(const Type& sample) { return writer_->write(const_cast<Type*>(&sample)); }
  std::size_t matched() const;
  // Waits until at least `count` readers match; false on timeout.
  bool wait_for_matched(std::size_t count, std::chrono::milliseconds timeout) const;
  // Whether a reader of `participant` is matched. A reader of a process that died unseen still
  // counts in matched() until its lease ends; this asks about one particular process.
  bool matched_in(const ParticipantKey& participant) const {
    return matched_readers_.any_of(participant);
  }
  bool wait_for_matched_in(const ParticipantKey& participant,
                           std::chrono::milliseconds timeout) const;
  eprosima::fastdds::dds::DataWriter* raw() const { return writer_; }

 private:
  friend class Participant;
  explicit Writer(Participant& p) : participant_(p) {}
  Participant& participant_;
  detail::MatchedReaders matched_readers_;  // outlives writer_: deleted in ~Writer
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
};

// A reader that hands every sample to a callback, on the middleware's thread. The callback must
// be quick and must not block on this reader.
template <class Spec>
class Reader {
 public:
  using Type = typename Spec::Type;
  using Callback = std::function<void(const Type&, const eprosima::fastdds::dds::SampleInfo&)>;
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;
  ~Reader();

  std::size_t matched() const;
  bool wait_for_matched(std::size_t count, std::chrono::milliseconds timeout) const;
  // Writers matched since the reader was made, those gone included: a restarted peer's new writer
  // shows here at once, while its killed predecessor counts in matched() until its lease ends.
  std::size_t matched_total() const;

  // Hands what the reader holds now to the callback, on the caller's thread, and returns how many
  // samples that was. A reliable sample is acknowledged to its writer once it is in the reader's
  // history, which can be before the listener runs; a process that must act on everything
  // acknowledged so far (tbt-sim before a lock-step STEP) takes it first. The listener may be
  // delivering at the same moment (no lock is shared with it: DDS holds its reader's lock while
  // the listener runs, so one would deadlock), so the callback must be thread-safe and must not
  // rely on the order between the two threads (SampleInfo's source_timestamp gives it).
  std::size_t take_pending() {
    return Listener::take_all(reader_, pending_sample_, listener_->callback());
  }

 private:
  friend class Participant;
  class Listener : public eprosima::fastdds::dds::DataReaderListener {
   public:
    explicit Listener(Callback cb) : callback_(std::move(cb)) {}
    void on_data_available(eprosima::fastdds::dds::DataReader* reader) override {
      take_all(reader, sample_, callback_);
    }
    const Callback& callback() const { return callback_; }
    static std::size_t take_all(eprosima::fastdds::dds::DataReader* reader, Type& sample,
                                const Callback& callback) {
      std::size_t n = 0;
      eprosima::fastdds::dds::SampleInfo info;
      while (reader->take_next_sample(&sample, &info) ==
             eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
        if (info.valid_data) {
          callback(sample, info);
          ++n;
        }
      }
      return n;
    }

   private:
    Callback callback_;
    Type sample_;  // reused: no allocation per sample once sequences reached their size
  };
  Reader(Participant& p, std::unique_ptr<Listener> l) : participant_(p), listener_(std::move(l)) {}
  Participant& participant_;
  std::unique_ptr<Listener> listener_;
  Type pending_sample_;  // take_pending()'s own: the listener's may be in use at the same time
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
};

class Participant {
 public:
  static Result<std::unique_ptr<Participant>> create(ParticipantOptions options = {});
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;
  ~Participant();

  int domain_id() const { return domain_id_; }
  const std::string& name() const { return name_; }
  // The enclave whose identity and permissions this participant uses; empty when unsecured.
  const std::string& enclave() const { return enclave_; }
  bool secure() const { return !enclave_.empty(); }
  // This participant's key, as participant_of() names it in other processes.
  ParticipantKey key() const;

  // Writers and readers with the QoS profile of the topic's spec (or `profile` when given).
  template <class Spec>
  Result<std::unique_ptr<Writer<Spec>>> make_writer(const Spec& spec, std::string profile = {});
  template <class Spec>
  Result<std::unique_ptr<Reader<Spec>>> make_reader(const Spec& spec,
                                                    typename Reader<Spec>::Callback callback,
                                                    std::string profile = {});

  eprosima::fastdds::dds::DomainParticipant* raw() const { return participant_; }

 private:
  template <class Spec>
  friend class Writer;
  template <class Spec>
  friend class Reader;
  Participant() = default;
  Result<eprosima::fastdds::dds::Topic*> topic(
      const std::string& name, const std::string& type,
      const std::function<eprosima::fastdds::dds::TypeSupport()>& make_type);
  void delete_writer(eprosima::fastdds::dds::DataWriter* w);
  void delete_reader(eprosima::fastdds::dds::DataReader* r);
  // Why an entity could not be created, for the error message.
  std::string refusal_hint(const char* topic, const std::string& profile, bool writer) const;

  int domain_id_ = 0;
  std::string name_;
  std::string enclave_;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::mutex mutex_;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
};

// ---- implementation of the templates -------------------------------------------------------

namespace detail {
bool wait_until(const std::function<bool()>& done, std::chrono::milliseconds timeout);
}

template <class Spec>
Writer<Spec>::~Writer() {
  participant_.delete_writer(writer_);
}

template <class Spec>
std::size_t Writer<Spec>::matched() const {
  eprosima::fastdds::dds::PublicationMatchedStatus status;
  writer_->get_publication_matched_status(status);
  return static_cast<std::size_t>(status.current_count);
}

template <class Spec>
bool Writer<Spec>::wait_for_matched(std::size_t count, std::chrono::milliseconds timeout) const {
  return detail::wait_until([&] { return matched() >= count; }, timeout);
}

template <class Spec>
Reader<Spec>::~Reader() {
  participant_.delete_reader(reader_);
}

template <class Spec>
bool Writer<Spec>::wait_for_matched_in(const ParticipantKey& participant,
                                       std::chrono::milliseconds timeout) const {
  return detail::wait_until([&] { return matched_in(participant); }, timeout);
}

template <class Spec>
std::size_t Reader<Spec>::matched() const {
  eprosima::fastdds::dds::SubscriptionMatchedStatus status;
  reader_->get_subscription_matched_status(status);
  return static_cast<std::size_t>(status.current_count);
}

template <class Spec>
std::size_t Reader<Spec>::matched_total() const {
  eprosima::fastdds::dds::SubscriptionMatchedStatus status;
  reader_->get_subscription_matched_status(status);
  return static_cast<std::size_t>(status.total_count);
}

template <class Spec>
bool Reader<Spec>::wait_for_matched(std::size_t count, std::chrono::milliseconds timeout) const {
  return detail::wait_until([&] { return matched() >= count; }, timeout);
}

template <class Spec>
Result<std::unique_ptr<Writer<Spec>>> Participant::make_writer(const Spec& spec,
                                                               std::string profile) {
  using PubSub = typename Spec::PubSubType;
  auto t = topic(spec.name, PubSub().getName(),
                 [] { return eprosima::fastdds::dds::TypeSupport(new PubSub()); });
  if (!t) return std::unexpected(t.error());
  if (profile.empty()) profile = spec.profile;
  auto writer = std::unique_ptr<Writer<Spec>>(new Writer<Spec>(*this));
  writer->writer_ = publisher_->create_datawriter_with_profile(
      *t, profile, &writer->matched_readers_,
      eprosima::fastdds::dds::StatusMask::publication_matched());
  if (writer->writer_ == nullptr) {
    return make_error(refusal_hint(spec.name, profile, true));
  }
  return writer;
}

template <class Spec>
Result<std::unique_ptr<Reader<Spec>>> Participant::make_reader(
    const Spec& spec, typename Reader<Spec>::Callback callback, std::string profile) {
  using PubSub = typename Spec::PubSubType;
  auto t = topic(spec.name, PubSub().getName(),
                 [] { return eprosima::fastdds::dds::TypeSupport(new PubSub()); });
  if (!t) return std::unexpected(t.error());
  if (profile.empty()) profile = spec.profile;
  auto listener = std::make_unique<typename Reader<Spec>::Listener>(std::move(callback));
  auto reader = std::unique_ptr<Reader<Spec>>(new Reader<Spec>(*this, std::move(listener)));
  reader->reader_ = subscriber_->create_datareader_with_profile(
      *t, profile, reader->listener_.get(), eprosima::fastdds::dds::StatusMask::data_available());
  if (reader->reader_ == nullptr) {
    reader->listener_.reset();
    return make_error(refusal_hint(spec.name, profile, false));
  }
  return reader;
}

}  // namespace tbt::dds

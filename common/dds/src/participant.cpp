#include "tbt/dds/participant.hpp"

#include <tinyxml2.h>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <set>
#include <thread>

namespace tbt::dds {

using eprosima::fastdds::dds::DomainParticipantFactory;
using eprosima::fastrtps::types::ReturnCode_t;

namespace detail {
bool wait_until(const std::function<bool()>& done, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!done()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    // Matching is a discovery event with no portable waitable here; a short poll is bounded.
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

void MatchedReaders::on_publication_matched(
    eprosima::fastdds::dds::DataWriter*,
    const eprosima::fastdds::dds::PublicationMatchedStatus& s) {
  const ParticipantKey p = participant_of(s.last_subscription_handle);
  std::lock_guard<std::mutex> l(mutex_);
  if (s.current_count_change > 0) {
    readers_.insert(p);
  } else if (s.current_count_change < 0) {
    if (auto it = readers_.find(p); it != readers_.end()) readers_.erase(it);
  }
}

bool MatchedReaders::any_of(const ParticipantKey& participant) const {
  std::lock_guard<std::mutex> l(mutex_);
  return readers_.contains(participant);
}
}  // namespace detail

ParticipantKey participant_of(const eprosima::fastdds::dds::InstanceHandle_t& endpoint) {
  // An endpoint's handle is its GUID: the participant's 12-byte prefix, then the entity id.
  const auto guid = eprosima::fastrtps::rtps::iHandle2GUID(endpoint);
  ParticipantKey k{};
  std::copy_n(guid.guidPrefix.value, k.size(), k.begin());
  return k;
}

ParticipantKey Participant::key() const {
  ParticipantKey k{};
  std::copy_n(participant_->guid().guidPrefix.value, k.size(), k.begin());
  return k;
}

ParticipantKey participant_of(const eprosima::fastdds::dds::SampleInfo& info) {
  return participant_of(info.publication_handle);
}

Result<int> default_domain_id() {
  const char* env = std::getenv("TBT_DOMAIN_ID");
  if (env == nullptr || *env == '\0') return 0;
  char* end = nullptr;
  long v = std::strtol(env, &end, 10);
  if (*end != '\0' || v < 0 || v > 232) {
    return make_error(std::string("TBT_DOMAIN_ID='") + env + "' is not a DDS domain id (0..232)");
  }
  return static_cast<int>(v);
}

std::string default_profiles_file() {
  const char* env = std::getenv("TBT_DDS_PROFILES");
  if (env != nullptr && *env != '\0') return env;
  return TBT_DEFAULT_DDS_PROFILES;
}

std::optional<SecuritySettings> security_settings(const ParticipantOptions& options) {
  auto env = [&](const char* name) -> std::string {
    if (!options.security_from_environment) return {};
    const char* v = std::getenv(name);
    return v == nullptr ? std::string() : std::string(v);
  };
  std::string keystore = options.security_keystore;
  if (keystore.empty()) keystore = env("TBT_SECURITY_KEYSTORE");
  if (keystore.empty()) return std::nullopt;
  std::string enclave = options.security_enclave;
  if (enclave.empty()) enclave = env("TBT_SECURITY_ENCLAVE");
  if (enclave.empty()) enclave = options.name;
  return SecuritySettings{keystore, enclave};
}

namespace {
constexpr const char* kParticipantProfile = "tbt_participant";

// Sets a participant property, replacing one of the same name (e.g. from the profiles file).
void set_property(eprosima::fastdds::dds::DomainParticipantQos& qos, const std::string& name,
                  const std::string& value) {
  auto& props = qos.properties().properties();
  for (auto& p : props) {
    if (p.name() == name) {
      p.value(value);
      return;
    }
  }
  props.emplace_back(name, value);
}
// Fast DDS keeps loaded profiles process-wide; load each file once.
std::mutex g_profiles_mutex;
std::set<std::string> g_loaded_profiles;
}  // namespace

Result<std::vector<std::string>> load_profiles(const std::string& path) {
  std::lock_guard<std::mutex> lock(g_profiles_mutex);
  if (!std::filesystem::exists(path)) {
    return make_error("DDS profiles file '" + path + "' does not exist");
  }
  auto* factory = DomainParticipantFactory::get_instance();
  if (!g_loaded_profiles.count(path)) {
    if (factory->load_XML_profiles_file(path) != ReturnCode_t::RETCODE_OK) {
      return make_error("DDS profiles file '" + path +
                        "' could not be parsed (see the XML parser's message above)");
    }
    g_loaded_profiles.insert(path);
  }
  // Check the file itself (the middleware's registry is process-wide and would hide a file
  // that lacks a profile another file already defined).
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(path.c_str()) != tinyxml2::XML_SUCCESS) {
    return make_error("DDS profiles file '" + path + "': " + doc.ErrorStr());
  }
  std::set<std::string> writers, readers;
  std::function<void(const tinyxml2::XMLElement*)> walk = [&](const tinyxml2::XMLElement* e) {
    for (; e != nullptr; e = e->NextSiblingElement()) {
      const char* n = e->Attribute("profile_name");
      if (n != nullptr && std::string(e->Name()) == "data_writer") writers.insert(n);
      if (n != nullptr && std::string(e->Name()) == "data_reader") readers.insert(n);
      walk(e->FirstChildElement());
    }
  };
  walk(doc.RootElement());
  std::vector<std::string> found;
  for (const char* name : topics::kProfileNames) {
    if (!writers.count(name)) {
      return make_error("DDS profiles file '" + path + "' has no <data_writer profile_name=\"" +
                        name + "\">");
    }
    if (!readers.count(name)) {
      return make_error("DDS profiles file '" + path + "' has no <data_reader profile_name=\"" +
                        name + "\">");
    }
    found.emplace_back(name);
  }
  return found;
}

Result<std::unique_ptr<Participant>> Participant::create(ParticipantOptions options) {
  int domain = options.domain_id;
  if (domain < 0) {
    auto d = default_domain_id();
    if (!d) return std::unexpected(d.error());
    domain = *d;
  }
  std::string profiles =
      options.profiles_file.empty() ? default_profiles_file() : options.profiles_file;
  auto loaded = load_profiles(profiles);
  if (!loaded) return std::unexpected(loaded.error());

  auto* factory = DomainParticipantFactory::get_instance();
  // Start from the file's participant profile: a QoS built from scratch would ignore the file.
  eprosima::fastdds::dds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(kParticipantProfile, qos) !=
      ReturnCode_t::RETCODE_OK) {
    return make_error("DDS profiles file '" + profiles + "' has no <participant profile_name=\"" +
                      kParticipantProfile + "\">");
  }
  qos.name(options.name);
  std::unique_ptr<Participant> p(new Participant());
  const auto security = security_settings(options);
  if (security) {
    // Fast DDS says no more than "could not create the participant" about a broken keystore:
    // check every file first and name the one that is wrong.
    auto files = check_enclave(*security, domain);
    if (!files) {
      return make_error("DDS security, enclave '" + security->enclave + "' of keystore " +
                        security->keystore.string() + ": " + files.error().message);
    }
    for (const auto& [name, value] : security_properties(*files)) set_property(qos, name, value);
    p->enclave_ = security->enclave;
  }
  p->domain_id_ = domain;
  p->name_ = options.name;
  p->participant_ = factory->create_participant(domain, qos);
  if (p->participant_ == nullptr) {
    return make_error("cannot create a DDS participant on domain " + std::to_string(domain) +
                      " with profiles '" + profiles + "'" +
                      (security ? " and the security enclave '" + security->enclave +
                                      "' (its files passed TbT's checks; see Fast DDS's log)"
                                : std::string()));
  }
  p->publisher_ = p->participant_->create_publisher(eprosima::fastdds::dds::PUBLISHER_QOS_DEFAULT);
  p->subscriber_ =
      p->participant_->create_subscriber(eprosima::fastdds::dds::SUBSCRIBER_QOS_DEFAULT);
  if (p->publisher_ == nullptr || p->subscriber_ == nullptr) {
    return make_error("cannot create a DDS publisher/subscriber");
  }
  return p;
}

Participant::~Participant() {
  if (participant_ == nullptr) return;
  participant_->delete_contained_entities();
  DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

Result<eprosima::fastdds::dds::Topic*> Participant::topic(
    const std::string& name, const std::string& type,
    const std::function<eprosima::fastdds::dds::TypeSupport()>& make_type) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (auto it = topics_.find(name); it != topics_.end()) return it->second;
  if (participant_->find_type(type).empty()) {
    if (make_type().register_type(participant_) != ReturnCode_t::RETCODE_OK) {
      return make_error("cannot register DDS type " + type);
    }
  }
  auto* t = participant_->create_topic(name, type, eprosima::fastdds::dds::TOPIC_QOS_DEFAULT);
  if (t == nullptr) return make_error("cannot create DDS topic " + name + " of type " + type);
  topics_[name] = t;
  return t;
}

std::string Participant::refusal_hint(const char* topic, const std::string& profile,
                                      bool writer) const {
  std::string m = std::string("cannot create a ") + (writer ? "writer" : "reader") + " for " +
                  topic + " with QoS profile '" + profile + "' (is it in the profiles file?";
  if (secure()) {
    m += std::string(" does the permissions file of enclave '") + enclave_ + "' allow " +
         (writer ? "publishing" : "subscribing to") + " it?";
  }
  return m + ")";
}

void Participant::delete_writer(eprosima::fastdds::dds::DataWriter* w) {
  if (w != nullptr) publisher_->delete_datawriter(w);
}

void Participant::delete_reader(eprosima::fastdds::dds::DataReader* r) {
  if (r != nullptr) subscriber_->delete_datareader(r);
}

}  // namespace tbt::dds

#include "tbt/dds/diagnostics.hpp"

#include <unistd.h>

#include "tbt/dds/time.hpp"

namespace tbt::dds {

bool has_role(const tbt_msgs::msg::dds_::Diagnostics_& sample, std::string_view role) {
  for (const auto& r : sample.roles()) {
    if (r == role) return true;
  }
  return false;
}

std::vector<std::string> default_roles(std::string_view process) {
  constexpr std::string_view kPrefix = "tbt-";
  if (process.starts_with(kPrefix)) process.remove_prefix(kPrefix.size());
  if (process.empty()) return {};
  return {std::string(process)};
}

Result<std::unique_ptr<DiagnosticsPublisher>> DiagnosticsPublisher::create(Participant& participant,
                                                                           std::string process) {
  auto roles = default_roles(process);
  return create(participant, std::move(process), std::move(roles));
}

Result<std::unique_ptr<DiagnosticsPublisher>> DiagnosticsPublisher::create(
    Participant& participant, std::string process, std::vector<std::string> roles) {
  std::unique_ptr<DiagnosticsPublisher> d(new DiagnosticsPublisher());
  auto w = participant.make_writer(topics::kDiagnostics);
  if (!w) return std::unexpected(w.error());
  d->writer_ = std::move(*w);
  char host[256] = {0};
  ::gethostname(host, sizeof(host) - 1);
  d->msg_.process(std::move(process));
  d->msg_.host(host);
  d->msg_.pid(static_cast<uint32_t>(::getpid()));
  d->msg_.idl_version(tbt_msgs::msg::IDL_VERSION);
  d->msg_.level(tbt_msgs::msg::DIAG_OK);
  d->msg_.roles(std::move(roles));
  return d;
}

void DiagnosticsPublisher::set(uint8_t level, std::string message) {
  std::lock_guard<std::mutex> lock(mutex_);
  msg_.level(level);
  msg_.message(std::move(message));
}

void DiagnosticsPublisher::set_value(const std::string& key, std::string value) {
  std::lock_guard<std::mutex> lock(mutex_);
  values_[key] = std::move(value);
}

void DiagnosticsPublisher::publish() {
  tbt_msgs::msg::dds_::Diagnostics_ msg;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    msg = msg_;
    msg.header().stamp(stamp_now());
    for (const auto& [k, v] : values_) {
      tbt_msgs::msg::dds_::KeyValue_ kv;
      kv.key(k);
      kv.value(v);
      msg.values().push_back(std::move(kv));
    }
    last_ = std::chrono::steady_clock::now();
  }
  // Written without the lock: a reader in this process gets the sample inside write(), on this
  // thread, and its callback may take a lock that is held where set_value() is called.
  writer_->write(msg);
}

void DiagnosticsPublisher::publish_if_due() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (std::chrono::steady_clock::now() - last_ < std::chrono::seconds(1)) return;
  }
  publish();
}

}  // namespace tbt::dds

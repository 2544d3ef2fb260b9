#pragma once
// Per-process health on rt/tbt/diagnostics: who (process, host, pid), which IDL version, a level
// and message, and key/value details; published on change and at least once a second.
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "tbt/dds/participant.hpp"

namespace tbt::dds {

class DiagnosticsPublisher {
 public:
  static Result<std::unique_ptr<DiagnosticsPublisher>> create(Participant& participant,
                                                              std::string process);
  void set(uint8_t level, std::string message);
  void set_value(const std::string& key, std::string value);
  // Publishes now. Called by the owner's loop at its own pace (cheap; not real-time critical).
  void publish();
  // Publishes if a second has passed since the last time.
  void publish_if_due();

 private:
  DiagnosticsPublisher() = default;
  std::unique_ptr<Writer<std::remove_cvref_t<decltype(topics::kDiagnostics)>>> writer_;
  std::mutex mutex_;
  tbt_msgs::msg::dds_::Diagnostics_ msg_;
  std::map<std::string, std::string> values_;
  std::chrono::steady_clock::time_point last_{};
};

}  // namespace tbt::dds

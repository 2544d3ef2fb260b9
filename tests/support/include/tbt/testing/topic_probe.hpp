#pragma once
// Keeps the latest sample of a topic (and a count) and lets a test wait, with a bound, until a
// sample satisfies a condition. Waits on a condition variable fed by the middleware's thread.
#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <vector>

#include "tbt/dds/participant.hpp"

namespace tbt::testing {

template <class Spec>
class TopicProbe {
 public:
  using Type = typename Spec::Type;
  TopicProbe(dds::Participant& p, const Spec& spec, std::string profile = {}) {
    auto r = p.make_reader(
        spec,
        [this](const Type& s, const auto&) {
          std::lock_guard<std::mutex> l(mutex_);
          latest_ = s;
          ++count_;
          if (keep_all_) all_.push_back(s);
          cv_.notify_all();
        },
        std::move(profile));
    if (!r) throw std::runtime_error(r.error().message);
    reader_ = std::move(*r);
  }

  // Waits until the latest sample satisfies `pred`; returns it, or nullopt after `timeout`.
  std::optional<Type> wait(const std::function<bool(const Type&)>& pred,
                           std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    std::unique_lock<std::mutex> l(mutex_);
    if (cv_.wait_for(l, timeout, [&] { return latest_ && pred(*latest_); })) return latest_;
    return std::nullopt;
  }
  std::optional<Type> wait_any(std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    return wait([](const Type&) { return true; }, timeout);
  }
  // Waits until at least `n` samples have arrived in all. (Predicates given to wait() must not
  // call back into the probe: they run under its lock.)
  bool wait_count(std::uint64_t n, std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    std::unique_lock<std::mutex> l(mutex_);
    return cv_.wait_for(l, timeout, [&] { return count_ >= n; });
  }
  std::optional<Type> latest() {
    std::lock_guard<std::mutex> l(mutex_);
    return latest_;
  }
  std::uint64_t count() {
    std::lock_guard<std::mutex> l(mutex_);
    return count_;
  }
  void keep_all(bool on) {
    std::lock_guard<std::mutex> l(mutex_);
    keep_all_ = on;
  }
  std::vector<Type> all() {
    std::lock_guard<std::mutex> l(mutex_);
    return all_;
  }
  dds::Reader<Spec>& reader() { return *reader_; }
  // Waits until a writer is matched beyond the first `seen` (reader().matched_total() read before
  // a peer restarted): the restarted peer's own, where a killed one's still counts in matched().
  bool wait_for_new_writer(std::size_t seen,
                           std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    return dds::detail::wait_until([&] { return reader_->matched_total() > seen; }, timeout);
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  std::optional<Type> latest_;
  std::uint64_t count_ = 0;
  bool keep_all_ = false;
  std::vector<Type> all_;
  std::unique_ptr<dds::Reader<Spec>> reader_;
};

}  // namespace tbt::testing

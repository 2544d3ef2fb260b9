#pragma once
// Frames lost on a stream with a sequence number, counted per sender: each writer numbers its own
// frames, so a gap is only a gap between two frames of the same writer (a second simulator, a
// restarted one or a replay has a count of its own; subtracting across them counted millions).
// Pure: the caller gives the writer's key and the time.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <map>

namespace tbt::monitor {

template <class Key>
class Losses {
 public:
  using Clock = std::chrono::steady_clock;
  struct Sender {
    std::uint64_t last_seq = 0;
    std::uint64_t received = 0;
    std::uint64_t lost = 0;
    Clock::time_point seen;
  };

  // At most `max_senders` are followed at once; a sender silent for `silence` is forgotten (its
  // losses stay in the total).
  explicit Losses(std::size_t max_senders = 32, Clock::duration silence = std::chrono::seconds(5))
      : max_(max_senders), silence_(silence) {}

  // A frame `seq` from `sender`. A gap counts the frames between; a number at or below the last
  // (the writer restarted its count) starts over without counting.
  void offer(const Key& sender, std::uint64_t seq, Clock::time_point now) {
    auto at = senders_.find(sender);
    if (at == senders_.end()) {
      if (senders_.size() >= max_) {
        ++ignored_;
        return;
      }
      senders_[sender] = {seq, 1, 0, now};
      return;
    }
    Sender& s = at->second;
    if (seq > s.last_seq + 1) {
      s.lost += seq - s.last_seq - 1;
      total_lost_ += seq - s.last_seq - 1;
    }
    s.last_seq = seq;
    ++s.received;
    s.seen = now;
  }

  void expire(Clock::time_point now) {
    std::erase_if(senders_, [&](const auto& e) { return now - e.second.seen > silence_; });
  }

  std::uint64_t total_lost() const { return total_lost_; }
  std::uint64_t ignored() const { return ignored_; }
  const std::map<Key, Sender>& senders() const { return senders_; }

 private:
  std::size_t max_;
  Clock::duration silence_;
  std::map<Key, Sender> senders_;
  std::uint64_t total_lost_ = 0;
  std::uint64_t ignored_ = 0;
};

}  // namespace tbt::monitor

#pragma once
// Which writer of a topic a process listens to when more than one speaks (a second robot, a
// replay, a hostile peer): the earliest heard that is still speaking. A writer silent for
// `silence` is gone (a killed simulator: its successor is a new writer) and the next one heard
// takes over. Samples of the others are ignored and counted, never blended in. Pure: the caller
// gives the writer's key and the time, as safety.hpp's state machine takes its clock.
#include <array>
#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include <fastdds/dds/subscriber/SampleInfo.hpp>

namespace tbt::dds {

// A DDS writer's GUID, as a sample's publication handle carries it.
using WriterKey = std::array<std::uint8_t, 16>;

WriterKey writer_of(const eprosima::fastdds::dds::SampleInfo& info);
// "writer 010f3a4b5c6d7e8f90a1b2c3.00000103": the participant prefix, then the entity.
std::string describe(const WriterKey& key);

class SourceSelector {
 public:
  using Clock = std::chrono::steady_clock;
  enum class Verdict {
    kAccepted,  // from the source listened to
    kSwitched,  // from a new source, listened to from now on (the last one fell silent)
    kIgnored,   // from another source while the one listened to speaks
  };

  explicit SourceSelector(Clock::duration silence, std::size_t kept = 16)
      : silence_(silence), kept_(kept) {}

  Verdict offer(const WriterKey& writer, Clock::time_point now);

  const std::optional<WriterKey>& current() const { return current_; }
  std::uint64_t ignored() const { return ignored_; }
  // The last writer ignored, if any.
  const std::optional<WriterKey>& last_ignored() const { return last_ignored_; }

 private:
  struct Heard {
    std::uint64_t order = 0;  // first heard: smaller is earlier
    Clock::time_point last;
  };
  Clock::duration silence_;
  std::size_t kept_;
  std::map<WriterKey, Heard> heard_;
  std::uint64_t next_order_ = 0;
  std::optional<WriterKey> current_;
  std::optional<WriterKey> last_ignored_;
  std::uint64_t ignored_ = 0;
};

}  // namespace tbt::dds

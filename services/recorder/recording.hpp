#pragma once
// The recorder's three jobs, as a library the process and its tests share: record the bus into an
// MCAP file, describe a file, and play one back onto the bus.
#include <atomic>
#include <condition_variable>
#include <filesystem>
#include <map>
#include <mutex>
#include <thread>

#include "tbt/mcap/mcap.hpp"
#include "topic_registry.hpp"

namespace tbt::recorder {

struct RecordOptions {
  std::filesystem::path out;
  std::vector<std::string> topics;  // empty: every topic of the table
  mcap::Compression compression = mcap::Compression::kZstd;
  std::size_t chunk_size = 1 << 20;
  // A chunk is also closed after this long, so a crash loses at most this much of a quiet bus.
  double chunk_seconds = 1.0;
  // Splitting, as rosbag2's --max-bag-size / --max-bag-duration: with either set, the files are
  // OUT's stem + "_0", "_1", ... + its extension, each a whole MCAP file; 0 = no limit.
  std::uint64_t split_bytes = 0;
  double split_seconds = 0.0;
  // Retention: after each split, the oldest recordings in OUT's directory (only files that
  // tbt-recorder wrote: their MCAP header says so) are deleted until the directory's recordings
  // total at most this; never the file being written. 0 = keep everything.
  std::uint64_t keep_bytes = 0;
  // Free-space floor of OUT's file system: below it recording does not start, and a recording
  // in progress stops cleanly (the file closed whole) with a message. 0 = no floor.
  std::uint64_t min_free_bytes = 0;
  // A ROS 2 bag (rosbag2's MCAP layout): profile "ros2", topics by their ROS names
  // ("/joint_states"), `ros2msg` schemas under ROS type names ("sensor_msgs/msg/JointState"), each
  // channel's `offered_qos_profiles`. The CDR bytes are the same. Else (the default) TbT's own:
  // DDS names and the IDL as `omgidl`.
  bool ros2 = false;
};

// rosbag2's `offered_qos_profiles` channel metadata (YAML) for one of TbT's QoS profile names.
std::string ros2_qos_yaml(const std::string& profile);

// The file of split `index` for `out` ("run.mcap" -> "run_3.mcap").
std::filesystem::path split_path(const std::filesystem::path& out, std::size_t index);
// Whether `path` is an MCAP file whose header names tbt-recorder as its writer.
bool written_by_recorder(const std::filesystem::path& path);
// Deletes the oldest of tbt-recorder's files in `dir` (by modification time) until they total at
// most `keep_bytes`, sparing `current`; returns the files deleted.
std::vector<std::filesystem::path> apply_retention(const std::filesystem::path& dir,
                                                   std::uint64_t keep_bytes,
                                                   const std::filesystem::path& current);

struct TopicStats {
  std::uint64_t received = 0;
  std::uint64_t lost = 0;  // sequence gaps of the writers seen
};

class Recorder {
 public:
  static Result<std::unique_ptr<Recorder>> start(dds::Participant& participant,
                                                 RecordOptions options);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Unsubscribes, writes what is queued, the statistics as metadata, the summary; closes.
  Result<void> stop();
  std::map<std::string, TopicStats> stats();
  std::uint64_t written();
  std::string error();  // the first write error, if any ("" while all is well)
  // Why recording stopped early though nothing failed (the free-space floor), else "".
  std::string stopped();
  // The file being written now (the last split's when splitting), and how many were opened.
  std::filesystem::path current_file();
  std::size_t files();

 private:
  Recorder() = default;
  void on_sample(std::size_t topic, const RawSample& s);
  void writer_loop();
  Result<void> drain();
  Result<void> open_file();   // the next file (write_mutex_ held or no writer thread yet)
  Result<void> close_file();  // the statistics as metadata, the summary (write_mutex_ held)
  Result<void> maybe_split(std::chrono::steady_clock::time_point now);
  std::string check_free_space() const;  // "" while above the floor

  RecordOptions options_;
  std::unique_ptr<mcap::Writer> writer_;
  std::vector<const TopicInfo*> topics_;
  std::vector<std::uint16_t> channels_;
  std::vector<std::unique_ptr<Subscription>> subscriptions_;

  struct Entry {
    std::uint16_t channel;
    std::uint32_t sequence;
    std::uint64_t log_time, publish_time;
    std::size_t offset, size;
  };
  // Double buffer: DDS callbacks append to one while the writer thread writes the other.
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<Entry> entries_;
  std::vector<std::uint8_t> arena_;
  std::vector<TopicStats> stats_;
  std::vector<TopicStats> file_base_;  // stats_ when the current file was opened
  std::map<std::pair<std::size_t, std::array<std::uint8_t, 16>>, std::uint64_t> last_sequence_;
  bool stopping_ = false;
  bool stop_called_ = false;
  std::string error_;
  std::string stopped_;
  std::filesystem::path current_;
  std::size_t files_ = 0;
  std::chrono::steady_clock::time_point file_started_;
  std::atomic<std::uint64_t> written_{0};
  std::thread thread_;
  std::mutex write_mutex_;
};

// Messages of a file that do not pass check_message (message_check.hpp), per topic: how many,
// and where the first is and what is wrong with it.
struct InvalidMessages {
  std::uint64_t count = 0;
  std::string
      first;  // e.g. "in the chunk at offset 95, record at 120 of it: it does not decode: ..."
};
using InvalidByTopic = std::map<std::string, InvalidMessages>;
std::uint64_t total(const InvalidByTopic& invalid);
// One line per topic, for stderr: "  rt/tbt/pedal: 2 (the first in ...: ...)".
std::string summarize(const InvalidByTopic& invalid);

// The exit status of `play` and `info` for a file holding invalid messages: play has played every
// valid one and skipped the rest, info has described the file; both say how many and where.
// Distinct from 1 (nothing done) so that a script can tell a partial replay from a full one.
inline constexpr int kExitInvalidMessages = 3;

struct Description {
  std::string text;
  InvalidByTopic invalid;  // of the topics TbT knows (the others cannot be checked)
};
// `tbt-recorder info`: a human-readable description, every message checked; an error for a file
// that is not MCAP or is corrupt (a cut-short file is described, with how much survived).
Result<Description> describe(const std::filesystem::path& path);

struct PlayOptions {
  double rate = 1.0;  // 2 = twice as fast
  bool loop = false;
  std::vector<std::string> topics;    // empty: every recorded topic TbT knows
  double wait_for_subscribers = 2.0;  // s to wait for every played topic to have a subscriber
};
struct PlayReport {
  std::uint64_t published = 0;
  std::uint64_t refused = 0;  // valid, but the middleware did not take them
  InvalidByTopic invalid;     // skipped, never published (counted over the first round only)
};
// Publishes the file's messages at their recorded pace (scaled by rate) until the end (or, with
// loop, until `stop` is set). Each message is checked (check_message) just before it would be
// published: one that fails is skipped and counted, never published.
Result<PlayReport> play(dds::Participant& participant, const std::filesystem::path& path,
                        const PlayOptions& options, const std::atomic<bool>& stop);

}  // namespace tbt::recorder

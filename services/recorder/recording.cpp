#include "recording.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "ros2msg.hpp"
#include "tbt/core/text.hpp"

namespace tbt::recorder {

namespace {
std::uint64_t now_ns() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::system_clock::now().time_since_epoch())
                                        .count());
}
}  // namespace

Result<std::unique_ptr<Recorder>> Recorder::start(dds::Participant& participant,
                                                  RecordOptions options) {
  auto r = std::unique_ptr<Recorder>(new Recorder());
  for (const auto& name : options.topics) {
    const auto* t = find_topic(name);
    if (t == nullptr) return make_error("unknown topic '" + name + "' (see `tbt-recorder topics`)");
    r->topics_.push_back(t);
  }
  if (options.topics.empty()) {
    for (const auto& t : all_topics()) r->topics_.push_back(&t);
  }
  r->stats_.assign(r->topics_.size(), {});
  r->options_ = std::move(options);
  if (auto why = r->check_free_space(); !why.empty()) return make_error(why);
  if (auto o = r->open_file(); !o) return std::unexpected(o.error());
  r->thread_ = std::thread([p = r.get()] { p->writer_loop(); });
  for (std::size_t i = 0; i < r->topics_.size(); ++i) {
    auto sub = r->topics_[i]->subscribe(
        participant, [p = r.get(), i](const RawSample& s) { p->on_sample(i, s); });
    if (!sub) {
      (void)r->stop();
      return std::unexpected(sub.error());
    }
    r->subscriptions_.push_back(std::move(*sub));
  }
  return r;
}

Recorder::~Recorder() {
  (void)stop();
}

std::filesystem::path split_path(const std::filesystem::path& out, std::size_t index) {
  auto p = out;
  p.replace_filename(out.stem().string() + "_" + std::to_string(index) + out.extension().string());
  return p;
}

bool written_by_recorder(const std::filesystem::path& path) {
  // Magic, then the Header record: opcode 0x01, u64 length, profile (u32 length + bytes),
  // library (u32 length + bytes).
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return false;
  std::uint8_t head[512];
  const std::size_t n = std::fread(head, 1, sizeof head, f);
  std::fclose(f);
  static const std::uint8_t kMagic[] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
  if (n < 8 + 9 + 4 || std::memcmp(head, kMagic, 8) != 0 || head[8] != 0x01) return false;
  auto u32 = [&](std::size_t at) {
    return static_cast<std::uint32_t>(head[at]) | static_cast<std::uint32_t>(head[at + 1]) << 8 |
           static_cast<std::uint32_t>(head[at + 2]) << 16 |
           static_cast<std::uint32_t>(head[at + 3]) << 24;
  };
  std::size_t at = 17;
  const std::uint32_t profile = u32(at);
  at += 4 + static_cast<std::size_t>(profile);
  if (profile > 256 || at + 4 > n) return false;
  const std::uint32_t library = u32(at);
  at += 4;
  if (library > 256 || at + library > n) return false;
  return std::string_view(reinterpret_cast<const char*>(head + at), library) == "tbt-recorder";
}

std::vector<std::filesystem::path> apply_retention(const std::filesystem::path& dir,
                                                   std::uint64_t keep_bytes,
                                                   const std::filesystem::path& current) {
  namespace fs = std::filesystem;
  struct File {
    fs::path path;
    fs::file_time_type time;
    std::uint64_t size;
  };
  std::vector<File> files;
  std::uint64_t total = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir.empty() ? fs::path(".") : dir, ec)) {
    if (!e.is_regular_file(ec) || e.path().extension() != ".mcap") continue;
    if (!written_by_recorder(e.path())) continue;  // never a file someone else put there
    const auto size = e.file_size(ec);
    if (ec) continue;
    files.push_back({e.path(), e.last_write_time(ec), size});
    total += size;
  }
  std::sort(files.begin(), files.end(),
            [](const File& a, const File& b) { return a.time < b.time; });
  std::vector<fs::path> deleted;
  for (const auto& f : files) {
    if (total <= keep_bytes) break;
    if (fs::equivalent(f.path, current, ec)) continue;
    if (fs::remove(f.path, ec)) {
      total -= f.size;
      deleted.push_back(f.path);
    }
  }
  return deleted;
}

std::string ros2_qos_yaml(const std::string& profile) {
  // rmw's enums: history 1 keep last, 2 keep all; reliability 1 reliable, 2 best effort;
  // durability 1 transient local, 2 volatile; liveliness 1 automatic. As deploy/dds/profiles.xml.
  struct Qos {
    int history, depth, reliability, durability;
    double deadline, lifespan;  // s; 0 = infinite
  };
  static const std::map<std::string, Qos> table = {
      {"sensor", {1, 1, 2, 2, 0, 0}},  {"state", {1, 1, 1, 1, 0, 0}},
      {"history", {2, 0, 1, 1, 0, 0}}, {"command", {1, 1, 1, 2, 1.0, 0}},
      {"event", {1, 64, 1, 2, 0, 0}},  {"touch", {1, 8, 1, 1, 0, 1.0}},
  };
  const auto it = table.find(profile);
  const Qos q = it != table.end() ? it->second : Qos{1, 1, 1, 2, 0, 0};
  auto duration = [](double s) {
    if (s <= 0.0) return std::string("    sec: 2147483647\n    nsec: 4294967295\n");
    const auto sec = static_cast<long long>(s);
    const auto nsec = static_cast<long long>((s - static_cast<double>(sec)) * 1e9);
    return "    sec: " + std::to_string(sec) + "\n    nsec: " + std::to_string(nsec) + "\n";
  };
  return "- history: " + std::to_string(q.history) + "\n  depth: " + std::to_string(q.depth) +
         "\n  reliability: " + std::to_string(q.reliability) +
         "\n  durability: " + std::to_string(q.durability) + "\n  deadline:\n" +
         duration(q.deadline) + "  lifespan:\n" + duration(q.lifespan) +
         "  liveliness: 1\n  liveliness_lease_duration:\n" + duration(0) +
         "  avoid_ros_namespace_conventions: false\n";
}

std::string Recorder::check_free_space() const {
  if (options_.min_free_bytes == 0) return {};
  std::error_code ec;
  auto dir = options_.out.parent_path();
  if (dir.empty()) dir = ".";
  const auto space = std::filesystem::space(dir, ec);
  if (ec) return "cannot read the free space of " + dir.string() + ": " + ec.message();
  if (space.available >= options_.min_free_bytes) return {};
  char text[200];
  std::snprintf(text, sizeof text, "%.1f MiB free on %s, below the floor of %.1f MiB (--min-free)",
                space.available / 1048576.0, dir.c_str(), options_.min_free_bytes / 1048576.0);
  return text;
}

Result<void> Recorder::open_file() {
  const bool splitting = options_.split_bytes > 0 || options_.split_seconds > 0.0;
  const auto path = splitting ? split_path(options_.out, files_) : options_.out;
  auto w = mcap::Writer::open(path, {options_.compression, options_.chunk_size,
                                     options_.ros2 ? "ros2" : "", "tbt-recorder"});
  if (!w) return std::unexpected(w.error());
  writer_ = std::move(*w);
  channels_.clear();
  std::map<std::string, std::uint16_t> schemas;
  for (const auto* t : topics_) {
    auto& s = schemas[t->type_name];
    if (options_.ros2) {
      if (s == 0) {
        auto text = ros2msg_schema(idl_text(), t->type_name);
        if (!text) return std::unexpected(text.error());  // the build's own IDL: a bug
        s = writer_->add_schema(ros2_type_name(t->type_name), "ros2msg", *text);
      }
      channels_.push_back(writer_->add_channel(
          s, ros2_topic_name(t->name), "cdr",
          {{"offered_qos_profiles", ros2_qos_yaml(t->profile)}, {"qos_profile", t->profile}}));
      continue;
    }
    if (s == 0) s = writer_->add_schema(t->type_name, "omgidl", idl_text());
    channels_.push_back(writer_->add_channel(s, t->name, "cdr", {{"qos_profile", t->profile}}));
  }
  file_base_ = stats_;
  current_ = path;
  ++files_;
  file_started_ = std::chrono::steady_clock::now();
  return {};
}

Result<void> Recorder::close_file() {
  std::map<std::string, std::string> meta;
  {
    std::lock_guard<std::mutex> l(mutex_);
    for (std::size_t i = 0; i < topics_.size(); ++i) {
      meta["received." + topics_[i]->name] =
          std::to_string(stats_[i].received - file_base_[i].received);
      meta["lost." + topics_[i]->name] = std::to_string(stats_[i].lost - file_base_[i].lost);
    }
  }
  if (files_ > 1 || options_.split_bytes > 0 || options_.split_seconds > 0.0)
    meta["split.index"] = std::to_string(files_ - 1);
  auto r = writer_->add_metadata("tbt.recorder", meta);
  auto c = writer_->close();
  writer_.reset();
  if (!r) return r;
  return c;
}

Result<void> Recorder::maybe_split(std::chrono::steady_clock::time_point now) {
  const bool by_size = options_.split_bytes > 0 && writer_->bytes_written() >= options_.split_bytes;
  const bool by_time = options_.split_seconds > 0.0 &&
                       now - file_started_ >= std::chrono::duration<double>(options_.split_seconds);
  if (!by_size && !by_time) return {};
  // The channels change with the file: no sample may be queued with the old file's ids.
  if (auto r = drain(); !r) return r;
  std::lock_guard<std::mutex> w(write_mutex_);
  if (auto r = close_file(); !r) return r;
  if (auto why = check_free_space(); !why.empty()) {
    std::lock_guard<std::mutex> l(mutex_);
    stopped_ = why;
    return {};
  }
  {
    // Hold the callbacks while the channel table is rebuilt (they read channels_).
    std::lock_guard<std::mutex> l(mutex_);
    if (auto r = open_file(); !r) return r;
    // What came since drain() was queued with the old ids, which are the new file's too (the
    // same topics in the same order), so it is kept.
  }
  if (options_.keep_bytes > 0) {
    for (const auto& p : apply_retention(options_.out.parent_path(), options_.keep_bytes, current_))
      std::fprintf(stderr, "tbt-recorder: deleted %s (keeping at most %.1f MiB of recordings)\n",
                   p.c_str(), options_.keep_bytes / 1048576.0);
  }
  return {};
}

void Recorder::on_sample(std::size_t topic, const RawSample& s) {
  const std::uint64_t t = now_ns();
  std::lock_guard<std::mutex> l(mutex_);
  if (stopping_) return;
  auto& stats = stats_[topic];
  ++stats.received;
  auto [it, fresh] = last_sequence_.try_emplace({topic, s.writer}, s.sequence);
  if (!fresh) {
    if (s.sequence > it->second + 1) stats.lost += s.sequence - it->second - 1;
    it->second = std::max(it->second, s.sequence);
  }
  entries_.push_back({channels_[topic], static_cast<std::uint32_t>(s.sequence), t,
                      s.source_time_ns ? s.source_time_ns : t, arena_.size(), s.cdr.size()});
  arena_.insert(arena_.end(), s.cdr.begin(), s.cdr.end());
  if (entries_.size() >= 512) cv_.notify_one();
}

Result<void> Recorder::drain() {
  std::vector<Entry> entries;
  std::vector<std::uint8_t> arena;
  {
    std::lock_guard<std::mutex> l(mutex_);
    entries.swap(entries_);
    arena.swap(arena_);
  }
  std::lock_guard<std::mutex> w(write_mutex_);
  for (const auto& e : entries) {
    auto r = writer_->write(e.channel, e.sequence, e.log_time, e.publish_time,
                            {arena.data() + e.offset, e.size});
    if (!r) return r;
  }
  written_ += entries.size();
  // Reuse the buffers' capacity for the next round.
  entries.clear();
  arena.clear();
  std::lock_guard<std::mutex> l(mutex_);
  if (entries_.empty()) {
    entries_.swap(entries);
    arena_.swap(arena);
  }
  return {};
}

void Recorder::writer_loop() {
  auto last_chunk = std::chrono::steady_clock::now();
  while (true) {
    {
      std::unique_lock<std::mutex> l(mutex_);
      cv_.wait_for(l, std::chrono::milliseconds(20),
                   [this] { return stopping_ || entries_.size() >= 512; });
      if (stopping_) break;
    }
    {
      std::lock_guard<std::mutex> l(mutex_);
      if (!stopped_.empty()) break;  // the free-space floor: nothing more is written
    }
    auto r = drain();
    const auto now = std::chrono::steady_clock::now();
    if (r && now - last_chunk > std::chrono::duration<double>(options_.chunk_seconds)) {
      {
        std::lock_guard<std::mutex> w(write_mutex_);
        r = writer_->flush_chunk();
      }
      last_chunk = now;
      // Once a chunk (about a second): the disk may be filling with other work's files too.
      if (auto why = check_free_space(); r && !why.empty()) {
        std::lock_guard<std::mutex> l(mutex_);
        stopped_ = why;
        break;
      }
    }
    if (r) r = maybe_split(now);
    if (!r) {
      std::lock_guard<std::mutex> l(mutex_);
      if (error_.empty()) error_ = r.error().message;
    }
  }
}

Result<void> Recorder::stop() {
  if (stop_called_) return {};
  stop_called_ = true;
  subscriptions_.clear();  // no more callbacks after this
  {
    std::lock_guard<std::mutex> l(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (!writer_) return {};  // stopped at a split by the free-space floor: closed already
  auto r = stopped().empty() ? drain() : Result<void>{};  // past the floor: not another byte
  std::lock_guard<std::mutex> w(write_mutex_);
  auto c = close_file();
  if (!r) return r;
  return c;
}

std::string Recorder::stopped() {
  std::lock_guard<std::mutex> l(mutex_);
  return stopped_;
}
std::filesystem::path Recorder::current_file() {
  std::lock_guard<std::mutex> w(write_mutex_);
  return current_;
}
std::size_t Recorder::files() {
  std::lock_guard<std::mutex> w(write_mutex_);
  return files_;
}

std::map<std::string, TopicStats> Recorder::stats() {
  std::lock_guard<std::mutex> l(mutex_);
  std::map<std::string, TopicStats> out;
  for (std::size_t i = 0; i < topics_.size(); ++i) out[topics_[i]->name] = stats_[i];
  return out;
}
std::uint64_t Recorder::written() {
  return written_;
}
std::string Recorder::error() {
  std::lock_guard<std::mutex> l(mutex_);
  return error_;
}

std::uint64_t total(const InvalidByTopic& invalid) {
  std::uint64_t n = 0;
  for (const auto& [topic, i] : invalid) n += i.count;
  return n;
}

std::string summarize(const InvalidByTopic& invalid) {
  std::string out;
  for (const auto& [topic, i] : invalid) {
    out += "  " + topic + ": " + std::to_string(i.count) + " (the first " + i.first + ")\n";
  }
  return out;
}

namespace {
void count_invalid(InvalidByTopic& invalid, const mcap::MessageView& m, const Error& e) {
  auto& i = invalid[m.channel->topic];
  if (i.count++ == 0) i.first = mcap::where(m) + ": " + to_valid_utf8(e.message);
}
}  // namespace

Result<Description> describe(const std::filesystem::path& path) {
  // Every message is checked as play would check it, on the topics TbT knows.
  InvalidByTopic invalid;
  auto r = mcap::scan(path, [&](const mcap::MessageView& m) {
    if (m.channel->message_encoding != "cdr") return;
    const auto* t = find_topic(m.channel->topic);
    if (t == nullptr) return;
    if (auto ok = t->check(m.data); !ok) count_invalid(invalid, m, ok.error());
  });
  if (!r) return std::unexpected(r.error());
  std::ostringstream o;
  char buf[256];
  o << "file:      " << to_valid_utf8(path.string()) << " (" << r->file_size << " bytes)\n";
  if (r->complete) {
    o << "status:    complete\n";
  } else {
    o << "status:    CUT SHORT (" << r->cut_short << "); " << r->readable_bytes << " of "
      << r->file_size << " bytes readable, " << r->chunks << " complete chunks, " << r->messages
      << " messages recovered\n";
  }
  if (const auto n = total(invalid); n > 0)
    o << "invalid:   " << n
      << " messages do not decode or hold implausible values; play skips them\n";
  o << "library:   " << r->library << (r->profile.empty() ? "" : ", profile " + r->profile) << "\n";
  const double duration = r->messages ? (r->end_time - r->start_time) * 1e-9 : 0.0;
  std::snprintf(buf, sizeof buf, "duration:  %.3f s\n", duration);
  o << buf;
  o << "chunks:    " << r->chunks;
  for (const auto& [c, n] : r->compressions) o << " (" << c << ": " << n << ")";
  o << "\nmessages:  " << r->messages << "\n";
  const auto meta = r->metadata.find("tbt.recorder");
  std::snprintf(buf, sizeof buf, "%-24s %-40s %10s %10s %8s %8s\n", "topic", "type", "messages",
                "rate Hz", "lost", "invalid");
  o << buf;
  for (const auto& [id, ch] : r->channels) {
    const auto count = r->channel_counts.count(id) ? r->channel_counts.at(id) : 0;
    std::string lost = "?";
    if (meta != r->metadata.end()) {
      auto it = meta->second.find("lost." + ch.topic);
      if (it != meta->second.end()) lost = it->second;
    }
    std::string bad = "?";  // a topic TbT does not know cannot be checked
    if (find_topic(ch.topic) != nullptr && ch.message_encoding == "cdr") {
      auto it = invalid.find(ch.topic);
      bad = std::to_string(it == invalid.end() ? 0 : it->second.count);
    }
    const std::string type = r->schemas.count(ch.schema_id) ? r->schemas.at(ch.schema_id).name : "";
    std::snprintf(buf, sizeof buf, "%-24s %-40s %10llu %10.1f %8s %8s\n", ch.topic.c_str(),
                  type.c_str(), static_cast<unsigned long long>(count),
                  duration > 0 ? count / duration : 0.0, lost.c_str(), bad.c_str());
    o << buf;
  }
  if (meta == r->metadata.end())
    o << "(no loss statistics: the recording was not closed by the recorder)\n";
  if (!invalid.empty()) o << "invalid messages, by topic:\n" << summarize(invalid);
  return Description{o.str(), std::move(invalid)};
}

Result<PlayReport> play(dds::Participant& participant, const std::filesystem::path& path,
                        const PlayOptions& options, const std::atomic<bool>& stop) {
  if (!(options.rate > 0.0 && std::isfinite(options.rate)))
    return make_error("the rate must be a positive number");
  // First pass: what the file holds (and whether it is readable at all) before anything is
  // published.
  auto report = mcap::scan(path);
  if (!report) return std::unexpected(report.error());
  const std::string name = to_valid_utf8(path.string());
  if (!report->complete)
    std::fprintf(stderr, "tbt-recorder: %s is cut short (%s); playing what survived\n",
                 name.c_str(), report->cut_short.c_str());
  std::map<std::string, std::unique_ptr<RawPublisher>> publishers;
  for (const auto& [id, ch] : report->channels) {
    if (!options.topics.empty() &&
        std::find(options.topics.begin(), options.topics.end(), ch.topic) == options.topics.end())
      continue;
    if (publishers.contains(ch.topic)) continue;
    const auto* t = find_topic(ch.topic);
    if (t == nullptr) {
      std::fprintf(stderr, "tbt-recorder: skipping topic %s: not a TbT topic\n", ch.topic.c_str());
      continue;
    }
    if (ch.message_encoding != "cdr") {
      std::fprintf(stderr, "tbt-recorder: skipping topic %s: encoding '%s', not cdr\n",
                   ch.topic.c_str(), ch.message_encoding.c_str());
      continue;
    }
    auto p = t->publisher(participant);
    if (!p) return std::unexpected(p.error());
    publishers[ch.topic] = std::move(*p);
  }
  if (publishers.empty()) return make_error("nothing to play: no TbT topic in " + name);
  // Discovery takes a moment: give subscribers the chance to match before the first message.
  // Every played topic is waited for (within the bound): a volatile topic whose reader matched
  // later than another topic's would lose its first messages.
  const auto wait_until = std::chrono::steady_clock::now() +
                          std::chrono::duration<double>(options.wait_for_subscribers);
  while (std::chrono::steady_clock::now() < wait_until && !stop) {
    bool all = std::all_of(publishers.begin(), publishers.end(),
                           [](const auto& p) { return p.second->matched() > 0; });
    if (all) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  PlayReport out;
  bool first_round = true;
  do {
    const auto t0 = std::chrono::steady_clock::now();
    std::uint64_t first = 0;
    bool started = false;
    auto r = mcap::scan(path, [&](const mcap::MessageView& m) {
      if (stop) return;
      auto it = publishers.find(m.channel->topic);
      if (it == publishers.end()) return;
      if (!started) first = m.log_time, started = true;
      const double at = (m.log_time >= first ? m.log_time - first : 0) * 1e-9 / options.rate;
      std::this_thread::sleep_until(t0 +
                                    std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>(at)));
      // publish checks the message whole before anything of it reaches the bus.
      if (auto p = it->second->publish(m.data); p) {
        ++out.published;
      } else if (p.error().code == ErrorCode::kUnavailable) {
        ++out.refused;
      } else if (first_round) {
        count_invalid(out.invalid, m, p.error());
      }
    });
    if (!r) return std::unexpected(r.error());
    first_round = false;
  } while (options.loop && !stop);
  // Reliable readers get the last messages before the process leaves the bus.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  for (auto& [topic, p] : publishers) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    p->wait_for_acknowledgments(std::max(left, std::chrono::milliseconds(0)));
  }
  return out;
}

}  // namespace tbt::recorder

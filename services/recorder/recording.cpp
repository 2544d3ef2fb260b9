#include "recording.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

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
  auto w = mcap::Writer::open(options.out,
                              {options.compression, options.chunk_size, "", "tbt-recorder"});
  if (!w) return std::unexpected(w.error());
  r->writer_ = std::move(*w);
  std::map<std::string, std::uint16_t> schemas;
  for (const auto* t : r->topics_) {
    auto& s = schemas[t->type_name];
    if (s == 0) s = r->writer_->add_schema(t->type_name, "omgidl", idl_text());
    r->channels_.push_back(
        r->writer_->add_channel(s, t->name, "cdr", {{"qos_profile", t->profile}}));
  }
  r->stats_.assign(r->topics_.size(), {});
  r->options_ = std::move(options);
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
    auto r = drain();
    if (r && std::chrono::steady_clock::now() - last_chunk >
                 std::chrono::duration<double>(options_.chunk_seconds)) {
      std::lock_guard<std::mutex> w(write_mutex_);
      r = writer_->flush_chunk();
      last_chunk = std::chrono::steady_clock::now();
    }
    if (!r) {
      std::lock_guard<std::mutex> l(mutex_);
      if (error_.empty()) error_ = r.error().message;
    }
  }
}

Result<void> Recorder::stop() {
  if (!writer_) return {};
  subscriptions_.clear();  // no more callbacks after this
  {
    std::lock_guard<std::mutex> l(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  auto r = drain();
  std::map<std::string, std::string> meta;
  for (std::size_t i = 0; i < topics_.size(); ++i) {
    meta["received." + topics_[i]->name] = std::to_string(stats_[i].received);
    meta["lost." + topics_[i]->name] = std::to_string(stats_[i].lost);
  }
  if (r) r = writer_->add_metadata("tbt.recorder", meta);
  auto c = writer_->close();
  writer_.reset();
  if (!r) return r;
  return c;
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

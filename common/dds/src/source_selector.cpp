#include "tbt/dds/source_selector.hpp"

#include <cstring>

namespace tbt::dds {

WriterKey writer_of(const eprosima::fastdds::dds::SampleInfo& info) {
  WriterKey k{};
  // The handle's value converts to its 16 octets (the writer's GUID).
  const eprosima::fastrtps::rtps::octet* v = info.publication_handle.value;
  std::memcpy(k.data(), v, k.size());
  return k;
}

std::string describe(const WriterKey& key) {
  static const char* const kHex = "0123456789abcdef";
  std::string s = "writer ";
  for (std::size_t i = 0; i < key.size(); ++i) {
    if (i == 12) s += '.';
    s += kHex[key[i] >> 4];
    s += kHex[key[i] & 15];
  }
  return s;
}

SourceSelector::Verdict SourceSelector::offer(const WriterKey& writer, Clock::time_point now) {
  auto it = heard_.find(writer);
  if (it == heard_.end()) {
    // Bounded: a peer making new writers at will forgets the quietest, never the current one.
    while (heard_.size() >= kept_) {
      auto quietest = heard_.end();
      for (auto h = heard_.begin(); h != heard_.end(); ++h) {
        if (current_ && h->first == *current_) continue;
        if (quietest == heard_.end() || h->second.last < quietest->second.last) quietest = h;
      }
      if (quietest == heard_.end()) break;
      heard_.erase(quietest);
    }
    it = heard_.emplace(writer, Heard{next_order_++, now}).first;
  }
  it->second.last = now;
  if (current_ && *current_ == writer) return Verdict::kAccepted;
  if (current_) {
    auto cur = heard_.find(*current_);
    // The one listened to still speaks, and was heard first: this one waits.
    if (cur != heard_.end() && now - cur->second.last <= silence_ &&
        cur->second.order < it->second.order) {
      ++ignored_;
      last_ignored_ = writer;
      return Verdict::kIgnored;
    }
  }
  const bool had = current_.has_value();
  current_ = writer;
  return had ? Verdict::kSwitched : Verdict::kAccepted;
}

}  // namespace tbt::dds

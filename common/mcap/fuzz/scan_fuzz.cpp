// libFuzzer target for the MCAP scanner (and the writer it must agree with). An input that starts
// with the MCAP magic is a file; any other input describes a recording to write. Beyond "no crash,
// no sanitizer report" (ASan catches any read out of bounds) it checks:
//   - a file: a refusal has a non-empty, valid UTF-8 message; an accepted file's report is
//     consistent (counts, times, sizes, complete <=> not cut short, text valid UTF-8); any prefix
//     of it scans too and delivers a prefix of its messages; the first `readable_bytes` of a
//     prefix deliver exactly what the prefix did;
//   - a described recording: written by the writer (uncompressed chunks of a fuzzed size, a few
//     channels, metadata), it scans back complete and verified with every message, byte for byte
//     and in order, from the file and from memory; cut anywhere it delivers a prefix of them; cut
//     and with bytes changed, what a scan accepts is a subsequence of them whenever the data
//     section's CRC was verified, and a refusal says why in UTF-8;
//   - recovering (ScanOptions::recover): a file scans as it does strictly whenever nothing was
//     skipped, and a skip means the file was not read whole; a written recording with one chunk's
//     length changed delivers every message but that chunk's, in order, with its metadata.
#include <fuzzer/FuzzedDataProvider.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "tbt/mcap/mcap.hpp"

namespace {

namespace mcap = tbt::mcap;
using Bytes = std::vector<std::uint8_t>;

void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "mcap_scan_fuzz: check failed: %s\n", what);
    std::abort();
  }
}

// An independent UTF-8 check (RFC 3629), so the scanner's own is not what judges it.
bool utf8(const std::string& s) {
  std::size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    std::size_t n = 0;
    std::uint32_t cp = 0;
    if (c < 0x80) {
      ++i;
      continue;
    } else if (c >= 0xC2 && c <= 0xDF) {
      n = 1, cp = c & 0x1F;
    } else if (c >= 0xE0 && c <= 0xEF) {
      n = 2, cp = c & 0x0F;
    } else if (c >= 0xF0 && c <= 0xF4) {
      n = 3, cp = c & 0x07;
    } else {
      return false;
    }
    for (std::size_t k = 1; k <= n; ++k) {
      if (i + k >= s.size()) return false;
      const auto d = static_cast<unsigned char>(s[i + k]);
      if ((d & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (d & 0x3F);
    }
    if ((n == 2 && cp < 0x800) || (n == 3 && (cp < 0x10000 || cp > 0x10FFFF)) ||
        (cp >= 0xD800 && cp <= 0xDFFF))
      return false;
    i += n + 1;
  }
  return true;
}

struct Message {
  std::string topic;
  std::uint32_t sequence;
  std::uint64_t log_time, publish_time;
  Bytes data;
  bool operator==(const Message&) const = default;
};

struct Scanned {
  tbt::Result<mcap::ScanReport> report;
  std::vector<Message> messages;
};

Scanned scan_memory(std::span<const std::uint8_t> file, const mcap::ScanOptions& options = {}) {
  std::vector<Message> got;
  auto r = mcap::scan_bytes(file, options, [&](const mcap::MessageView& m) {
    check(m.channel != nullptr, "a message has its channel");
    got.push_back({m.channel->topic, m.sequence, m.log_time, m.publish_time,
                   Bytes(m.data.begin(), m.data.end())});
  });
  return {std::move(r), std::move(got)};
}

bool is_prefix(const std::vector<Message>& a, const std::vector<Message>& of) {
  return a.size() <= of.size() && std::equal(a.begin(), a.end(), of.begin());
}
bool is_subsequence(const std::vector<Message>& a, const std::vector<Message>& of) {
  std::size_t j = 0;
  for (const auto& m : a) {
    while (j < of.size() && !(of[j] == m)) ++j;
    if (j == of.size()) return false;
    ++j;
  }
  return true;
}

// What every scan result must satisfy, accepted or refused.
void check_result(const Scanned& s, std::size_t size) {
  if (!s.report) {
    check(!s.report.error().message.empty(), "a refusal says why");
    check(utf8(s.report.error().message), "a refusal is valid UTF-8");
    return;
  }
  const auto& r = *s.report;
  check(r.file_size == size, "file_size is the input's size");
  check(r.readable_bytes <= r.file_size, "readable_bytes within the file");
  check(r.complete == r.cut_short.empty(), "complete exactly when not cut short");
  check(r.messages == s.messages.size(), "every counted message was delivered");
  std::uint64_t counted = 0;
  for (const auto& [id, n] : r.channel_counts) {
    check(r.channels.contains(id), "counts only for known channels");
    counted += n;
  }
  check(counted == r.messages, "per-channel counts add up");
  std::uint64_t chunks = 0;
  for (const auto& [c, n] : r.compressions) chunks += n;
  check(chunks == r.chunks, "per-compression chunk counts add up");
  for (const auto& m : s.messages)
    check(m.log_time >= r.start_time && m.log_time <= r.end_time, "times within start..end");
  check(utf8(r.cut_short) && utf8(r.profile) && utf8(r.library), "report text is UTF-8");
  for (const auto& d : r.damaged) check(utf8(d.what), "a damage is said in UTF-8");
  check(r.damaged.empty() || !r.complete, "a file with a damaged record is not read whole");
  for (const auto& [id, ch] : r.channels) {
    check(utf8(ch.topic) && utf8(ch.message_encoding), "channel text is UTF-8");
    for (const auto& [k, v] : ch.metadata) check(utf8(k) && utf8(v), "channel metadata UTF-8");
  }
  for (const auto& [id, sc] : r.schemas) check(utf8(sc.name) && utf8(sc.encoding), "schema text");
  for (const auto& [name, values] : r.metadata) {
    check(utf8(name), "metadata name is UTF-8");
    for (const auto& [k, v] : values) check(utf8(k) && utf8(v), "metadata values are UTF-8");
  }
}

// Recovering changes a scan only where it skips a damaged record.
void check_recovering(std::span<const std::uint8_t> file, const Scanned& strict) {
  const Scanned recovering = scan_memory(file, {.recover = true});
  check_result(recovering, file.size());
  if (!recovering.report || !recovering.report->damaged.empty()) return;
  check(strict.report.has_value(), "nothing skipped: accepted strictly too");
  check(recovering.messages == strict.messages, "nothing skipped: the strict scan's messages");
  check(recovering.report->cut_short == strict.report->cut_short &&
            recovering.report->complete == strict.report->complete,
        "nothing skipped: the strict scan's report");
}

void fuzz_file(std::span<const std::uint8_t> file) {
  const Scanned full = scan_memory(file);
  check_result(full, file.size());
  check_recovering(file, full);
  if (!full.report) return;
  // A prefix (cut where the input's last bytes say): what a file cut short there would hold.
  std::size_t cut = file.size();
  if (file.size() >= 2) cut = (file[file.size() - 1] | (file[file.size() - 2] << 8)) % file.size();
  const Scanned part = scan_memory(file.first(cut));
  check_result(part, cut);
  if (cut < 8) {
    check(!part.report, "less than the magic is not MCAP");
    return;
  }
  check(part.report.has_value(), "a prefix of an accepted file is accepted");
  check(is_prefix(part.messages, full.messages), "a prefix delivers a prefix of the messages");
  check(part.report->messages <= full.report->messages, "a prefix holds no more");
  // readable_bytes is where the last complete record ends: those bytes hold all that was read.
  const Scanned readable = scan_memory(file.first(part.report->readable_bytes));
  check(readable.report.has_value() && readable.messages == part.messages,
        "the readable part delivers what the prefix delivered");
}

std::string ascii(FuzzedDataProvider& in, std::size_t max) {
  std::string s = in.ConsumeRandomLengthString(max);
  for (auto& c : s) c = static_cast<char>(0x20 + static_cast<unsigned char>(c) % 0x5F);
  return s;
}

std::filesystem::path temp_file() {
  static const std::filesystem::path p = [] {
    std::error_code ec;
    auto dir = std::filesystem::path("/dev/shm");
    if (!std::filesystem::is_directory(dir, ec)) dir = std::filesystem::temp_directory_path();
    return dir / ("tbt_mcap_scan_fuzz_" + std::to_string(::getpid()) + ".mcap");
  }();
  return p;
}

void fuzz_recording(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  mcap::WriterOptions options;
  options.compression = mcap::Compression::kNone;
  options.chunk_size = in.ConsumeIntegralInRange<std::size_t>(1, 2048);
  options.profile = in.ConsumeBool() ? "x-tbt" : "";
  options.library = ascii(in, 16);
  const auto path = temp_file();
  std::vector<Message> written;
  std::map<std::string, std::map<std::string, std::string>> metadata;
  {
    auto w = mcap::Writer::open(path, options);
    check(w.has_value(), "the writer opens its file");
    const auto schema =
        (*w)->add_schema("pkg::msg::dds_::" + ascii(in, 12), "omgidl", ascii(in, 64));
    std::vector<std::uint16_t> channels;
    std::vector<std::string> topics;
    const int n_channels = in.ConsumeIntegralInRange(1, 4);
    for (int i = 0; i < n_channels; ++i) {
      topics.push_back("rt/" + std::to_string(i) + ascii(in, 12));
      std::map<std::string, std::string> meta;
      if (in.ConsumeBool()) meta[ascii(in, 8)] = ascii(in, 8);
      channels.push_back(
          (*w)->add_channel(in.ConsumeBool() ? schema : 0, topics.back(), "cdr", meta));
    }
    const int n_messages = in.ConsumeIntegralInRange(0, 48);
    for (int i = 0; i < n_messages; ++i) {
      if (in.ConsumeIntegralInRange(0, 15) == 0) {
        const std::string name = ascii(in, 8);
        std::map<std::string, std::string> values{{ascii(in, 8), ascii(in, 8)}};
        check((*w)->add_metadata(name, values).has_value(), "metadata is written");
        metadata[name] = values;
      }
      const auto c = in.ConsumeIntegralInRange<std::size_t>(0, channels.size() - 1);
      Message m{topics[c], in.ConsumeIntegral<std::uint32_t>(), in.ConsumeIntegral<std::uint64_t>(),
                in.ConsumeIntegral<std::uint64_t>(),
                in.ConsumeBytes<std::uint8_t>(in.ConsumeIntegralInRange<std::size_t>(0, 300))};
      check((*w)->write(channels[c], m.sequence, m.log_time, m.publish_time, m.data).has_value(),
            "a message is written");
      written.push_back(std::move(m));
    }
    check((*w)->close().has_value(), "the writer closes its file");
  }
  Bytes file(std::filesystem::file_size(path));
  {
    std::ifstream f(path, std::ios::binary);
    f.read(reinterpret_cast<char*>(file.data()), static_cast<std::streamsize>(file.size()));
    check(f.good(), "the writer's file is read back");
  }
  // From the file, then from memory: the same, and every message as written.
  std::vector<Message> from_file;
  std::vector<std::uint64_t> chunk_of;  // each message's chunk offset
  auto r = mcap::scan(path, [&](const mcap::MessageView& m) {
    from_file.push_back({m.channel->topic, m.sequence, m.log_time, m.publish_time,
                         Bytes(m.data.begin(), m.data.end())});
    chunk_of.push_back(m.offset);
  });
  check(r.has_value(), "the writer's file scans");
  check(r->complete && r->cut_short.empty() && r->data_verified, "the writer's file is complete");
  check(r->readable_bytes == file.size(), "all of it is readable");
  check(from_file == written, "every message comes back, in order, byte for byte");
  check(r->metadata == metadata, "the metadata comes back");
  check(r->profile == options.profile && r->library == options.library, "the header comes back");
  check(r->summary_verified, "the writer's summary CRC holds");
  const Scanned whole = scan_memory(file);
  check_result(whole, file.size());
  check(whole.report.has_value() && whole.messages == written, "memory and file agree");

  // One chunk's length changed: a recovering scan finds every other chunk through the index.
  if (!chunk_of.empty()) {
    std::vector<std::uint64_t> chunks;
    for (const auto c : chunk_of) {
      if (chunks.empty() || chunks.back() != c) chunks.push_back(c);
    }
    const auto damaged = chunks[in.ConsumeIntegralInRange<std::size_t>(0, chunks.size() - 1)];
    Bytes copy = file;
    std::uint64_t length = 0;
    for (int i = 0; i < 8; ++i) length |= std::uint64_t{copy[damaged + 1 + i]} << (8 * i);
    const auto changed_to = length ^ in.ConsumeIntegralInRange<std::uint64_t>(1, ~0ULL);
    for (int i = 0; i < 8; ++i)
      copy[damaged + 1 + i] = static_cast<std::uint8_t>(changed_to >> (8 * i));
    const Scanned recovered = scan_memory(copy, {.recover = true});
    check_result(recovered, copy.size());
    check(recovered.report.has_value(), "a damaged chunk length is recovered from");
    std::vector<Message> expected;
    for (std::size_t i = 0; i < written.size(); ++i) {
      if (chunk_of[i] != damaged) expected.push_back(written[i]);
    }
    check(recovered.messages == expected, "every message but the damaged chunk's, in order");
    check(recovered.report->damaged.size() == 1 && recovered.report->damaged[0].offset == damaged,
          "the damaged chunk is the one skipped");
    check(recovered.report->chunks + 1 == chunks.size() &&
              recovered.report->indexed_chunks == chunks.size(),
          "the other chunks are read");
    check(recovered.report->metadata == metadata, "the metadata is read through its index");
  }

  // Cut, and perhaps changed.
  const auto cut = in.ConsumeIntegralInRange<std::size_t>(0, file.size());
  Bytes changed(file.begin(), file.begin() + static_cast<std::ptrdiff_t>(cut));
  const int flips = changed.empty() ? 0 : in.ConsumeIntegralInRange(0, 3);
  for (int i = 0; i < flips; ++i) {
    const auto at = in.ConsumeIntegralInRange<std::size_t>(0, changed.size() - 1);
    changed[at] ^= in.ConsumeIntegralInRange<std::uint8_t>(1, 255);
  }
  const Scanned after = scan_memory(changed);
  check_result(after, changed.size());
  check_recovering(changed, after);
  if (flips == 0 && cut >= 8) {
    check(after.report.has_value(), "a cut-short file is not an error");
    check(is_prefix(after.messages, written), "a cut-short file delivers a prefix of the messages");
    check(cut < file.size() || after.messages == written, "uncut: everything");
  } else if (after.report && after.report->data_verified) {
    check(is_subsequence(after.messages, written), "nothing is made up in a verified file");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size >= 8 && std::memcmp(data, mcap::kMagic, 8) == 0) {
    fuzz_file({data, size});
  } else {
    fuzz_recording(data, size);
  }
  return 0;
}

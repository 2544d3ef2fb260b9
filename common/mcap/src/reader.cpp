#include <cerrno>
#include <cstring>

#include "bytes.hpp"
#include "codec.hpp"
#include "tbt/core/text.hpp"
#include "tbt/mcap/mcap.hpp"

namespace tbt::mcap {

using namespace detail;

namespace {

// The largest record taken: a chunk of the largest uncompressed size, with room for a codec that
// inflated it. A longer one is corrupt, and reading it would allocate as much.
constexpr std::uint64_t kMaxRecordBytes = 2 * kMaxChunkBytes;

std::string at(std::uint64_t offset) {
  return " at offset " + std::to_string(offset);
}

// MCAP's strings are UTF-8; they become text here (info, messages, topic names), so they are
// checked once, at the boundary.
bool all_text(std::initializer_list<const std::string*> strings) {
  for (const auto* s : strings) {
    if (!is_valid_utf8(*s)) return false;
  }
  return true;
}
bool all_text(const std::map<std::string, std::string>& m) {
  for (const auto& [k, v] : m) {
    if (!is_valid_utf8(k) || !is_valid_utf8(v)) return false;
  }
  return true;
}

class Scanner {
 public:
  Scanner(ScanReport& report, const std::function<void(const MessageView&)>& on_message)
      : report_(report), on_message_(on_message) {}

  // One record of the data section (`chunk` = nullopt), or of the chunk at `offset` (`chunk` =
  // the record's offset among the chunk's records).
  Result<void> handle(std::uint8_t opcode, std::span<const std::uint8_t> content,
                      std::uint64_t offset, std::optional<std::uint64_t> chunk) {
    const bool in_chunk = chunk.has_value();
    const std::string loc =
        in_chunk ? " in the chunk" + at(offset) + " (record at " + std::to_string(*chunk) + ")"
                 : at(offset);
    Cursor c(content);
    if (!seen_header_ && opcode != kHeader)
      return make_error("the first record" + at(offset) + " is not a header (opcode " +
                        std::to_string(opcode) + ")");
    switch (opcode) {
      case kHeader: {
        if (in_chunk) return make_error("a header record inside a chunk" + loc);
        if (seen_header_) return make_error("a second header record" + loc);
        seen_header_ = true;
        report_.profile = c.str();
        report_.library = c.str();
        if (!c.ok()) return make_error("malformed header record" + loc);
        if (!all_text({&report_.profile, &report_.library})) {
          report_.profile.clear();
          report_.library.clear();
          return make_error("header record" + loc + ": its profile or library is not UTF-8");
        }
        break;
      }
      case kSchema: {
        Schema s;
        s.id = c.le<std::uint16_t>();
        s.name = c.str();
        s.encoding = c.str();
        s.data = c.str();
        if (!c.ok()) return make_error("malformed schema record" + loc);
        if (s.id == 0) return make_error("schema record with id 0" + loc);
        if (!all_text({&s.name, &s.encoding}))
          return make_error("schema record" + loc + ": its name or encoding is not UTF-8");
        report_.schemas[s.id] = std::move(s);
        break;
      }
      case kChannel: {
        Channel ch;
        ch.id = c.le<std::uint16_t>();
        ch.schema_id = c.le<std::uint16_t>();
        ch.topic = c.str();
        ch.message_encoding = c.str();
        ch.metadata = c.string_map();
        if (!c.ok()) return make_error("malformed channel record" + loc);
        if (!all_text({&ch.topic, &ch.message_encoding}) || !all_text(ch.metadata))
          return make_error("channel record" + loc +
                            ": its topic, encoding or metadata is not UTF-8");
        if (ch.schema_id != 0 && !report_.schemas.contains(ch.schema_id)) {
          return make_error("channel '" + ch.topic + "'" + loc + " names unknown schema " +
                            std::to_string(ch.schema_id));
        }
        report_.channels[ch.id] = std::move(ch);
        break;
      }
      case kMessage: {
        const auto channel = c.le<std::uint16_t>();
        const auto sequence = c.le<std::uint32_t>();
        const auto log_time = c.le<std::uint64_t>();
        const auto publish_time = c.le<std::uint64_t>();
        auto data = c.rest();
        if (!c.ok()) return make_error("malformed message record" + loc);
        auto it = report_.channels.find(channel);
        if (it == report_.channels.end()) {
          return make_error("message" + loc + " on unknown channel " + std::to_string(channel));
        }
        report_.start_time =
            report_.messages == 0 ? log_time : std::min(report_.start_time, log_time);
        report_.end_time = std::max(report_.end_time, log_time);
        ++report_.messages;
        ++report_.channel_counts[channel];
        if (on_message_)
          on_message_(
              MessageView{&it->second, sequence, log_time, publish_time, data, offset, chunk});
        break;
      }
      case kChunk: {
        if (in_chunk) return make_error("a chunk inside a chunk" + loc);
        c.le<std::uint64_t>();  // start time
        c.le<std::uint64_t>();  // end time
        const auto size = c.le<std::uint64_t>();
        const auto crc = c.le<std::uint32_t>();
        const auto compression = c.str();
        const auto n = c.le<std::uint64_t>();
        auto records = c.bytes(n);
        if (!c.ok()) return make_error("malformed chunk record" + loc);
        auto plain = decompress(compression, records, size, offset);
        if (!plain) return std::unexpected(plain.error());
        if (crc != 0 && crc32(*plain) != crc)
          return make_error("chunk" + loc + " fails its CRC: corrupt");
        ++report_.chunks;
        ++report_.compressions[compression.empty() ? "none" : compression];
        // Inner records: every one must fit (a chunk is written whole; a short one is corrupt).
        std::span<const std::uint8_t> rest(*plain);
        std::uint64_t inner = 0;
        while (!rest.empty()) {
          if (rest.size() < 9) return make_error("chunk" + loc + " ends inside a record");
          Cursor h(rest);
          const auto op = h.le<std::uint8_t>();
          const auto len = h.le<std::uint64_t>();
          if (len > rest.size() - 9)
            return make_error("chunk" + loc + ": record" + at(inner) + " overruns it");
          if (auto r = handle(op, rest.subspan(9, len), offset, inner); !r) return r;
          rest = rest.subspan(9 + len);
          inner += 9 + len;
        }
        break;
      }
      case kMetadata: {
        auto name = c.str();
        auto values = c.string_map();
        if (!c.ok()) return make_error("malformed metadata record" + loc);
        if (!is_valid_utf8(name) || !all_text(values))
          return make_error("metadata record" + loc + ": its name or values are not UTF-8");
        report_.metadata[name] = std::move(values);
        break;
      }
      default:
        break;  // indexes, statistics, summary offsets, unknown opcodes: not needed to read
    }
    return {};
  }

 private:
  ScanReport& report_;
  const std::function<void(const MessageView&)>& on_message_;
  bool seen_header_ = false;
};

// Where the bytes come from: a file read record by record (a recording is not loaded whole), or
// a buffer. `read` copies up to `n` bytes and says how many there were.
struct FileSource {
  std::FILE* file;
  std::size_t read(void* out, std::size_t n) { return std::fread(out, 1, n, file); }
};
struct SpanSource {
  std::span<const std::uint8_t> data;
  std::size_t pos = 0;
  std::size_t read(void* out, std::size_t n) {
    n = std::min(n, data.size() - pos);
    if (n > 0) std::memcpy(out, data.data() + pos, n);
    pos += n;
    return n;
  }
};

template <class Source>
Result<ScanReport> scan_source(Source& source, std::uint64_t size, const std::string& file_name,
                               const std::function<void(const MessageView&)>& on_message) {
  ScanReport report;
  report.file_size = size;
  const std::string name = to_valid_utf8(file_name) + ": ";
  unsigned char magic[8];
  if (source.read(magic, 8) != 8 || std::memcmp(magic, kMagic, 8) != 0) {
    return make_error(name + "not an MCAP file (no MCAP magic at the start)");
  }
  Scanner scanner(report, on_message);
  std::uint64_t offset = 8;
  std::uint32_t data_crc = crc32({kMagic, 8});
  report.readable_bytes = 8;
  Bytes content;
  bool in_summary = false;
  while (true) {
    std::uint8_t head[9];
    const std::size_t got = source.read(head, 9);
    if (got == 0) {
      report.cut_short = "the file ends" + at(offset) + " without a footer";
      break;
    }
    if (got < 9) {
      report.cut_short = "the file ends inside a record header" + at(offset);
      break;
    }
    Cursor h({head, 9});
    const auto opcode = h.le<std::uint8_t>();
    const auto len = h.le<std::uint64_t>();
    const std::uint64_t left = report.file_size - std::min(report.file_size, offset + 9);
    if (len > left) {
      report.cut_short = "record" + at(offset) + " (opcode " + std::to_string(opcode) + ") needs " +
                         std::to_string(len) + " bytes; the file ends " + std::to_string(left) +
                         " bytes later";
      break;
    }
    if (len > kMaxRecordBytes) {
      return make_error(name + "record" + at(offset) + " claims " + std::to_string(len) +
                        " bytes, more than any record this reader takes: corrupt");
    }
    content.resize(len);
    if (source.read(content.data(), len) != len) {
      report.cut_short = "read error in the record" + at(offset);
      break;
    }
    if (opcode == kDataEnd) {
      Cursor c(content);
      const auto crc = c.le<std::uint32_t>();
      if (c.ok() && crc != 0 && crc != data_crc)
        return make_error(name + "the data section fails its CRC: corrupt");
      report.data_verified = c.ok() && crc != 0;
      in_summary = true;
    } else if (opcode == kFooter) {
      report.readable_bytes = offset + 9 + len;
      unsigned char end[8];
      report.complete = source.read(end, 8) == 8 && std::memcmp(end, kMagic, 8) == 0;
      if (report.complete) {
        report.readable_bytes += 8;
      } else {
        report.cut_short = "the footer is not followed by the MCAP magic";
      }
      break;
    } else if (!in_summary) {
      // The summary repeats schemas and channels; the data section alone is what a cut-short
      // file still has, so only it is read.
      if (auto r = scanner.handle(opcode, content, offset, std::nullopt); !r)
        return make_error(r.error().code, name + r.error().message);
    }
    data_crc = crc32({head, 9}, data_crc);
    data_crc = crc32(content, data_crc);
    offset += 9 + len;
    report.readable_bytes = offset;
  }
  return report;
}

}  // namespace

std::string where(const MessageView& message) {
  if (!message.offset_in_chunk) return at(message.offset).substr(1);
  return "in the chunk" + at(message.offset) + ", record at " +
         std::to_string(*message.offset_in_chunk) + " of it";
}

Result<ScanReport> scan(const std::filesystem::path& path,
                        const std::function<void(const MessageView&)>& on_message) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr)
    return make_error(ErrorCode::kUnavailable,
                      "cannot open " + to_valid_utf8(path.string()) + ": " + std::strerror(errno));
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> guard(f, std::fclose);
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  FileSource source{f};
  return scan_source(source, ec ? 0 : size, path.string(), on_message);
}

Result<ScanReport> scan_bytes(std::span<const std::uint8_t> file,
                              const std::function<void(const MessageView&)>& on_message,
                              const std::string& name) {
  SpanSource source{file};
  return scan_source(source, file.size(), name, on_message);
}

}  // namespace tbt::mcap

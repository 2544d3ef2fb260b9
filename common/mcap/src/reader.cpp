#include <cerrno>
#include <cstdio>
#include <cstring>
#include <optional>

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
        auto chunk = open_chunk(content, offset);
        if (!chunk) return std::unexpected(chunk.error());
        return chunk_records(*chunk, offset);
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

  struct Chunk {
    Bytes records;  // uncompressed
    std::string compression;
  };
  // A chunk record's content, decompressed and checked whole (CRC, every inner record inside it)
  // before anything of it is delivered: what fails here is damage, not a wrong record.
  static Result<Chunk> open_chunk(std::span<const std::uint8_t> content, std::uint64_t offset) {
    const std::string loc = at(offset);
    Cursor c(content);
    c.le<std::uint64_t>();  // start time
    c.le<std::uint64_t>();  // end time
    const auto size = c.le<std::uint64_t>();
    const auto crc = c.le<std::uint32_t>();
    auto compression = c.str();
    const auto n = c.le<std::uint64_t>();
    auto records = c.bytes(n);
    if (!c.ok()) return make_error("malformed chunk record" + loc);
    auto plain = decompress(compression, records, size, offset);
    if (!plain) return std::unexpected(plain.error());
    if (crc != 0 && crc32(*plain) != crc)
      return make_error("chunk" + loc + " fails its CRC: corrupt");
    // Inner records: every one must fit (a chunk is written whole; a short one is corrupt).
    std::span<const std::uint8_t> rest(*plain);
    std::uint64_t inner = 0;
    while (!rest.empty()) {
      if (rest.size() < 9) return make_error("chunk" + loc + " ends inside a record");
      Cursor h(rest);
      h.le<std::uint8_t>();
      const auto len = h.le<std::uint64_t>();
      if (len > rest.size() - 9)
        return make_error("chunk" + loc + ": record" + at(inner) + " overruns it");
      rest = rest.subspan(9 + len);
      inner += 9 + len;
    }
    return Chunk{std::move(*plain), std::move(compression)};
  }

  // The records of an opened chunk, each handled in turn.
  Result<void> chunk_records(const Chunk& chunk, std::uint64_t offset) {
    ++report_.chunks;
    ++report_.compressions[chunk.compression.empty() ? "none" : chunk.compression];
    std::span<const std::uint8_t> rest(chunk.records);
    std::uint64_t inner = 0;
    while (!rest.empty()) {
      Cursor h(rest);
      const auto op = h.le<std::uint8_t>();
      const auto len = h.le<std::uint64_t>();
      if (auto r = handle(op, rest.subspan(9, len), offset, inner); !r) return r;
      rest = rest.subspan(9 + len);
      inner += 9 + len;
    }
    return {};
  }

  bool seen_header() const { return seen_header_; }

 private:
  ScanReport& report_;
  const std::function<void(const MessageView&)>& on_message_;
  bool seen_header_ = false;
};

// Where the bytes come from: a file read record by record (a recording is not loaded whole), or
// a buffer. `read` copies up to `n` bytes and says how many there were.
// `seek` moves to an offset for the next read (the footer and the index are at the end).
struct FileSource {
  std::FILE* file;
  std::size_t read(void* out, std::size_t n) { return std::fread(out, 1, n, file); }
  bool seek(std::uint64_t offset) {
    return ::fseeko(file, static_cast<off_t>(offset), SEEK_SET) == 0;
  }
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
  bool seek(std::uint64_t offset) {
    if (offset > data.size()) return false;
    pos = static_cast<std::size_t>(offset);
    return true;
  }
};

// Reads `n` bytes at `offset` (the source is left after them).
template <class Source>
bool read_at(Source& source, std::uint64_t offset, void* out, std::size_t n) {
  return source.seek(offset) && source.read(out, n) == n;
}

// The CRC of [from, to), read in pieces (a summary can be megabytes).
template <class Source>
std::optional<std::uint32_t> crc_of(Source& source, std::uint64_t from, std::uint64_t to) {
  if (from > to || !source.seek(from)) return std::nullopt;
  std::uint32_t crc = 0;
  Bytes piece(1 << 16);
  while (from < to) {
    const auto n = static_cast<std::size_t>(std::min<std::uint64_t>(piece.size(), to - from));
    if (source.read(piece.data(), n) != n) return std::nullopt;
    crc = crc32({piece.data(), n}, crc);
    from += n;
  }
  return crc;
}

struct Footer {
  std::uint64_t offset = 0;  // of the footer record
  std::uint64_t summary_start = 0, summary_offset_start = 0;
  std::uint32_t summary_crc = 0;
};
constexpr std::uint64_t kFooterBytes = 9 + 20;

// The footer a file ends with (its record, then the magic), if it ends with one.
template <class Source>
std::optional<Footer> read_footer(Source& source, std::uint64_t size) {
  if (size < 8 + kFooterBytes + 8) return std::nullopt;
  std::uint8_t tail[kFooterBytes + 8];
  if (!read_at(source, size - sizeof tail, tail, sizeof tail)) return std::nullopt;
  if (std::memcmp(tail + kFooterBytes, kMagic, 8) != 0) return std::nullopt;
  Cursor c({tail, kFooterBytes});
  if (c.le<std::uint8_t>() != kFooter || c.le<std::uint64_t>() != 20) return std::nullopt;
  Footer f;
  f.offset = size - sizeof tail;
  f.summary_start = c.le<std::uint64_t>();
  f.summary_offset_start = c.le<std::uint64_t>();
  f.summary_crc = c.le<std::uint32_t>();
  return f;
}

// The summary CRC covers the summary's start through the footer's summary offset field.
template <class Source>
Result<bool> check_summary_crc(Source& source, const Footer& f) {
  if (f.summary_start > f.offset || (f.summary_start != 0 && f.summary_start < 8)) {
    return make_error("the footer" + at(f.offset) + " puts the summary at offset " +
                      std::to_string(f.summary_start) + ", outside the file before it: corrupt");
  }
  if (f.summary_crc == 0) return false;  // not written
  const std::uint64_t from = f.summary_start != 0 ? f.summary_start : f.offset;
  const auto crc = crc_of(source, from, f.offset + 9 + 16);
  if (!crc) return make_error("the summary before the footer" + at(f.offset) + " cannot be read");
  if (*crc != f.summary_crc) {
    return make_error("the summary fails the footer's CRC (footer" + at(f.offset) + "): corrupt");
  }
  return true;
}

// What a recovering scan knows from the summary: where each indexed record of the data section
// is, as (opcode, whole record length) by offset, and the summary's schema and channel records.
struct Index {
  std::map<std::uint64_t, std::pair<std::uint8_t, std::uint64_t>> records;
  std::uint64_t chunks = 0;
  std::uint64_t data_end = 0;  // where the data end record is in a standard layout (0: unknown)
  std::vector<std::pair<std::uint8_t, Bytes>> definitions;  // schema and channel contents
};

constexpr std::uint64_t kMaxSummaryBytes = 256ULL << 20;

// The index of a file ending with a usable footer and summary, else nullopt (then a recovering
// scan recovers nothing more than a strict one).
template <class Source>
std::optional<Index> read_index(Source& source, std::uint64_t size) {
  const auto footer = read_footer(source, size);
  if (!footer || footer->summary_start == 0) return std::nullopt;
  auto crc = check_summary_crc(source, *footer);
  if (!crc) return std::nullopt;
  const std::uint64_t end =
      footer->summary_offset_start != 0 ? footer->summary_offset_start : footer->offset;
  if (end < footer->summary_start || end > footer->offset ||
      end - footer->summary_start > kMaxSummaryBytes)
    return std::nullopt;
  Bytes summary(static_cast<std::size_t>(end - footer->summary_start));
  if (!read_at(source, footer->summary_start, summary.data(), summary.size())) return std::nullopt;
  Index index;
  // Indexed records lie in the data section, before its data end record (13 bytes).
  const std::uint64_t data_end = footer->summary_start >= 8 + 13 ? footer->summary_start - 13 : 0;
  const auto inside = [&](std::uint64_t offset, std::uint64_t length) {
    return offset >= 8 && length >= 9 && offset <= data_end && length <= data_end - offset;
  };
  std::span<const std::uint8_t> rest(summary);
  while (rest.size() >= 9) {
    Cursor h(rest);
    const auto op = h.le<std::uint8_t>();
    const auto len = h.le<std::uint64_t>();
    if (len > rest.size() - 9) break;
    const auto content = rest.subspan(9, static_cast<std::size_t>(len));
    Cursor c(content);
    if (op == kChunkIndex) {
      c.le<std::uint64_t>();  // message start time
      c.le<std::uint64_t>();  // message end time
      const auto offset = c.le<std::uint64_t>();
      const auto length = c.le<std::uint64_t>();
      if (c.ok() && inside(offset, length)) {
        index.records[offset] = {kChunk, length};
        ++index.chunks;
      }
    } else if (op == kMetadataIndex) {
      const auto offset = c.le<std::uint64_t>();
      const auto length = c.le<std::uint64_t>();
      if (c.ok() && inside(offset, length)) index.records[offset] = {kMetadata, length};
    } else if (op == kSchema || op == kChannel) {
      index.definitions.emplace_back(op, Bytes(content.begin(), content.end()));
    }
    rest = rest.subspan(9 + static_cast<std::size_t>(len));
  }
  if (index.chunks == 0) return std::nullopt;
  index.data_end = data_end;
  return index;
}

template <class Source>
Result<ScanReport> scan_source(Source& source, std::uint64_t size, const std::string& file_name,
                               const ScanOptions& options,
                               const std::function<void(const MessageView&)>& on_message) {
  ScanReport report;
  report.file_size = size;
  const std::string name = to_valid_utf8(file_name) + ": ";
  unsigned char magic[8];
  if (source.read(magic, 8) != 8 || std::memcmp(magic, kMagic, 8) != 0) {
    return make_error(name + "not an MCAP file (no MCAP magic at the start)");
  }
  std::optional<Index> index;
  if (options.recover) {
    index = read_index(source, size);
    if (index) report.indexed_chunks = index->chunks;
    if (!source.seek(8)) return make_error(name + "cannot read the file again after its index");
  }
  Scanner scanner(report, on_message);
  std::uint64_t offset = 8;
  std::uint32_t data_crc = crc32({kMagic, 8});
  report.readable_bytes = 8;
  Bytes content;
  bool in_summary = false;
  bool definitions_merged = false;
  // A damaged record: skipped to the next indexed record after it when recovering (true), else
  // the caller reports it as before (false).
  const auto skip_damage = [&](std::string what) -> bool {
    if (!index || in_summary || !scanner.seen_header()) return false;
    report.damaged.push_back({offset, to_valid_utf8(what)});
    // The summary's schemas and channels, for messages after the damage whose definitions were
    // in it (ids already known keep theirs; a bad definition is left out).
    if (!definitions_merged) {
      definitions_merged = true;
      for (const auto& [op, bytes] : index->definitions) {
        Cursor c(bytes);
        const auto id = c.le<std::uint16_t>();
        const bool known =
            op == kSchema ? report.schemas.contains(id) : report.channels.contains(id);
        if (c.ok() && !known) (void)scanner.handle(op, bytes, offset, std::nullopt);
      }
    }
    // The data end record is a target too, but not checked as the indexed ones are: the summary
    // does not say where it is, only where it ends.
    const auto next = index->records.upper_bound(offset);
    std::uint64_t target = next != index->records.end() ? next->first : size;
    if (index->data_end > offset) target = std::min(target, index->data_end);
    if (target >= size || !source.seek(target)) {
      offset = size;  // nothing indexed after it
      return true;
    }
    offset = target;
    return true;
  };
  while (true) {
    if (offset >= size && !report.damaged.empty()) break;  // skipped past the last indexed record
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
    if (index && !in_summary) {
      const auto known = index->records.find(offset);
      if (known != index->records.end() &&
          (known->second.first != opcode || known->second.second != 9 + len)) {
        if (skip_damage("the record" + at(offset) + " (opcode " + std::to_string(opcode) + ", " +
                        std::to_string(9 + len) + " bytes) is not the one the summary " +
                        "indexes there (opcode " + std::to_string(known->second.first) + ", " +
                        std::to_string(known->second.second) + " bytes)"))
          continue;
      }
    }
    if (len > left) {
      const std::string what = "record" + at(offset) + " (opcode " + std::to_string(opcode) +
                               ") needs " + std::to_string(len) + " bytes; the file ends " +
                               std::to_string(left) + " bytes later";
      if (skip_damage(what)) continue;
      report.cut_short = what;
      // The same words whether recovering or not (nothing was skipped).
      if (read_footer(source, size)) {
        report.cut_short +=
            ", but the file ends with a footer: the record's length is damaged, "
            "not the file cut short";
      }
      break;
    }
    if (len > kMaxRecordBytes) {
      const std::string what = "record" + at(offset) + " claims " + std::to_string(len) +
                               " bytes, more than any record this reader takes: corrupt";
      if (skip_damage(what)) continue;
      return make_error(name + what);
    }
    content.resize(len);
    if (source.read(content.data(), len) != len) {
      report.cut_short = "read error in the record" + at(offset);
      break;
    }
    if (opcode == kDataEnd) {
      Cursor c(content);
      const auto crc = c.le<std::uint32_t>();
      // After a skipped record the CRC cannot match: the damage is reported already.
      if (report.damaged.empty() && c.ok() && crc != 0 && crc != data_crc) {
        const std::string what = "the data section fails its CRC: corrupt";
        if (!index) return make_error(name + what);
        report.damaged.push_back({offset, what});
      }
      report.data_verified = report.damaged.empty() && c.ok() && crc != 0;
      in_summary = true;
    } else if (opcode == kFooter) {
      if (report.damaged.empty()) report.readable_bytes = offset + 9 + len;
      unsigned char end[8];
      const bool magic_follows = source.read(end, 8) == 8 && std::memcmp(end, kMagic, 8) == 0;
      if (magic_follows && report.damaged.empty()) report.readable_bytes += 8;
      if (!magic_follows) {
        report.cut_short = "the footer is not followed by the MCAP magic";
        break;
      }
      Cursor c(content);
      Footer f;
      f.offset = offset;
      f.summary_start = c.le<std::uint64_t>();
      f.summary_offset_start = c.le<std::uint64_t>();
      f.summary_crc = c.le<std::uint32_t>();
      if (!c.ok()) return make_error(name + "malformed footer record" + at(offset));
      auto verified = check_summary_crc(source, f);
      if (!verified) {
        if (!options.recover) return make_error(name + verified.error().message);
        report.damaged.push_back({offset, verified.error().message});
      } else {
        report.summary_verified = *verified;
      }
      report.complete = report.damaged.empty();
      break;
    } else if (!in_summary) {
      // The summary repeats schemas and channels; the data section alone is what a cut-short
      // file still has, so only it is read.
      if (opcode == kChunk && scanner.seen_header()) {
        auto chunk = Scanner::open_chunk(content, offset);
        if (!chunk) {
          if (skip_damage(chunk.error().message)) continue;
          return make_error(chunk.error().code, name + chunk.error().message);
        }
        if (auto r = scanner.chunk_records(*chunk, offset); !r)
          return make_error(r.error().code, name + r.error().message);
      } else if (auto r = scanner.handle(opcode, content, offset, std::nullopt); !r) {
        return make_error(r.error().code, name + r.error().message);
      }
    }
    data_crc = crc32({head, 9}, data_crc);
    data_crc = crc32(content, data_crc);
    offset += 9 + len;
    if (report.damaged.empty()) report.readable_bytes = offset;
  }
  if (!report.damaged.empty()) {
    const auto n = report.damaged.size();
    std::string why = std::to_string(n) + (n == 1 ? " damaged record" : " damaged records") +
                      " skipped (the first: " + report.damaged.front().what + "); " +
                      std::to_string(report.chunks) + " of " +
                      std::to_string(report.indexed_chunks) +
                      " chunks read through the chunk index";
    report.cut_short = report.cut_short.empty() ? why : why + "; " + report.cut_short;
    report.complete = false;
  }
  return report;
}

}  // namespace

std::string where(const MessageView& message) {
  if (!message.offset_in_chunk) return at(message.offset).substr(1);
  return "in the chunk" + at(message.offset) + ", record at " +
         std::to_string(*message.offset_in_chunk) + " of it";
}

Result<ScanReport> scan(const std::filesystem::path& path, const ScanOptions& options,
                        const std::function<void(const MessageView&)>& on_message) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr)
    return make_error(ErrorCode::kUnavailable,
                      "cannot open " + to_valid_utf8(path.string()) + ": " + std::strerror(errno));
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> guard(f, std::fclose);
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  FileSource source{f};
  return scan_source(source, ec ? 0 : size, path.string(), options, on_message);
}

Result<ScanReport> scan(const std::filesystem::path& path,
                        const std::function<void(const MessageView&)>& on_message) {
  return scan(path, ScanOptions{}, on_message);
}

Result<ScanReport> scan_bytes(std::span<const std::uint8_t> file, const ScanOptions& options,
                              const std::function<void(const MessageView&)>& on_message,
                              const std::string& name) {
  SpanSource source{file};
  return scan_source(source, file.size(), name, options, on_message);
}

Result<ScanReport> scan_bytes(std::span<const std::uint8_t> file,
                              const std::function<void(const MessageView&)>& on_message,
                              const std::string& name) {
  return scan_bytes(file, ScanOptions{}, on_message, name);
}

}  // namespace tbt::mcap

#include <unistd.h>

#include <cstring>

#include "bytes.hpp"
#include "codec.hpp"
#include "tbt/core/text.hpp"
#include "tbt/mcap/mcap.hpp"

namespace tbt::mcap {

using namespace detail;

Result<Compression> compression_from_string(const std::string& s) {
  if (s.empty() || s == "none") return Compression::kNone;
  if (s == "zstd") return Compression::kZstd;
  if (s == "lz4") return Compression::kLz4;
  return make_error("unknown compression '" + to_valid_utf8(s) + "' (zstd, lz4 or none)");
}

const char* to_string(Compression c) {
  switch (c) {
    case Compression::kZstd:
      return "zstd";
    case Compression::kLz4:
      return "lz4";
    case Compression::kNone:
      return "";
  }
  return "";
}

std::uint32_t crc32(std::span<const std::uint8_t> data, std::uint32_t previous) {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1U) ? 0xEDB88320U ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t c = ~previous;
  for (std::uint8_t b : data) c = table[(c ^ b) & 0xFFU] ^ (c >> 8);
  return ~c;
}

Result<std::unique_ptr<Writer>> Writer::open(const std::filesystem::path& path,
                                             WriterOptions options) {
  if (!options.profile.empty() && options.profile.rfind("x-", 0) != 0 &&
      options.profile != "ros1" && options.profile != "ros2") {
    return make_error("MCAP profile '" + options.profile +
                      "' is neither registered nor an x- name");
  }
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr)
    return make_error("cannot create " + path.string() + ": " + std::strerror(errno));
  auto w = std::unique_ptr<Writer>(new Writer(f, path, std::move(options)));
  Bytes header;
  put_str(header, w->options_.profile);
  put_str(header, w->options_.library);
  if (auto r = w->put_raw(kMagic, sizeof(kMagic)); !r) return std::unexpected(r.error());
  if (auto r = w->put(record(kHeader, header)); !r) return std::unexpected(r.error());
  return w;
}

Writer::Writer(std::FILE* f, std::filesystem::path path, WriterOptions options)
    : file_(f), path_(std::move(path)), options_(std::move(options)) {}

Writer::~Writer() {
  if (!closed_) {
    if (auto r = close(); !r) std::fprintf(stderr, "tbt-mcap: %s\n", r.error().message.c_str());
  }
}

Result<void> Writer::put_raw(const std::uint8_t* data, std::size_t n) {
  if (std::fwrite(data, 1, n, file_) != n)
    return make_error("writing " + path_.string() + ": " + std::strerror(errno));
  data_crc_ = crc32({data, n}, data_crc_);
  offset_ += n;
  return {};
}
Result<void> Writer::put(const Bytes& bytes) {
  return put_raw(bytes.data(), bytes.size());
}

std::uint16_t Writer::add_schema(const std::string& name, const std::string& encoding,
                                 const std::string& data) {
  schemas_.push_back(
      {static_cast<std::uint16_t>(schemas_.size() + 1), name, encoding, data});  // 0 = no schema
  schema_in_chunk_.push_back(false);
  schema_written_.push_back(false);
  return schemas_.back().id;
}

std::uint16_t Writer::add_channel(std::uint16_t schema_id, const std::string& topic,
                                  const std::string& message_encoding,
                                  const std::map<std::string, std::string>& metadata) {
  channels_.push_back(
      {static_cast<std::uint16_t>(channels_.size()), schema_id, topic, message_encoding, metadata});
  channel_in_chunk_.push_back(false);
  channel_written_.push_back(false);
  return channels_.back().id;
}

namespace {
Bytes schema_record(const Schema& s) {
  Bytes b;
  put_le(b, s.id);
  put_str(b, s.name);
  put_str(b, s.encoding);
  put_str(b, s.data);
  return record(kSchema, b);
}
Bytes channel_record(const Channel& c) {
  Bytes b;
  put_le(b, c.id);
  put_le(b, c.schema_id);
  put_str(b, c.topic);
  put_str(b, c.message_encoding);
  put_string_map(b, c.metadata);
  return record(kChannel, b);
}
void append(Bytes& to, const Bytes& b) {
  to.insert(to.end(), b.begin(), b.end());
}
}  // namespace

Result<void> Writer::write(std::uint16_t channel, std::uint32_t sequence, std::uint64_t log_time,
                           std::uint64_t publish_time, std::span<const std::uint8_t> data) {
  if (closed_) return make_error("the MCAP writer is closed");
  if (channel >= channels_.size())
    return make_error("unknown MCAP channel " + std::to_string(channel));
  const Channel& c = channels_[channel];
  // A reader that streams the file (or recovers a cut-short one) meets every schema and channel
  // in the chunk before its first message.
  if (c.schema_id != 0 && !schema_in_chunk_[c.schema_id - 1]) {
    append(chunk_, schema_record(schemas_[c.schema_id - 1]));
    schema_in_chunk_[c.schema_id - 1] = true;
    schema_written_[c.schema_id - 1] = true;
  }
  if (!channel_in_chunk_[channel]) {
    append(chunk_, channel_record(c));
    channel_in_chunk_[channel] = true;
    channel_written_[channel] = true;
  }
  const std::uint64_t at = chunk_.size();
  chunk_.push_back(kMessage);
  put_le<std::uint64_t>(chunk_, 2 + 4 + 8 + 8 + data.size());
  put_le(chunk_, channel);
  put_le(chunk_, sequence);
  put_le(chunk_, log_time);
  put_le(chunk_, publish_time);
  chunk_.insert(chunk_.end(), data.begin(), data.end());
  if (chunk_index_.empty()) chunk_start_ = chunk_end_ = log_time;  // the chunk's first message
  chunk_index_[channel].emplace_back(log_time, at);
  chunk_start_ = std::min(chunk_start_, log_time);
  chunk_end_ = std::max(chunk_end_, log_time);
  start_time_ = message_count_ == 0 ? log_time : std::min(start_time_, log_time);
  end_time_ = std::max(end_time_, log_time);
  ++message_count_;
  ++channel_counts_[channel];
  if (chunk_.size() >= options_.chunk_size) return flush_chunk();
  return {};
}

Result<void> Writer::flush_chunk() {
  if (closed_) return {};
  if (chunk_index_.empty()) return {};  // no message in it: nothing worth a chunk
  auto packed = compress(options_.compression, chunk_);
  if (!packed) return std::unexpected(packed.error());
  const Bytes& compressed = *packed;
  Bytes content;
  put_le(content, chunk_start_);
  put_le(content, chunk_end_);
  put_le<std::uint64_t>(content, chunk_.size());
  put_le(content, crc32(chunk_));
  put_str(content, to_string(options_.compression));
  put_le<std::uint64_t>(content, compressed.size());
  append(content, compressed);
  const std::uint64_t chunk_offset = offset_;
  const Bytes chunk_record = record(kChunk, content);
  if (auto r = put(chunk_record); !r) return r;
  // Message indexes follow their chunk.
  std::map<std::uint16_t, std::uint64_t> index_offsets;
  const std::uint64_t indexes_start = offset_;
  for (const auto& [channel, entries] : chunk_index_) {
    Bytes m;
    put_le(m, channel);
    put_le<std::uint32_t>(m, static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [t, off] : entries) {
      put_le(m, t);
      put_le(m, off);
    }
    index_offsets[channel] = offset_;
    if (auto r = put(record(kMessageIndex, m)); !r) return r;
  }
  Bytes ci;
  put_le(ci, chunk_start_);
  put_le(ci, chunk_end_);
  put_le(ci, chunk_offset);
  put_le<std::uint64_t>(ci, chunk_record.size());
  put_u16_u64_map(ci, index_offsets);
  put_le<std::uint64_t>(ci, offset_ - indexes_start);
  put_str(ci, to_string(options_.compression));
  put_le<std::uint64_t>(ci, compressed.size());
  put_le<std::uint64_t>(ci, chunk_.size());
  chunk_indexes_.push_back(record(kChunkIndex, ci));
  ++chunk_count_;
  chunk_.clear();
  chunk_index_.clear();
  std::fill(schema_in_chunk_.begin(), schema_in_chunk_.end(), false);
  std::fill(channel_in_chunk_.begin(), channel_in_chunk_.end(), false);
  // To the OS: a kill -9 from here on cannot lose this chunk (a power cut can: no fsync per chunk).
  if (std::fflush(file_) != 0)
    return make_error("writing " + path_.string() + ": " + std::strerror(errno));
  return {};
}

Result<void> Writer::add_metadata(const std::string& name,
                                  const std::map<std::string, std::string>& values) {
  if (closed_) return make_error("the MCAP writer is closed");
  if (auto r = flush_chunk(); !r) return r;
  Bytes m;
  put_str(m, name);
  put_string_map(m, values);
  const Bytes rec = record(kMetadata, m);
  Bytes idx;
  put_le(idx, offset_);
  put_le<std::uint64_t>(idx, rec.size());
  put_str(idx, name);
  metadata_indexes_.push_back(record(kMetadataIndex, idx));
  ++metadata_count_;
  return put(rec);
}

Result<void> Writer::close() {
  if (closed_) return {};
  auto r = finish();
  closed_ = true;
  if (std::fclose(file_) != 0 && r)
    r = make_error("closing " + path_.string() + ": " + std::strerror(errno));
  return r;
}

Result<void> Writer::finish() {
  if (auto r = flush_chunk(); !r) return r;
  Bytes de;
  put_le(de, data_crc_);
  if (auto r = put(record(kDataEnd, de)); !r) return r;
  // The summary: schemas and channels again (indexed readers need them there), statistics,
  // chunk and metadata indexes; then one summary offset per group; then the footer.
  const std::uint64_t summary_start = offset_;
  data_crc_ = 0;  // from here on it accumulates the summary CRC
  struct Group {
    std::uint8_t opcode;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  auto group = [&](std::uint8_t opcode, const std::vector<Bytes>& records) -> Result<void> {
    if (records.empty()) return {};
    const std::uint64_t start = offset_;
    for (const auto& rec : records) {
      if (auto e = put(rec); !e) return e;
    }
    groups.push_back({opcode, start, offset_ - start});
    return {};
  };
  std::vector<Bytes> schemas, channels;
  for (const auto& s : schemas_) schemas.push_back(schema_record(s));
  for (const auto& c : channels_) channels.push_back(channel_record(c));
  Bytes st;
  put_le(st, message_count_);
  put_le<std::uint16_t>(st, static_cast<std::uint16_t>(schemas_.size()));
  put_le<std::uint32_t>(st, static_cast<std::uint32_t>(channels_.size()));
  put_le<std::uint32_t>(st, 0);  // attachments
  put_le(st, metadata_count_);
  put_le(st, chunk_count_);
  put_le(st, start_time_);
  put_le(st, end_time_);
  put_u16_u64_map(st, channel_counts_);
  if (auto e = group(kSchema, schemas); !e) return e;
  if (auto e = group(kChannel, channels); !e) return e;
  if (auto e = group(kStatistics, {record(kStatistics, st)}); !e) return e;
  if (auto e = group(kChunkIndex, chunk_indexes_); !e) return e;
  if (auto e = group(kMetadataIndex, metadata_indexes_); !e) return e;
  const std::uint64_t summary_offset_start = offset_;
  for (const auto& g : groups) {
    Bytes so;
    put_le(so, g.opcode);
    put_le(so, g.start);
    put_le(so, g.length);
    if (auto e = put(record(kSummaryOffset, so)); !e) return e;
  }
  // Footer: the summary CRC covers from the summary start through the footer's offsets.
  Bytes footer;
  footer.push_back(kFooter);
  put_le<std::uint64_t>(footer, 20);
  put_le(footer, summary_start);
  put_le(footer, summary_offset_start);
  const std::uint32_t summary_crc = crc32(footer, data_crc_);
  put_le(footer, summary_crc);
  if (auto e = put(footer); !e) return e;
  if (auto e = put_raw(kMagic, sizeof(kMagic)); !e) return e;
  if (std::fflush(file_) != 0 || ::fsync(fileno(file_)) != 0) {
    return make_error("writing " + path_.string() + ": " + std::strerror(errno));
  }
  return {};
}

}  // namespace tbt::mcap

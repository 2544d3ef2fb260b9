#pragma once
// tbt::mcap — MCAP files (https://mcap.dev/spec), written and read by TbT's recorder. Pure: bytes
// and files, no DDS. The writer makes chunked, compressed (zstd, lz4 or none) files with message
// indexes, the summary (schemas, channels, statistics, chunk and metadata indexes), summary
// offsets and CRCs, so indexed readers (Foxglove, @mcap/core) open them. Each chunk is written
// whole when it closes, so a process killed mid-recording leaves every closed chunk readable.
// The reader scans a file from its start, validating as it goes, and recovers what a cut-short
// file holds; a corrupt file gets an error naming the offset and what is wrong, or, when asked
// (ScanOptions::recover), has its damaged records skipped through the summary's chunk index.
#include <array>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "tbt/core/error.hpp"

namespace tbt::mcap {

inline constexpr unsigned char kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum class Compression { kNone, kZstd, kLz4 };
Result<Compression> compression_from_string(const std::string& s);  // "none"|""|"zstd"|"lz4"
const char* to_string(Compression c);                               // as in the file: ""|zstd|lz4

// CRC-32 (ISO-HDLC, as zlib), incremental: crc32(data, crc32(prefix)).
std::uint32_t crc32(std::span<const std::uint8_t> data, std::uint32_t previous = 0);

struct Schema {
  std::uint16_t id = 0;
  std::string name;
  std::string encoding;
  std::string data;
};

struct Channel {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;
  std::string topic;
  std::string message_encoding;
  std::map<std::string, std::string> metadata;
};

struct WriterOptions {
  Compression compression = Compression::kZstd;
  std::size_t chunk_size = 1 << 20;  // uncompressed bytes before a chunk closes
  std::string profile;               // "" or an "x-..." name
  std::string library = "tbt-mcap";
};

class Writer {
 public:
  static Result<std::unique_ptr<Writer>> open(const std::filesystem::path& path,
                                              WriterOptions options = {});
  ~Writer();  // closes if not closed (errors then only reach stderr)
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Names, encodings, topics and metadata are text: valid UTF-8 (as MCAP requires and the reader
  // checks).
  std::uint16_t add_schema(const std::string& name, const std::string& encoding,
                           const std::string& data);
  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic,
                            const std::string& message_encoding,
                            const std::map<std::string, std::string>& metadata = {});
  // Times in nanoseconds. The message goes into the open chunk; a full chunk is written out.
  Result<void> write(std::uint16_t channel, std::uint32_t sequence, std::uint64_t log_time,
                     std::uint64_t publish_time, std::span<const std::uint8_t> data);
  Result<void> add_metadata(const std::string& name,
                            const std::map<std::string, std::string>& values);
  // Writes the open chunk out now (and flushes it to the OS).
  Result<void> flush_chunk();
  // The open chunk, the data end, the summary and the footer. Idempotent.
  Result<void> close();

  std::uint64_t message_count() const { return message_count_; }
  std::uint64_t bytes_written() const { return offset_; }

 private:
  explicit Writer(std::FILE* f, std::filesystem::path path, WriterOptions options);
  Result<void> finish();
  Result<void> put(const std::vector<std::uint8_t>& bytes);
  Result<void> put_raw(const std::uint8_t* data, std::size_t n);

  std::FILE* file_;
  std::filesystem::path path_;
  WriterOptions options_;
  bool closed_ = false;
  std::uint64_t offset_ = 0;
  std::uint32_t data_crc_ = 0;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::vector<bool> schema_in_chunk_, channel_in_chunk_;  // written into the current chunk yet?
  std::vector<bool> schema_written_, channel_written_;    // written into any chunk yet?
  // The open chunk.
  std::vector<std::uint8_t> chunk_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>>
      chunk_index_;  // (time, offset)
  // The summary, as it grows.
  std::vector<std::vector<std::uint8_t>> chunk_indexes_, metadata_indexes_;
  std::map<std::uint16_t, std::uint64_t> channel_counts_;
  std::uint64_t message_count_ = 0, start_time_ = 0, end_time_ = 0;
  std::uint32_t chunk_count_ = 0, metadata_count_ = 0;
};

struct MessageView {
  const Channel* channel;
  std::uint32_t sequence;
  std::uint64_t log_time, publish_time;
  std::span<const std::uint8_t> data;
  // Where the message record is: its offset in the file, or, for one inside a chunk (as the
  // writer puts every message), the chunk's offset in the file and the record's offset among the
  // chunk's uncompressed records.
  std::uint64_t offset = 0;
  std::optional<std::uint64_t> offset_in_chunk;
};
// "at offset 123" or "in the chunk at offset 123, record at 45 of it": where to look.
std::string where(const MessageView& message);

struct ScanOptions {
  // Off (the default): a damaged record is an error, as it always was. On: when the file ends with
  // a footer whose summary (CRC-checked when it has one) holds a chunk index, a damaged record of
  // the data section (a length past the end of the file or other than the index's, a chunk that
  // fails its CRC, does not decompress or whose records overrun it) is skipped: the scan goes on
  // at the next chunk, metadata or data end record the summary indexes after it, and the report
  // lists it (`damaged`). Messages keep their file order; those of a damaged chunk are lost, as
  // are records between it and the next indexed one. Without a usable index nothing changes.
  bool recover = false;
};

// A record a recovering scan skipped.
struct Damage {
  std::uint64_t offset = 0;
  std::string what;  // "the chunk at offset 95: its record claims ... bytes, the chunk index ..."
};

// What a scan found.
struct ScanReport {
  std::string profile, library;
  bool complete = false;  // footer found, and nothing was skipped: the file was read whole
  // The data section's CRC was there and matched: every record before the summary is as written.
  // Without it (a cut-short file) only chunks are checked, by their own CRCs.
  bool data_verified = false;
  // The footer's summary CRC was there and matched the summary (a mismatch is an error, or, when
  // recovering, a damage).
  bool summary_verified = false;
  // Why the file was not read whole ("" when it was): cut short, or records skipped as damaged.
  std::string cut_short;
  std::uint64_t file_size = 0;
  // Up to the end of the last complete record before the scan stopped or met the first damage.
  std::uint64_t readable_bytes = 0;
  std::uint64_t chunks = 0, messages = 0;  // chunks read (and their messages delivered)
  std::uint64_t indexed_chunks = 0;        // recovering: the chunks the summary's index lists
  std::vector<Damage> damaged;             // recovering: what was skipped, in file order
  std::uint64_t start_time = 0, end_time = 0;
  std::map<std::uint16_t, Schema> schemas;
  std::map<std::uint16_t, Channel> channels;
  std::map<std::uint16_t, std::uint64_t> channel_counts;
  std::map<std::string, std::map<std::string, std::string>> metadata;
  std::map<std::string, std::uint64_t> compressions;  // chunks per compression
};

// Reads `path` from its start and calls `on_message` (if given) for every message, in file order.
// Errors: not an MCAP file, a corrupt record or chunk (CRC, lengths, compression), a record that
// does not parse (a string past its record, text that is not UTF-8), a message on an unknown
// channel, a record larger than any this reader takes (2 GiB) — each naming the offset, in a
// valid UTF-8 message. A file cut short (no footer) is not an error: the report says where and
// why the scan stopped, and everything before it was delivered. What is delivered is always a
// subsequence of the messages of the records before the scan stopped: nothing is made up.
// The footer's summary CRC is checked when it is not 0.
Result<ScanReport> scan(const std::filesystem::path& path,
                        const std::function<void(const MessageView&)>& on_message = {});
Result<ScanReport> scan(const std::filesystem::path& path, const ScanOptions& options,
                        const std::function<void(const MessageView&)>& on_message = {});
// The same on a file held in memory; `name` begins its error messages ("name: ...").
Result<ScanReport> scan_bytes(std::span<const std::uint8_t> file,
                              const std::function<void(const MessageView&)>& on_message = {},
                              const std::string& name = "<memory>");
Result<ScanReport> scan_bytes(std::span<const std::uint8_t> file, const ScanOptions& options,
                              const std::function<void(const MessageView&)>& on_message = {},
                              const std::string& name = "<memory>");

}  // namespace tbt::mcap

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tbt/core/text.hpp"
#include "tbt/mcap/mcap.hpp"

namespace {

namespace fs = std::filesystem;
using tbt::mcap::Compression;

fs::path temp(const std::string& name) {
  const auto p =
      fs::temp_directory_path() / ("tbt_mcap_" + std::to_string(::getpid()) + "_" + name);
  fs::remove(p);
  return p;
}

std::vector<std::uint8_t> payload(std::uint32_t i) {
  std::vector<std::uint8_t> d(40 + i % 17);
  for (std::size_t k = 0; k < d.size(); ++k) d[k] = static_cast<std::uint8_t>(i * 31 + k);
  return d;
}

// Writes `n` messages alternating on two channels; returns the file.
fs::path write_file(const std::string& name, Compression c, std::uint32_t n,
                    std::size_t chunk = 4096) {
  const auto p = temp(name);
  auto w = tbt::mcap::Writer::open(p, {c, chunk, "x-tbt", "test"});
  EXPECT_TRUE(w);
  const auto s =
      (*w)->add_schema("pkg::msg::dds_::A_", "omgidl", "module pkg { struct A_ { long x; }; };");
  const auto a = (*w)->add_channel(s, "rt/a", "cdr", {{"qos", "sensor"}});
  const auto b = (*w)->add_channel(s, "rt/b", "cdr");
  for (std::uint32_t i = 0; i < n; ++i) {
    EXPECT_TRUE((*w)->write(i % 2 ? b : a, i, 1000 + i * 10ULL, 1000 + i * 10ULL, payload(i)));
  }
  EXPECT_TRUE((*w)->add_metadata("tbt.recorder", {{"lost.rt/a", "0"}}));
  EXPECT_TRUE((*w)->close());
  return p;
}

class RoundTrip : public ::testing::TestWithParam<Compression> {};

TEST_P(RoundTrip, EveryMessageComesBackInOrderWithItsChannelAndTimes) {
  const auto p = write_file("rt" + std::to_string(static_cast<int>(GetParam())), GetParam(), 1000);
  std::uint32_t i = 0;
  bool ok = true;
  auto r = tbt::mcap::scan(p, [&](const tbt::mcap::MessageView& m) {
    ok = ok && m.sequence == i && m.log_time == 1000 + i * 10ULL &&
         m.channel->topic == (i % 2 ? "rt/b" : "rt/a") &&
         std::vector<std::uint8_t>(m.data.begin(), m.data.end()) == payload(i);
    ++i;
  });
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(ok);
  EXPECT_EQ(i, 1000U);
  EXPECT_TRUE(r->complete);
  EXPECT_TRUE(r->cut_short.empty());
  EXPECT_EQ(r->profile, "x-tbt");
  EXPECT_GT(r->chunks, 5U);
  EXPECT_EQ(r->channels.at(0).metadata.at("qos"), "sensor");
  EXPECT_EQ(r->metadata.at("tbt.recorder").at("lost.rt/a"), "0");
  EXPECT_EQ(r->readable_bytes, r->file_size);
}

INSTANTIATE_TEST_SUITE_P(Compressions, RoundTrip,
                         ::testing::Values(Compression::kNone, Compression::kZstd,
                                           Compression::kLz4));

TEST(Mcap, CompressionShrinksRepetitiveData) {
  const auto none = write_file("none", Compression::kNone, 2000);
  const auto zstd = write_file("zstd", Compression::kZstd, 2000);
  EXPECT_LT(fs::file_size(zstd) * 2, fs::file_size(none));
}

TEST(Mcap, ACutShortFileYieldsEveryCompleteChunkAndSaysItWasCut) {
  const auto p = write_file("cut", Compression::kZstd, 3000, 2048);
  auto full = tbt::mcap::scan(p);
  ASSERT_TRUE(full);
  std::ifstream in(p, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), {});
  // Cut at many places: never an error or a crash; the messages recovered only grow with length.
  std::uint64_t previous = 0;
  for (std::size_t cut = 8; cut < bytes.size(); cut += bytes.size() / 97) {
    const auto q = temp("cut_part");
    std::ofstream(q, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(cut));
    auto r = tbt::mcap::scan(q);
    ASSERT_TRUE(r) << "cut at " << cut << ": " << r.error().message;
    EXPECT_FALSE(r->complete);
    EXPECT_FALSE(r->cut_short.empty());
    EXPECT_GE(r->messages, previous);
    EXPECT_LE(r->readable_bytes, cut);
    previous = r->messages;
    fs::remove(q);
  }
  EXPECT_GT(previous, full->messages * 8 / 10) << "most of the messages survive a cut near the end";
}

TEST(Mcap, CorruptionIsAnErrorNamingTheOffset) {
  const auto p = write_file("corrupt", Compression::kNone, 500);
  std::fstream f(p, std::ios::binary | std::ios::in | std::ios::out);
  f.seekp(300);  // inside the first chunk's records
  f.put('\x5a');
  f.close();
  auto r = tbt::mcap::scan(p);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("offset"), std::string::npos) << r.error().message;
}

TEST(Mcap, NotAnMcapFileIsRefused) {
  const auto p = temp("notmcap");
  std::ofstream(p) << "hello, this is text";
  auto r = tbt::mcap::scan(p);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("not an MCAP file"), std::string::npos);
  EXPECT_FALSE(tbt::mcap::scan(temp("missing")));
}

TEST(Mcap, Crc32MatchesTheStandardCheckValue) {
  const std::string s = "123456789";
  EXPECT_EQ(tbt::mcap::crc32({reinterpret_cast<const std::uint8_t*>(s.data()), s.size()}),
            0xCBF43926U);
}

TEST(Mcap, RandomGarbageNeverCrashesTheScanner) {
  std::uint64_t x = 88172645463325252ULL;
  for (int round = 0; round < 300; ++round) {
    std::vector<std::uint8_t> bytes(tbt::mcap::kMagic, tbt::mcap::kMagic + 8);
    const int n = 9 + round * 7;
    for (int i = 0; i < n; ++i) {
      x ^= x << 13, x ^= x >> 7, x ^= x << 17;
      bytes.push_back(static_cast<std::uint8_t>(x));
    }
    if (round % 3 == 0) bytes[8] = 0x06;  // a chunk header with random fields
    const auto p = temp("garbage");
    std::ofstream(p, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()),
               static_cast<std::streamsize>(bytes.size()));
    (void)tbt::mcap::scan(p);  // an error or a cut-short report; nothing else
    fs::remove(p);
  }
}

std::vector<std::uint8_t> bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<std::uint8_t>((std::istreambuf_iterator<char>(in)), {});
}

// play and info name the place of a bad message: the offsets must lead to it.
TEST(Mcap, EveryMessageSaysWhereItIsAndMemoryAndFileAgree) {
  const auto p = write_file("where", Compression::kNone, 200, 1024);
  const auto bytes = bytes_of(p);
  std::vector<std::string> from_file, from_memory;
  auto r = tbt::mcap::scan(p, [&](const tbt::mcap::MessageView& m) {
    from_file.push_back(tbt::mcap::where(m));
    ASSERT_TRUE(m.offset_in_chunk.has_value()) << "the writer puts every message in a chunk";
    ASSERT_LT(m.offset, bytes.size());
    EXPECT_EQ(bytes[m.offset], 0x06) << "a chunk record";
    // An uncompressed chunk's records follow its 49 bytes of record header and fields.
    const std::size_t at = m.offset + 49 + *m.offset_in_chunk;
    ASSERT_LT(at + 31 + m.data.size(), bytes.size() + 1);
    EXPECT_EQ(bytes[at], 0x05) << "a message record";
    EXPECT_TRUE(
        std::equal(m.data.begin(), m.data.end(), bytes.begin() + static_cast<long>(at + 31)));
  });
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(r->data_verified);
  auto q = tbt::mcap::scan_bytes(
      bytes, [&](const tbt::mcap::MessageView& m) { from_memory.push_back(tbt::mcap::where(m)); });
  ASSERT_TRUE(q) << q.error().message;
  EXPECT_EQ(from_file, from_memory);
  EXPECT_EQ(from_file.size(), 200U);
  EXPECT_EQ(from_file.front().rfind("in the chunk at offset ", 0), 0U) << from_file.front();
}

// A topic that is not UTF-8 used to be taken and printed as it was (info wrote the bytes out).
TEST(Mcap, TextThatIsNotUtf8IsRefusedNamingTheRecord) {
  const auto p = temp("not_utf8");
  {
    auto w = tbt::mcap::Writer::open(p, {Compression::kNone, 4096, "", "test"});
    ASSERT_TRUE(w);
    const auto c = (*w)->add_channel(0, "rt/\xff\xfe", "cdr");
    ASSERT_TRUE((*w)->write(c, 0, 1, 1, payload(0)));
    ASSERT_TRUE((*w)->close());
  }
  auto r = tbt::mcap::scan(p);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("channel record in the chunk at offset"), std::string::npos)
      << r.error().message;
  EXPECT_NE(r.error().message.find("not UTF-8"), std::string::npos) << r.error().message;
  EXPECT_TRUE(tbt::is_valid_utf8(r.error().message));
}

// A header whose strings overrun it, or a file whose first record is something else, used to be
// read as if there were no header.
TEST(Mcap, AFileMustBeginWithAWellFormedHeader) {
  std::vector<std::uint8_t> file(tbt::mcap::kMagic, tbt::mcap::kMagic + 8);
  auto put_record = [&](std::uint8_t op, const std::vector<std::uint8_t>& content) {
    file.push_back(op);
    for (int i = 0; i < 8; ++i)
      file.push_back(static_cast<std::uint8_t>(content.size() >> (8 * i)));
    file.insert(file.end(), content.begin(), content.end());
  };
  put_record(0x01, {200, 0, 0, 0, 'x'});  // a profile of 200 bytes in a record of 5
  auto r = tbt::mcap::scan_bytes(file);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("malformed header record at offset 8"), std::string::npos)
      << r.error().message;
  file.resize(8);
  put_record(0x0C, {0, 0, 0, 0, 0, 0, 0, 0});  // metadata first
  r = tbt::mcap::scan_bytes(file);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("is not a header"), std::string::npos) << r.error().message;
}

// An uncompressed chunk claiming a gigabyte that it does not hold is refused (before the
// gigabyte is allocated: the sizes are compared first).
TEST(Mcap, AChunkClaimingMoreThanItHoldsIsRefused) {
  const auto p = write_file("claims", Compression::kNone, 4, 1 << 20);
  auto bytes = bytes_of(p);
  std::uint64_t chunk = 0;
  ASSERT_TRUE(tbt::mcap::scan(p, [&](const tbt::mcap::MessageView& m) { chunk = m.offset; }));
  ASSERT_EQ(bytes[chunk], 0x06);
  const std::size_t size_field = chunk + 9 + 16;  // after the opcode, length, start and end times
  const std::uint64_t claim = 1ULL << 30;
  for (int i = 0; i < 8; ++i) bytes[size_field + i] = static_cast<std::uint8_t>(claim >> (8 * i));
  auto r = tbt::mcap::scan_bytes(bytes);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("uncompressed chunk at offset " + std::to_string(chunk) +
                                   " has the wrong size"),
            std::string::npos)
      << r.error().message;
}

// Messages as (chunk offset, sequence), from a scan.
std::vector<std::pair<std::uint64_t, std::uint32_t>> messages_of(
    std::span<const std::uint8_t> bytes, const tbt::mcap::ScanOptions& options,
    tbt::Result<tbt::mcap::ScanReport>& report) {
  std::vector<std::pair<std::uint64_t, std::uint32_t>> out;
  report = tbt::mcap::scan_bytes(bytes, options, [&](const tbt::mcap::MessageView& m) {
    out.emplace_back(m.offset, m.sequence);
  });
  return out;
}

void put_u64(std::vector<std::uint8_t>& bytes, std::size_t at, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) bytes[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
}

// A length of one chunk damaged (the first of 11): the file still ends with its footer and its
// chunk index, which says where the other ten are. The scan used to stop there, as if the file
// were cut short: "0 complete chunks".
TEST(Mcap, AChunkWithADamagedLengthIsSkippedThroughTheChunkIndex) {
  const auto p = write_file("damaged_length", Compression::kZstd, 245, 2048);
  auto bytes = bytes_of(p);
  tbt::Result<tbt::mcap::ScanReport> clean = tbt::make_error("not scanned");
  const auto all = messages_of(bytes, {}, clean);
  ASSERT_TRUE(clean) << clean.error().message;
  ASSERT_EQ(clean->chunks, 11U);
  EXPECT_TRUE(clean->summary_verified);
  std::vector<std::uint64_t> chunks;
  for (const auto& [chunk, seq] : all) {
    if (chunks.empty() || chunks.back() != chunk) chunks.push_back(chunk);
  }
  ASSERT_EQ(chunks.size(), 11U);
  for (const std::size_t damaged : {std::size_t{0}, std::size_t{4}}) {
    SCOPED_TRACE(damaged);
    auto copy = bytes;
    for (const std::uint64_t length : {std::uint64_t{1} << 40, std::uint64_t{100}}) {
      put_u64(copy, chunks[damaged] + 1, length);
      // Strict: as before, where it stops, but saying the length is damaged, not the file cut.
      tbt::Result<tbt::mcap::ScanReport> strict = tbt::make_error("not scanned");
      messages_of(copy, {}, strict);
      if (length > copy.size()) {
        ASSERT_TRUE(strict) << strict.error().message;
        EXPECT_EQ(strict->chunks, damaged);
        EXPECT_NE(strict->cut_short.find("the record's length is damaged"), std::string::npos)
            << strict->cut_short;
      } else {
        EXPECT_FALSE(strict) << "a short length breaks the chunk record";
      }
      // Recovering: the ten intact chunks, every one of their messages, in file order.
      tbt::Result<tbt::mcap::ScanReport> r = tbt::make_error("not scanned");
      const auto got = messages_of(copy, {.recover = true}, r);
      ASSERT_TRUE(r) << r.error().message;
      std::vector<std::pair<std::uint64_t, std::uint32_t>> expected;
      for (const auto& m : all) {
        if (m.first != chunks[damaged]) expected.push_back(m);
      }
      EXPECT_EQ(got, expected);
      EXPECT_EQ(r->chunks, 10U);
      EXPECT_EQ(r->indexed_chunks, 11U);
      ASSERT_EQ(r->damaged.size(), 1U);
      EXPECT_EQ(r->damaged[0].offset, chunks[damaged]);
      EXPECT_FALSE(r->complete);
      EXPECT_FALSE(r->data_verified);
      EXPECT_TRUE(r->summary_verified);
      EXPECT_NE(r->cut_short.find("10 of 11 chunks read through the chunk index"),
                std::string::npos)
          << r->cut_short;
      EXPECT_EQ(r->metadata.at("tbt.recorder").at("lost.rt/a"), "0") << "metadata after it";
      EXPECT_EQ(r->readable_bytes, chunks[damaged]);
    }
  }
  // A chunk that fails its CRC is an error (strict), or skipped the same way.
  auto flipped = bytes;
  flipped[chunks[6] + 100] ^= 0x40;
  tbt::Result<tbt::mcap::ScanReport> strict = tbt::make_error("not scanned");
  messages_of(flipped, {}, strict);
  ASSERT_FALSE(strict);
  tbt::Result<tbt::mcap::ScanReport> r = tbt::make_error("not scanned");
  messages_of(flipped, {.recover = true}, r);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->chunks, 10U);
  ASSERT_EQ(r->damaged.size(), 1U);
  EXPECT_EQ(r->damaged[0].offset, chunks[6]);
  // An intact file reads the same either way.
  tbt::Result<tbt::mcap::ScanReport> intact = tbt::make_error("not scanned");
  EXPECT_EQ(messages_of(bytes, {.recover = true}, intact), all);
  ASSERT_TRUE(intact);
  EXPECT_TRUE(intact->complete && intact->data_verified && intact->damaged.empty());
}

// The footer's summary CRC covers the summary (schemas, channels, statistics, the chunk and
// metadata indexes an indexed reader relies on); it used to be ignored.
TEST(Mcap, ASummaryThatFailsTheFootersCrcIsReported) {
  const auto p = write_file("summary_crc", Compression::kNone, 50, 1024);
  const auto bytes = bytes_of(p);
  const std::size_t footer = bytes.size() - 8 - 29;
  ASSERT_EQ(bytes[footer], 0x02);
  std::uint64_t summary_start = 0;
  for (int i = 0; i < 8; ++i) summary_start |= std::uint64_t{bytes[footer + 9 + i]} << (8 * i);
  ASSERT_GT(summary_start, 8U);
  ASSERT_LT(summary_start, footer);
  for (const std::size_t at : {footer + 9 + 16, static_cast<std::size_t>(summary_start) + 12}) {
    SCOPED_TRACE(at);
    auto copy = bytes;
    copy[at] ^= 0x01;  // the CRC itself, or a byte of the summary's first record
    auto r = tbt::mcap::scan_bytes(copy);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("the summary fails the footer's CRC"), std::string::npos)
        << r.error().message;
    // Recovering, the data are all there (their own CRC holds); the summary's damage is said.
    auto recovered = tbt::mcap::scan_bytes(copy, {.recover = true});
    ASSERT_TRUE(recovered) << recovered.error().message;
    EXPECT_EQ(recovered->messages, 50U);
    EXPECT_TRUE(recovered->data_verified);
    EXPECT_FALSE(recovered->summary_verified);
    EXPECT_FALSE(recovered->complete);
    ASSERT_EQ(recovered->damaged.size(), 1U);
    EXPECT_EQ(recovered->damaged[0].offset, footer);
  }
  auto r = tbt::mcap::scan_bytes(bytes);
  ASSERT_TRUE(r);
  EXPECT_TRUE(r->summary_verified);
  EXPECT_TRUE(r->complete);
}

}  // namespace

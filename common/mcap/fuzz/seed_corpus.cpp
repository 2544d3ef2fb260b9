// Writes the scanner fuzzer's seed corpus with the project's own writer: small valid recordings
// (uncompressed chunks, which the fuzzer's build reads; one zstd file for the path it refuses),
// the same cut short, one with a damaged chunk length, and a few inputs of the fuzzer's other mode
// (a recording to write).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "tbt/mcap/mcap.hpp"

namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;

Bytes payload(std::uint32_t i) {
  Bytes d(8 + i % 23);
  d[0] = 0x00, d[1] = 0x01;  // a CDR encapsulation header, as the recorder stores
  for (std::size_t k = 4; k < d.size(); ++k) d[k] = static_cast<std::uint8_t>(i * 31 + k);
  return d;
}

bool write_recording(const fs::path& path, tbt::mcap::Compression c, std::size_t chunk,
                     std::uint32_t messages) {
  auto w = tbt::mcap::Writer::open(path, {c, chunk, "", "tbt-recorder"});
  if (!w) return false;
  const auto s = (*w)->add_schema("tbt_msgs::msg::dds_::Pedal_", "omgidl",
                                  "module tbt_msgs { module msg { module dds_ { struct Pedal_ "
                                  "{ boolean pressed; string source; }; }; }; };");
  const auto a = (*w)->add_channel(s, "rt/tbt/pedal", "cdr", {{"qos_profile", "state"}});
  const auto b = (*w)->add_channel(s, "rt/tbt/bridge/estop", "cdr");
  for (std::uint32_t i = 0; i < messages; ++i) {
    const std::uint64_t t = 1'000'000'000ULL + i * 10'000'000ULL;
    if (!(*w)->write(i % 3 ? a : b, i, t, t, payload(i))) return false;
  }
  if (!(*w)->add_metadata("tbt.recorder",
                          {{"lost.rt/tbt/pedal", "0"}, {"received.rt/tbt/pedal", "9"}}))
    return false;
  return (*w)->close().has_value();
}

Bytes read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), {});
}
void write(const fs::path& p, const Bytes& b) {
  std::ofstream(p, std::ios::binary)
      .write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s DIR\n", argv[0]);
    return 2;
  }
  const fs::path dir = argv[1];
  fs::create_directories(dir);
  int n = 0;
  using tbt::mcap::Compression;
  const struct {
    const char* name;
    Compression compression;
    std::size_t chunk;
    std::uint32_t messages;
  } files[] = {{"one-chunk", Compression::kNone, 1 << 20, 6},
               {"many-chunks", Compression::kNone, 120, 12},
               {"empty", Compression::kNone, 1 << 20, 0},
               {"zstd", Compression::kZstd, 200, 6}};
  for (const auto& f : files) {
    const auto p = dir / (std::string("recording-") + f.name + ".mcap");
    if (!write_recording(p, f.compression, f.chunk, f.messages)) {
      std::fprintf(stderr, "cannot write %s\n", p.c_str());
      return 1;
    }
    ++n;
  }
  // Cut short, as kill -9 leaves a recording: inside the second chunk, and before the footer.
  const Bytes many = read(dir / "recording-many-chunks.mcap");
  for (std::size_t cut : {many.size() / 3, many.size() - 30}) {
    write(dir / ("cut-" + std::to_string(cut) + ".mcap"),
          Bytes(many.begin(), many.begin() + static_cast<std::ptrdiff_t>(cut)));
    ++n;
  }
  // A chunk's length damaged (the second chunk's, past the end of the file): whole but for it, so
  // a recovering scan goes on through the chunk index.
  {
    Bytes damaged = many;
    std::size_t second = 0;
    std::size_t at = 8;
    int chunks = 0;
    while (at + 9 <= damaged.size() && second == 0) {
      std::uint64_t len = 0;
      for (int i = 0; i < 8; ++i) len |= std::uint64_t{damaged[at + 1 + i]} << (8 * i);
      if (damaged[at] == 0x06 && ++chunks == 2) second = at;
      at += 9 + len;
    }
    if (second == 0) {
      std::fprintf(stderr, "no second chunk in recording-many-chunks.mcap\n");
      return 1;
    }
    damaged[second + 6] = 0x7F;  // the length's sixth byte: about 2^47 bytes
    write(dir / "damaged-chunk-length.mcap", damaged);
    ++n;
  }
  // The other mode: any input that does not start with the magic describes a recording to write.
  for (int k = 0; k < 3; ++k) {
    Bytes d;
    for (int i = 0; i < 64 + 96 * k; ++i)
      d.push_back(static_cast<std::uint8_t>((i * 37 + k * 11) & 0x7F));
    write(dir / ("describe-" + std::to_string(k)), d);
    ++n;
  }
  std::printf("%d seeds in %s\n", n, dir.c_str());
  return 0;
}

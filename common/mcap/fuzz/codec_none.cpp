// The fuzzer's chunk codec: uncompressed chunks only (it is built from source by clang++ without
// zstd and lz4). The same checks as src/codec.cpp for "none"; any other compression is refused
// as the real reader refuses one it lacks.
#include "../src/codec.hpp"
#include "tbt/core/text.hpp"

namespace tbt::mcap::detail {

Result<Bytes> compress(Compression compression, std::span<const std::uint8_t> in) {
  if (compression != Compression::kNone)
    return make_error(ErrorCode::kUnsupported, "this build writes uncompressed chunks only");
  return Bytes(in.begin(), in.end());
}

Result<Bytes> decompress(const std::string& compression, std::span<const std::uint8_t> in,
                         std::uint64_t size, std::uint64_t offset) {
  const std::string at = " at offset " + std::to_string(offset);
  if (size > kMaxChunkBytes)
    return make_error("chunk" + at + " claims " + std::to_string(size) + " bytes uncompressed");
  if (!compression.empty())
    return make_error(ErrorCode::kUnsupported, "chunk" + at + " uses compression '" +
                                                   to_valid_utf8(compression) +
                                                   "', which this reader lacks");
  if (in.size() != size) return make_error("uncompressed chunk" + at + " has the wrong size");
  return Bytes(in.begin(), in.end());
}

}  // namespace tbt::mcap::detail

#pragma once
// The chunk codecs, apart from the record code so that a build without zstd and lz4 (the
// fuzzer's, which compiles the scanner and the writer from source) links codec_none.cpp instead.
#include <cstdint>
#include <span>
#include <string>

#include "bytes.hpp"
#include "tbt/core/error.hpp"
#include "tbt/mcap/mcap.hpp"

namespace tbt::mcap::detail {

// No chunk inflates beyond this here: it bounds what a corrupt chunk header can make us allocate.
inline constexpr std::uint64_t kMaxChunkBytes = 1ULL << 30;

Result<Bytes> compress(Compression compression, std::span<const std::uint8_t> in);

// The chunk at `offset` (for messages), `size` bytes once decompressed, with the compression its
// record names ("" = none). Checks what it can before allocating.
Result<Bytes> decompress(const std::string& compression, std::span<const std::uint8_t> in,
                         std::uint64_t size, std::uint64_t offset);

}  // namespace tbt::mcap::detail

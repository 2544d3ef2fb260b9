#include "codec.hpp"

#include <lz4frame.h>
#include <zstd.h>

#include <cstring>

#include "tbt/core/text.hpp"

namespace tbt::mcap::detail {

namespace {
std::string at(std::uint64_t offset) {
  return " at offset " + std::to_string(offset);
}
}  // namespace

Result<Bytes> compress(Compression compression, std::span<const std::uint8_t> in) {
  Bytes out;
  switch (compression) {
    case Compression::kZstd: {
      out.resize(ZSTD_compressBound(in.size()));
      const std::size_t n = ZSTD_compress(out.data(), out.size(), in.data(), in.size(), 3);
      if (ZSTD_isError(n)) return make_error(std::string("zstd: ") + ZSTD_getErrorName(n));
      out.resize(n);
      break;
    }
    case Compression::kLz4: {
      out.resize(LZ4F_compressFrameBound(in.size(), nullptr));
      const std::size_t n =
          LZ4F_compressFrame(out.data(), out.size(), in.data(), in.size(), nullptr);
      if (LZ4F_isError(n)) return make_error(std::string("lz4: ") + LZ4F_getErrorName(n));
      out.resize(n);
      break;
    }
    case Compression::kNone:
      out.assign(in.begin(), in.end());
      break;
  }
  return out;
}

Result<Bytes> decompress(const std::string& compression, std::span<const std::uint8_t> in,
                         std::uint64_t size, std::uint64_t offset) {
  if (size > kMaxChunkBytes)
    return make_error("chunk" + at(offset) + " claims " + std::to_string(size) +
                      " bytes uncompressed");
  if (compression.empty()) {
    if (in.size() != size)
      return make_error("uncompressed chunk" + at(offset) + " has the wrong size");
    return Bytes(in.begin(), in.end());
  }
  if (compression == "zstd") {
    // The writer stores the content size in the frame: a size that disagrees is refused before
    // the buffer is allocated.
    const auto framed = ZSTD_getFrameContentSize(in.data(), in.size());
    if (framed == ZSTD_CONTENTSIZE_ERROR || (framed != ZSTD_CONTENTSIZE_UNKNOWN && framed != size))
      return make_error("zstd chunk" + at(offset) + " does not decompress");
    Bytes out(size);
    const std::size_t n = ZSTD_decompress(out.data(), out.size(), in.data(), in.size());
    if (ZSTD_isError(n) || n != size)
      return make_error("zstd chunk" + at(offset) + " does not decompress");
    return out;
  }
  if (compression == "lz4") {
    // LZ4 inflates at most about 255 times: a larger claim is corrupt (checked before allocating).
    if (size > 255 * static_cast<std::uint64_t>(in.size()) + 64)
      return make_error("lz4 chunk" + at(offset) + " claims more than it can hold");
    Bytes out(size);
    LZ4F_dctx* ctx = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION)))
      return make_error(ErrorCode::kInternal, "lz4: no context");
    std::size_t out_pos = 0, in_pos = 0;
    std::size_t ret = 1;
    while (ret != 0 && in_pos < in.size() && out_pos <= out.size()) {
      std::size_t out_n = out.size() - out_pos, in_n = in.size() - in_pos;
      ret = LZ4F_decompress(ctx, out.data() + out_pos, &out_n, in.data() + in_pos, &in_n, nullptr);
      if (LZ4F_isError(ret)) break;
      out_pos += out_n;
      in_pos += in_n;
      if (out_n == 0 && in_n == 0) break;
    }
    LZ4F_freeDecompressionContext(ctx);
    if (LZ4F_isError(ret) || ret != 0 || out_pos != size)
      return make_error("lz4 chunk" + at(offset) + " does not decompress");
    return out;
  }
  return make_error(ErrorCode::kUnsupported, "chunk" + at(offset) + " uses compression '" +
                                                 to_valid_utf8(compression) +
                                                 "', which this reader lacks");
}

}  // namespace tbt::mcap::detail

// CRC-32 and the chunk codecs (libzstd, liblz4's frame format) behind the MCAP reader and writer.
// Private to voxtrav::bag.
#pragma once

#include <lz4frame.h>
#include <zstd.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "voxtrav/common/status.hpp"

namespace voxtrav::bag {

// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320, as zlib and MCAP use), updatable:
// Crc32Update(Crc32Update(0, a), b) == CRC of a followed by b. Table-driven (slicing by 8);
// thread-safe; does not allocate.
std::uint32_t Crc32Update(std::uint32_t crc, const void* data, std::size_t size) noexcept;

// Decompressors that keep their library contexts between calls. Decompress() fills exactly
// `out_size` bytes at `out` or fails with kCorrupt naming what the codec reported ("zstd: ...",
// "lz4: ..."), including output longer or shorter than `out_size`. Allocation: the contexts once.
class Decompressor {
 public:
  Decompressor() = default;
  ~Decompressor();
  Decompressor(const Decompressor&) = delete;
  Decompressor& operator=(const Decompressor&) = delete;

  Status Zstd(const std::uint8_t* in, std::size_t in_size, std::uint8_t* out,
              std::size_t out_size) noexcept;
  // Before allocating the output: kCorrupt if the zstd frames of `in` declare their content size
  // and it is not `out_size` (or the frame headers are malformed). Frames without a declared size
  // pass (Zstd() checks the size it produces).
  static Status CheckZstdSize(const std::uint8_t* in, std::size_t in_size,
                              std::size_t out_size) noexcept;
  Status Lz4(const std::uint8_t* in, std::size_t in_size, std::uint8_t* out,
             std::size_t out_size) noexcept;

 private:
  ZSTD_DCtx* zstd_ = nullptr;
  LZ4F_dctx* lz4_ = nullptr;
};

// Compressors for the writer: replace *out with the compressed form of [in, in + size). Allocate.
class Compressor {
 public:
  Compressor() = default;
  ~Compressor();
  Compressor(const Compressor&) = delete;
  Compressor& operator=(const Compressor&) = delete;

  Status Zstd(const std::uint8_t* in, std::size_t size, int level, std::string* out);
  Status Lz4(const std::uint8_t* in, std::size_t size, std::string* out);

 private:
  ZSTD_CCtx* zstd_ = nullptr;
};

}  // namespace voxtrav::bag

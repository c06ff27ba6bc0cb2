#include "codec.hpp"

#include <array>
#include <cstring>

namespace voxtrav::bag {

namespace {

using CrcTables = std::array<std::array<std::uint32_t, 256>, 8>;

constexpr CrcTables MakeCrcTables() {
  CrcTables t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[0][i] = c;
  }
  for (std::size_t s = 1; s < 8; ++s) {
    for (std::size_t i = 0; i < 256; ++i) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xffu];
  }
  return t;
}

constexpr CrcTables kCrc = MakeCrcTables();

}  // namespace

std::uint32_t Crc32Update(std::uint32_t crc, const void* data, std::size_t size) noexcept {
  const auto* p = static_cast<const std::uint8_t*>(data);
  std::uint32_t c = ~crc;
  while (size >= 8) {
    const std::uint32_t lo =
        c ^ (static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
             static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24);
    c = kCrc[7][lo & 0xff] ^ kCrc[6][(lo >> 8) & 0xff] ^ kCrc[5][(lo >> 16) & 0xff] ^
        kCrc[4][lo >> 24] ^ kCrc[3][p[4]] ^ kCrc[2][p[5]] ^ kCrc[1][p[6]] ^ kCrc[0][p[7]];
    p += 8;
    size -= 8;
  }
  while (size-- > 0) c = kCrc[0][(c ^ *p++) & 0xff] ^ (c >> 8);
  return ~c;
}

Decompressor::~Decompressor() {
  if (zstd_ != nullptr) ZSTD_freeDCtx(zstd_);
  if (lz4_ != nullptr) LZ4F_freeDecompressionContext(lz4_);
}

Status Decompressor::Zstd(const std::uint8_t* in, std::size_t in_size, std::uint8_t* out,
                          std::size_t out_size) noexcept {
  if (zstd_ == nullptr) {
    zstd_ = ZSTD_createDCtx();
    if (zstd_ == nullptr) return Status::Error(StatusCode::kUnavailable, "zstd: no context");
  }
  std::uint8_t dummy = 0;  // zstd wants a valid pointer even for an empty output
  const std::size_t r =
      ZSTD_decompressDCtx(zstd_, out_size == 0 ? &dummy : out, out_size, in, in_size);
  if (ZSTD_isError(r)) {
    return Status::Error(StatusCode::kCorrupt, "zstd: {}", ZSTD_getErrorName(r));
  }
  if (r != out_size) {
    return Status::Error(StatusCode::kCorrupt, "zstd: {} bytes decompressed, {} expected", r,
                         out_size);
  }
  return Status::Ok();
}

Status Decompressor::CheckZstdSize(const std::uint8_t* in, std::size_t in_size,
                                   std::size_t out_size) noexcept {
  // The first frame's declared size; a single frame must declare exactly out_size, and no frame
  // may declare more.
  const unsigned long long declared = ZSTD_getFrameContentSize(in, in_size);
  if (declared == ZSTD_CONTENTSIZE_ERROR) {
    return Status::Error(StatusCode::kCorrupt, "zstd: malformed frame header");
  }
  if (declared == ZSTD_CONTENTSIZE_UNKNOWN) return Status::Ok();
  const std::size_t first_frame = ZSTD_findFrameCompressedSize(in, in_size);
  const bool single = !ZSTD_isError(first_frame) && first_frame == in_size;
  if (declared > out_size || (single && declared != out_size)) {
    return Status::Error(StatusCode::kCorrupt, "zstd: the frames hold {} bytes, {} expected",
                         declared, out_size);
  }
  return Status::Ok();
}

Status Decompressor::Lz4(const std::uint8_t* in, std::size_t in_size, std::uint8_t* out,
                         std::size_t out_size) noexcept {
  if (lz4_ == nullptr) {
    if (LZ4F_isError(LZ4F_createDecompressionContext(&lz4_, LZ4F_VERSION))) {
      lz4_ = nullptr;
      return Status::Error(StatusCode::kUnavailable, "lz4: no context");
    }
  }
  LZ4F_resetDecompressionContext(lz4_);
  std::size_t in_pos = 0;
  std::size_t out_pos = 0;
  // One or more frames back to back; each call consumes input and/or produces output, or the
  // stream is stuck (truncated input, or output that does not fit).
  while (in_pos < in_size) {
    std::size_t out_n = out_size - out_pos;
    std::size_t in_n = in_size - in_pos;
    const std::size_t r = LZ4F_decompress(lz4_, out + out_pos, &out_n, in + in_pos, &in_n, nullptr);
    if (LZ4F_isError(r)) {
      LZ4F_resetDecompressionContext(lz4_);
      return Status::Error(StatusCode::kCorrupt, "lz4: {} at input byte {}", LZ4F_getErrorName(r),
                           in_pos);
    }
    in_pos += in_n;
    out_pos += out_n;
    // Stuck (no progress) or out of input before the frame's end: the frame is cut off, or it
    // holds more than out_size bytes.
    if (r != 0 && ((in_n == 0 && out_n == 0) || in_pos == in_size)) {
      LZ4F_resetDecompressionContext(lz4_);
      return Status::Error(StatusCode::kCorrupt,
                           "lz4: frame cut off or longer than the {} bytes expected ({} decoded)",
                           out_size, out_pos);
    }
  }
  if (out_pos != out_size) {
    return Status::Error(StatusCode::kCorrupt, "lz4: {} bytes decompressed, {} expected", out_pos,
                         out_size);
  }
  return Status::Ok();
}

Compressor::~Compressor() {
  if (zstd_ != nullptr) ZSTD_freeCCtx(zstd_);
}

Status Compressor::Zstd(const std::uint8_t* in, std::size_t size, int level, std::string* out) {
  if (zstd_ == nullptr) {
    zstd_ = ZSTD_createCCtx();
    if (zstd_ == nullptr) return Status::Error(StatusCode::kUnavailable, "zstd: no context");
  }
  out->resize(ZSTD_compressBound(size));
  const std::size_t r = ZSTD_compressCCtx(zstd_, out->data(), out->size(), in, size, level);
  if (ZSTD_isError(r)) {
    return Status::Error(StatusCode::kInternal, "zstd: {}", ZSTD_getErrorName(r));
  }
  out->resize(r);
  return Status::Ok();
}

Status Compressor::Lz4(const std::uint8_t* in, std::size_t size, std::string* out) {
  LZ4F_preferences_t prefs;
  std::memset(&prefs, 0, sizeof(prefs));
  prefs.frameInfo.contentSize = size;  // lets readers size their output before decoding
  out->resize(LZ4F_compressFrameBound(size, &prefs));
  const std::size_t r = LZ4F_compressFrame(out->data(), out->size(), in, size, &prefs);
  if (LZ4F_isError(r)) {
    return Status::Error(StatusCode::kInternal, "lz4: {}", LZ4F_getErrorName(r));
  }
  out->resize(r);
  return Status::Ok();
}

}  // namespace voxtrav::bag

// MCAP wire format details shared by the reader and the writer (private to voxtrav::bag).
// Field layouts: https://mcap.dev/spec. Every multi-byte integer is little-endian; String and
// Array/Map carry a uint32 byte length; a record is <opcode u8><content length u64><content>.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

namespace voxtrav::bag::mcap {

inline constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
inline constexpr std::size_t kMagicSize = sizeof(kMagic);
inline constexpr std::size_t kRecordPrefix = 9;    // opcode + uint64 length
inline constexpr std::size_t kFooterContent = 20;  // summary_start, summary_offset_start, crc
inline constexpr std::size_t kMessageHeader = 22;  // channel, sequence, log_time, publish_time

enum Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

// Lowercase name of an opcode for messages ("chunk index"), "opcode 0x.." style names are built by
// the caller for unknown ones (this returns "unknown").
constexpr const char* OpcodeName(std::uint8_t op) noexcept {
  switch (op) {
    case kHeader:
      return "header";
    case kFooter:
      return "footer";
    case kSchema:
      return "schema";
    case kChannel:
      return "channel";
    case kMessage:
      return "message";
    case kChunk:
      return "chunk";
    case kMessageIndex:
      return "message index";
    case kChunkIndex:
      return "chunk index";
    case kAttachment:
      return "attachment";
    case kAttachmentIndex:
      return "attachment index";
    case kStatistics:
      return "statistics";
    case kMetadata:
      return "metadata";
    case kMetadataIndex:
      return "metadata index";
    case kSummaryOffset:
      return "summary offset";
    case kDataEnd:
      return "data end";
    default:
      return "unknown";
  }
}

inline std::uint64_t LoadLe(const std::uint8_t* p, std::size_t n) noexcept {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return v;
}

// Bounds-checked reads of one record's content held in memory. Each getter returns false, and
// consumes nothing, if the field would run past the end; `pos()` then names where it stopped.
// Views returned point into the content. Does not allocate.
class FieldReader {
 public:
  FieldReader(const std::uint8_t* data, std::size_t size) noexcept : data_(data), size_(size) {}

  template <typename T>
  bool Int(T* out) noexcept {
    if (size_ - pos_ < sizeof(T)) return false;
    *out = static_cast<T>(LoadLe(data_ + pos_, sizeof(T)));
    pos_ += sizeof(T);
    return true;
  }
  // A uint32 length-prefixed string (or byte array).
  bool String(std::string_view* out) noexcept {
    std::uint32_t n = 0;
    if (size_ - pos_ < 4) return false;
    n = static_cast<std::uint32_t>(LoadLe(data_ + pos_, 4));
    if (size_ - pos_ - 4 < n) return false;
    *out = std::string_view(reinterpret_cast<const char*>(data_ + pos_ + 4), n);
    pos_ += 4 + std::size_t{n};
    return true;
  }
  // A uint32 byte length followed by that many bytes (Array / Map payload), as a sub-reader.
  bool Sized(FieldReader* out) noexcept {
    std::string_view bytes;
    if (!String(&bytes)) return false;
    *out = FieldReader(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    return true;
  }
  std::size_t pos() const noexcept { return pos_; }
  std::size_t remaining() const noexcept { return size_ - pos_; }
  const std::uint8_t* here() const noexcept { return data_ + pos_; }
  bool done() const noexcept { return pos_ == size_; }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

// Appends little-endian fields to a byte string (the writer's buffers). Allocates as it grows.
class FieldWriter {
 public:
  explicit FieldWriter(std::string* out) noexcept : out_(out) {}
  template <typename T>
  void Int(T v) {
    char b[sizeof(T)];
    for (std::size_t i = 0; i < sizeof(T); ++i) {
      b[i] = static_cast<char>((static_cast<std::uint64_t>(v) >> (8 * i)) & 0xff);
    }
    out_->append(b, sizeof(T));
  }
  void String(std::string_view s) {
    Int(static_cast<std::uint32_t>(s.size()));
    out_->append(s.data(), s.size());
  }
  void Bytes(const void* data, std::size_t n) { out_->append(static_cast<const char*>(data), n); }
  // Opens a record: opcode and a length placeholder; returns the position to pass to EndRecord.
  std::size_t BeginRecord(std::uint8_t opcode) {
    out_->push_back(static_cast<char>(opcode));
    const std::size_t at = out_->size();
    Int(std::uint64_t{0});
    return at;
  }
  // Fills in the length of the record opened at `at` (the content written since).
  void EndRecord(std::size_t at) {
    const std::uint64_t len = out_->size() - at - 8;
    for (std::size_t i = 0; i < 8; ++i)
      (*out_)[at + i] = static_cast<char>((len >> (8 * i)) & 0xff);
  }

 private:
  std::string* out_;
};

}  // namespace voxtrav::bag::mcap

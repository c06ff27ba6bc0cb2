// McapReader: see the theory of operation in voxtrav/bag/mcap_reader.hpp.
#include "voxtrav/bag/mcap_reader.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <limits>
#include <map>
#include <string_view>
#include <utility>

#include "codec.hpp"
#include "mcap_format.hpp"

namespace voxtrav::bag {

namespace {

using mcap::FieldReader;

constexpr std::uint64_t kNoChunk = std::numeric_limits<std::uint64_t>::max();
constexpr std::uint64_t kMaxTime =
    static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());

// The bytes of the file: a descriptor read with pread, or caller-owned memory.
class ByteSource {
 public:
  virtual ~ByteSource() = default;
  std::uint64_t size() const noexcept { return size_; }
  // Reads [offset, offset + n), which the caller has checked lies inside size().
  virtual Status Read(std::uint64_t offset, std::size_t n, std::uint8_t* out) noexcept = 0;

 protected:
  std::uint64_t size_ = 0;
};

class MemorySource final : public ByteSource {
 public:
  MemorySource(const std::uint8_t* data, std::size_t size) noexcept : data_(data) { size_ = size; }
  Status Read(std::uint64_t offset, std::size_t n, std::uint8_t* out) noexcept override {
    if (n > 0) std::memcpy(out, data_ + offset, n);
    return Status::Ok();
  }

 private:
  const std::uint8_t* data_;
};

class FileSource final : public ByteSource {
 public:
  ~FileSource() override {
    if (fd_ >= 0) ::close(fd_);
  }
  Status Open(const std::string& path) noexcept {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) {
      return Status::Error(errno == ENOENT ? StatusCode::kNotFound : StatusCode::kIoError,
                           "cannot open: {}", std::strerror(errno));
    }
    struct stat st {};
    if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
      return Status::Error(StatusCode::kIoError, "not a regular file");
    }
    size_ = static_cast<std::uint64_t>(st.st_size);
    return Status::Ok();
  }
  Status Read(std::uint64_t offset, std::size_t n, std::uint8_t* out) noexcept override {
    std::size_t done = 0;
    while (done < n) {
      const ssize_t r = ::pread(fd_, out + done, n - done, static_cast<off_t>(offset + done));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) {
        return Status::Error(StatusCode::kIoError, "read of {} bytes at offset {} failed: {}", n,
                             offset, r == 0 ? "the file shrank" : std::strerror(errno));
      }
      done += static_cast<std::size_t>(r);
    }
    return Status::Ok();
  }

 private:
  int fd_ = -1;
};

// Where a record sits, for error messages: in the file, or inside a chunk's records.
struct Where {
  std::uint64_t chunk = kNoChunk;  // file offset of the enclosing Chunk record
  std::uint64_t offset = 0;        // file offset of the record, or offset in the chunk's records
  std::uint8_t opcode = 0;
};

Status At(const Where& w, const Status& s) {
  if (s.ok()) return s;
  char buf[112];
  const char* name = mcap::OpcodeName(w.opcode);
  const auto r = w.chunk == kNoChunk
                     ? fmt::format_to_n(buf, sizeof(buf) - 1, "{} at offset {}", name, w.offset)
                     : fmt::format_to_n(buf, sizeof(buf) - 1,
                                        "chunk at offset {}, {} at offset {} of its records",
                                        w.chunk, name, w.offset);
  buf[std::min(r.size, sizeof(buf) - 1)] = '\0';
  return s.WithContext(buf);
}

template <typename... Args>
Status Corrupt(const Where& w, fmt::format_string<Args...> f, Args&&... args) {
  return At(w, Status::Error(StatusCode::kCorrupt, f, std::forward<Args>(args)...));
}

Status CutOff(const Where& w, const char* field, const FieldReader& r, std::size_t length) {
  return Corrupt(w, "field '{}' at byte {} runs past the record's {} bytes", field, r.pos(),
                 length);
}

enum class Codec : std::uint8_t { kNone, kLz4, kZstd };

struct SchemaRec {
  std::string name;
  std::string encoding;
  std::string data;
  bool operator==(const SchemaRec& o) const {
    return name == o.name && encoding == o.encoding && data == o.data;
  }
};

struct ChannelRec {
  std::uint16_t schema_id = 0;
  std::string topic;
  std::string encoding;
  std::vector<std::pair<std::string, std::string>> metadata;
  bool operator==(const ChannelRec& o) const {
    return schema_id == o.schema_id && topic == o.topic && encoding == o.encoding &&
           metadata == o.metadata;
  }
};

struct ChunkInfo {
  std::uint64_t record_offset = 0;   // of its opcode
  std::uint64_t record_length = 0;   // opcode, length and content
  std::uint64_t records_offset = 0;  // file offset of the (compressed) records
  std::uint64_t records_size = 0;    // compressed size
  std::uint64_t uncompressed_size = 0;
  std::uint32_t crc = 0;
  Codec codec = Codec::kNone;
  std::uint64_t start = 0;  // message_start_time
  std::uint64_t end = 0;    // message_end_time
};

// A Message record's content: in a chunk's records (offset into the group's buffer) or in the
// file (offset into the file).
struct Entry {
  std::uint64_t log_time = 0;
  std::uint64_t offset = 0;
  std::uint64_t length = 0;
};

// Messages being merged: one decompressed chunk, or the messages outside chunks.
struct Group {
  std::uint64_t key = 0;  // file offset of the chunk (ties in log time keep file order)
  bool in_file = false;   // entries point into the file (messages outside chunks)
  std::vector<std::uint8_t> buffer;
  std::vector<Entry> entries;
  std::size_t next = 0;
  std::uint64_t budget = 0;  // bytes counted against ReaderOptions::max_loaded_bytes
};

enum class ChunkMode {
  kRegister,  // open without a usable summary: Schemas / Channels defined here, messages counted
  kIterate,   // Next(): records must agree with what open registered
};

}  // namespace

struct McapReader::Impl {
  std::unique_ptr<ByteSource> src;
  ReaderOptions options;
  std::string profile;
  std::string library;
  bool has_summary = false;
  std::map<std::uint16_t, SchemaRec> schemas;
  std::map<std::uint16_t, ChannelRec> channels;
  std::vector<ChunkInfo> chunks;                  // sorted by (start, record_offset) once open
  std::vector<Entry> loose;                       // messages outside chunks
  std::map<std::uint16_t, std::uint64_t> counts;  // messages per channel, when known
  bool counts_known = false;
  std::vector<TopicInfo> topics;
  std::vector<std::int32_t> channel_topic;  // channel id -> topics index, -1: none

  // Iteration state.
  std::size_t next_chunk = 0;
  std::vector<std::unique_ptr<Group>> loaded;
  std::unique_ptr<Group> retired;                // emptied; its last message is still in view
  std::vector<std::vector<std::uint8_t>> spare;  // buffers of retired groups, for reuse
  std::uint64_t loaded_bytes = 0;
  std::vector<std::uint8_t> compressed;  // a chunk's compressed records
  std::vector<std::uint8_t> record;      // a record read from the file
  Decompressor decompressor;
  bool failed = false;

  // Reads the content of the record at `offset` (opcode and length already known) into `record`.
  Status ReadContent(const Where& w, std::uint64_t offset, std::uint64_t length) {
    if (length > options.max_chunk_bytes) {
      return At(w, Status::Error(StatusCode::kBudgetExceeded,
                                 "length {} exceeds the limit of {} bytes per record", length,
                                 options.max_chunk_bytes));
    }
    record.resize(static_cast<std::size_t>(length));
    return At(w, src->Read(offset + mcap::kRecordPrefix, record.size(), record.data()));
  }

  // Schema / Channel records: registered (first time) or checked against the earlier record.
  Status OnSchema(const Where& w, const std::uint8_t* p, std::size_t n) {
    FieldReader r(p, n);
    std::uint16_t id = 0;
    std::string_view name, encoding, data;
    if (!r.Int(&id)) return CutOff(w, "id", r, n);
    if (!r.String(&name)) return CutOff(w, "name", r, n);
    if (!r.String(&encoding)) return CutOff(w, "encoding", r, n);
    if (!r.String(&data)) return CutOff(w, "data", r, n);
    if (id == 0) return Status::Ok();  // invalid id: ignored, as the spec says
    SchemaRec s{std::string(name), std::string(encoding), std::string(data)};
    const auto it = schemas.find(id);
    if (it == schemas.end()) {
      schemas.emplace(id, std::move(s));
    } else if (!(it->second == s)) {
      return Corrupt(w, "schema {} differs from an earlier schema record with that id", id);
    }
    return Status::Ok();
  }

  Status OnChannel(const Where& w, const std::uint8_t* p, std::size_t n, bool* is_new) {
    FieldReader r(p, n);
    std::uint16_t id = 0;
    ChannelRec c;
    std::string_view topic, encoding;
    FieldReader meta(nullptr, 0);
    if (!r.Int(&id)) return CutOff(w, "id", r, n);
    if (!r.Int(&c.schema_id)) return CutOff(w, "schema_id", r, n);
    if (!r.String(&topic)) return CutOff(w, "topic", r, n);
    if (!r.String(&encoding)) return CutOff(w, "message_encoding", r, n);
    if (!r.Sized(&meta)) return CutOff(w, "metadata", r, n);
    c.topic = topic;
    c.encoding = encoding;
    while (!meta.done()) {
      std::string_view k, v;
      if (!meta.String(&k) || !meta.String(&v)) {
        return Corrupt(w, "channel {}: metadata entry at byte {} runs past the map", id,
                       meta.pos());
      }
      c.metadata.emplace_back(std::string(k), std::string(v));
    }
    const auto it = channels.find(id);
    *is_new = it == channels.end();
    if (*is_new) {
      channels.emplace(id, std::move(c));
    } else if (!(it->second == c)) {
      return Corrupt(w, "channel {} differs from an earlier channel record with that id", id);
    }
    return Status::Ok();
  }

  // Parses the fixed part of a Message record's content.
  static bool MessageHeader(const std::uint8_t* p, std::size_t n, std::uint16_t* channel,
                            std::uint32_t* sequence, std::uint64_t* log_time,
                            std::uint64_t* publish_time) {
    FieldReader r(p, n);
    return r.Int(channel) && r.Int(sequence) && r.Int(log_time) && r.Int(publish_time);
  }

  Status TakeBudget(const Where& w, std::uint64_t bytes) {
    if (bytes > options.max_loaded_bytes - std::min(loaded_bytes, options.max_loaded_bytes)) {
      return At(w, Status::Error(StatusCode::kBudgetExceeded,
                                 "{} more bytes would exceed the limit of {} bytes of chunks held "
                                 "at once ({} held: chunks overlapping in time)",
                                 bytes, options.max_loaded_bytes, loaded_bytes));
    }
    loaded_bytes += bytes;
    return Status::Ok();
  }

  std::vector<std::uint8_t> SpareBuffer() {
    if (spare.empty()) return {};
    std::vector<std::uint8_t> b = std::move(spare.back());
    spare.pop_back();
    return b;
  }

  void Recycle(std::unique_ptr<Group> g) {
    if (g == nullptr) return;
    loaded_bytes -= std::min(loaded_bytes, g->budget);
    if (!g->in_file && spare.size() < 2) spare.push_back(std::move(g->buffer));
  }

  // Decompresses and walks one chunk. kRegister: defines schemas/channels, counts messages, keeps
  // no entries. kIterate: fills *g with the chunk's messages sorted by (log time, offset).
  Status LoadChunk(const ChunkInfo& c, ChunkMode mode, Group* g) {
    Where w{kNoChunk, c.record_offset, mcap::kChunk};
    g->key = c.record_offset;
    if (c.codec != Codec::kNone) {
      compressed.resize(static_cast<std::size_t>(c.records_size));
      VOXTRAV_RETURN_IF_ERROR(
          At(w, src->Read(c.records_offset, compressed.size(), compressed.data())));
      if (c.codec == Codec::kZstd) {
        VOXTRAV_RETURN_IF_ERROR(
            At(w, Decompressor::CheckZstdSize(compressed.data(), compressed.size(),
                                              static_cast<std::size_t>(c.uncompressed_size))));
      }
    }
    g->budget = c.uncompressed_size;
    VOXTRAV_RETURN_IF_ERROR(TakeBudget(w, g->budget));
    g->buffer = SpareBuffer();
    g->buffer.resize(static_cast<std::size_t>(c.uncompressed_size));
    if (c.codec == Codec::kNone) {
      VOXTRAV_RETURN_IF_ERROR(
          At(w, src->Read(c.records_offset, g->buffer.size(), g->buffer.data())));
    } else {
      const Status s = c.codec == Codec::kZstd
                           ? decompressor.Zstd(compressed.data(), compressed.size(),
                                               g->buffer.data(), g->buffer.size())
                           : decompressor.Lz4(compressed.data(), compressed.size(),
                                              g->buffer.data(), g->buffer.size());
      VOXTRAV_RETURN_IF_ERROR(At(w, s));
    }
    if (options.verify_crcs && c.crc != 0) {
      const std::uint32_t crc = Crc32Update(0, g->buffer.data(), g->buffer.size());
      if (crc != c.crc) {
        return Corrupt(w, "CRC of the uncompressed records is {:08x}, the chunk says {:08x}", crc,
                       c.crc);
      }
    }
    const std::uint8_t* p = g->buffer.data();
    const std::size_t n = g->buffer.size();
    std::size_t pos = 0;
    while (pos < n) {
      Where rw{c.record_offset, pos, 0};
      if (n - pos < mcap::kRecordPrefix) {
        return Corrupt(rw, "record header cut off by the end of the chunk's records ({} bytes)",
                       n - pos);
      }
      rw.opcode = p[pos];
      const std::uint64_t len = mcap::LoadLe(p + pos + 1, 8);
      if (len > n - pos - mcap::kRecordPrefix) {
        return Corrupt(rw, "length {} runs past the chunk's records ({} bytes left)", len,
                       n - pos - mcap::kRecordPrefix);
      }
      const std::uint8_t* content = p + pos + mcap::kRecordPrefix;
      const std::size_t clen = static_cast<std::size_t>(len);
      switch (rw.opcode) {
        case mcap::kSchema: {
          if (mode == ChunkMode::kIterate) {
            const std::size_t before = schemas.size();
            VOXTRAV_RETURN_IF_ERROR(OnSchema(rw, content, clen));
            if (schemas.size() != before) {
              return Corrupt(rw, "schema not in the summary (nor met when the file was opened)");
            }
          } else {
            VOXTRAV_RETURN_IF_ERROR(OnSchema(rw, content, clen));
          }
          break;
        }
        case mcap::kChannel: {
          bool is_new = false;
          VOXTRAV_RETURN_IF_ERROR(OnChannel(rw, content, clen, &is_new));
          if (is_new && mode == ChunkMode::kIterate) {
            return Corrupt(rw, "channel not in the summary (nor met when the file was opened)");
          }
          break;
        }
        case mcap::kMessage: {
          std::uint16_t channel = 0;
          std::uint32_t sequence = 0;
          std::uint64_t log_time = 0, publish_time = 0;
          if (!MessageHeader(content, clen, &channel, &sequence, &log_time, &publish_time)) {
            return Corrupt(rw, "{} bytes, shorter than a message header ({} bytes)", len,
                           mcap::kMessageHeader);
          }
          if (channels.find(channel) == channels.end()) {
            return Corrupt(rw, "message on channel {}, which no earlier channel record defines",
                           channel);
          }
          if (log_time < c.start || log_time > c.end) {
            return Corrupt(rw, "log time {} outside the chunk's message time range [{}, {}]",
                           log_time, c.start, c.end);
          }
          if (log_time > kMaxTime || publish_time > kMaxTime) {
            return At(rw, Status::Error(StatusCode::kUnsupported,
                                        "time beyond 2^63 - 1 ns (log {}, publish {})", log_time,
                                        publish_time));
          }
          if (mode == ChunkMode::kRegister) {
            ++counts[channel];
          } else {
            g->entries.push_back({log_time, pos + mcap::kRecordPrefix, len});
          }
          break;
        }
        case mcap::kHeader:
        case mcap::kFooter:
        case mcap::kChunk:
        case mcap::kMessageIndex:
        case mcap::kChunkIndex:
        case mcap::kAttachment:
        case mcap::kAttachmentIndex:
        case mcap::kStatistics:
        case mcap::kMetadata:
        case mcap::kMetadataIndex:
        case mcap::kSummaryOffset:
        case mcap::kDataEnd:
          return Corrupt(rw, "not allowed inside a chunk (only schema, channel and message)");
        default:
          break;  // an opcode this version does not know: skipped
      }
      pos += mcap::kRecordPrefix + clen;
    }
    if (mode == ChunkMode::kIterate) {
      const std::uint64_t entry_bytes = g->entries.size() * sizeof(Entry);
      VOXTRAV_RETURN_IF_ERROR(TakeBudget(w, entry_bytes));
      g->budget += entry_bytes;
      std::sort(g->entries.begin(), g->entries.end(), [](const Entry& a, const Entry& b) {
        return a.log_time != b.log_time ? a.log_time < b.log_time : a.offset < b.offset;
      });
    }
    return Status::Ok();
  }

  // The Chunk record's header fields (the records stay in the file).
  Status OnChunk(const Where& w, std::uint64_t offset, std::uint64_t length, ChunkInfo* out) {
    // message_start_time, message_end_time, uncompressed_size, uncompressed_crc, compression
    // (uint32 length + name), records (uint64 length + bytes).
    std::uint8_t head[32];
    if (length < sizeof(head)) {
      return Corrupt(w, "{} bytes, shorter than a chunk header", length);
    }
    VOXTRAV_RETURN_IF_ERROR(At(w, src->Read(offset + mcap::kRecordPrefix, sizeof(head), head)));
    FieldReader r(head, sizeof(head));
    std::uint32_t name_len = 0;
    (void)(r.Int(&out->start) && r.Int(&out->end) && r.Int(&out->uncompressed_size) &&
           r.Int(&out->crc) && r.Int(&name_len));
    if (name_len > length - sizeof(head)) {
      return Corrupt(w, "compression name of {} bytes runs past the record", name_len);
    }
    if (name_len > 16) {
      return At(
          w, Status::Error(StatusCode::kUnsupported,
                           "compression name of {} bytes (zstd, lz4 or none expected)", name_len));
    }
    char name_buf[16 + 8];
    const std::uint64_t after_name = sizeof(head) + name_len;
    if (length - after_name < 8) {
      return Corrupt(w, "records length field runs past the record ({} bytes)", length);
    }
    VOXTRAV_RETURN_IF_ERROR(
        At(w, src->Read(offset + mcap::kRecordPrefix + sizeof(head), name_len + 8u,
                        reinterpret_cast<std::uint8_t*>(name_buf))));
    const std::string_view name(name_buf, name_len);
    out->records_size = mcap::LoadLe(reinterpret_cast<const std::uint8_t*>(name_buf) + name_len, 8);
    out->record_offset = offset;
    out->record_length = mcap::kRecordPrefix + length;
    out->records_offset = offset + mcap::kRecordPrefix + after_name + 8;
    if (out->records_size > length - after_name - 8) {
      return Corrupt(w, "compressed size {} exceeds the record ({} bytes left)", out->records_size,
                     length - after_name - 8);
    }
    if (name.empty()) {
      out->codec = Codec::kNone;
    } else if (name == "zstd") {
      out->codec = Codec::kZstd;
    } else if (name == "lz4") {
      out->codec = Codec::kLz4;
    } else {
      return At(w, Status::Error(StatusCode::kUnsupported,
                                 "compression '{}' (zstd, lz4 or none are supported)", name));
    }
    if (out->uncompressed_size > options.max_chunk_bytes) {
      return At(w, Status::Error(StatusCode::kBudgetExceeded,
                                 "uncompressed size {} exceeds the limit of {} bytes per chunk",
                                 out->uncompressed_size, options.max_chunk_bytes));
    }
    if (out->codec == Codec::kNone && out->records_size != out->uncompressed_size) {
      return Corrupt(w, "uncompressed chunk of {} bytes says its uncompressed size is {}",
                     out->records_size, out->uncompressed_size);
    }
    // Compressed data is never much larger than its content (zstd and lz4 frame bounds).
    if (out->records_size > out->uncompressed_size + out->uncompressed_size / 128 + 4096) {
      return Corrupt(w, "compressed size {} is implausibly larger than the uncompressed size {}",
                     out->records_size, out->uncompressed_size);
    }
    if (out->start > out->end) {
      return Corrupt(w, "message start time {} after its end time {}", out->start, out->end);
    }
    return Status::Ok();
  }

  // Reads the 9-byte prefix of the record at `pos`, which must fit before `limit`, with its
  // content. `section` names the section in messages.
  Status Prefix(std::uint64_t pos, std::uint64_t limit, const char* section, Where* w,
                std::uint64_t* length) {
    w->offset = pos;
    w->opcode = 0;
    if (limit - pos < mcap::kRecordPrefix) {
      return Corrupt(*w, "record header cut off by the end of the {} ({} bytes left)", section,
                     limit - pos);
    }
    std::uint8_t prefix[mcap::kRecordPrefix];
    VOXTRAV_RETURN_IF_ERROR(At(*w, src->Read(pos, sizeof(prefix), prefix)));
    w->opcode = prefix[0];
    *length = mcap::LoadLe(prefix + 1, 8);
    if (*length > limit - pos - mcap::kRecordPrefix) {
      return Corrupt(*w, "length {} exceeds the {} ({} bytes left)", *length, section,
                     limit - pos - mcap::kRecordPrefix);
    }
    return Status::Ok();
  }

  // Checks the CRC of [begin, end) against `expected`.
  Status CheckCrc(std::uint64_t begin, std::uint64_t end, std::uint32_t expected, const Where& w,
                  const char* what) {
    std::uint32_t crc = 0;
    std::vector<std::uint8_t> block(std::size_t{1} << 16);
    for (std::uint64_t at = begin; at < end;) {
      const std::size_t n =
          static_cast<std::size_t>(std::min<std::uint64_t>(block.size(), end - at));
      VOXTRAV_RETURN_IF_ERROR(At(w, src->Read(at, n, block.data())));
      crc = Crc32Update(crc, block.data(), n);
      at += n;
    }
    if (crc != expected) {
      return Corrupt(w, "{} CRC is {:08x}, the file says {:08x}", what, crc, expected);
    }
    return Status::Ok();
  }

  Status Open() {
    const std::uint64_t size = src->size();
    std::uint8_t magic[mcap::kMagicSize];
    if (size < mcap::kMagicSize || !src->Read(0, sizeof(magic), magic).ok() ||
        std::memcmp(magic, mcap::kMagic, 5) != 0) {
      return Status::Error(StatusCode::kCorrupt, "not an MCAP file (no magic at offset 0)");
    }
    if (magic[5] != '0') {
      return Status::Error(StatusCode::kUnsupported, "MCAP major version '{:c}' (only 0 is read)",
                           static_cast<char>(magic[5]));
    }
    if (std::memcmp(magic, mcap::kMagic, sizeof(magic)) != 0) {
      return Status::Error(StatusCode::kCorrupt, "not an MCAP file (bad magic at offset 0)");
    }
    const std::uint64_t tail = mcap::kRecordPrefix + mcap::kFooterContent + mcap::kMagicSize;
    if (size < mcap::kMagicSize + mcap::kRecordPrefix + tail) {
      return Status::Error(StatusCode::kCorrupt,
                           "file of {} bytes is truncated: too short for header and footer", size);
    }
    VOXTRAV_RETURN_IF_ERROR(src->Read(size - mcap::kMagicSize, sizeof(magic), magic));
    if (std::memcmp(magic, mcap::kMagic, sizeof(magic)) != 0) {
      return Status::Error(StatusCode::kCorrupt,
                           "no MCAP magic at the end of the file (offset {}): truncated, or not "
                           "closed by its writer",
                           size - mcap::kMagicSize);
    }
    // Footer.
    const std::uint64_t footer_offset = size - tail;
    std::uint8_t footer[mcap::kRecordPrefix + mcap::kFooterContent];
    VOXTRAV_RETURN_IF_ERROR(src->Read(footer_offset, sizeof(footer), footer));
    const Where fw{kNoChunk, footer_offset, mcap::kFooter};
    if (footer[0] != mcap::kFooter || mcap::LoadLe(footer + 1, 8) != mcap::kFooterContent) {
      return Corrupt(fw, "no footer record before the trailing magic (opcode 0x{:02x}, length {})",
                     footer[0], mcap::LoadLe(footer + 1, 8));
    }
    const std::uint64_t summary_start = mcap::LoadLe(footer + 9, 8);
    const std::uint64_t summary_offset_start = mcap::LoadLe(footer + 17, 8);
    const std::uint32_t summary_crc = static_cast<std::uint32_t>(mcap::LoadLe(footer + 25, 4));

    // Header.
    Where hw{kNoChunk, mcap::kMagicSize, mcap::kHeader};
    std::uint64_t len = 0;
    VOXTRAV_RETURN_IF_ERROR(Prefix(mcap::kMagicSize, footer_offset, "file", &hw, &len));
    if (hw.opcode != mcap::kHeader) {
      return Corrupt(hw, "the first record is opcode 0x{:02x}, not a header", hw.opcode);
    }
    VOXTRAV_RETURN_IF_ERROR(ReadContent(hw, mcap::kMagicSize, len));
    {
      FieldReader r(record.data(), record.size());
      std::string_view prof, lib;
      if (!r.String(&prof)) return CutOff(hw, "profile", r, record.size());
      if (!r.String(&lib)) return CutOff(hw, "library", r, record.size());
      profile = prof;
      library = lib;
    }
    const std::uint64_t header_end = mcap::kMagicSize + mcap::kRecordPrefix + len;

    if (summary_start != 0 && (summary_start < header_end || summary_start > footer_offset)) {
      return Corrupt(fw, "summary start {} outside the file's sections [{}, {}]", summary_start,
                     header_end, footer_offset);
    }
    const std::uint64_t offsets_floor = summary_start != 0 ? summary_start : header_end;
    if (summary_offset_start != 0 &&
        (summary_offset_start < offsets_floor || summary_offset_start > footer_offset)) {
      return Corrupt(fw, "summary offset start {} outside [{}, {}]", summary_offset_start,
                     offsets_floor, footer_offset);
    }
    const std::uint64_t summary_end =
        summary_offset_start != 0 ? summary_offset_start : footer_offset;
    const std::uint64_t data_end = summary_start != 0          ? summary_start
                                   : summary_offset_start != 0 ? summary_offset_start
                                                               : footer_offset;

    // Summary first: its channels decide whether chunks must be opened now.
    std::vector<std::pair<std::uint64_t, std::uint64_t>> chunk_indexes;  // offset, length
    bool summary_channels = false;
    bool have_statistics = false;
    has_summary = summary_start != 0;
    if (has_summary) {
      if (options.verify_crcs && summary_crc != 0) {
        VOXTRAV_RETURN_IF_ERROR(CheckCrc(summary_start, footer_offset + mcap::kRecordPrefix + 16,
                                         summary_crc, fw, "summary"));
      }
      for (std::uint64_t pos = summary_start; pos < summary_end;) {
        Where w{};
        VOXTRAV_RETURN_IF_ERROR(Prefix(pos, summary_end, "summary section", &w, &len));
        switch (w.opcode) {
          case mcap::kSchema:
            VOXTRAV_RETURN_IF_ERROR(ReadContent(w, pos, len));
            VOXTRAV_RETURN_IF_ERROR(OnSchema(w, record.data(), record.size()));
            break;
          case mcap::kChannel: {
            bool is_new = false;
            VOXTRAV_RETURN_IF_ERROR(ReadContent(w, pos, len));
            VOXTRAV_RETURN_IF_ERROR(OnChannel(w, record.data(), record.size(), &is_new));
            summary_channels = true;
            break;
          }
          case mcap::kStatistics:
            VOXTRAV_RETURN_IF_ERROR(ReadContent(w, pos, len));
            VOXTRAV_RETURN_IF_ERROR(OnStatistics(w, &have_statistics));
            break;
          case mcap::kChunkIndex: {
            VOXTRAV_RETURN_IF_ERROR(ReadContent(w, pos, len));
            FieldReader r(record.data(), record.size());
            std::uint64_t start = 0, end = 0, offset = 0, length = 0;
            if (!(r.Int(&start) && r.Int(&end) && r.Int(&offset) && r.Int(&length))) {
              return CutOff(w, "chunk_length", r, record.size());
            }
            chunk_indexes.emplace_back(offset, length);
            break;
          }
          case mcap::kAttachmentIndex:
          case mcap::kMetadataIndex:
            break;
          case mcap::kHeader:
          case mcap::kFooter:
          case mcap::kMessage:
          case mcap::kChunk:
          case mcap::kMessageIndex:
          case mcap::kAttachment:
          case mcap::kMetadata:
          case mcap::kSummaryOffset:
          case mcap::kDataEnd:
            return Corrupt(w, "not allowed in the summary section");
          default:
            break;
        }
        pos += mcap::kRecordPrefix + len;
      }
    }
    for (std::uint64_t pos = summary_end; pos < footer_offset;) {
      Where w{};
      VOXTRAV_RETURN_IF_ERROR(Prefix(pos, footer_offset, "summary offset section", &w, &len));
      if (w.opcode != mcap::kSummaryOffset && w.opcode <= mcap::kDataEnd) {
        return Corrupt(w, "not allowed in the summary offset section");
      }
      pos += mcap::kRecordPrefix + len;
    }

    // Data section. Without channels in a summary, every chunk is opened now (kRegister).
    const bool register_pass = !summary_channels;
    bool data_end_seen = false;
    for (std::uint64_t pos = header_end; pos < data_end;) {
      Where w{};
      VOXTRAV_RETURN_IF_ERROR(Prefix(pos, data_end, "data section", &w, &len));
      switch (w.opcode) {
        case mcap::kSchema:
          VOXTRAV_RETURN_IF_ERROR(ReadContent(w, pos, len));
          VOXTRAV_RETURN_IF_ERROR(OnSchema(w, record.data(), record.size()));
          break;
        case mcap::kChannel: {
          bool is_new = false;
          VOXTRAV_RETURN_IF_ERROR(ReadContent(w, pos, len));
          VOXTRAV_RETURN_IF_ERROR(OnChannel(w, record.data(), record.size(), &is_new));
          break;
        }
        case mcap::kMessage: {
          if (len > options.max_chunk_bytes) {
            return At(w, Status::Error(StatusCode::kBudgetExceeded,
                                       "length {} exceeds the limit of {} bytes per record", len,
                                       options.max_chunk_bytes));
          }
          std::uint8_t head[mcap::kMessageHeader];
          if (len < sizeof(head)) {
            return Corrupt(w, "{} bytes, shorter than a message header ({} bytes)", len,
                           sizeof(head));
          }
          VOXTRAV_RETURN_IF_ERROR(At(w, src->Read(pos + mcap::kRecordPrefix, sizeof(head), head)));
          std::uint16_t channel = 0;
          std::uint32_t sequence = 0;
          std::uint64_t log_time = 0, publish_time = 0;
          MessageHeader(head, sizeof(head), &channel, &sequence, &log_time, &publish_time);
          if (log_time > kMaxTime || publish_time > kMaxTime) {
            return At(w, Status::Error(StatusCode::kUnsupported,
                                       "time beyond 2^63 - 1 ns (log {}, publish {})", log_time,
                                       publish_time));
          }
          if (register_pass) {
            if (channels.find(channel) == channels.end()) {
              return Corrupt(w, "message on channel {}, which no earlier channel record defines",
                             channel);
            }
            ++counts[channel];
          }
          if ((loose.size() + 1) * sizeof(Entry) > options.max_loaded_bytes) {
            return At(w, Status::Error(StatusCode::kBudgetExceeded,
                                       "more messages outside chunks than the index limit of {} "
                                       "bytes holds",
                                       options.max_loaded_bytes));
          }
          loose.push_back({log_time, pos, len});
          break;
        }
        case mcap::kChunk: {
          ChunkInfo c;
          VOXTRAV_RETURN_IF_ERROR(OnChunk(w, pos, len, &c));
          if ((chunks.size() + 1) * sizeof(ChunkInfo) > options.max_loaded_bytes) {
            return At(w, Status::Error(StatusCode::kBudgetExceeded,
                                       "more chunks than the index limit of {} bytes holds",
                                       options.max_loaded_bytes));
          }
          if (register_pass) {
            Group scratch;
            const Status s = LoadChunk(c, ChunkMode::kRegister, &scratch);
            loaded_bytes -= std::min(loaded_bytes, scratch.budget);
            spare.clear();
            spare.push_back(std::move(scratch.buffer));
            VOXTRAV_RETURN_IF_ERROR(s);
          }
          chunks.push_back(c);
          break;
        }
        case mcap::kMessageIndex:
        case mcap::kAttachment:
        case mcap::kMetadata:
          break;
        case mcap::kDataEnd: {
          if (len < 4) return Corrupt(w, "{} bytes, shorter than its CRC field", len);
          std::uint8_t crc_bytes[4];
          VOXTRAV_RETURN_IF_ERROR(At(w, src->Read(pos + mcap::kRecordPrefix, 4, crc_bytes)));
          const std::uint32_t crc = static_cast<std::uint32_t>(mcap::LoadLe(crc_bytes, 4));
          if (pos + mcap::kRecordPrefix + len != data_end) {
            return Corrupt(w, "{} bytes of records follow the data end record before offset {}",
                           data_end - (pos + mcap::kRecordPrefix + len), data_end);
          }
          if (options.verify_data_crc && crc != 0) {
            VOXTRAV_RETURN_IF_ERROR(CheckCrc(0, pos, crc, w, "data section"));
          }
          data_end_seen = true;
          break;
        }
        case mcap::kHeader:
        case mcap::kFooter:
        case mcap::kChunkIndex:
        case mcap::kAttachmentIndex:
        case mcap::kStatistics:
        case mcap::kMetadataIndex:
        case mcap::kSummaryOffset:
          return Corrupt(w, "not allowed in the data section");
        default:
          break;  // unknown opcode: skipped
      }
      if (data_end_seen) break;
      pos += mcap::kRecordPrefix + len;
    }
    spare.clear();

    // The summary's chunk indexes must name the chunks found.
    if (!chunk_indexes.empty()) {
      if (chunk_indexes.size() != chunks.size()) {
        return Status::Error(StatusCode::kCorrupt,
                             "summary at offset {}: {} chunk indexes for {} chunks in the data "
                             "section",
                             summary_start, chunk_indexes.size(), chunks.size());
      }
      std::vector<std::pair<std::uint64_t, std::uint64_t>> found;
      for (const ChunkInfo& c : chunks) found.emplace_back(c.record_offset, c.record_length);
      std::sort(found.begin(), found.end());
      std::sort(chunk_indexes.begin(), chunk_indexes.end());
      for (std::size_t i = 0; i < found.size(); ++i) {
        if (found[i] != chunk_indexes[i]) {
          return Status::Error(StatusCode::kCorrupt,
                               "summary at offset {}: a chunk index names a chunk of {} bytes at "
                               "offset {}, which the data section does not have",
                               summary_start, chunk_indexes[i].second, chunk_indexes[i].first);
        }
      }
    }
    counts_known = register_pass || have_statistics;
    VOXTRAV_RETURN_IF_ERROR(BuildTopics());

    std::sort(chunks.begin(), chunks.end(), [](const ChunkInfo& a, const ChunkInfo& b) {
      return a.start != b.start ? a.start < b.start : a.record_offset < b.record_offset;
    });
    if (!loose.empty()) {
      auto g = std::make_unique<Group>();
      g->in_file = true;
      g->entries = std::move(loose);
      std::sort(g->entries.begin(), g->entries.end(), [](const Entry& a, const Entry& b) {
        return a.log_time != b.log_time ? a.log_time < b.log_time : a.offset < b.offset;
      });
      loaded.push_back(std::move(g));
    }
    return Status::Ok();
  }

  Status OnStatistics(const Where& w, bool* have) {
    FieldReader r(record.data(), record.size());
    std::uint64_t message_count = 0, start = 0, end = 0;
    std::uint16_t schema_count = 0;
    std::uint32_t channel_count = 0, attachment_count = 0, metadata_count = 0, chunk_count = 0;
    FieldReader map(nullptr, 0);
    if (!(r.Int(&message_count) && r.Int(&schema_count) && r.Int(&channel_count) &&
          r.Int(&attachment_count) && r.Int(&metadata_count) && r.Int(&chunk_count) &&
          r.Int(&start) && r.Int(&end))) {
      return CutOff(w, "message_end_time", r, record.size());
    }
    if (!r.Sized(&map)) return CutOff(w, "channel_message_counts", r, record.size());
    if (map.remaining() % 10 != 0) {
      return Corrupt(w, "channel_message_counts of {} bytes is not a whole number of entries",
                     map.remaining());
    }
    std::map<std::uint16_t, std::uint64_t> stats;
    while (!map.done()) {
      std::uint16_t channel = 0;
      std::uint64_t count = 0;
      (void)(map.Int(&channel) && map.Int(&count));
      stats[channel] = count;
    }
    // An empty map means the statistic is not available.
    if (!stats.empty() || message_count == 0) {
      counts = std::move(stats);
      *have = true;
    }
    return Status::Ok();
  }

  Status BuildTopics() {
    std::map<std::string, std::size_t, std::less<>> topic_index;  // name -> topics index
    channel_topic.assign(channels.empty() ? 0 : std::size_t{channels.rbegin()->first} + 1, -1);
    for (const auto& [id, c] : channels) {
      const SchemaRec* schema = nullptr;
      if (c.schema_id != 0) {
        const auto it = schemas.find(c.schema_id);
        if (it == schemas.end()) {
          return Status::Error(StatusCode::kCorrupt,
                               "channel {} ('{}') uses schema {}, which the "
                               "file does not define",
                               id, c.topic, c.schema_id);
        }
        schema = &it->second;
      }
      const std::string type = schema != nullptr ? schema->name : std::string();
      std::string qos;
      for (const auto& [k, v] : c.metadata) {
        if (k == "offered_qos_profiles") qos = v;
      }
      const auto [found, inserted] = topic_index.emplace(c.topic, topics.size());
      const std::size_t t = found->second;
      if (inserted) {
        TopicInfo info;
        info.name = c.topic;
        info.type = type;
        info.serialization_format = c.encoding;
        info.offered_qos_profiles = qos;
        if (schema != nullptr) {
          info.definition_encoding = schema->encoding;
          info.definition = schema->data;
        }
        if (counts_known) info.message_count = 0;
        topics.push_back(std::move(info));
      } else if (topics[t].type != type || topics[t].serialization_format != c.encoding) {
        return Status::Error(StatusCode::kUnsupported,
                             "topic '{}' has channels of different types or encodings ('{}' {}, "
                             "'{}' {})",
                             c.topic, topics[t].type, topics[t].serialization_format, type,
                             c.encoding);
      }
      channel_topic[id] = static_cast<std::int32_t>(t);
      if (counts_known) {
        const auto it = counts.find(id);
        if (it != counts.end()) *topics[t].message_count += it->second;
      }
    }
    return Status::Ok();
  }

  Status Next(MessageView* msg, bool* more) {
    if (failed) return Status::Error(StatusCode::kInternal, "reader used after an error");
    Recycle(std::move(retired));
    while (true) {
      Group* best = nullptr;
      for (const auto& g : loaded) {
        const Entry& e = g->entries[g->next];
        if (best == nullptr) {
          best = g.get();
          continue;
        }
        const Entry& b = best->entries[best->next];
        const std::uint64_t ek = g->in_file ? e.offset : g->key;
        const std::uint64_t bk = best->in_file ? b.offset : best->key;
        if (e.log_time < b.log_time || (e.log_time == b.log_time && ek < bk)) best = g.get();
      }
      if (next_chunk < chunks.size() &&
          (best == nullptr || chunks[next_chunk].start <= best->entries[best->next].log_time)) {
        auto g = std::make_unique<Group>();
        const Status s = LoadChunk(chunks[next_chunk], ChunkMode::kIterate, g.get());
        ++next_chunk;
        if (!s.ok()) {
          failed = true;
          return s;
        }
        if (g->entries.empty()) {
          Recycle(std::move(g));
        } else {
          loaded.push_back(std::move(g));
        }
        continue;
      }
      if (best == nullptr) {
        *more = false;
        return Status::Ok();
      }
      const Status s = Emit(best, msg);
      if (!s.ok()) {
        failed = true;
        return s;
      }
      *more = true;
      return Status::Ok();
    }
  }

  Status Emit(Group* g, MessageView* msg) {
    const Entry& e = g->entries[g->next++];
    const std::uint8_t* content = nullptr;
    Where w{g->in_file ? kNoChunk : g->key, e.offset, mcap::kMessage};
    if (g->in_file) {
      VOXTRAV_RETURN_IF_ERROR(ReadContent(w, e.offset, e.length));
      content = record.data();
    } else {
      content = g->buffer.data() + e.offset;
      w.offset = e.offset - mcap::kRecordPrefix;
    }
    std::uint16_t channel = 0;
    std::uint32_t sequence = 0;
    std::uint64_t log_time = 0, publish_time = 0;
    MessageHeader(content, static_cast<std::size_t>(e.length), &channel, &sequence, &log_time,
                  &publish_time);
    if (channel >= channel_topic.size() || channel_topic[channel] < 0) {
      return Corrupt(w, "message on channel {}, which the file does not define", channel);
    }
    msg->topic = static_cast<std::size_t>(channel_topic[channel]);
    msg->log_time_ns = static_cast<std::int64_t>(log_time);
    msg->publish_time_ns = static_cast<std::int64_t>(publish_time);
    msg->sequence = sequence;
    msg->data = content + mcap::kMessageHeader;
    msg->size = static_cast<std::size_t>(e.length) - mcap::kMessageHeader;
    if (g->next == g->entries.size()) {
      // Keep the group (its buffer holds the message just returned) until the next call.
      const auto it = std::find_if(loaded.begin(), loaded.end(),
                                   [g](const std::unique_ptr<Group>& p) { return p.get() == g; });
      retired = std::move(*it);
      loaded.erase(it);
    }
    return Status::Ok();
  }
};

McapReader::McapReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
McapReader::~McapReader() = default;

Status McapReader::Open(const std::string& path, const ReaderOptions& options,
                        std::unique_ptr<McapReader>* out) {
  auto src = std::make_unique<FileSource>();
  VOXTRAV_RETURN_IF_ERROR(src->Open(path));
  auto impl = std::make_unique<Impl>();
  impl->src = std::move(src);
  impl->options = options;
  VOXTRAV_RETURN_IF_ERROR(impl->Open());
  out->reset(new McapReader(std::move(impl)));
  return Status::Ok();
}

Status McapReader::OpenMemory(const std::uint8_t* bytes, std::size_t size,
                              const ReaderOptions& options, std::unique_ptr<McapReader>* out) {
  auto impl = std::make_unique<Impl>();
  impl->src = std::make_unique<MemorySource>(bytes, size);
  impl->options = options;
  VOXTRAV_RETURN_IF_ERROR(impl->Open());
  out->reset(new McapReader(std::move(impl)));
  return Status::Ok();
}

const std::vector<TopicInfo>& McapReader::topics() const { return impl_->topics; }
Status McapReader::Next(MessageView* msg, bool* more) { return impl_->Next(msg, more); }
const std::string& McapReader::profile() const { return impl_->profile; }
const std::string& McapReader::library() const { return impl_->library; }
bool McapReader::has_summary() const { return impl_->has_summary; }
std::size_t McapReader::chunk_count() const { return impl_->chunks.size(); }

}  // namespace voxtrav::bag

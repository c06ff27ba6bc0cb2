#include "voxtrav/bag/mcap_writer.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <map>

#include "codec.hpp"
#include "mcap_format.hpp"
#include "voxtrav/bag/ros2_definitions.hpp"

namespace voxtrav::bag {

namespace {

struct ChunkIndexRec {
  std::uint64_t start = 0, end = 0, offset = 0, length = 0;
  std::vector<std::pair<std::uint16_t, std::uint64_t>> index_offsets;  // channel -> file offset
  std::uint64_t index_length = 0;
  std::uint64_t compressed_size = 0, uncompressed_size = 0;
};

const char* CompressionName(McapCompression c) noexcept {
  switch (c) {
    case McapCompression::kLz4:
      return "lz4";
    case McapCompression::kZstd:
      return "zstd";
    case McapCompression::kNone:
      break;
  }
  return "";
}

}  // namespace

Status ParseMcapCompression(std::string_view name, McapCompression* out) noexcept {
  if (name == "none") {
    *out = McapCompression::kNone;
  } else if (name == "lz4") {
    *out = McapCompression::kLz4;
  } else if (name == "zstd") {
    *out = McapCompression::kZstd;
  } else {
    return Status::Error(StatusCode::kInvalidArgument, "MCAP compression '{}' (none, lz4 or zstd)",
                         name);
  }
  return Status::Ok();
}

struct McapWriter::Impl {
  std::string path;
  McapWriterOptions options;
  std::FILE* file = nullptr;
  std::uint64_t offset = 0;    // bytes written so far
  std::uint32_t data_crc = 0;  // CRC of everything written so far (the data section)
  bool failed = false;
  bool closed = false;

  std::string schemas_summary;   // Schema records, for the summary
  std::string channels_summary;  // Channel records, for the summary
  std::map<std::string, std::uint16_t, std::less<>> ros2_schemas;  // type -> schema id
  std::uint16_t schema_count = 0;
  std::uint32_t channel_count = 0;
  std::vector<std::uint64_t> per_channel;  // messages written per channel (sequence numbers)

  // The open chunk.
  std::string chunk;  // uncompressed records
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index;
  std::uint64_t chunk_start = 0, chunk_end = 0;
  bool chunk_has_messages = false;
  Compressor compressor;
  std::string compressed;
  std::string scratch;

  std::vector<ChunkIndexRec> chunk_indexes;
  std::uint64_t message_count = 0;
  std::uint64_t start_time = 0, end_time = 0;

  Status Fail(Status s) {
    failed = true;
    return s;
  }

  Status Put(const void* data, std::size_t n) {
    if (n == 0) return Status::Ok();
    if (std::fwrite(data, 1, n, file) != n) {
      return Fail(
          Status::Error(StatusCode::kIoError, "{}: write failed: {}", path, std::strerror(errno)));
    }
    data_crc = Crc32Update(data_crc, data, n);
    offset += n;
    return Status::Ok();
  }
  Status Put(const std::string& s) { return Put(s.data(), s.size()); }

  Status Usable() const {
    if (failed || closed) {
      return Status::Error(StatusCode::kInvalidArgument, "{}: writer {}", path,
                           failed ? "failed earlier" : "already closed");
    }
    return Status::Ok();
  }

  // Writes the open chunk and its message indexes.
  Status FlushChunk() {
    if (chunk.empty()) return Status::Ok();
    const std::uint32_t crc = Crc32Update(0, chunk.data(), chunk.size());
    const std::string* records = &chunk;
    switch (options.compression) {
      case McapCompression::kZstd:
        VOXTRAV_RETURN_IF_ERROR(compressor.Zstd(reinterpret_cast<const std::uint8_t*>(chunk.data()),
                                                chunk.size(), options.zstd_level, &compressed));
        records = &compressed;
        break;
      case McapCompression::kLz4:
        VOXTRAV_RETURN_IF_ERROR(compressor.Lz4(reinterpret_cast<const std::uint8_t*>(chunk.data()),
                                               chunk.size(), &compressed));
        records = &compressed;
        break;
      case McapCompression::kNone:
        break;
    }
    ChunkIndexRec idx;
    idx.start = chunk_has_messages ? chunk_start : 0;
    idx.end = chunk_has_messages ? chunk_end : 0;
    idx.offset = offset;
    idx.compressed_size = records->size();
    idx.uncompressed_size = chunk.size();
    scratch.clear();
    mcap::FieldWriter w(&scratch);
    const std::size_t at = w.BeginRecord(mcap::kChunk);
    w.Int(idx.start);
    w.Int(idx.end);
    w.Int(static_cast<std::uint64_t>(chunk.size()));
    w.Int(crc);
    w.String(CompressionName(options.compression));
    w.Int(static_cast<std::uint64_t>(records->size()));
    // The records follow the header; the length covers them too.
    const std::uint64_t len = scratch.size() - at - 8 + records->size();
    for (std::size_t i = 0; i < 8; ++i)
      scratch[at + i] = static_cast<char>((len >> (8 * i)) & 0xff);
    VOXTRAV_RETURN_IF_ERROR(Put(scratch));
    VOXTRAV_RETURN_IF_ERROR(Put(*records));
    idx.length = offset - idx.offset;

    const std::uint64_t index_start = offset;
    for (const auto& [channel, entries] : chunk_index) {
      scratch.clear();
      mcap::FieldWriter iw(&scratch);
      const std::size_t rec = iw.BeginRecord(mcap::kMessageIndex);
      iw.Int(channel);
      iw.Int(static_cast<std::uint32_t>(entries.size() * 16));
      for (const auto& [log_time, at_offset] : entries) {
        iw.Int(log_time);
        iw.Int(at_offset);
      }
      iw.EndRecord(rec);
      idx.index_offsets.emplace_back(channel, offset);
      VOXTRAV_RETURN_IF_ERROR(Put(scratch));
    }
    idx.index_length = offset - index_start;
    chunk_indexes.push_back(std::move(idx));
    chunk.clear();
    chunk_index.clear();
    chunk_has_messages = false;
    return Status::Ok();
  }

  Status Close() {
    if (closed) return Status::Ok();
    VOXTRAV_RETURN_IF_ERROR(Usable());
    Status s = FlushChunk();
    if (s.ok()) s = Finish();
    const bool close_failed = std::fclose(file) != 0;
    file = nullptr;
    if (!s.ok()) return Fail(s);
    if (close_failed) {
      return Fail(
          Status::Error(StatusCode::kIoError, "{}: close failed: {}", path, std::strerror(errno)));
    }
    closed = true;
    return Status::Ok();
  }

  Status Finish() {
    scratch.clear();
    mcap::FieldWriter w(&scratch);
    std::size_t at = w.BeginRecord(mcap::kDataEnd);
    w.Int(data_crc);
    w.EndRecord(at);
    VOXTRAV_RETURN_IF_ERROR(Put(scratch));

    std::uint64_t summary_start = 0;
    std::uint64_t summary_offset_start = 0;
    data_crc = 0;  // from here on: the summary CRC
    if (options.summary) {
      summary_start = offset;
      struct Group {
        std::uint8_t opcode;
        std::uint64_t start, length;
      };
      std::vector<Group> groups;
      auto group = [&](std::uint8_t opcode, const std::string& bytes) -> Status {
        if (bytes.empty()) return Status::Ok();
        groups.push_back({opcode, offset, bytes.size()});
        return Put(bytes);
      };
      VOXTRAV_RETURN_IF_ERROR(group(mcap::kSchema, schemas_summary));
      VOXTRAV_RETURN_IF_ERROR(group(mcap::kChannel, channels_summary));

      scratch.clear();
      at = w.BeginRecord(mcap::kStatistics);
      w.Int(message_count);
      w.Int(schema_count);
      w.Int(channel_count);
      w.Int(std::uint32_t{0});  // attachments
      w.Int(std::uint32_t{0});  // metadata
      w.Int(static_cast<std::uint32_t>(chunk_indexes.size()));
      w.Int(message_count == 0 ? 0 : start_time);
      w.Int(message_count == 0 ? 0 : end_time);
      std::uint32_t nonzero = 0;
      for (std::uint64_t n : per_channel) nonzero += n != 0 ? 1u : 0u;
      w.Int(nonzero * 10u);
      for (std::size_t c = 0; c < per_channel.size(); ++c) {
        if (per_channel[c] == 0) continue;
        w.Int(static_cast<std::uint16_t>(c));
        w.Int(per_channel[c]);
      }
      w.EndRecord(at);
      VOXTRAV_RETURN_IF_ERROR(group(mcap::kStatistics, scratch));

      std::string indexes;
      mcap::FieldWriter iw(&indexes);
      for (const ChunkIndexRec& c : chunk_indexes) {
        const std::size_t rec = iw.BeginRecord(mcap::kChunkIndex);
        iw.Int(c.start);
        iw.Int(c.end);
        iw.Int(c.offset);
        iw.Int(c.length);
        iw.Int(static_cast<std::uint32_t>(c.index_offsets.size() * 10));
        for (const auto& [channel, index_offset] : c.index_offsets) {
          iw.Int(channel);
          iw.Int(index_offset);
        }
        iw.Int(c.index_length);
        iw.String(CompressionName(options.compression));
        iw.Int(c.compressed_size);
        iw.Int(c.uncompressed_size);
        iw.EndRecord(rec);
      }
      VOXTRAV_RETURN_IF_ERROR(group(mcap::kChunkIndex, indexes));

      summary_offset_start = offset;
      scratch.clear();
      for (const Group& g : groups) {
        at = w.BeginRecord(mcap::kSummaryOffset);
        w.Int(g.opcode);
        w.Int(g.start);
        w.Int(g.length);
        w.EndRecord(at);
      }
      VOXTRAV_RETURN_IF_ERROR(Put(scratch));
    }
    scratch.clear();
    w.Int(mcap::kFooter);
    w.Int(static_cast<std::uint64_t>(mcap::kFooterContent));
    w.Int(summary_start);
    w.Int(summary_offset_start);
    // The summary CRC covers the summary, the summary offsets and the footer up to this field.
    const std::uint32_t summary_crc = Crc32Update(data_crc, scratch.data(), scratch.size());
    w.Int(summary_start != 0 ? summary_crc : 0u);
    w.Bytes(mcap::kMagic, mcap::kMagicSize);
    return Put(scratch);
  }
};

McapWriter::McapWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

McapWriter::~McapWriter() {
  if (impl_ != nullptr && impl_->file != nullptr) {
    if (!impl_->failed && !impl_->closed) {
      (void)impl_->Close();
    } else {
      std::fclose(impl_->file);
    }
  }
}

Status McapWriter::Create(const std::string& path, const McapWriterOptions& options,
                          std::unique_ptr<McapWriter>* out) {
  if (options.chunk_bytes == 0 || options.zstd_level < 1 || options.zstd_level > 19) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "MCAP writer: chunk_bytes must be > 0 and zstd_level in 1..19");
  }
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->options = options;
  impl->file = std::fopen(path.c_str(), "wb");
  if (impl->file == nullptr) {
    return Status::Error(StatusCode::kIoError, "{}: cannot create: {}", path, std::strerror(errno));
  }
  std::setvbuf(impl->file, nullptr, _IOFBF, std::size_t{1} << 20);
  std::string head;
  mcap::FieldWriter w(&head);
  w.Bytes(mcap::kMagic, mcap::kMagicSize);
  const std::size_t at = w.BeginRecord(mcap::kHeader);
  w.String("ros2");
  w.String(options.library);
  w.EndRecord(at);
  VOXTRAV_RETURN_IF_ERROR(impl->Put(head));
  out->reset(new McapWriter(std::move(impl)));
  return Status::Ok();
}

Status McapWriter::AddSchema(std::string_view name, std::string_view encoding,
                             std::string_view data, std::uint16_t* id) {
  Impl& m = *impl_;
  VOXTRAV_RETURN_IF_ERROR(m.Usable());
  if (m.schema_count == 0xffff) {
    return Status::Error(StatusCode::kBudgetExceeded, "{}: 65535 schemas already", m.path);
  }
  *id = ++m.schema_count;
  for (std::string* dst : {&m.chunk, &m.schemas_summary}) {
    mcap::FieldWriter w(dst);
    const std::size_t at = w.BeginRecord(mcap::kSchema);
    w.Int(*id);
    w.String(name);
    w.String(encoding);
    w.String(data);
    w.EndRecord(at);
  }
  return Status::Ok();
}

Status McapWriter::AddChannel(std::string_view topic, std::string_view message_encoding,
                              std::uint16_t schema_id,
                              const std::vector<std::pair<std::string, std::string>>& metadata,
                              std::uint16_t* id) {
  Impl& m = *impl_;
  VOXTRAV_RETURN_IF_ERROR(m.Usable());
  if (schema_id > m.schema_count) {
    return Status::Error(StatusCode::kInvalidArgument, "{}: channel '{}' on unknown schema {}",
                         m.path, topic, schema_id);
  }
  if (m.channel_count > 0xffff) {
    return Status::Error(StatusCode::kBudgetExceeded, "{}: 65536 channels already", m.path);
  }
  *id = static_cast<std::uint16_t>(m.channel_count++);
  m.per_channel.push_back(0);
  std::size_t map_bytes = 0;
  for (const auto& [k, v] : metadata) map_bytes += 8 + k.size() + v.size();
  for (std::string* dst : {&m.chunk, &m.channels_summary}) {
    mcap::FieldWriter w(dst);
    const std::size_t at = w.BeginRecord(mcap::kChannel);
    w.Int(*id);
    w.Int(schema_id);
    w.String(topic);
    w.String(message_encoding);
    w.Int(static_cast<std::uint32_t>(map_bytes));
    for (const auto& [k, v] : metadata) {
      w.String(k);
      w.String(v);
    }
    w.EndRecord(at);
  }
  return Status::Ok();
}

Status McapWriter::AddRos2Channel(std::string_view topic, std::string_view ros2_type,
                                  std::string_view offered_qos_profiles, std::uint16_t* id) {
  Impl& m = *impl_;
  VOXTRAV_RETURN_IF_ERROR(m.Usable());
  std::uint16_t schema = 0;
  const auto it = m.ros2_schemas.find(ros2_type);
  if (it != m.ros2_schemas.end()) {
    schema = it->second;
  } else {
    std::string definition;
    VOXTRAV_RETURN_IF_ERROR(Ros2MessageDefinition(ros2_type, &definition));
    VOXTRAV_RETURN_IF_ERROR(AddSchema(ros2_type, "ros2msg", definition, &schema));
    m.ros2_schemas.emplace(std::string(ros2_type), schema);
  }
  return AddChannel(topic, "cdr", schema,
                    {{"offered_qos_profiles", std::string(offered_qos_profiles)}}, id);
}

Status McapWriter::Write(std::uint16_t channel, std::int64_t log_time_ns,
                         std::int64_t publish_time_ns, const std::uint8_t* data, std::size_t size) {
  Impl& m = *impl_;
  VOXTRAV_RETURN_IF_ERROR(m.Usable());
  if (channel >= m.channel_count || log_time_ns < 0 || publish_time_ns < 0) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "{}: message on channel {} of {} at log time {} / publish time {} ns",
                         m.path, channel, m.channel_count, log_time_ns, publish_time_ns);
  }
  const auto log_time = static_cast<std::uint64_t>(log_time_ns);
  m.chunk_index[channel].emplace_back(log_time, m.chunk.size());
  mcap::FieldWriter w(&m.chunk);
  w.Int(mcap::kMessage);
  w.Int(static_cast<std::uint64_t>(mcap::kMessageHeader + size));
  w.Int(channel);
  w.Int(static_cast<std::uint32_t>(m.per_channel[channel]++));
  w.Int(log_time);
  w.Int(static_cast<std::uint64_t>(publish_time_ns));
  w.Bytes(data, size);
  if (!m.chunk_has_messages) {
    m.chunk_start = m.chunk_end = log_time;
    m.chunk_has_messages = true;
  }
  m.chunk_start = std::min(m.chunk_start, log_time);
  m.chunk_end = std::max(m.chunk_end, log_time);
  if (m.message_count == 0) m.start_time = m.end_time = log_time;
  m.start_time = std::min(m.start_time, log_time);
  m.end_time = std::max(m.end_time, log_time);
  ++m.message_count;
  if (m.chunk.size() >= m.options.chunk_bytes) {
    const Status s = m.FlushChunk();
    if (!s.ok()) return m.Fail(s);
  }
  return Status::Ok();
}

Status McapWriter::Close() { return impl_->Close(); }

std::uint64_t McapWriter::message_count() const noexcept { return impl_->message_count; }

}  // namespace voxtrav::bag

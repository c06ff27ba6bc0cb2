// McapWriter: writes MCAP files (https://mcap.dev/spec) that rosbag2, Foxglove and @mcap/core
// read: profile "ros2", chunked (zstd, lz4 frame, or uncompressed), a Message Index per channel
// after every chunk, and a summary section (Schemas, Channels, Statistics, Chunk Indexes, Summary
// Offsets) with its CRC; Data End carries the CRC of the whole data section.
//
// Layout written:
//   magic, Header("ros2", library)
//   per chunk: Chunk(Schema and Channel records added since the last chunk, then Messages),
//              Message Index records (one per channel in the chunk, ascending channel id)
//   Data End, [summary: Schemas, Channels, Statistics, Chunk Indexes; Summary Offsets], Footer,
//   magic
// Schema and Channel records go into the chunk that is open when they are added, as the official
// writers do, so a streaming reader meets them before the messages that use them.
//
// Determinism: the bytes depend only on the calls made (no clock, no host, no random ids): the
// same calls write the same file, byte for byte.
//
// Ownership and errors: the writer owns its FILE*. Every call returns a Status (kIoError naming
// the path on a failed write, kInvalidArgument for misuse such as an unknown channel or a negative
// time); after an error the file is incomplete and the writer refuses further calls. The
// destructor closes the file if Close() was not called, dropping any error: call Close() to see
// it. Allocation: the current chunk's buffers grow to the largest chunk written (the chunk target
// plus one message); every call may allocate. Thread-safety: one thread at a time.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "voxtrav/common/status.hpp"

namespace voxtrav::bag {

enum class McapCompression : std::uint8_t { kNone, kLz4, kZstd };

// "none" | "lz4" | "zstd" (as on command lines) to the enum; kInvalidArgument otherwise.
Status ParseMcapCompression(std::string_view name, McapCompression* out) noexcept;

struct McapWriterOptions {
  McapCompression compression = McapCompression::kZstd;
  // A chunk is closed once its uncompressed records reach this many bytes (so it holds at least
  // one message; a message larger than this makes a chunk of one message).
  std::size_t chunk_bytes = std::size_t{4} << 20;
  int zstd_level = 3;               // 1 (fast) .. 19
  bool summary = true;              // false: no summary section (Footer right after Data End)
  std::string library = "voxtrav";  // the Header's library field
};

class McapWriter {
 public:
  // Creates (truncates) `path` and writes the magic and the Header.
  static Status Create(const std::string& path, const McapWriterOptions& options,
                       std::unique_ptr<McapWriter>* out);
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  // A schema (ids count from 1). `encoding` e.g. "ros2msg"; `data` the definition text.
  Status AddSchema(std::string_view name, std::string_view encoding, std::string_view data,
                   std::uint16_t* id);
  // A channel (ids count from 0) on `schema_id` (0: no schema, or an id from AddSchema).
  Status AddChannel(std::string_view topic, std::string_view message_encoding,
                    std::uint16_t schema_id,
                    const std::vector<std::pair<std::string, std::string>>& metadata,
                    std::uint16_t* id);
  // The rosbag2 way: a channel on `topic` with message encoding "cdr", metadata
  // offered_qos_profiles, and the ros2msg schema of `ros2_type` (e.g. "nav_msgs/msg/Odometry")
  // from the built-in definitions (ros2_definitions.hpp; kNotFound for another type), added once
  // per type.
  Status AddRos2Channel(std::string_view topic, std::string_view ros2_type,
                        std::string_view offered_qos_profiles, std::uint16_t* id);

  // One message on `channel`: `data` (the serialized bytes, copied), log and publish time in ns
  // (>= 0). Its sequence number is the count of messages written on the channel before it. Writes
  // the chunk when it reaches options.chunk_bytes.
  Status Write(std::uint16_t channel, std::int64_t log_time_ns, std::int64_t publish_time_ns,
               const std::uint8_t* data, std::size_t size);

  // Writes the last chunk, Data End, the summary and the Footer, and closes the file. Idempotent
  // once it succeeded.
  Status Close();

  std::uint64_t message_count() const noexcept;

 private:
  struct Impl;
  explicit McapWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace voxtrav::bag

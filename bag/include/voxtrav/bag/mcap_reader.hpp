// McapReader: the MCAP container format (https://mcap.dev/spec, major version 0), the project's own
// implementation (Debian has no MCAP C++ library).
//
// Theory of operation
//   Open validates the frame of the file and indexes it without decompressing anything, when the
//   file has a summary:
//     1. the leading magic and the Header record; the Footer and trailing magic at the end (a file
//        without them was not closed, e.g. a recording cut short, and is refused);
//     2. one linear pass over the data section, reading only record headers: Schema and Channel
//        records outside chunks are registered, each Chunk's header (time range, sizes,
//        compression) is kept, messages outside chunks are indexed by (log time, offset); Message
//        Index, Attachment and Metadata records are skipped by their length, as are opcodes this
//        version does not know; Data End ends the section (its CRC is checked on request);
//     3. the summary section, if any (its CRC checked): Schemas and Channels (the topics), the
//        Statistics (message counts), Chunk Indexes (each must name a chunk found in step 2).
//     Without a summary, every chunk is decompressed once at open to find the Schema and Channel
//     records inside and count the messages, so topics() is complete before the first message.
//   Next() merges in log-time order across chunks whose time ranges overlap: chunks are taken in
//   order of their message_start_time; one is decompressed (zstd, lz4 frame, or none), CRC-checked
//   and its message records sorted by log time when its start time is not later than the
//   earliest pending message. So only overlapping chunks are held at once (bounded by
//   ReaderOptions::max_loaded_bytes). Ties in log time keep file order. Message Index records are
//   not needed for this and not read.
//
// Refusals: every Status names the file offset of the record at fault and the record, e.g.
// "chunk at offset 1234: compressed size 99999 exceeds the file (500 bytes left)" or "chunk at
// offset 1234, record at offset 56 of its records: message on unknown channel 7". Codes:
// kCorrupt (structure, CRC, a length running past its record or the file, a message outside its
// chunk's time range, a channel on an unknown schema), kUnsupported (another major version, a
// compression other than zstd / lz4 / none, a time beyond int64 ns), kBudgetExceeded (the
// ReaderOptions limits), kIoError. Nothing is allocated from a length field before it has been
// checked against the bytes the file holds (and, for decompressed sizes, against the options).
//
// Allocation: Open allocates the index (proportional to the number of chunks and of messages
// outside chunks); Next() allocates when it decompresses a chunk larger than any so far.
// Thread-safety: one thread at a time.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "voxtrav/bag/message.hpp"
#include "voxtrav/common/status.hpp"

namespace voxtrav::bag {

class McapReader final : public MessageSource {
 public:
  // Opens the file at `path` (read with pread; nothing is mapped, so a file shrinking under the
  // reader is an I/O error, not a crash).
  static Status Open(const std::string& path, const ReaderOptions& options,
                     std::unique_ptr<McapReader>* out);
  // Reads the MCAP file held in `bytes` (not copied: it must outlive the reader).
  static Status OpenMemory(const std::uint8_t* bytes, std::size_t size,
                           const ReaderOptions& options, std::unique_ptr<McapReader>* out);
  ~McapReader() override;
  McapReader(const McapReader&) = delete;
  McapReader& operator=(const McapReader&) = delete;

  const std::vector<TopicInfo>& topics() const override;
  Status Next(MessageView* msg, bool* more) override;

  // From the Header record.
  const std::string& profile() const;  // "ros2" for rosbag2 and voxtrav files
  const std::string& library() const;
  bool has_summary() const;         // the file has a summary section
  std::size_t chunk_count() const;  // Chunk records in the data section

 private:
  struct Impl;
  explicit McapReader(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace voxtrav::bag

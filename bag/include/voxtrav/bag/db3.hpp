// rosbag2's SQLite storage (".db3", storage id "sqlite3"), through libsqlite3.
//
// Schema read (rosbag2 Foxy .. Jazzy; columns are found by name, so the older and newer layouts
// both read):
//   topics(id INTEGER PRIMARY KEY, name TEXT, type TEXT, serialization_format TEXT
//          [, offered_qos_profiles TEXT] [, type_description_hash TEXT])
//   messages(id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp INTEGER, data BLOB)
//   [message_definitions(id, topic_type TEXT, encoding TEXT, encoded_message_definition TEXT,
//                        type_description_hash TEXT)]   (Iron and later; optional)
//   [schema(schema_version, ros_distro)], [metadata(...)]   (not needed to read)
// Messages come in `timestamp` order (rosbag2's timestamp_idx serves it; a row out of that order,
// which only a corrupt index can produce, is refused), ties by row id. The
// database is opened read-only, with SQLite's defensive mode on and untrusted schema (no views,
// triggers or functions from the file run), so a crafted file can do no more than fail.
//
// Refusals name the table, the row id and the column: "messages row 17: topic_id 9 is not in the
// topics table", "topics row 2: column 'type' is NULL, not text"; kCorrupt for what SQLite reports
// as malformed, "not a database" and missing tables or columns; kIoError when it cannot be read.
// Per-message files of a compressed bag (compression_mode MESSAGE) are not decompressed here:
// BagReader refuses compressed bags from their metadata.yaml.
//
// Allocation: Open reads the topic table and counts messages per topic (one pass over the
// messages table's rows, not their data); Next() does not allocate in voxtrav code (SQLite's page
// cache may). Thread-safety: one thread at a time per object.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "voxtrav/bag/message.hpp"
#include "voxtrav/common/status.hpp"

namespace voxtrav::bag {

class Db3Reader final : public MessageSource {
 public:
  static Status Open(const std::string& path, std::unique_ptr<Db3Reader>* out);
  ~Db3Reader() override;
  Db3Reader(const Db3Reader&) = delete;
  Db3Reader& operator=(const Db3Reader&) = delete;

  const std::vector<TopicInfo>& topics() const override;
  Status Next(MessageView* msg, bool* more) override;

 private:
  struct Impl;
  explicit Db3Reader(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Writes a .db3 the way rosbag2 Iron and later do (schema version 4: schema, metadata, topics with
// type_description_hash, message_definitions, messages, timestamp_idx), all in one transaction
// committed by Close(). For tests and small tools; recordings for replay are MCAP. The metadata
// table is created empty (rosbag2 copies metadata.yaml into it; readers do not need it).
// Allocation: every call may allocate. Thread-safety: one thread at a time.
class Db3Writer {
 public:
  // Creates `path` (it must not exist). `page_size` is SQLite's page size (512 .. 65536, a power
  // of two; small pages make small files, e.g. fuzzer seeds).
  static Status Create(const std::string& path, int page_size, std::unique_ptr<Db3Writer>* out);
  ~Db3Writer();
  Db3Writer(const Db3Writer&) = delete;
  Db3Writer& operator=(const Db3Writer&) = delete;

  // A topic (ids count from 1); `definition` is the ros2msg text stored in message_definitions
  // (empty: none stored). Topics of the same type share one definition row.
  Status AddTopic(std::string_view name, std::string_view type, std::string_view qos,
                  std::string_view definition, std::int64_t* id);
  Status Write(std::int64_t topic_id, std::int64_t timestamp_ns, const std::uint8_t* data,
               std::size_t size);
  // Commits and closes. Without it (destruction), nothing is committed.
  Status Close();

 private:
  struct Impl;
  explicit Db3Writer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace voxtrav::bag

// BagReader: a ROS 2 bag as one stream of messages in log-time order, whatever its storage.
//
// `path` may be
//   - one file, recognised by its first bytes (not its name): MCAP (McapReader) or SQLite
//     (Db3Reader);
//   - a rosbag2 bag directory: its metadata.yaml (rosbag2_bagfile_information) names the files
//     (relative_file_paths, read in that order); a directory without metadata.yaml is read as the
//     *.db3 and *.mcap files in it, in name order; a path naming metadata.yaml itself reads its
//     directory.
// The files' messages are merged by log time (ties: the earlier file first), their topics by name
// (a topic of two types in two files is refused).
//
// Refused (the Status names the file, and the record or row inside it):
//   - compressed rosbag2 bags (metadata.yaml compression_format set, FILE or MESSAGE mode):
//     kUnsupported; decompress them first (`ros2 bag convert` with an output without compression);
//   - a metadata.yaml that does not parse or lacks relative_file_paths, a listed file that is
//     missing: kCorrupt / kNotFound;
//   - every refusal of McapReader and Db3Reader (mcap_reader.hpp, db3.hpp).
//
// Allocation: Open allocates (one reader per file); Next() as the readers do.
// Thread-safety: one thread at a time.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "voxtrav/bag/message.hpp"
#include "voxtrav/common/status.hpp"

namespace voxtrav::bag {

enum class StorageFormat : std::uint8_t { kMcap, kDb3 };

struct BagFile {
  std::string path;
  StorageFormat format = StorageFormat::kMcap;
};

class BagReader final : public MessageSource {
 public:
  static Status Open(const std::string& path, const ReaderOptions& options,
                     std::unique_ptr<BagReader>* out);
  ~BagReader() override;
  BagReader(const BagReader&) = delete;
  BagReader& operator=(const BagReader&) = delete;

  // Topics of all files, in order of first appearance (file order, then each file's order).
  const std::vector<TopicInfo>& topics() const override;
  // The next message of the whole bag; errors carry the file's name as context.
  Status Next(MessageView* msg, bool* more) override;
  // The files read, in the order given (metadata.yaml) or by name.
  const std::vector<BagFile>& files() const;

 private:
  struct Impl;
  explicit BagReader(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace voxtrav::bag

// What every bag reader yields: the topics of a bag and its messages as raw serialized bytes, in
// log-time order. Shared by the MCAP and SQLite (.db3) readers and by BagReader, which merges the
// files of a rosbag2 directory.
//
// A replay driver opens a BagReader (bag_reader.hpp), reads topics() once to pick what it needs
// (by name and ROS 2 type; the message definition is there for tools that decode generically) and
// then calls Next() until it reports the end:
//
//   std::unique_ptr<voxtrav::bag::BagReader> bag;
//   VOXTRAV_RETURN_IF_ERROR(voxtrav::bag::BagReader::Open(path, {}, &bag));
//   voxtrav::bag::MessageView m;
//   bool more = false;
//   while (true) {
//     VOXTRAV_RETURN_IF_ERROR(bag->Next(&m, &more));
//     if (!more) break;
//     const voxtrav::bag::TopicInfo& t = bag->topics()[m.topic];
//     ...  // t.name, t.type, m.log_time_ns, the CDR bytes m.data[0, m.size)
//   }
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"

namespace voxtrav::bag {

// One topic of a bag. In MCAP, every channel of the same topic name is merged into one topic (a
// bag whose channels of one name disagree on the type is refused); in a rosbag2 directory, the
// topics of all its files are merged by name the same way.
struct TopicInfo {
  std::string name;                  // ROS topic, e.g. "/lidar/front/points"
  std::string type;                  // ROS 2 type, e.g. "sensor_msgs/msg/PointCloud2"; "" if the
                                     // bag names none (an MCAP channel without schema)
  std::string serialization_format;  // "cdr" for ROS 2 bags (MCAP message_encoding)
  std::string offered_qos_profiles;  // rosbag2's YAML list of the publishers' QoS; may be empty
  std::string definition_encoding;   // "ros2msg", "ros2idl", or "" when the bag has no definition
  std::string definition;            // the message definition as stored (ros2msg: the type's .msg
                                     // text, then each dependency after a line of 80 '=' and a
                                     // line "MSG: pkg/Name")
  // Messages on the topic, when the bag says or the reader counted them at open (db3: counted;
  // MCAP: from the Statistics record, or counted when the file has no summary).
  std::optional<std::uint64_t> message_count;
};

// One message. `data` points into the reader's buffers: valid until the next call to Next() or
// until the reader is destroyed, whichever comes first. Not owned by the caller.
struct MessageView {
  std::size_t topic = 0;               // index into the reader's topics()
  std::int64_t log_time_ns = 0;        // when it was recorded (MCAP log_time, rosbag2 timestamp);
                                       // ns since the epoch for rosbag2 and voxtrav recordings
  std::int64_t publish_time_ns = 0;    // MCAP publish_time; db3: equal to log_time_ns
  std::uint32_t sequence = 0;          // MCAP sequence; db3: 0
  const std::uint8_t* data = nullptr;  // serialized message (ROS 2 CDR: 4-byte encapsulation
  std::size_t size = 0;                // header, then the payload), exactly as recorded
};

// Limits that bound what a malformed or hostile bag can make a reader allocate. Every length field
// is also checked against the bytes the file actually holds before anything is allocated for it.
struct ReaderOptions {
  // Largest uncompressed MCAP chunk (and largest single record outside chunks) accepted; larger
  // ones are refused with kBudgetExceeded. rosbag2 and voxtrav write chunks of a few MiB (a chunk
  // grows past its target only by one message).
  std::uint64_t max_chunk_bytes = std::uint64_t{256} << 20;
  // Decompressed MCAP chunk bytes held at once (chunks whose time ranges overlap must be held
  // together to yield messages in log-time order); kBudgetExceeded beyond it.
  std::uint64_t max_loaded_bytes = std::uint64_t{1} << 30;
  // Check MCAP chunk CRCs (as each chunk is decompressed) and the summary CRC (at open).
  bool verify_crcs = true;
  // Also check the MCAP data section CRC: reads the whole data section once at open.
  bool verify_data_crc = false;
};

// One file's messages in log-time order (ties: file order). Implemented by McapReader and
// Db3Reader. Thread-safety: one thread at a time per object.
class MessageSource {
 public:
  virtual ~MessageSource() = default;
  // The topics, fixed at open. MessageView::topic indexes this vector.
  virtual const std::vector<TopicInfo>& topics() const = 0;
  // The next message into *msg and *more = true, or *more = false at the end (then *msg is left
  // unchanged, and later calls report the end again). On an error (a corrupt record, an I/O
  // error) the Status names it and the source must not be used further. Allocates only when a
  // buffer must grow (a chunk larger than any before).
  virtual Status Next(MessageView* msg, bool* more) = 0;
};

}  // namespace voxtrav::bag

// Recording Fast DDS generated messages (ddsidl) into an MCAP file the way rosbag2 records ROS 2
// topics: the CDR bytes a DataWriter sends (4-byte encapsulation header, then the payload), on a
// channel with the type's ros2msg schema. Target voxtrav::bag_dds (header-only; it needs Fast DDS,
// which voxtrav::bag itself does not).
//
//   voxtrav::bag::Ros2Channel<nav_msgs::msg::OdometryPubSubType> odom;
//   VOXTRAV_RETURN_IF_ERROR(odom.Create(*writer, "/odom", qos_yaml));
//   VOXTRAV_RETURN_IF_ERROR(odom.Write(*writer, msg, stamp_ns));
//
// Ownership: a Ros2Channel belongs to the one McapWriter it was created on (pass the same writer
// to Write). Allocation: Write grows the serialization buffer when a message is larger than any
// before; otherwise it allocates only inside McapWriter (chunk buffers). Thread-safety: one thread
// at a time per object (and per writer).
#pragma once

#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstdint>
#include <string>
#include <string_view>

#include "voxtrav/bag/mcap_writer.hpp"
#include "voxtrav/bag/ros2_definitions.hpp"
#include "voxtrav/common/status.hpp"

namespace voxtrav::bag {

// The CDR bytes of `msg` as a Fast DDS DataWriter produces them, into *payload (grown to the
// type's serialized size bound). kInternal if Fast DDS refuses the message.
template <typename PubSubType>
Status SerializeCdr(PubSubType& type, const typename PubSubType::type& msg,
                    eprosima::fastrtps::rtps::SerializedPayload_t* payload) {
  auto* data = const_cast<typename PubSubType::type*>(&msg);  // serialize does not modify it
  payload->reserve(type.getSerializedSizeProvider(data)());
  payload->length = 0;
  if (!type.serialize(data, payload)) {
    return Status::Error(StatusCode::kInternal, "Fast DDS could not serialize a {}",
                         type.getName());
  }
  return Status::Ok();
}

template <typename PubSubType>
class Ros2Channel {
 public:
  Ros2Channel() = default;
  Ros2Channel(const Ros2Channel&) = delete;  // the payload owns its buffer
  Ros2Channel& operator=(const Ros2Channel&) = delete;

  // Adds the channel on `topic` (ROS name, e.g. "/odom") with the type's ROS 2 name and built-in
  // definition (kNotFound for a type without one).
  Status Create(McapWriter& writer, std::string_view topic, std::string_view offered_qos_profiles) {
    std::string ros2_type;
    VOXTRAV_RETURN_IF_ERROR(DdsTypeToRos2(type_.getName(), &ros2_type));
    return writer.AddRos2Channel(topic, ros2_type, offered_qos_profiles, &channel_);
  }

  // Serializes `msg` and writes it with log and publish time `time_ns`.
  Status Write(McapWriter& writer, const typename PubSubType::type& msg, std::int64_t time_ns) {
    VOXTRAV_RETURN_IF_ERROR(SerializeCdr(type_, msg, &payload_));
    return writer.Write(channel_, time_ns, time_ns, payload_.data, payload_.length);
  }

  std::uint16_t channel() const noexcept { return channel_; }

 private:
  PubSubType type_;
  eprosima::fastrtps::rtps::SerializedPayload_t payload_;
  std::uint16_t channel_ = 0;
};

}  // namespace voxtrav::bag

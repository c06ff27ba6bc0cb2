// RawBytesType: a TopicDataType that puts arbitrary bytes on the wire, verbatim (encapsulation
// header included), under any type name: a hostile or broken participant publishing under
// sensor_msgs::msg::dds_::PointCloud2_ & co. Test-only.
//
// Register it on its own Participant (a participant holds one type per name, and the voxtrav
// Publisher/Subscriber register the real type under the same name): RawWriter does.
#pragma once

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "voxtrav/runtime/dds/participant.hpp"

namespace voxtrav::test {

struct RawBytes {
  std::vector<std::uint8_t> bytes;
};

class RawBytesType : public eprosima::fastdds::dds::TopicDataType {
 public:
  // `max_bytes`: the largest sample this writer will send.
  RawBytesType(const std::string& type_name, std::uint32_t max_bytes) {
    setName(type_name.c_str());
    m_typeSize = max_bytes;
    m_isGetKeyDefined = false;
  }

  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override {
    const auto& b = static_cast<RawBytes*>(data)->bytes;
    if (payload->max_size < b.size()) return false;
    if (!b.empty()) std::memcpy(payload->data, b.data(), b.size());
    payload->length = static_cast<std::uint32_t>(b.size());
    payload->encapsulation = (b.size() > 1 && (b[1] & 1u) != 0) ? CDR_LE : CDR_BE;
    return true;
  }

  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    auto& b = static_cast<RawBytes*>(data)->bytes;
    b.assign(payload->data, payload->data + payload->length);
    return true;
  }

  std::function<std::uint32_t()> getSerializedSizeProvider(void* data) override {
    const auto n = static_cast<std::uint32_t>(static_cast<RawBytes*>(data)->bytes.size());
    return [n] { return n; };
  }

  void* createData() override { return new RawBytes(); }
  void deleteData(void* data) override { delete static_cast<RawBytes*>(data); }

  bool getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t*, bool) override { return false; }
};

// A reliable writer of raw bytes under `type_name` on `ros_topic`, owning its own participant
// (which must not be used for anything else): any participant in the domain.
class RawWriter {
 public:
  RawWriter(std::unique_ptr<dds::Participant> participant, const std::string& ros_topic,
            const char* type_name, int depth)
      : participant_(std::move(participant)) {
    eprosima::fastdds::dds::Topic* t = nullptr;
    const Status s = participant_->GetTopic(
        ros_topic, eprosima::fastdds::dds::TypeSupport(new RawBytesType(type_name, 1u << 16)), &t);
    EXPECT_TRUE(s.ok()) << s.message();
    if (t == nullptr) return;
    eprosima::fastdds::dds::DataWriterQos qos = participant_->WriterQos(dds::QosKind::kReliable);
    qos.history().depth = depth;
    writer_ = participant_->publisher()->create_datawriter(t, qos);
    EXPECT_NE(writer_, nullptr);
  }
  ~RawWriter() {
    if (writer_ != nullptr) participant_->publisher()->delete_datawriter(writer_);
  }
  RawWriter(const RawWriter&) = delete;
  RawWriter& operator=(const RawWriter&) = delete;

  bool Write(const std::vector<std::uint8_t>& bytes) {
    RawBytes raw{bytes};
    return writer_ != nullptr && writer_->write(&raw);
  }
  bool WaitForMatched(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    eprosima::fastdds::dds::PublicationMatchedStatus st;
    while (writer_ != nullptr && std::chrono::steady_clock::now() < deadline) {
      writer_->get_publication_matched_status(st);
      if (st.current_count >= 1) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
  }

 private:
  std::unique_ptr<dds::Participant> participant_;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
};

}  // namespace voxtrav::test

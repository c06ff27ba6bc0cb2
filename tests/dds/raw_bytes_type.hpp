// RawBytesType: a TopicDataType that puts arbitrary bytes on the wire, verbatim (encapsulation
// header included), under any type name: a hostile or broken participant publishing under
// sensor_msgs::msg::dds_::PointCloud2_ & co. Test-only; used by the in-process tests and by the
// garbage_publisher tool (no GoogleTest dependency).
//
// Register it on its own Participant (a participant holds one type per name, and the voxtrav
// Publisher/Subscriber register the real type under the same name): RawWriter does.
#pragma once

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/rtps/common/SerializedPayload.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/dds/participant.hpp"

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

// A writer of raw bytes under `type_name` on `ros_topic` with the QoS of the project's profile for
// `qos` (reliable by default: it matches reliable and best-effort readers alike), owning its own
// participant (which must not be used for anything else): any participant in the domain.
// A set-up failure is printed to stderr and kept in status(); Write() and WaitForMatched() then
// return false.
class RawWriter {
 public:
  RawWriter(std::unique_ptr<dds::Participant> participant, const std::string& ros_topic,
            const char* type_name, int depth, dds::QosKind qos = dds::QosKind::kReliable,
            std::uint32_t max_bytes = 1u << 16)
      : participant_(std::move(participant)) {
    if (participant_ == nullptr) {
      status_ = Status::Error(StatusCode::kInvalidArgument, "raw writer on {}: no participant", ros_topic);
    } else {
      eprosima::fastdds::dds::Topic* t = nullptr;
      status_ = participant_->GetTopic(
          ros_topic, eprosima::fastdds::dds::TypeSupport(new RawBytesType(type_name, max_bytes)), &t);
      if (status_.ok()) {
        eprosima::fastdds::dds::DataWriterQos wq = participant_->WriterQos(qos);
        wq.history().depth = depth;
        writer_ = participant_->publisher()->create_datawriter(t, wq);
        if (writer_ == nullptr) {
          status_ = Status::Error(StatusCode::kUnavailable, "raw writer on {}: no DataWriter", ros_topic);
        }
      }
    }
    if (!status_.ok()) std::fprintf(stderr, "RawWriter: %s\n", status_.message());
  }
  ~RawWriter() {
    if (writer_ != nullptr) participant_->publisher()->delete_datawriter(writer_);
  }
  RawWriter(const RawWriter&) = delete;
  RawWriter& operator=(const RawWriter&) = delete;

  const Status& status() const noexcept { return status_; }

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
  Status status_;
};

}  // namespace voxtrav::test

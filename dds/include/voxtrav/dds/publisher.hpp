// Publisher<PubSubType>: a typed DataWriter on a ROS 2 topic.
//
// Thread-safety: Create() is set-up (allocates). Write() may be called from one thread at a time;
// it does not allocate in voxtrav code (Fast DDS may, the first time a larger sample is written).
#pragma once

#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>

#include <chrono>
#include <memory>
#include <string>
#include <string_view>
#include <thread>

#include "voxtrav/common/status.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/safe_type.hpp"

namespace voxtrav::dds {

template <typename PubSubType>
class Publisher {
 public:
  using Message = typename PubSubType::type;

  static Status Create(Participant& participant, std::string_view ros_topic, QosKind qos_kind,
                       std::unique_ptr<Publisher>* out) {
    std::unique_ptr<Publisher> p(new Publisher());
    eprosima::fastdds::dds::Topic* topic = nullptr;
    // The same registered type as Subscriber's (SafePubSubType: serialize is the generated one),
    // so a reader created later in this participant on a topic of this type is protected too.
    VOXTRAV_RETURN_IF_ERROR(participant.GetTopic(
        ros_topic, eprosima::fastdds::dds::TypeSupport(new SafePubSubType<PubSubType>()), &topic));
    p->writer_ = participant.publisher()->create_datawriter(topic, participant.WriterQos(qos_kind));
    if (p->writer_ == nullptr) {
      return Status::Error(StatusCode::kUnavailable, "could not create a writer on '{}'",
                           topic->get_name());
    }
    p->participant_ = &participant;
    p->topic_name_ = topic->get_name();
    *out = std::move(p);
    return Status::Ok();
  }

  ~Publisher() {
    if (writer_ != nullptr) participant_->publisher()->delete_datawriter(writer_);
  }
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  // Serializes and sends `msg`. Returns false if Fast DDS refused the sample (counted).
  bool Write(const Message& msg) noexcept {
    // Fast DDS takes a non-const pointer but does not modify the sample.
    const bool ok = writer_->write(const_cast<Message*>(&msg));
    if (!ok) ++write_failures_;
    return ok;
  }

  // Number of matched readers right now.
  int matched() const {
    eprosima::fastdds::dds::PublicationMatchedStatus status;
    writer_->get_publication_matched_status(status);
    return status.current_count;
  }

  // Set-up helper: waits until at least `count` readers matched or the timeout passed.
  bool WaitForMatched(int count, std::chrono::milliseconds timeout) const {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (matched() < count) {
      if (std::chrono::steady_clock::now() >= deadline) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return true;
  }

  std::uint64_t write_failures() const noexcept { return write_failures_; }
  const std::string& topic_name() const noexcept { return topic_name_; }
  eprosima::fastdds::dds::DataWriter* native() const noexcept { return writer_; }

 private:
  Publisher() = default;
  Participant* participant_ = nullptr;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
  std::string topic_name_;
  std::uint64_t write_failures_ = 0;
};

}  // namespace voxtrav::dds

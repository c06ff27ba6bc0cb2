// ROS 2 services on plain Fast DDS, wire-compatible with rmw_fastrtps (Humble and later): a
// ServiceServer answers `ros2 service call` and rclcpp/rclpy clients, a ServiceClient calls a
// ROS 2 service server, with no ROS installation.
//
// Wire convention (rmw_fastrtps_shared_cpp rmw_request.cpp / rmw_response.cpp and the service and
// client listeners, Fast DDS 2.x):
//   - the service "/x/y" is two topics: requests on "rq/x/yRequest" of type
//     <pkg>::srv::dds_::<Srv>_Request_, replies on "rr/x/yReply" of type
//     <pkg>::srv::dds_::<Srv>_Response_ (topic_names.hpp RosServiceToDds); QoS
//     rmw_qos_profile_services_default: reliable, volatile, keep last 10 (QosKind::kService);
//   - the requester writes a request with WriteParams whose related_sample_identity's writer GUID
//     is the GUID of its reply reader (sequence number unknown); Fast DDS assigns the request's
//     own sample identity (request writer GUID + sequence number) and returns it in the params;
//   - the replier takes the request with its SampleInfo; the reply's related_sample_identity is
//     the request's sample identity, with the writer GUID replaced by the requester's reply-reader
//     GUID when the request carried one (ReplyIdentity below);
//   - every requester of a service reads every reply on the shared reply topic and keeps those
//     whose related_sample_identity names it (its reply reader's or its request writer's GUID)
//     and its pending request's sequence number (IsReplyTo below); others are not for it.
//   - the replier waits a moment for the requester's reply reader to match before writing (as
//     rmw_fastrtps does: discovery is not symmetric, and a reliable write before the match is lost
//     for that reader), but only when the request named its reply reader: a reply identity that
//     carries the request writer's GUID (a requester that named none) names no reader to wait for
//     (RTPS entity kind, NamesReplyReader below), so the reply goes out at once.
//
// Malformed requests and replies: both types are registered as SafePubSubType (safe_type.hpp), so
// a sample that does not decode is dropped inside take_next_sample and counted (undecodable()),
// never fatal; it cannot be answered (its identity is not returned).
//
// Threads and allocation: these are for non-real-time threads (the daemon's vt-service thread,
// voxtrav-ctl). Create allocates; Take/Reply/Call may allocate in Fast DDS (and in the message, for
// string members) and Reply/Call block up to their timeouts. A server's matched-reader bookkeeping
// runs in a DataWriterListener on Fast DDS's threads, under a mutex, and only records GUIDs.
// Thread-safety: each object is used by one thread; counters may be read from any thread.
#pragma once

#include <fastdds/dds/core/condition/StatusCondition.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/rtps/common/InstanceHandle.h>
#include <fastdds/rtps/common/SampleIdentity.h>
#include <fastdds/rtps/common/WriteParams.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/safe_type.hpp"
#include "voxtrav/dds/topic_names.hpp"

namespace voxtrav::dds {

using SampleIdentity = eprosima::fastrtps::rtps::SampleIdentity;
using Guid = eprosima::fastrtps::rtps::GUID_t;

// Replier side: the related_sample_identity a reply to the request taken with `request_info`
// carries: the request's sample identity, its writer GUID replaced by the requester's reply-reader
// GUID (request_info.related_sample_identity.writer_guid()) when that is known. Pure; no allocation.
SampleIdentity ReplyIdentity(const eprosima::fastdds::dds::SampleInfo& request_info) noexcept;

// Replier side: whether `reply_to` (ReplyIdentity's result) names the requester's reply reader,
// i.e. its GUID's RTPS entity kind is a reader's (RTPS 9.3.1.2: kind bit 0x04), rather than the
// request writer's GUID of a requester that named none. Pure; no allocation.
bool NamesReplyReader(const SampleIdentity& reply_to) noexcept;

// Requester side: whether a reply whose SampleInfo is `reply_info` answers the request this
// requester wrote with identity `request` (as returned in WriteParams::sample_identity()), where
// `reply_reader` is the GUID of this requester's reply reader: the reply's related sequence number
// is the request's and its related writer GUID is either the request writer's or the reply
// reader's. Pure; no allocation.
bool IsReplyTo(const eprosima::fastdds::dds::SampleInfo& reply_info, const SampleIdentity& request,
               const Guid& reply_reader) noexcept;

// The WriteParams a requester writes its request with: related_sample_identity names the reply
// reader (its sequence number stays unknown), as rmw_fastrtps' __rmw_send_request.
eprosima::fastrtps::rtps::WriteParams RequestWriteParams(const Guid& reply_reader) noexcept;

namespace detail {

// Records the GUIDs of the readers a DataWriter is matched with (Fast DDS's listener thread) so a
// replier can wait for one requester's reply reader. Mutex-protected; never used on a Run path.
class MatchedReaders final : public eprosima::fastdds::dds::DataWriterListener {
 public:
  void on_publication_matched(eprosima::fastdds::dds::DataWriter*,
                              const eprosima::fastdds::dds::PublicationMatchedStatus& info) override {
    const Guid guid = eprosima::fastrtps::rtps::iHandle2GUID(info.last_subscription_handle);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (info.current_count_change > 0) {
        if (std::find(readers_.begin(), readers_.end(), guid) == readers_.end()) {
          readers_.push_back(guid);
        }
      } else if (info.current_count_change < 0) {
        readers_.erase(std::remove(readers_.begin(), readers_.end(), guid), readers_.end());
      }
    }
    changed_.notify_all();
  }

  // Waits up to `timeout` until `reader` is matched; true if it is.
  bool WaitFor(const Guid& reader, std::chrono::milliseconds timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    return changed_.wait_for(lock, timeout, [&] {
      return std::find(readers_.begin(), readers_.end(), reader) != readers_.end();
    });
  }

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<Guid> readers_;
};

// The request and reply topics of `ros_service` (rq/<name>Request, rr/<name>Reply) with their
// bounds-checked type supports. Allocates.
template <typename RequestPubSubType, typename ResponsePubSubType>
Status ServiceTopics(Participant& participant, std::string_view ros_service,
                     eprosima::fastdds::dds::Topic** request_topic,
                     eprosima::fastdds::dds::Topic** reply_topic) {
  std::string rq, rr;
  VOXTRAV_RETURN_IF_ERROR(RosServiceToDds(ros_service, &rq, &rr));
  VOXTRAV_RETURN_IF_ERROR(participant.GetDdsTopic(
      rq, eprosima::fastdds::dds::TypeSupport(new SafePubSubType<RequestPubSubType>()), request_topic));
  return participant.GetDdsTopic(
      rr, eprosima::fastdds::dds::TypeSupport(new SafePubSubType<ResponsePubSubType>()), reply_topic);
}

}  // namespace detail

// The replier of one service. Requests are taken on the caller's thread (Take); the caller waits
// for them on request_condition() (e.g. in a WaitSet with other servers' conditions).
template <typename RequestPubSubType, typename ResponsePubSubType>
class ServiceServer {
 public:
  using Request = typename RequestPubSubType::type;
  using Response = typename ResponsePubSubType::type;

  // Creates the request reader and the reply writer of `ros_service` (e.g. "/voxtrav/reset").
  // kInvalidArgument for a bad name, kUnavailable if Fast DDS refuses an entity. Allocates.
  static Status Create(Participant& participant, std::string_view ros_service,
                       std::unique_ptr<ServiceServer>* out) {
    std::unique_ptr<ServiceServer> s(new ServiceServer());
    eprosima::fastdds::dds::Topic* request_topic = nullptr;
    eprosima::fastdds::dds::Topic* reply_topic = nullptr;
    VOXTRAV_RETURN_IF_ERROR((detail::ServiceTopics<RequestPubSubType, ResponsePubSubType>(
        participant, ros_service, &request_topic, &reply_topic)));
    s->participant_ = &participant;
    s->writer_ = participant.publisher()->create_datawriter(
        reply_topic, participant.WriterQos(QosKind::kService), &s->matched_,
        eprosima::fastdds::dds::StatusMask::publication_matched());
    s->reader_ = participant.subscriber()->create_datareader(
        request_topic, participant.ReaderQos(QosKind::kService));
    if (s->writer_ == nullptr || s->reader_ == nullptr) {
      return Status::Error(StatusCode::kUnavailable, "could not create the endpoints of service '{}'",
                           ros_service);
    }
    s->reader_->get_statuscondition().set_enabled_statuses(
        eprosima::fastdds::dds::StatusMask::data_available());
    s->name_ = std::string(ros_service);
    *out = std::move(s);
    return Status::Ok();
  }

  ~ServiceServer() {
    if (reader_ != nullptr) participant_->subscriber()->delete_datareader(reader_);
    if (writer_ != nullptr) participant_->publisher()->delete_datawriter(writer_);
  }
  ServiceServer(const ServiceServer&) = delete;
  ServiceServer& operator=(const ServiceServer&) = delete;

  // Takes the next request that decodes into *request; *reply_to receives the identity to answer
  // with (ReplyIdentity). false when none is pending. Undecodable requests met on the way are
  // dropped by Fast DDS and counted in undecodable().
  bool Take(Request* request, SampleIdentity* reply_to) {
    const ScopedUndecodableSink sink(&undecodable_);
    eprosima::fastdds::dds::SampleInfo info;
    while (reader_->take_next_sample(request, &info) == ReturnCodeOk()) {
      if (!info.valid_data) continue;
      *reply_to = ReplyIdentity(info);
      requests_.fetch_add(1, std::memory_order_relaxed);
      return true;
    }
    return false;
  }

  // Writes `response` as the reply to the request identified by `reply_to`, after waiting up to
  // `match_timeout` for the requester's reply reader to be matched when the request named one
  // (NamesReplyReader; the write goes ahead either way). false if Fast DDS refused the write
  // (counted in reply_failures()).
  bool Reply(const SampleIdentity& reply_to, const Response& response,
             std::chrono::milliseconds match_timeout) {
    if (NamesReplyReader(reply_to)) (void)matched_.WaitFor(reply_to.writer_guid(), match_timeout);
    eprosima::fastrtps::rtps::WriteParams params;
    params.related_sample_identity(reply_to);
    const bool ok = writer_->write(const_cast<Response*>(&response), params);
    if (!ok) reply_failures_.fetch_add(1, std::memory_order_relaxed);
    return ok;
  }

  // Triggered while requests are pending (data available on the request reader).
  eprosima::fastdds::dds::StatusCondition& request_condition() { return reader_->get_statuscondition(); }

  const std::string& name() const noexcept { return name_; }
  std::uint64_t requests() const noexcept { return requests_.load(std::memory_order_relaxed); }
  std::uint64_t undecodable() const noexcept { return undecodable_.load(std::memory_order_relaxed); }
  std::uint64_t reply_failures() const noexcept {
    return reply_failures_.load(std::memory_order_relaxed);
  }

 private:
  ServiceServer() = default;
  static eprosima::fastrtps::types::ReturnCode_t ReturnCodeOk() {
    return eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  }

  Participant* participant_ = nullptr;
  detail::MatchedReaders matched_;  // before writer_: outlives it
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  std::string name_;
  std::atomic<std::uint64_t> requests_{0};
  std::atomic<std::uint64_t> undecodable_{0};
  std::atomic<std::uint64_t> reply_failures_{0};
};

// Why a call failed (Status carries the reason text; this the category, e.g. for exit codes).
enum class CallError : std::uint8_t {
  kNone = 0,
  kNoService,   // no replier matched within the discovery timeout
  kWriteFailed, // Fast DDS refused the request
  kNoReply,     // no reply for this request within the reply timeout
};

// The requester of one service.
template <typename RequestPubSubType, typename ResponsePubSubType>
class ServiceClient {
 public:
  using Request = typename RequestPubSubType::type;
  using Response = typename ResponsePubSubType::type;

  // Creates the request writer and the reply reader of `ros_service`. Allocates.
  static Status Create(Participant& participant, std::string_view ros_service,
                       std::unique_ptr<ServiceClient>* out) {
    std::unique_ptr<ServiceClient> c(new ServiceClient());
    eprosima::fastdds::dds::Topic* request_topic = nullptr;
    eprosima::fastdds::dds::Topic* reply_topic = nullptr;
    VOXTRAV_RETURN_IF_ERROR((detail::ServiceTopics<RequestPubSubType, ResponsePubSubType>(
        participant, ros_service, &request_topic, &reply_topic)));
    c->participant_ = &participant;
    c->reader_ = participant.subscriber()->create_datareader(
        reply_topic, participant.ReaderQos(QosKind::kService));
    c->writer_ = participant.publisher()->create_datawriter(
        request_topic, participant.WriterQos(QosKind::kService));
    if (c->writer_ == nullptr || c->reader_ == nullptr) {
      return Status::Error(StatusCode::kUnavailable, "could not create the endpoints of service '{}'",
                           ros_service);
    }
    c->reader_->get_statuscondition().set_enabled_statuses(
        eprosima::fastdds::dds::StatusMask::data_available());
    c->waitset_.attach_condition(c->reader_->get_statuscondition());
    c->name_ = std::string(ros_service);
    *out = std::move(c);
    return Status::Ok();
  }

  ~ServiceClient() {
    if (reader_ != nullptr) {
      (void)waitset_.detach_condition(reader_->get_statuscondition());
      participant_->subscriber()->delete_datareader(reader_);
    }
    if (writer_ != nullptr) participant_->publisher()->delete_datawriter(writer_);
  }
  ServiceClient(const ServiceClient&) = delete;
  ServiceClient& operator=(const ServiceClient&) = delete;

  // Whether a replier is there: the request writer matched a reader and the reply reader a writer
  // (what rmw_fastrtps' service_server_is_available checks).
  bool ServiceAvailable() const {
    eprosima::fastdds::dds::PublicationMatchedStatus pub;
    eprosima::fastdds::dds::SubscriptionMatchedStatus sub;
    writer_->get_publication_matched_status(pub);
    reader_->get_subscription_matched_status(sub);
    return pub.current_count > 0 && sub.current_count > 0;
  }

  // Polls ServiceAvailable() every 10 ms for up to `timeout`.
  bool WaitForService(std::chrono::milliseconds timeout) const {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (!ServiceAvailable()) {
      if (std::chrono::steady_clock::now() >= deadline) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return true;
  }

  // Sends `request` and waits up to `reply_timeout` for its reply into *response. Replies to other
  // requests (other requesters', or earlier calls' late replies) are skipped and counted in
  // foreign_replies(); undecodable ones in undecodable(). *error (may be null) gets the category.
  // Does not wait for discovery: call WaitForService first.
  Status Call(const Request& request, Response* response, std::chrono::milliseconds reply_timeout,
              CallError* error = nullptr) {
    CallError local = CallError::kNone;
    CallError* err = error != nullptr ? error : &local;
    *err = CallError::kNone;
    eprosima::fastrtps::rtps::WriteParams params = RequestWriteParams(reader_->guid());
    if (!writer_->write(const_cast<Request*>(&request), params)) {
      *err = CallError::kWriteFailed;
      return Status::Error(StatusCode::kUnavailable, "service '{}': the request could not be written",
                           name_);
    }
    last_request_ = params.sample_identity();
    const ScopedUndecodableSink sink(&undecodable_);
    const auto deadline = std::chrono::steady_clock::now() + reply_timeout;
    eprosima::fastdds::dds::SampleInfo info;
    eprosima::fastdds::dds::ConditionSeq triggered;
    for (;;) {
      while (reader_->take_next_sample(response, &info) ==
             eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        if (IsReplyTo(info, last_request_, reader_->guid())) return Status::Ok();
        foreign_replies_.fetch_add(1, std::memory_order_relaxed);
      }
      const auto now = std::chrono::steady_clock::now();
      if (now >= deadline) break;
      const auto left = std::chrono::duration_cast<std::chrono::nanoseconds>(deadline - now);
      (void)waitset_.wait(triggered, eprosima::fastrtps::Duration_t(
                                         static_cast<std::int32_t>(left.count() / 1000000000),
                                         static_cast<std::uint32_t>(left.count() % 1000000000)));
    }
    *err = CallError::kNoReply;
    return Status::Error(StatusCode::kUnavailable, "service '{}': no reply within {} ms", name_,
                         reply_timeout.count());
  }

  // The identity of the last request written (Fast DDS's sequence number for this writer).
  const SampleIdentity& last_request() const noexcept { return last_request_; }
  const Guid& reply_reader_guid() const { return reader_->guid(); }
  const std::string& name() const noexcept { return name_; }
  std::uint64_t foreign_replies() const noexcept {
    return foreign_replies_.load(std::memory_order_relaxed);
  }
  std::uint64_t undecodable() const noexcept { return undecodable_.load(std::memory_order_relaxed); }

 private:
  ServiceClient() = default;

  Participant* participant_ = nullptr;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  eprosima::fastdds::dds::WaitSet waitset_;
  std::string name_;
  SampleIdentity last_request_;
  std::atomic<std::uint64_t> foreign_replies_{0};
  std::atomic<std::uint64_t> undecodable_{0};
};

}  // namespace voxtrav::dds

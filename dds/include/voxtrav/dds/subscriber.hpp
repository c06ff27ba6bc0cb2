// Subscriber<PubSubType>: a typed DataReader whose samples are taken on the subscriber's own
// WaitSet thread, straight into preallocated slots of a SlotRing, and handed to one consumer.
//
// Theory of operation
//   No listener callbacks are used: Fast DDS's receive threads only mark the reader's status
//   condition. The subscriber's thread waits on a WaitSet (data-available condition + a stop guard
//   condition), then takes every available sample with take_next_sample() directly into the ring's
//   write slot, stamps it, and publishes the slot. When the consumer falls behind, the ring drops
//   the OLDEST pending sample and counts it. Slots are initialised once by the caller's reserve
//   function (e.g. reserving a cloud's data vector for the point budget), so deserialising into a
//   reused slot does not allocate once the slot is large enough. A message's byte payload
//   (`std::vector<uint8_t>& data()`, as in PointCloud2) is then faulted in, its whole reserved
//   capacity touched once at set-up: otherwise the first sample into each slot pays the page
//   faults of its 1.8 MB (measured, bench dds_latency: the first ring-size clouds of a run took
//   4.6-7.5 ms on a quiet 2-vCPU guest, 6-20 ms loaded, instead of ~1 ms). Memory cost: the
//   reservation becomes resident, (ring_capacity + 3) x the reserved bytes per subscriber.
//
//   Copies: Fast DDS deserializes the sample from its reader history straight into the write slot
//   (take_next_sample); PointCloud2's data arrives by a single vector::assign, without the
//   generated code's zero-fill (DirectDecoder, safe_type.hpp). Nothing is copied after that: the
//   consumer reads the slot in place.
//
//   Undecodable samples: the topic's type is registered as SafePubSubType<PubSubType>
//   (safe_type.hpp), whose deserialize() never throws and returns false for any byte sequence the
//   generated code cannot decode (bad encapsulation, truncated, oversize sequence length, another
//   type's bytes). Fast DDS then drops that change from the reader's history and take_next_sample()
//   goes on to the next change (RETCODE_OK) or returns RETCODE_NO_DATA: the bad sample is
//   consumed once, never retried, and the write slot is not published. The take thread installs
//   its own counter as the thread's undecodable sink, so undecodable() counts this subscriber's
//   failures only, although every topic of one type in a participant shares one registered type.
//
// Contract
//   - One consumer thread calls Acquire()/AcquireNewest()/Release()/WaitForData().
//   - Counters may be read from any thread.
//   - The take path (TakeAvailable) does not allocate (beyond a slot outgrowing its reservation),
//     lock in voxtrav code, or throw; an undecodable sample costs two relaxed atomic increments.
//   - Consumer calls never allocate and never block, except WaitForData(), which blocks up to its
//     timeout (CLOCK_MONOTONIC) on a POSIX semaphore (no lock is shared with the taking thread).
#pragma once

#include <semaphore.h>

#include <fastdds/dds/core/condition/GuardCondition.hpp>
#include <fastdds/dds/core/condition/StatusCondition.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include "voxtrav/common/clock.hpp"
#include "voxtrav/common/status.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/safe_type.hpp"
#include "voxtrav/dds/slot_ring.hpp"

namespace voxtrav::dds {

namespace detail {

// Whether Message has a byte payload `std::vector<uint8_t>& data()` (PointCloud2, Image, ...).
template <typename M, typename = void>
struct HasBytePayload : std::false_type {};
template <typename M>
struct HasBytePayload<M, std::void_t<decltype(std::declval<M&>().data())>>
    : std::is_same<decltype(std::declval<M&>().data()), std::vector<std::uint8_t>&> {};

// Set-up only: writes every byte of `v`'s reserved capacity once (so its pages are resident and
// the first decode into it takes no page faults), then restores its size. Does not reallocate.
inline void FaultInCapacity(std::vector<std::uint8_t>& v) {
  const std::size_t size = v.size();
  v.resize(v.capacity());
  v.resize(size);
}

}  // namespace detail

template <typename Message>
struct Sample {
  Message msg;
  std::int64_t source_time_ns = 0;   // writer's source timestamp (wall clock, ns)
  std::int64_t receive_time_ns = 0;  // when the WaitSet thread took it (WallClockNs, for stamps)
  std::int64_t receive_mono_ns = 0;  // the same moment on MonotonicNs (timeouts, rates, silence)
  std::uint64_t sequence = 0;        // per-subscriber count of samples taken, from 1
};

struct SubscriberOptions {
  std::size_t ring_capacity = 4;  // pending samples before the oldest is dropped
  std::string thread_name;        // at most 15 characters; defaults to "dds-take"
};

template <typename PubSubType>
class Subscriber {
 public:
  using Message = typename PubSubType::type;
  using Slot = Sample<Message>;
  // What is registered with Fast DDS for the topic: the generated type, made exception-safe.
  using WireType = SafePubSubType<PubSubType>;

  // `reserve` is called once per slot at set-up to size its buffers for the worst case.
  static Status Create(Participant& participant, std::string_view ros_topic, QosKind qos_kind,
                       const SubscriberOptions& options, const std::function<void(Message&)>& reserve,
                       std::unique_ptr<Subscriber>* out) {
    std::unique_ptr<Subscriber> s(new Subscriber(options.ring_capacity, reserve));
    eprosima::fastdds::dds::Topic* topic = nullptr;
    VOXTRAV_RETURN_IF_ERROR(participant.GetTopic(
        ros_topic, eprosima::fastdds::dds::TypeSupport(new WireType()), &topic));
    s->reader_ = participant.subscriber()->create_datareader(topic, participant.ReaderQos(qos_kind));
    if (s->reader_ == nullptr) {
      return Status::Error(StatusCode::kUnavailable, "could not create a reader on '{}'",
                           topic->get_name());
    }
    s->participant_ = &participant;
    s->topic_name_ = topic->get_name();
    s->reader_->get_statuscondition().set_enabled_statuses(
        eprosima::fastdds::dds::StatusMask::data_available());
    s->waitset_.attach_condition(s->reader_->get_statuscondition());
    s->waitset_.attach_condition(s->stop_);
    const std::string thread_name = options.thread_name.empty() ? "dds-take" : options.thread_name;
    s->thread_ = std::thread([raw = s.get(), thread_name] {
      pthread_setname_np(pthread_self(), thread_name.substr(0, 15).c_str());
      raw->TakeLoop();
    });
    *out = std::move(s);
    return Status::Ok();
  }

  ~Subscriber() {
    Stop();
    if (reader_ != nullptr) participant_->subscriber()->delete_datareader(reader_);
    sem_destroy(&available_);
  }
  Subscriber(const Subscriber&) = delete;
  Subscriber& operator=(const Subscriber&) = delete;

  // Stops the taking thread. Idempotent.
  void Stop() {
    if (thread_.joinable()) {
      running_.store(false, std::memory_order_release);
      stop_.set_trigger_value(true);
      thread_.join();
    }
  }

  // Pending samples the ring holds at most (SubscriberOptions::ring_capacity).
  std::size_t capacity() const noexcept { return ring_.capacity(); }

  // Consumer: the oldest pending sample (or nullptr), valid until the next consumer call.
  Slot* Acquire() noexcept { return ring_.Acquire(); }
  // Consumer: the newest pending sample; older pending ones are skipped (counted).
  Slot* AcquireNewest() noexcept { return ring_.AcquireNewest(); }
  void Release() noexcept { ring_.Release(); }

  // Consumer: blocks until a sample may be pending or the timeout passes. Returns false on
  // timeout. A true return is a hint: Acquire() can still return nullptr after a drop.
  bool WaitForData(std::chrono::nanoseconds timeout) noexcept {
    return WaitNs(&available_, timeout.count());
  }

  int matched() const {
    eprosima::fastdds::dds::SubscriptionMatchedStatus status;
    reader_->get_subscription_matched_status(status);
    return status.current_count;
  }

  // Counters (any thread).
  std::uint64_t received() const noexcept { return ring_.published(); }
  std::uint64_t dropped() const noexcept { return ring_.dropped(); }
  std::uint64_t skipped() const noexcept { return ring_.skipped(); }
  std::uint64_t take_errors() const noexcept { return take_errors_.load(std::memory_order_relaxed); }
  // Samples of this topic that could not be deserialized and were dropped (each counted once).
  std::uint64_t undecodable() const noexcept { return undecodable_.load(std::memory_order_relaxed); }
  const std::string& topic_name() const noexcept { return topic_name_; }

 private:
  Subscriber(std::size_t capacity, const std::function<void(Message&)>& reserve)
      : ring_(capacity, [&reserve](Slot& slot) {
          if (reserve) reserve(slot.msg);
          if constexpr (detail::HasBytePayload<Message>::value) detail::FaultInCapacity(slot.msg.data());
        }) {
    sem_init(&available_, 0, 0);
  }

  void TakeLoop() {
    // Deserialization runs on this thread, inside take_next_sample(): count its failures here.
    const ScopedUndecodableSink sink(&undecodable_);
    eprosima::fastdds::dds::ConditionSeq triggered;
    const eprosima::fastrtps::Duration_t period(0, 200000000);  // re-check `running_` at 5 Hz
    while (running_.load(std::memory_order_acquire)) {
      if (waitset_.wait(triggered, period) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
        continue;
      }
      TakeAvailable();
    }
  }

  // Takes what the reader holds, at most its history depth plus the ring size per wake-up.
  // RETCODE_NO_DATA also ends the loop when the only changes left were undecodable: Fast DDS
  // removed them from the history while looking for a decodable one (counted by the sink).
  void TakeAvailable() {
    eprosima::fastdds::dds::SampleInfo info;
    for (std::size_t n = 0; n < kMaxTakesPerWake; ++n) {
      Slot& slot = ring_.write_slot();
      const auto rc = reader_->take_next_sample(&slot.msg, &info);
      if (rc == eprosima::fastrtps::types::ReturnCode_t::RETCODE_NO_DATA) break;
      if (rc != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
        take_errors_.fetch_add(1, std::memory_order_relaxed);
        break;
      }
      if (!info.valid_data) continue;
      slot.source_time_ns = static_cast<std::int64_t>(info.source_timestamp.seconds()) * 1000000000LL +
                            info.source_timestamp.nanosec();
      slot.receive_time_ns = WallClockNs();
      slot.receive_mono_ns = MonotonicNs();
      slot.sequence = ++taken_;
      ring_.Publish();
      sem_post(&available_);
    }
  }

  static constexpr std::size_t kMaxTakesPerWake = 64;

  dds::SlotRing<Slot> ring_;
  Participant* participant_ = nullptr;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  eprosima::fastdds::dds::WaitSet waitset_;
  eprosima::fastdds::dds::GuardCondition stop_;
  std::thread thread_;
  std::atomic<bool> running_{true};
  std::atomic<std::uint64_t> take_errors_{0};
  std::atomic<std::uint64_t> undecodable_{0};  // the take thread's undecodable sink
  std::uint64_t taken_ = 0;
  std::string topic_name_;
  sem_t available_{};
};

}  // namespace voxtrav::dds

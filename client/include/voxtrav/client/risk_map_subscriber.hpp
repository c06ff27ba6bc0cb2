// RiskMapSubscriber: subscribes to voxtrav's risk map, native (voxtrav_msgs/RiskMap on
// /voxtrav/risk_map, the default) or as the risk PointCloud2 (/voxtrav/risk), and hands the NEWEST
// map, decoded, to the caller's thread.
//
// Theory of operation
//   A dds::Subscriber (dds/include/voxtrav/dds/subscriber.hpp) takes samples on its own
//   WaitSet thread into preallocated slots of a drop-oldest ring; DDS threads never decode and never
//   wait for the caller. TakeNewest(), on the caller's thread, skips to the newest pending sample,
//   decodes it into the caller's planned RiskMap and releases the slot. A malformed sample is
//   counted (decode_errors()) and its Status returned; the caller's map is then empty.
//
// QoS: reliable, volatile, keep last 10 (kReliableReaderDepth, dds/qos.hpp: a fragmented sample
// under reassembly survives other writers' samples; kReliable for the PointCloud2; kSharedLatest,
// the same with preallocated samples, for the native RiskMap: the daemon's writer offers data
// sharing, this reader does not take it, see kSharedLatest in participant.hpp). A reliable reader
// does not match a best-effort writer.
//
// Allocation: Create() allocates (DDS entities, ring slots reserved for max_voxels x max_channels).
// TakeNewest() does not allocate in voxtrav code; Fast DDS may grow a slot's vectors on the take
// thread if a sample exceeds the reserve.
// Thread-safety: one consumer thread calls WaitForData()/TakeNewest(); counters from any thread.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "voxtrav/client/risk_map.hpp"
#include "voxtrav/common/status.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/subscriber.hpp"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"

namespace voxtrav::client {

inline constexpr const char* kRiskMapTopic = "/voxtrav/risk_map";  // voxtrav_msgs/RiskMap
inline constexpr const char* kRiskCloudTopic = "/voxtrav/risk";    // sensor_msgs/PointCloud2

enum class RiskTopicType : std::uint8_t {
  kNative = 0,  // voxtrav_msgs/msg/RiskMap
  kCloud,       // sensor_msgs/msg/PointCloud2 (risk layout)
};

struct RiskMapSubscriberOptions {
  RiskTopicType type = RiskTopicType::kNative;
  std::string topic;                        // ROS 2 topic; empty: kRiskMapTopic / kRiskCloudTopic
  std::size_t max_voxels = kNativeMaxVoxels;  // budget of PlanMap() and of the slot reserves
  std::size_t max_channels = kMaxChannels;
  RiskCloudOptions cloud;                   // PointCloud2 only: resolution, centre tolerance
  std::size_t ring_capacity = 2;            // pending samples before the oldest is dropped
  std::string thread_name = "risk-take";    // the take thread, at most 15 characters
};

// When and how a map arrived (wall clock, ns since the Unix epoch).
struct RiskMapReceipt {
  std::int64_t receive_time_ns = 0;  // taken by the subscriber's thread
  std::int64_t source_time_ns = 0;   // the writer's source timestamp
  std::uint64_t sequence = 0;        // samples taken by this subscriber, from 1
};

class RiskMapSubscriber {
 public:
  // Creates the reader on `participant` (not owned; must outlive the subscriber). Allocates.
  static Status Create(dds::Participant& participant, const RiskMapSubscriberOptions& options,
                       std::unique_ptr<RiskMapSubscriber>* out);
  ~RiskMapSubscriber();
  RiskMapSubscriber(const RiskMapSubscriber&) = delete;
  RiskMapSubscriber& operator=(const RiskMapSubscriber&) = delete;

  // Plans `map` for this subscriber's budget. Allocates.
  Status PlanMap(RiskMap* map) const { return map->Plan(options_.max_voxels, options_.max_channels); }

  // Blocks up to `timeout` for a sample; false on timeout (a true return is a hint).
  bool WaitForData(std::chrono::nanoseconds timeout) noexcept;

  // Decodes the newest pending sample (older pending ones are skipped and counted) into `map`
  // (planned by PlanMap). *received = false and Ok when nothing is pending; *received = true and Ok
  // for a new map; *received = true and the decoder's error for a malformed sample (map emptied).
  // `receipt` may be null. Never allocates.
  Status TakeNewest(RiskMap* map, RiskMapReceipt* receipt, bool* received) noexcept;

  int matched() const;
  std::uint64_t received() const noexcept;  // samples taken from DDS
  std::uint64_t dropped() const noexcept;   // dropped by the ring (consumer too slow)
  std::uint64_t skipped() const noexcept;   // skipped by TakeNewest (an older one was pending)
  // Samples whose CDR bytes could not be decoded (dropped at the DDS boundary, never fatal).
  std::uint64_t undecodable() const noexcept;
  std::uint64_t decoded() const noexcept { return decoded_.load(std::memory_order_relaxed); }
  std::uint64_t decode_errors() const noexcept {
    return decode_errors_.load(std::memory_order_relaxed);
  }
  const std::string& topic_name() const noexcept;  // the DDS topic, e.g. "rt/voxtrav/risk_map"
  const RiskMapSubscriberOptions& options() const noexcept { return options_; }

 private:
  explicit RiskMapSubscriber(const RiskMapSubscriberOptions& options) : options_(options) {}

  using NativeSub = dds::Subscriber<voxtrav_msgs::msg::RiskMapPubSubType>;
  using CloudSub = dds::Subscriber<sensor_msgs::msg::PointCloud2PubSubType>;

  RiskMapSubscriberOptions options_;
  std::unique_ptr<NativeSub> native_;
  std::unique_ptr<CloudSub> cloud_;
  std::atomic<std::uint64_t> decoded_{0};
  std::atomic<std::uint64_t> decode_errors_{0};
};

}  // namespace voxtrav::client

// RiskMapSubscriber: see risk_map_subscriber.hpp.
#include "voxtrav/client/risk_map_subscriber.hpp"

#include "voxtrav/codecs/risk_map.hpp"

namespace voxtrav::client {

Status RiskMapSubscriber::Create(dds::Participant& participant,
                                 const RiskMapSubscriberOptions& options,
                                 std::unique_ptr<RiskMapSubscriber>* out) {
  if (options.max_voxels < 1 || options.max_voxels > kMaxPlanVoxels || options.max_channels < 1 ||
      options.max_channels > kMaxChannels) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "RiskMapSubscriber: budget {} voxels x {} channels out of range",
                         options.max_voxels, options.max_channels);
  }
  std::unique_ptr<RiskMapSubscriber> s(new RiskMapSubscriber(options));
  dds::SubscriberOptions sub_options;
  sub_options.ring_capacity = options.ring_capacity;
  sub_options.thread_name = options.thread_name;
  const std::size_t voxels = options.max_voxels;
  const std::size_t channels = options.max_channels;
  if (options.type == RiskTopicType::kNative) {
    const std::string topic = options.topic.empty() ? kRiskMapTopic : options.topic;
    // kSharedLatest: reliable, preallocated samples, as the daemon's writer.
    VOXTRAV_RETURN_IF_ERROR(NativeSub::Create(
        participant, topic, dds::QosKind::kSharedLatest, sub_options,
        [voxels, channels](voxtrav_msgs::msg::RiskMap& m) {
          codecs::ReserveRiskMap(voxels, channels, &m);
        },
        &s->native_));
  } else {
    const std::string topic = options.topic.empty() ? kRiskCloudTopic : options.topic;
    VOXTRAV_RETURN_IF_ERROR(CloudSub::Create(
        participant, topic, dds::QosKind::kReliable, sub_options,
        [voxels, channels](sensor_msgs::msg::PointCloud2& m) {
          m.data().reserve(voxels * (12 + 4 * channels));
          m.fields().reserve(3 + channels);
        },
        &s->cloud_));
  }
  *out = std::move(s);
  return Status::Ok();
}

RiskMapSubscriber::~RiskMapSubscriber() = default;

bool RiskMapSubscriber::WaitForData(std::chrono::nanoseconds timeout) noexcept {
  return native_ != nullptr ? native_->WaitForData(timeout) : cloud_->WaitForData(timeout);
}

Status RiskMapSubscriber::TakeNewest(RiskMap* map, RiskMapReceipt* receipt, bool* received) noexcept {
  *received = false;
  Status status;
  const auto fill = [&](const auto& sample) {
    *received = true;
    if (receipt != nullptr) {
      receipt->receive_time_ns = sample.receive_time_ns;
      receipt->source_time_ns = sample.source_time_ns;
      receipt->sequence = sample.sequence;
    }
  };
  if (native_ != nullptr) {
    auto* sample = native_->AcquireNewest();
    if (sample == nullptr) return Status::Ok();
    fill(*sample);
    status = DecodeRiskMap(sample->msg, map);
    native_->Release();
  } else {
    auto* sample = cloud_->AcquireNewest();
    if (sample == nullptr) return Status::Ok();
    fill(*sample);
    status = DecodeRiskCloud(sample->msg, options_.cloud, map);
    cloud_->Release();
  }
  if (status.ok()) {
    decoded_.fetch_add(1, std::memory_order_relaxed);
  } else {
    decode_errors_.fetch_add(1, std::memory_order_relaxed);
  }
  return status;
}

int RiskMapSubscriber::matched() const { return native_ ? native_->matched() : cloud_->matched(); }
std::uint64_t RiskMapSubscriber::received() const noexcept {
  return native_ ? native_->received() : cloud_->received();
}
std::uint64_t RiskMapSubscriber::dropped() const noexcept {
  return native_ ? native_->dropped() : cloud_->dropped();
}
std::uint64_t RiskMapSubscriber::undecodable() const noexcept {
  return native_ ? native_->undecodable() : cloud_->undecodable();
}
std::uint64_t RiskMapSubscriber::skipped() const noexcept {
  return native_ ? native_->skipped() : cloud_->skipped();
}
const std::string& RiskMapSubscriber::topic_name() const noexcept {
  return native_ ? native_->topic_name() : cloud_->topic_name();
}

}  // namespace voxtrav::client

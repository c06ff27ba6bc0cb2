#include "voxtrav/runtime/output/risk_encoder.hpp"

#include <cmath>
#include <cstring>
#include <string_view>
#include <type_traits>
#include <utility>

#include "sensor_msgs/msg/PointCloud2.h"
#include "voxtrav/codecs/pointcloud2.hpp"
#include "voxtrav_msgs/msg/RiskMap.h"

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the risk cloud is written in host order and declares is_bigendian = false"
#endif

namespace voxtrav::output {

namespace {

// The bounded strings of voxtrav_msgs/RiskMap, from the generated type (string<31> channel names,
// string<63> frame_id in the IDL).
using FrameId = std::decay_t<decltype(std::declval<const voxtrav_msgs::msg::RiskMap&>().frame_id())>;
using ChannelName = std::decay_t<
    decltype(std::declval<const voxtrav_msgs::msg::RiskMap&>().channel_names())>::value_type;
constexpr std::size_t kMaxChannelName = ChannelName::max_size;
constexpr std::size_t kMaxFrameId = FrameId::max_size;

void SetStamp(std::int64_t t_ns, std::int32_t* sec, std::uint32_t* nanosec) noexcept {
  // Floor division: stamps before 1970 keep nanosec in [0, 1e9).
  std::int64_t s = t_ns / 1000000000, n = t_ns % 1000000000;
  if (n < 0) {
    n += 1000000000;
    --s;
  }
  *sec = static_cast<std::int32_t>(s);
  *nanosec = static_cast<std::uint32_t>(n);
}

}  // namespace

Status RiskEncoder::Plan(const std::vector<std::string>& channel_names,
                         const std::string& odom_frame, std::size_t max_voxels) {
  using voxtrav_msgs::msg::RiskMap_Constants::MAX_CHANNELS;
  const int channels = static_cast<int>(channel_names.size());
  if (channels < 1 || channel_names.size() > MAX_CHANNELS) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "risk output: the model has {} channels; 1..{} are supported", channels,
                         MAX_CHANNELS);
  }
  for (const std::string& n : channel_names) {
    if (n.size() > kMaxChannelName) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "risk output: channel name '{}' is longer than {} characters", n,
                           kMaxChannelName);
    }
  }
  if (odom_frame.size() > kMaxFrameId) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "frames.odom '{}' is longer than the {} characters of a RiskMap",
                         odom_frame, kMaxFrameId);
  }
  channel_names_ = channel_names;
  odom_frame_ = odom_frame;
  max_voxels_ = max_voxels;
  return Status::Ok();
}

void RiskEncoder::PlanCloud(sensor_msgs::msg::PointCloud2* msg) const {
  // x, y, z, then one FLOAT32 per channel, packed.
  std::vector<codecs::FieldSpec> fields;
  std::uint32_t offset = 0;
  auto add = [&](std::string_view name) {
    fields.push_back({name, offset, codecs::PointDatatype::kFloat32});
    offset += 4;
  };
  for (std::string_view name : {"x", "y", "z"}) add(name);
  for (const std::string& name : channel_names_) add(name);
  codecs::SetFields(fields.data(), fields.size(), msg);
  msg->header().frame_id(odom_frame_);
  msg->height(1);
  msg->width(0);
  msg->is_bigendian(false);
  msg->point_step(offset);
  msg->row_step(0);
  msg->is_dense(true);
  msg->data().clear();
  msg->data().reserve(max_voxels_ * offset);
}

Status RiskEncoder::PlanRiskMap(voxtrav_msgs::msg::RiskMap* msg) const {
  using voxtrav_msgs::msg::RiskMap_Constants::MAX_VOXELS;
  msg->frame_id(odom_frame_);
  std::vector<ChannelName> names;
  for (const std::string& n : channel_names_) names.emplace_back(n);
  msg->channel_names(std::move(names));
  msg->channel_count(static_cast<std::uint8_t>(channel_names_.size()));
  const std::size_t voxels = max_voxels_ < MAX_VOXELS ? max_voxels_ : MAX_VOXELS;
  msg->voxels().reserve(voxels);
  msg->risk().reserve(voxels * channel_names_.size());
  return Status::Ok();
}

Status RiskEncoder::WriteCloud(const postprocess::RiskFrame& frame,
                                   sensor_msgs::msg::PointCloud2* msg) const noexcept {
  const std::uint32_t step = msg->point_step();
  const std::size_t bytes = static_cast<std::size_t>(frame.count) * step;
  if (bytes > msg->data().capacity() || 12u + 4u * static_cast<std::uint32_t>(frame.channels) != step) {
    return Status::Error(StatusCode::kBudgetExceeded,
                         "risk cloud: {} voxels x {} channels do not fit the plan", frame.count,
                         frame.channels);
  }
  msg->data().resize(bytes);
  std::uint8_t* dst = msg->data().data();
  for (std::int32_t i = 0; i < frame.count; ++i) {
    const Eigen::Vector3d p = frame.Centre(i);
    const float xyz[3] = {static_cast<float>(p.x()), static_cast<float>(p.y()),
                          static_cast<float>(p.z())};
    std::memcpy(dst, xyz, sizeof(xyz));
    std::memcpy(dst + 12, &frame.risk[static_cast<std::size_t>(i) * frame.channels],
                4 * static_cast<std::size_t>(frame.channels));
    dst += step;
  }
  msg->width(static_cast<std::uint32_t>(frame.count));
  msg->row_step(static_cast<std::uint32_t>(bytes));
  SetStamp(frame.pose_ns, &msg->header().stamp().sec(), &msg->header().stamp().nanosec());
  return Status::Ok();
}

Status RiskEncoder::WriteRiskMap(const postprocess::RiskFrame& frame, std::uint32_t index,
                                     voxtrav_msgs::msg::RiskMap* msg) const noexcept {
  const std::size_t n = static_cast<std::size_t>(frame.count);
  const std::size_t nc = static_cast<std::size_t>(frame.channels);
  if (n > msg->voxels().capacity() || n * nc > msg->risk().capacity() ||
      nc != msg->channel_count()) {
    return Status::Error(StatusCode::kBudgetExceeded,
                         "risk map: {} voxels x {} channels exceed the message's {} voxels", n, nc,
                         msg->voxels().capacity());
  }
  const double r = frame.resolution_m;
  const std::int32_t ox = static_cast<std::int32_t>(std::floor(frame.p_odom_base.x() / r));
  const std::int32_t oy = static_cast<std::int32_t>(std::floor(frame.p_odom_base.y() / r));
  const std::int32_t oz = static_cast<std::int32_t>(std::floor(frame.p_odom_base.z() / r));
  msg->voxels().resize(n);
  msg->risk().resize(n * nc);
  for (std::size_t i = 0; i < n; ++i) {
    const postprocess::VoxelKey& k = frame.keys[i];
    const std::int32_t dx = k.x - ox, dy = k.y - oy, dz = k.z - oz;
    if (dx < -32768 || dx > 32767 || dy < -32768 || dy > 32767 || dz < -32768 || dz > 32767) {
      msg->voxels().clear();
      msg->risk().clear();
      return Status::Error(StatusCode::kOutOfRange, "risk map: voxel {} is too far from the base", i);
    }
    voxtrav_msgs::msg::RiskVoxel& v = msg->voxels()[i];
    v.x(static_cast<std::int16_t>(dx));
    v.y(static_cast<std::int16_t>(dy));
    v.z(static_cast<std::int16_t>(dz));
    for (std::size_t c = 0; c < nc; ++c) {
      const float risk = frame.risk[i * nc + c];
      // NaN and negatives -> 0, above 1 -> 255; round half to even.
      const float q = std::nearbyint((!(risk > 0.0f) ? 0.0f : risk > 1.0f ? 1.0f : risk) * 255.0f);
      msg->risk()[i * nc + c] = static_cast<std::uint8_t>(q);
    }
  }
  SetStamp(frame.pose_ns, &msg->stamp().sec(), &msg->stamp().nanosec());
  msg->index(index);
  msg->resolution_m(static_cast<float>(r));
  msg->origin_x(ox);
  msg->origin_y(oy);
  msg->origin_z(oz);
  msg->base_x(static_cast<float>(frame.p_odom_base.x()));
  msg->base_y(static_cast<float>(frame.p_odom_base.y()));
  msg->base_z(static_cast<float>(frame.p_odom_base.z()));
  msg->base_yaw(static_cast<float>(frame.yaw));
  return Status::Ok();
}

}  // namespace voxtrav::output

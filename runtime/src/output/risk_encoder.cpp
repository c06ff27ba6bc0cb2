#include "voxtrav/runtime/output/risk_encoder.hpp"

#include <cstring>
#include <string_view>

#include "sensor_msgs/msg/PointCloud2.h"
#include "voxtrav/codecs/pointcloud2.hpp"
#include "voxtrav/codecs/risk_map.hpp"
#include "voxtrav/codecs/stamp.hpp"
#include "voxtrav_msgs/msg/RiskMap.h"

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the risk cloud is written in host order and declares is_bigendian = false"
#endif

namespace voxtrav::output {

Status RiskEncoder::Plan(const std::vector<std::string>& channel_names,
                         const std::string& odom_frame, std::size_t max_voxels) {
  VOXTRAV_RETURN_IF_ERROR(codecs::CheckRiskMapLayout(channel_names, odom_frame));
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
  VOXTRAV_RETURN_IF_ERROR(codecs::PlanRiskMapNames(channel_names_, odom_frame_, msg));
  codecs::ReserveRiskMap(max_voxels_, channel_names_.size(), msg);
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
  codecs::StampFromNs(frame.pose_ns, &msg->header().stamp().sec(), &msg->header().stamp().nanosec());
  return Status::Ok();
}

Status RiskEncoder::WriteRiskMap(const postprocess::RiskFrame& frame, std::uint32_t index,
                                 voxtrav_msgs::msg::RiskMap* msg) const noexcept {
  codecs::RiskMapHeader header;
  header.stamp_ns = frame.pose_ns;
  header.index = index;
  header.resolution_m = frame.resolution_m;
  header.base_x = frame.p_odom_base.x();
  header.base_y = frame.p_odom_base.y();
  header.base_z = frame.p_odom_base.z();
  header.base_yaw = frame.yaw;
  return codecs::EncodeRiskMap(header, frame.keys.get(), frame.risk.get(),
                               static_cast<std::size_t>(frame.count),
                               static_cast<std::size_t>(frame.channels), msg);
}

}  // namespace voxtrav::output

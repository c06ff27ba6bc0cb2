#include "voxtrav/runtime/postprocess/risk_frame.hpp"

#include <new>

namespace voxtrav::postprocess {

Status RiskFrame::Plan(std::size_t max_voxels, int channel_count) {
  if (max_voxels == 0 || channel_count < 1 || channel_count > 255) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "risk frame: need >= 1 voxel and 1..255 channels, got {} and {}",
                         max_voxels, channel_count);
  }
  try {
    cells.reset(new kernels::Coord[max_voxels]());
    keys.reset(new VoxelKey[max_voxels]());
    risk.reset(new float[max_voxels * static_cast<std::size_t>(channel_count)]());
  } catch (const std::bad_alloc&) {
    return Status::Error(StatusCode::kUnavailable, "risk frame: out of memory for {} voxels",
                         max_voxels);
  }
  capacity = max_voxels;
  channels = channel_count;
  count = 0;
  return Status::Ok();
}

}  // namespace voxtrav::postprocess

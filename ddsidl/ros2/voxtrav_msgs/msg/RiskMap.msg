# voxtrav_msgs/msg/RiskMap: the compact native risk map the voxtrav daemon publishes on
# /voxtrav/risk_map (the same voxels as the /voxtrav/risk PointCloud2, in about 1/8 of the bytes).
# Laid out field for field, with the same bounds and constants, as the daemon's own definition
# ddsidl/idl/voxtrav_msgs/msg/RiskMap.idl: keep the two identical (test ddsidl_ros2_msg_decode).
# Every member is bounded, so the type is bounded.
#
# Geometry: voxel v sits at centre ((origin + v.xyz) + 0.5) * resolution_m in frame_id (the
# odometry frame), i.e. (origin_x + v.x, origin_y + v.y, origin_z + v.z) is its map voxel index
# (floor(p / resolution_m) of any point p inside it).
# Risk: risk[v * channel_count + c] / 255 is 1 - traversability of channel c at voxel v
# (0 = safe, 255 = certain failure).

uint32 MAX_VOXELS=65536
uint32 MAX_CHANNELS=18
uint32 MAX_RISK_BYTES=1179648  # MAX_VOXELS * MAX_CHANNELS

builtin_interfaces/Time stamp  # the window's base pose time
string<=63 frame_id            # odometry frame
uint32 index                   # risk frames this daemon computed before this one
float32 resolution_m           # voxel edge (m)
int32 origin_x                 # map voxel index of voxel (0, 0, 0): the base's map voxel
int32 origin_y
int32 origin_z
float32 base_x                 # T_odom_base at stamp: position (m) and yaw (rad)
float32 base_y
float32 base_z
float32 base_yaw
uint8 channel_count
string<=31[<=18] channel_names  # the PointCloud2's risk field names, e.g. "risk"
RiskVoxel[<=65536] voxels
uint8[<=1179648] risk           # voxels.size() * channel_count values, voxel-major

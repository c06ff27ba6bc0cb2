# voxtrav_msgs/msg/RiskVoxel: one voxel of a voxtrav_msgs/msg/RiskMap, as an offset in voxels from
# the map's origin (see RiskMap.msg). Laid out field for field as
# ddsidl/idl/voxtrav_msgs/msg/RiskMap.idl (struct RiskVoxel).

int16 x  # map voxel index relative to RiskMap.origin_x
int16 y  # ... origin_y
int16 z  # ... origin_z

// ROS 2 topic naming on plain DDS: the ROS topic "/x/y" (or the relative "x/y", resolved against
// the root namespace) is the DDS topic "rt/x/y".
#pragma once

#include <string>
#include <string_view>

#include "voxtrav/common/status.hpp"

namespace voxtrav::dds {

// Maps a ROS 2 topic name to its DDS topic name. Rejects empty names, characters ROS 2 does not
// allow, empty tokens ("//", trailing "/") and names that already carry the "rt/" prefix.
// Allocates (writes *dds_topic); call at set-up, not on a Run path.
Status RosTopicToDds(std::string_view ros_topic, std::string* dds_topic);

}  // namespace voxtrav::dds

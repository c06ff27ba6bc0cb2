// ROS 2 topic and service naming on plain DDS (rmw_fastrtps' prefixes): the ROS topic "/x/y" (or
// the relative "x/y", resolved against the root namespace) is the DDS topic "rt/x/y"; the ROS
// service "/x/y" is the request topic "rq/x/yRequest" and the reply topic "rr/x/yReply".
#pragma once

#include <string>
#include <string_view>

#include "voxtrav/common/status.hpp"

namespace voxtrav::dds {

// Maps a ROS 2 topic name to its DDS topic name. Rejects empty names, characters ROS 2 does not
// allow, empty tokens ("//", trailing "/") and names that already carry the "rt/" prefix.
// Allocates (writes *dds_topic); call at set-up, not on a Run path.
Status RosTopicToDds(std::string_view ros_topic, std::string* dds_topic);

// Maps a ROS 2 service name to its two DDS topic names, with the same checks as RosTopicToDds
// (a name already carrying "rq/" or "rr/" is refused too). Allocates; set-up only.
Status RosServiceToDds(std::string_view ros_service, std::string* request_topic,
                       std::string* reply_topic);

}  // namespace voxtrav::dds

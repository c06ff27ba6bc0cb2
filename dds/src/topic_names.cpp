#include "voxtrav/dds/topic_names.hpp"

namespace voxtrav::dds {

Status RosTopicToDds(std::string_view ros_topic, std::string* dds_topic) {
  if (ros_topic.empty()) {
    return Status::Error(StatusCode::kInvalidArgument, "empty topic name");
  }
  if (ros_topic.substr(0, 3) == "rt/") {
    return Status::Error(StatusCode::kInvalidArgument,
                         "topic '{}' is already a DDS name; give the ROS name ('/x')", ros_topic);
  }
  for (const char c : ros_topic) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '/';
    if (!ok) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "topic '{}' has character '{}' not allowed in ROS 2 names", ros_topic, c);
    }
  }
  if (ros_topic.back() == '/' || ros_topic.find("//") != std::string_view::npos) {
    return Status::Error(StatusCode::kInvalidArgument, "topic '{}' has an empty name token",
                         ros_topic);
  }
  const std::string_view rel = ros_topic.front() == '/' ? ros_topic.substr(1) : ros_topic;
  dds_topic->assign("rt/");
  dds_topic->append(rel.data(), rel.size());
  return Status::Ok();
}

Status RosServiceToDds(std::string_view ros_service, std::string* request_topic,
                       std::string* reply_topic) {
  if (ros_service.substr(0, 3) == "rq/" || ros_service.substr(0, 3) == "rr/") {
    return Status::Error(StatusCode::kInvalidArgument,
                         "service '{}' is already a DDS name; give the ROS name ('/x')", ros_service);
  }
  std::string topic;
  const Status s = RosTopicToDds(ros_service, &topic);
  if (!s.ok()) return s.WithContext("service name");
  const std::string_view rel = std::string_view(topic).substr(3);  // without "rt/"
  request_topic->assign("rq/").append(rel.data(), rel.size()).append("Request");
  reply_topic->assign("rr/").append(rel.data(), rel.size()).append("Reply");
  return Status::Ok();
}

}  // namespace voxtrav::dds

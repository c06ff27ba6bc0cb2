#include "voxtrav/dds/topic_names.hpp"

#include <gtest/gtest.h>

namespace voxtrav::dds {
namespace {

std::string Map(const char* ros) {
  std::string out;
  const Status s = RosTopicToDds(ros, &out);
  return s.ok() ? out : std::string("error: ") + s.message();
}

TEST(TopicNames, RosNamesGetTheRtPrefix) {
  EXPECT_EQ(Map("/voxtrav/risk"), "rt/voxtrav/risk");
  EXPECT_EQ(Map("/diagnostics"), "rt/diagnostics");
  EXPECT_EQ(Map("odom"), "rt/odom");
}

TEST(TopicNames, InvalidNamesAreRejectedWithReason) {
  EXPECT_EQ(Map(""), "error: empty topic name");
  EXPECT_NE(Map("/a b").find("not allowed"), std::string::npos);
  EXPECT_NE(Map("/a//b").find("empty name token"), std::string::npos);
  EXPECT_NE(Map("/a/").find("empty name token"), std::string::npos);
  EXPECT_NE(Map("rt/odom").find("already a DDS name"), std::string::npos);
}

}  // namespace
}  // namespace voxtrav::dds

// Runs with FASTRTPS_DEFAULT_PROFILES_FILE=tests/dds/user_profile.xml (set by ctest).
#include <gtest/gtest.h>

#include <cstdlib>

#include "voxtrav/dds/participant.hpp"

namespace voxtrav::dds {
namespace {

TEST(ProfileOverride, UserProfileReplacesShippedOne) {
  const char* env = std::getenv("FASTRTPS_DEFAULT_PROFILES_FILE");
  ASSERT_NE(env, nullptr);
  ParticipantOptions options;
  options.domain_id = 231;
  std::unique_ptr<Participant> p;
  const Status s = Participant::Create(options, &p);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(p->profile_source(), env);
  // From the user's file.
  EXPECT_EQ(p->ReaderQos(QosKind::kSensorData).history().depth, 3);
  // Not in the user's file: compiled-in default.
  const auto wq = p->WriterQos(QosKind::kReliable);
  EXPECT_EQ(wq.reliability().kind, eprosima::fastdds::dds::RELIABLE_RELIABILITY_QOS);
  EXPECT_EQ(wq.history().depth, kReliableDepth);
  eprosima::fastdds::dds::DomainParticipantQos qos;
  ASSERT_EQ(p->native()->get_qos(qos), eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK);
  EXPECT_FALSE(qos.transport().use_builtin_transports);
  ASSERT_EQ(qos.transport().user_transports.size(), 1u);
}

}  // namespace
}  // namespace voxtrav::dds

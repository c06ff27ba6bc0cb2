// QoS of voxtrav's endpoints (dds/include/voxtrav/dds/qos.hpp): the compiled-in defaults against
// a table written from the ROS 2 / tf2 QoS they follow, the shipped XML profile against those
// defaults (every field Fast DDS compares, so the two cannot drift apart), and the transport
// adaptation of a UDP-only participant.
#include <gtest/gtest.h>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>

#include <memory>
#include <string>

#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/qos.hpp"

namespace voxtrav::dds {
namespace {

namespace fdds = eprosima::fastdds::dds;
namespace frtps = eprosima::fastrtps;

const std::string kShippedProfile = std::string(VOXTRAV_SOURCE_DIR) + "/dds/config/dds_profile.xml";

struct Row {
  QosKind kind;
  const char* name;
  fdds::ReliabilityQosPolicyKind reliability;
  fdds::DurabilityQosPolicyKind durability;
  int reader_depth, writer_depth;
  frtps::rtps::MemoryManagementPolicy memory;
  fdds::DataSharingKind reader_sharing, writer_sharing;
};

// ROS 2's sensor-data and services-default profiles, tf2_ros's static listener / broadcaster,
// the risk map's data-sharing writer (qos.hpp, kSharedLatest); reliable readers keep last 10 as
// ROS 2's default subscription profile, reliable writers only the latest output.
const Row kTable[] = {
    {QosKind::kSensorData, "sensor", fdds::BEST_EFFORT_RELIABILITY_QOS,
     fdds::VOLATILE_DURABILITY_QOS, 5, 5, frtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE,
     fdds::AUTO, fdds::AUTO},
    {QosKind::kReliable, "reliable", fdds::RELIABLE_RELIABILITY_QOS, fdds::VOLATILE_DURABILITY_QOS,
     10, 1, frtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE, fdds::AUTO, fdds::AUTO},
    {QosKind::kSharedLatest, "shared", fdds::RELIABLE_RELIABILITY_QOS,
     fdds::VOLATILE_DURABILITY_QOS, 10, 1, frtps::rtps::PREALLOCATED_MEMORY_MODE, fdds::OFF,
     fdds::AUTO},
    {QosKind::kService, "service", fdds::RELIABLE_RELIABILITY_QOS, fdds::VOLATILE_DURABILITY_QOS,
     10, 10, frtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE, fdds::OFF, fdds::OFF},
    {QosKind::kStaticTransforms, "tf_static", fdds::RELIABLE_RELIABILITY_QOS,
     fdds::TRANSIENT_LOCAL_DURABILITY_QOS, 100, 1,
     frtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE, fdds::OFF, fdds::OFF},
};

// The policies in which two QoS differ (Fast DDS's operator== compares exactly these), for the
// failure message; empty when equal.
std::string DiffPolicies(const fdds::DataReaderQos& a, const fdds::DataReaderQos& b) {
  std::string out;
  if (!(a.durability() == b.durability())) out += " durability";
  if (!(a.deadline() == b.deadline())) out += " deadline";
  if (!(a.latency_budget() == b.latency_budget())) out += " latency_budget";
  if (!(a.liveliness() == b.liveliness())) out += " liveliness";
  if (!(a.reliability() == b.reliability())) out += " reliability";
  if (!(a.destination_order() == b.destination_order())) out += " destination_order";
  if (!(a.history() == b.history())) out += " history";
  if (!(a.resource_limits() == b.resource_limits())) out += " resource_limits";
  if (!(a.user_data() == b.user_data())) out += " user_data";
  if (!(a.ownership() == b.ownership())) out += " ownership";
  if (!(a.time_based_filter() == b.time_based_filter())) out += " time_based_filter";
  if (!(a.reader_data_lifecycle() == b.reader_data_lifecycle())) out += " reader_data_lifecycle";
  if (!(a.lifespan() == b.lifespan())) out += " lifespan";
  if (!(a.durability_service() == b.durability_service())) out += " durability_service";
  if (!(a.reliable_reader_qos() == b.reliable_reader_qos())) out += " reliable_reader_qos";
  if (!(a.type_consistency() == b.type_consistency())) out += " type_consistency";
  if (!(a.expects_inline_qos() == b.expects_inline_qos())) out += " expects_inline_qos";
  if (!(a.properties() == b.properties())) out += " properties";
  if (!(a.endpoint() == b.endpoint())) out += " endpoint";
  if (!(a.reader_resource_limits() == b.reader_resource_limits())) out += " reader_resource_limits";
  if (!(a.data_sharing() == b.data_sharing())) out += " data_sharing";
  return out;
}

std::string DiffPolicies(const fdds::DataWriterQos& a, const fdds::DataWriterQos& b) {
  std::string out;
  if (!(a.durability() == b.durability())) out += " durability";
  if (!(a.durability_service() == b.durability_service())) out += " durability_service";
  if (!(a.deadline() == b.deadline())) out += " deadline";
  if (!(a.latency_budget() == b.latency_budget())) out += " latency_budget";
  if (!(a.liveliness() == b.liveliness())) out += " liveliness";
  if (!(a.reliability() == b.reliability())) out += " reliability";
  if (!(a.destination_order() == b.destination_order())) out += " destination_order";
  if (!(a.history() == b.history())) out += " history";
  if (!(a.resource_limits() == b.resource_limits())) out += " resource_limits";
  if (!(a.transport_priority() == b.transport_priority())) out += " transport_priority";
  if (!(a.lifespan() == b.lifespan())) out += " lifespan";
  if (!(a.user_data() == b.user_data())) out += " user_data";
  if (!(a.ownership() == b.ownership())) out += " ownership";
  if (!(a.ownership_strength() == b.ownership_strength())) out += " ownership_strength";
  if (!(a.writer_data_lifecycle() == b.writer_data_lifecycle())) out += " writer_data_lifecycle";
  if (!(a.publish_mode() == b.publish_mode())) out += " publish_mode";
  if (!(a.representation() == b.representation())) out += " representation";
  if (!(a.properties() == b.properties())) out += " properties";
  if (!(a.reliable_writer_qos() == b.reliable_writer_qos())) out += " reliable_writer_qos";
  if (!(a.endpoint() == b.endpoint())) out += " endpoint";
  if (!(a.writer_resource_limits() == b.writer_resource_limits())) out += " writer_resource_limits";
  if (!(a.throughput_controller() == b.throughput_controller())) out += " throughput_controller";
  if (!(a.data_sharing() == b.data_sharing())) out += " data_sharing";
  return out;
}

TEST(Qos, TableCoversEveryKindOnce) {
  ASSERT_EQ(std::size(kTable), std::size(kAllQosKinds));
  for (std::size_t i = 0; i < std::size(kTable); ++i) EXPECT_EQ(kTable[i].kind, kAllQosKinds[i]);
}

TEST(Qos, DefaultsFollowTheTable) {
  for (const Row& r : kTable) {
    SCOPED_TRACE(r.name);
    EXPECT_EQ(std::string(ReaderProfileName(r.kind)), std::string("voxtrav_") + r.name + "_reader");
    EXPECT_EQ(std::string(WriterProfileName(r.kind)), std::string("voxtrav_") + r.name + "_writer");
    const fdds::DataReaderQos rq = DefaultReaderQos(r.kind);
    const fdds::DataWriterQos wq = DefaultWriterQos(r.kind);
    EXPECT_EQ(rq.reliability().kind, r.reliability);
    EXPECT_EQ(wq.reliability().kind, r.reliability);
    EXPECT_EQ(rq.durability().kind, r.durability);
    EXPECT_EQ(wq.durability().kind, r.durability);
    EXPECT_EQ(rq.history().kind, fdds::KEEP_LAST_HISTORY_QOS);
    EXPECT_EQ(wq.history().kind, fdds::KEEP_LAST_HISTORY_QOS);
    EXPECT_EQ(rq.history().depth, r.reader_depth);
    EXPECT_EQ(wq.history().depth, r.writer_depth);
    EXPECT_EQ(rq.endpoint().history_memory_policy, r.memory);
    EXPECT_EQ(wq.endpoint().history_memory_policy, r.memory);
    EXPECT_EQ(rq.data_sharing().kind(), r.reader_sharing);
    EXPECT_EQ(wq.data_sharing().kind(), r.writer_sharing);
    // Reliable writers heartbeat well inside the LiDAR period (fragment_loss_test.cpp).
    const frtps::Duration_t hb = wq.reliable_writer_qos().times.heartbeatPeriod;
    if (r.reliability == fdds::RELIABLE_RELIABILITY_QOS) {
      EXPECT_EQ(hb, frtps::Duration_t(0, kHeartbeatPeriodNs));
    } else {
      EXPECT_EQ(hb, frtps::rtps::WriterTimes().heartbeatPeriod);
    }
  }
  // The risk map's bounded history: the reader preallocates 2 and holds at most depth + 1, the
  // writer depth + 2 spare payloads, and a write never blocks.
  const fdds::DataReaderQos rq = DefaultReaderQos(QosKind::kSharedLatest);
  EXPECT_EQ(rq.resource_limits().max_samples, 11);
  EXPECT_EQ(rq.resource_limits().max_instances, 1);
  EXPECT_EQ(rq.resource_limits().max_samples_per_instance, 11);
  EXPECT_EQ(rq.resource_limits().allocated_samples, 2);
  const fdds::DataWriterQos wq = DefaultWriterQos(QosKind::kSharedLatest);
  EXPECT_EQ(wq.resource_limits().max_samples, 1);
  EXPECT_EQ(wq.resource_limits().max_instances, 1);
  EXPECT_EQ(wq.resource_limits().max_samples_per_instance, 1);
  EXPECT_EQ(wq.resource_limits().allocated_samples, 1);
  EXPECT_EQ(wq.resource_limits().extra_samples, 2u);
  EXPECT_EQ(wq.reliability().max_blocking_time.seconds, 0);
  EXPECT_EQ(wq.reliability().max_blocking_time.nanosec, 0u);
  // Every other kind keeps Fast DDS's defaults for what the table does not name.
  EXPECT_EQ(DefaultWriterQos(QosKind::kReliable).resource_limits().max_samples,
            fdds::DATAWRITER_QOS_DEFAULT.resource_limits().max_samples);
}

TEST(Qos, UdpOnlyTurnsDataSharingOffAndNothingElse) {
  for (const Transport t : {Transport::kProfile, Transport::kSharedMemory, Transport::kUdpLoopback}) {
    for (const QosKind k : kAllQosKinds) {
      fdds::DataReaderQos rq = DefaultReaderQos(k);
      fdds::DataWriterQos wq = DefaultWriterQos(k);
      AdaptToTransport(t, &rq);
      AdaptToTransport(t, &wq);
      fdds::DataReaderQos rq_expected = DefaultReaderQos(k);
      fdds::DataWriterQos wq_expected = DefaultWriterQos(k);
      if (t == Transport::kUdpLoopback) {
        rq_expected.data_sharing().off();
        wq_expected.data_sharing().off();
      }
      EXPECT_TRUE(rq == rq_expected) << ReaderProfileName(k);
      EXPECT_TRUE(wq == wq_expected) << WriterProfileName(k);
    }
  }
}

std::unique_ptr<Participant> MakeParticipant(Transport transport, const char* name,
                                             const std::string& profile) {
  ParticipantOptions options;
  options.domain_id = 96;  // DDS domain 96; no data is exchanged
  options.name = name;
  options.transport = transport;
  options.profile_file = profile;
  std::unique_ptr<Participant> p;
  const Status s = Participant::Create(options, &p);
  EXPECT_TRUE(s.ok()) << s.message();
  return p;
}

// The shipped XML and the compiled-in defaults are one configuration: a missing file changes
// nothing. Compared with Fast DDS's own QoS equality (every policy), not a few fields.
TEST(Qos, ShippedProfileEqualsCompiledInDefaults) {
  auto p = MakeParticipant(Transport::kProfile, "qos_profile", kShippedProfile);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->profile_source(), kShippedProfile);
  for (const QosKind k : kAllQosKinds) {
    EXPECT_TRUE(p->ReaderQos(k) == DefaultReaderQos(k))
        << ReaderProfileName(k) << " differs in" << DiffPolicies(p->ReaderQos(k), DefaultReaderQos(k));
    EXPECT_TRUE(p->WriterQos(k) == DefaultWriterQos(k))
        << WriterProfileName(k) << " differs in" << DiffPolicies(p->WriterQos(k), DefaultWriterQos(k));
  }
}

TEST(Qos, ShippedParticipantTransportsEqualCompiledInDefaults) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  ASSERT_EQ(factory->load_XML_profiles_file(kShippedProfile), frtps::types::ReturnCode_t::RETCODE_OK);
  fdds::DomainParticipantQos from_file;
  ASSERT_EQ(factory->get_participant_qos_from_profile(kParticipantProfile, from_file),
            frtps::types::ReturnCode_t::RETCODE_OK);
  fdds::DomainParticipantQos compiled = fdds::PARTICIPANT_QOS_DEFAULT;
  SetTransports(Transport::kProfile, &compiled);
  const auto& a = from_file.transport();
  const auto& b = compiled.transport();
  EXPECT_EQ(a.use_builtin_transports, b.use_builtin_transports);
  EXPECT_FALSE(a.use_builtin_transports);
  EXPECT_EQ(a.send_socket_buffer_size, b.send_socket_buffer_size);
  EXPECT_EQ(a.listen_socket_buffer_size, b.listen_socket_buffer_size);
  ASSERT_EQ(a.user_transports.size(), 2u);
  ASSERT_EQ(b.user_transports.size(), 2u);
  using Shm = eprosima::fastdds::rtps::SharedMemTransportDescriptor;
  using Udp = eprosima::fastdds::rtps::UDPv4TransportDescriptor;
  const auto shm_a = std::dynamic_pointer_cast<Shm>(a.user_transports[0]);
  const auto shm_b = std::dynamic_pointer_cast<Shm>(b.user_transports[0]);
  ASSERT_TRUE(shm_a && shm_b);
  EXPECT_EQ(shm_a->segment_size(), kShmSegmentBytes);
  EXPECT_TRUE(*shm_a == *shm_b);
  const auto udp_a = std::dynamic_pointer_cast<Udp>(a.user_transports[1]);
  const auto udp_b = std::dynamic_pointer_cast<Udp>(b.user_transports[1]);
  ASSERT_TRUE(udp_a && udp_b);
  EXPECT_EQ(udp_a->sendBufferSize, kUdpSocketBufferBytes);
  EXPECT_EQ(udp_a->interfaceWhiteList, udp_b->interfaceWhiteList);
  EXPECT_TRUE(*udp_a == *udp_b);
}

// A UDP-only participant (no shared memory wanted or possible: containers, qemu-user) turns data
// sharing off on the profile's QoS too, and keeps the rest of it.
TEST(Qos, UdpOnlyParticipantHasNoDataSharing) {
  auto shm = MakeParticipant(Transport::kProfile, "qos_shared_profile", kShippedProfile);
  auto udp = MakeParticipant(Transport::kUdpLoopback, "qos_shared_udp", kShippedProfile);
  ASSERT_TRUE(shm && udp);
  EXPECT_EQ(shm->WriterQos(QosKind::kSharedLatest).data_sharing().kind(), fdds::AUTO);
  EXPECT_EQ(udp->WriterQos(QosKind::kSharedLatest).data_sharing().kind(), fdds::OFF);
  fdds::DataWriterQos expected = DefaultWriterQos(QosKind::kSharedLatest);
  expected.data_sharing().off();
  EXPECT_TRUE(udp->WriterQos(QosKind::kSharedLatest) == expected)
      << DiffPolicies(udp->WriterQos(QosKind::kSharedLatest), expected);
}

}  // namespace
}  // namespace voxtrav::dds

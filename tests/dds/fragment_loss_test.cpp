// A reliable output larger than one RTPS message (the risk PointCloud2 beyond ~64 kB goes out as
// DATA_FRAGs) on a link that loses fragments: with voxtrav's reliable writer QoS the reader keeps
// the writer's rate. The reader NACKs a missing fragment only when a heartbeat tells it what the
// writer has; with Fast DDS's default 3 s heartbeat period (and voxtrav's 4 MiB send buffers, which
// make piggybacked heartbeats rare) the next write replaces the sample first (keep last 1), so
// every sample that loses a fragment is lost. The negative control runs the same link with the
// default period and must lose samples: it proves the link drops fragments and the assertion can
// fail.
//
// Two in-process participants on DDS domain 91 (intraprocess delivery off): the writer's transport
// is Fast DDS's test UDPv4 transport dropping a share of its DATA_FRAG messages, the reader's plain
// UDPv4.
#include <gtest/gtest.h>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/test_UDPv4TransportDescriptor.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "raw_bytes_type.hpp"
#include "voxtrav/dds/qos.hpp"

namespace voxtrav::dds {
namespace {

using namespace std::chrono_literals;
namespace fdds = eprosima::fastdds::dds;
namespace frtps = eprosima::fastrtps;
namespace transport = eprosima::fastdds::rtps;
using Clock = std::chrono::steady_clock;

constexpr int kDomain = 91;
constexpr std::uint32_t kSampleBytes = 70000;  // two fragments at the 64 kB UDP message size
constexpr int kRateHz = 10;
constexpr int kSeconds = 4;
// Share of the writer's DATA_FRAG messages the test transport drops (it drops by a counter, not at
// random: at 40 % every other sample loses a fragment).
constexpr std::uint8_t kDropPercent = 40;
constexpr const char* kTypeName = "voxtrav_test::FragmentedBlob";
constexpr const char* kTopicName = "rt/voxtrav_test/fragment_loss";

// Counts samples by arrival second (since `start`); runs on Fast DDS's receive thread.
class CountingListener : public fdds::DataReaderListener {
 public:
  explicit CountingListener(Clock::time_point start) : start_(start) {}
  void on_data_available(fdds::DataReader* reader) override {
    test::RawBytes sample;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&sample, &info) == frtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      const auto s = std::chrono::duration_cast<std::chrono::seconds>(Clock::now() - start_).count();
      if (s >= 0 && s < static_cast<long>(std::size(per_second_))) per_second_[s].fetch_add(1);
    }
  }
  int in_second(int s) const { return per_second_[s].load(); }

 private:
  Clock::time_point start_;
  std::atomic<int> per_second_[16] = {};
};

struct Link {
  fdds::DomainParticipant* writer_participant = nullptr;
  fdds::DomainParticipant* reader_participant = nullptr;
  fdds::DataWriter* writer = nullptr;
  fdds::DataReader* reader = nullptr;
};

fdds::DomainParticipant* MakeParticipant(const char* name,
                                         std::shared_ptr<transport::TransportDescriptorInterface> t) {
  fdds::DomainParticipantQos qos = fdds::PARTICIPANT_QOS_DEFAULT;
  qos.name(name);
  qos.transport().use_builtin_transports = false;
  qos.transport().user_transports.push_back(std::move(t));
  qos.transport().send_socket_buffer_size = kUdpSocketBufferBytes;
  qos.transport().listen_socket_buffer_size = kUdpSocketBufferBytes;
  auto* p = fdds::DomainParticipantFactory::get_instance()->create_participant(kDomain, qos);
  if (p != nullptr) {
    fdds::TypeSupport type(new test::RawBytesType(kTypeName, kSampleBytes + 64));
    type.register_type(p);
  }
  return p;
}

// Per-second receive counts over kSeconds of 10 Hz writes through a link dropping `drop_percent`
// of the writer's DATA_FRAGs, the writer with `writer_qos`, the reader with voxtrav's reliable
// reader QoS. Empty if set-up failed.
std::vector<int> RunLink(fdds::DataWriterQos writer_qos, std::uint8_t drop_percent) {
  // Both participants live in this process: without this Fast DDS would hand samples over in
  // memory (intraprocess delivery) and never touch the transports.
  frtps::LibrarySettingsAttributes library;
  library.intraprocess_delivery = frtps::INTRAPROCESS_OFF;
  frtps::xmlparser::XMLProfileManager::library_settings(library);
  auto lossy = std::make_shared<transport::test_UDPv4TransportDescriptor>();
  lossy->dropDataFragMessagesPercentage = drop_percent;
  // Socket buffers as voxtrav's participants have them (qos.hpp): a reliable writer piggybacks a
  // heartbeat on its data only once per send-buffer's worth of bytes (4 MiB: ~60 clouds), so
  // repairs wait for the periodic heartbeat.
  lossy->sendBufferSize = kUdpSocketBufferBytes;
  lossy->receiveBufferSize = kUdpSocketBufferBytes;
  auto udp = std::make_shared<transport::UDPv4TransportDescriptor>();
  Link l;
  l.writer_participant = MakeParticipant("fragment_loss_writer", lossy);
  l.reader_participant = MakeParticipant("fragment_loss_reader", udp);
  std::vector<int> counts;
  if (l.writer_participant != nullptr && l.reader_participant != nullptr) {
    fdds::Topic* wt = l.writer_participant->create_topic(kTopicName, kTypeName, fdds::TOPIC_QOS_DEFAULT);
    fdds::Topic* rt = l.reader_participant->create_topic(kTopicName, kTypeName, fdds::TOPIC_QOS_DEFAULT);
    fdds::Publisher* pub = l.writer_participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    fdds::Subscriber* sub = l.reader_participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    writer_qos.data_sharing().off();
    fdds::DataReaderQos rq = DefaultReaderQos(QosKind::kReliable);
    rq.data_sharing().off();
    // Writes start at `go` (discovery takes well under 2 s); the listener counts from there.
    l.writer = pub->create_datawriter(wt, writer_qos);
    fdds::PublicationMatchedStatus st;
    const Clock::time_point go = Clock::now() + 2s;
    auto counting = std::make_unique<CountingListener>(go);
    l.reader = sub->create_datareader(rt, rq, counting.get());
    const auto deadline = Clock::now() + 10s;
    while (l.writer != nullptr && Clock::now() < deadline) {
      l.writer->get_publication_matched_status(st);
      if (st.current_count >= 1) break;
      std::this_thread::sleep_for(5ms);
    }
    if (l.writer != nullptr && l.reader != nullptr && st.current_count >= 1) {
      std::this_thread::sleep_until(go);
      test::RawBytes blob{std::vector<std::uint8_t>(kSampleBytes, 0x5a)};
      blob.bytes[0] = 0; blob.bytes[1] = 1; blob.bytes[2] = 0; blob.bytes[3] = 0;  // CDR_LE header
      for (int i = 0; i < kRateHz * kSeconds; ++i) {
        std::this_thread::sleep_until(go + i * std::chrono::milliseconds(1000 / kRateHz));
        l.writer->write(&blob);
      }
      std::this_thread::sleep_until(go + std::chrono::seconds(kSeconds) + 200ms);
      for (int s = 0; s < kSeconds; ++s) counts.push_back(counting->in_second(s));
    }
    if (l.reader != nullptr) sub->delete_datareader(l.reader);
    if (l.writer != nullptr) pub->delete_datawriter(l.writer);
  }
  for (auto* p : {l.writer_participant, l.reader_participant}) {
    if (p == nullptr) continue;
    p->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(p);
  }
  return counts;
}

std::string Show(const std::vector<int>& v) {
  std::string s;
  for (int n : v) s += std::to_string(n) + " ";
  return s;
}

TEST(FragmentLoss, ReliableOutputKeepsItsRateWhenFragmentsAreLost) {
  const std::vector<int> counts = RunLink(DefaultWriterQos(QosKind::kReliable), kDropPercent);
  ASSERT_EQ(counts.size(), static_cast<std::size_t>(kSeconds)) << "set-up failed";
  // A lost fragment is NACKed and resent within one heartbeat period, before the next write
  // replaces the sample (keep last 1).
  EXPECT_GE(*std::min_element(counts.begin(), counts.end()), 8) << "samples per second: " << Show(counts);
}

TEST(FragmentLoss, NegativeControlDefaultHeartbeatLosesSamples) {
  fdds::DataWriterQos qos = DefaultWriterQos(QosKind::kReliable);
  qos.reliable_writer_qos().times = frtps::rtps::WriterTimes();  // Fast DDS's 3 s heartbeat
  const std::vector<int> counts = RunLink(qos, kDropPercent);
  ASSERT_EQ(counts.size(), static_cast<std::size_t>(kSeconds)) << "set-up failed";
  EXPECT_LT(*std::min_element(counts.begin(), counts.end()), 8) << "samples per second: " << Show(counts);
}

}  // namespace
}  // namespace voxtrav::dds

// A reliable output larger than one RTPS message (the risk PointCloud2 beyond ~64 kB goes out as
// DATA_FRAGs) on a link that loses fragments: with voxtrav's reliable QoS the reader keeps the
// writer's rate, also while a second writer floods the topic. Two mechanisms lose such a sample,
// each with a negative control that runs the same link without the fix and must lose samples (it
// proves the link drops fragments and the assertion can fail):
//   - Repair: the reader NACKs a missing fragment only when a heartbeat tells it what the writer
//     has; with Fast DDS's default 3 s heartbeat period (and voxtrav's 4 MiB send buffers, which
//     make piggybacked heartbeats rare) the next write replaces the sample first (writer keep last
//     1), so every sample that loses a fragment is lost. Fix: kHeartbeatPeriodNs.
//   - Eviction: a reader keeps a sample that is still being reassembled in its history, where it
//     counts against the keep-last depth of its instance (a keyless topic has one). With depth 1,
//     any complete sample that arrives meanwhile from another writer on the topic (a 50 Hz garbage
//     publisher, a replay, a second daemon) evicts it, and the reader acknowledges it as received:
//     it is lost for good, and the longer a repair or a loaded CPU makes reassembly, the more are.
//     Fix: kReliableReaderDepth.
//
// In-process participants on DDS domain 91 (intraprocess delivery off): the writer's transport is
// Fast DDS's test UDPv4 transport dropping a share of its DATA_FRAG messages, the reader's and the
// second writer's plain UDPv4.
#include <gtest/gtest.h>

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/test_UDPv4TransportDescriptor.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>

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
// The second writer's rate in the flood cases: garbage_e2e_test.sh's garbage publisher.
constexpr int kFloodHz = 50;
constexpr const char* kTypeName = "voxtrav_test::FragmentedBlob";
// ctest runs the cases in parallel processes on the same domain: each uses its own topic.
std::string TopicName() {
  return std::string("rt/voxtrav_test/fragment_loss_") +
         ::testing::UnitTest::GetInstance()->current_test_info()->name();
}

// Counts the big samples (kSampleBytes; the second writer's are smaller) by arrival second (since
// `start`); runs on Fast DDS's receive thread.
class CountingListener : public fdds::DataReaderListener {
 public:
  explicit CountingListener(Clock::time_point start) : start_(start) {}
  void on_data_available(fdds::DataReader* reader) override {
    test::RawBytes sample;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&sample, &info) == frtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || sample.bytes.size() != kSampleBytes) continue;
      const auto s =
          std::chrono::duration_cast<std::chrono::seconds>(Clock::now() - start_).count();
      if (s >= 0 && s < static_cast<long>(std::size(per_second_))) per_second_[s].fetch_add(1);
    }
  }
  int in_second(int s) const { return per_second_[s].load(); }

 private:
  Clock::time_point start_;
  std::atomic<int> per_second_[16] = {};
};

fdds::DomainParticipant* MakeParticipant(
    const char* name, std::shared_ptr<transport::TransportDescriptorInterface> t) {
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

// A participant with one writer (or reader) on the test topic.
struct Endpoint {
  fdds::DomainParticipant* participant = nullptr;
  fdds::Publisher* publisher = nullptr;
  fdds::Subscriber* subscriber = nullptr;
  fdds::DataWriter* writer = nullptr;
  fdds::DataReader* reader = nullptr;
  ~Endpoint() {
    if (participant == nullptr) return;
    participant->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant);
  }
};

bool AddWriter(Endpoint* e, fdds::DataWriterQos qos) {
  if (e->participant == nullptr) return false;
  fdds::Topic* t = e->participant->create_topic(TopicName(), kTypeName, fdds::TOPIC_QOS_DEFAULT);
  e->publisher = e->participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  qos.data_sharing().off();
  e->writer = e->publisher->create_datawriter(t, qos);
  return e->writer != nullptr;
}

// Waits up to 10 s until `w` matches `n` readers.
bool Matched(fdds::DataWriter* w, int n) {
  const auto deadline = Clock::now() + 10s;
  fdds::PublicationMatchedStatus st;
  while (Clock::now() < deadline) {
    w->get_publication_matched_status(st);
    if (st.current_count >= n) return true;
    std::this_thread::sleep_for(5ms);
  }
  return false;
}

test::RawBytes Blob(std::size_t n) {
  test::RawBytes b{std::vector<std::uint8_t>(n, 0x5a)};
  b.bytes[0] = 0;
  b.bytes[1] = 1;
  b.bytes[2] = 0;
  b.bytes[3] = 0;  // CDR_LE header
  return b;
}

struct Case {
  fdds::DataWriterQos writer_qos = DefaultWriterQos(QosKind::kReliable);
  fdds::DataReaderQos reader_qos = DefaultReaderQos(QosKind::kReliable);
  int flood_hz = 0;  // a second writer's 100-byte samples on the same topic (0: none)
};

// Per-second receive counts of the big samples over kSeconds of 10 Hz writes through a link
// dropping kDropPercent of the writer's DATA_FRAGs. Empty if set-up failed.
std::vector<int> RunLink(Case c) {
  // All participants live in this process: without this Fast DDS would hand samples over in
  // memory (intraprocess delivery) and never touch the transports.
  frtps::LibrarySettingsAttributes library;
  library.intraprocess_delivery = frtps::INTRAPROCESS_OFF;
  frtps::xmlparser::XMLProfileManager::library_settings(library);
  auto lossy = std::make_shared<transport::test_UDPv4TransportDescriptor>();
  lossy->dropDataFragMessagesPercentage = kDropPercent;
  // Socket buffers as voxtrav's participants have them (qos.hpp): a reliable writer piggybacks a
  // heartbeat on its data only once per send-buffer's worth of bytes (4 MiB: ~60 clouds), so
  // repairs wait for the periodic heartbeat.
  lossy->sendBufferSize = kUdpSocketBufferBytes;
  lossy->receiveBufferSize = kUdpSocketBufferBytes;
  // Writes start at `go` (discovery takes well under 2 s); the listener counts from there. It
  // outlives the endpoints (they are destroyed first).
  const Clock::time_point go = Clock::now() + 2s;
  CountingListener counting(go);
  Endpoint w, r, flood;
  w.participant = MakeParticipant("fragment_loss_writer", lossy);
  r.participant = MakeParticipant("fragment_loss_reader",
                                  std::make_shared<transport::UDPv4TransportDescriptor>());
  if (c.flood_hz > 0) {
    flood.participant = MakeParticipant("fragment_loss_flood",
                                        std::make_shared<transport::UDPv4TransportDescriptor>());
    if (!AddWriter(&flood, DefaultWriterQos(QosKind::kReliable))) return {};
  }
  if (!AddWriter(&w, c.writer_qos) || r.participant == nullptr) return {};
  fdds::Topic* rt = r.participant->create_topic(TopicName(), kTypeName, fdds::TOPIC_QOS_DEFAULT);
  r.subscriber = r.participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  c.reader_qos.data_sharing().off();
  r.reader = r.subscriber->create_datareader(rt, c.reader_qos, &counting);
  if (r.reader == nullptr || !Matched(w.writer, 1) ||
      (c.flood_hz > 0 && !Matched(flood.writer, 1))) {
    return {};
  }
  std::atomic<bool> done{false};
  std::thread flooder([&] {
    const test::RawBytes small = Blob(100);
    for (int i = 0; c.flood_hz > 0 && !done.load(); ++i) {
      std::this_thread::sleep_until(go + i * std::chrono::microseconds(1'000'000 / c.flood_hz));
      flood.writer->write(const_cast<test::RawBytes*>(&small));
    }
  });
  test::RawBytes blob = Blob(kSampleBytes);
  for (int i = 0; i < kRateHz * kSeconds; ++i) {
    std::this_thread::sleep_until(go + i * std::chrono::milliseconds(1000 / kRateHz));
    w.writer->write(&blob);
  }
  std::this_thread::sleep_until(go + std::chrono::seconds(kSeconds) + 200ms);
  done = true;
  flooder.join();
  std::vector<int> counts;
  for (int s = 0; s < kSeconds; ++s) counts.push_back(counting.in_second(s));
  return counts;
}

// Runs `c` and checks its slowest second: at least 8 of the 10 samples when the fix is in place
// (`keeps_rate`), fewer in a negative control.
void ExpectRate(const Case& c, bool keeps_rate) {
  const std::vector<int> counts = RunLink(c);
  ASSERT_EQ(counts.size(), static_cast<std::size_t>(kSeconds)) << "set-up failed";
  std::string shown;
  for (int n : counts) shown += std::to_string(n) + " ";
  const int slowest = *std::min_element(counts.begin(), counts.end());
  EXPECT_EQ(slowest >= 8, keeps_rate) << "samples per second: " << shown;
}

// A lost fragment is NACKed and resent within one heartbeat period, before the next write
// replaces the sample (writer keep last 1).
TEST(FragmentLoss, ReliableOutputKeepsItsRateWhenFragmentsAreLost) { ExpectRate(Case{}, true); }

TEST(FragmentLoss, NegativeControlDefaultHeartbeatLosesSamples) {
  Case c;
  c.writer_qos.reliable_writer_qos().times = frtps::rtps::WriterTimes();  // Fast DDS's 3 s
  ExpectRate(c, false);
}

// The sample under repair stays in the reader's history while the flood's samples pass it.
TEST(FragmentLoss, ReliableOutputKeepsItsRateUnderASecondWritersFlood) {
  Case c;
  c.flood_hz = kFloodHz;
  ExpectRate(c, true);
}

TEST(FragmentLoss, SharedLatestReaderKeepsItsRateUnderASecondWritersFlood) {
  Case c;
  c.flood_hz = kFloodHz;
  c.reader_qos = DefaultReaderQos(QosKind::kSharedLatest);
  ExpectRate(c, true);
}

TEST(FragmentLoss, NegativeControlReaderDepthOneLosesSamplesUnderAFlood) {
  Case c;
  c.flood_hz = kFloodHz;
  c.reader_qos.history().depth = 1;
  ExpectRate(c, false);
}

}  // namespace
}  // namespace voxtrav::dds

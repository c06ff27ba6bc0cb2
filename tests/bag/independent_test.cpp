// Bags written by independent writers, read by the project's readers: MCAP files from @mcap/core's
// McapWriter with Foxglove's CDR encoder (node/write_mcap.js: zstd and lz4 chunks, with and without
// a summary, and without chunks), and a two-file rosbag2 directory with metadata.yaml from Python's
// sqlite3 module with hand-encoded CDR (write_db3.py: the Humble and the Iron layouts). Every
// message is decoded with the project's Fast DDS types and compared with the known values the
// writers document.
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "bag_testing.hpp"
#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "temp_path.hpp"
#include "tf2_msgs/msg/TFMessagePubSubTypes.h"
#include "voxtrav/bag/bag_reader.hpp"
#include "voxtrav/bag/mcap_reader.hpp"

namespace {

namespace fs = std::filesystem;
using voxtrav::Status;
using voxtrav::test::ReadAll;
using voxtrav::test::ReadMessage;

constexpr std::int64_t kT0 = 1600000000LL * 1000000000LL;
constexpr std::int64_t kMs = 1000000;
const char* const kQos = "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n";

template <typename PubSubType>
typename PubSubType::type Decode(const ReadMessage& m) {
  PubSubType ps;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(m.data.size()));
  std::memcpy(payload.data, m.data.data(), m.data.size());
  payload.length = static_cast<std::uint32_t>(m.data.size());
  typename PubSubType::type msg;
  bool ok = false;
  try {
    ok = ps.deserialize(&payload, &msg);
  } catch (...) {
    ok = false;
  }
  EXPECT_TRUE(ok) << m.topic << " at " << m.log_time_ns << " does not decode";
  return msg;
}

std::int64_t Stamp(const builtin_interfaces::msg::Time& t) {
  return static_cast<std::int64_t>(t.sec()) * 1000000000LL + t.nanosec();
}

class Independent : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(voxtrav::test::TempPath("independent"));
    fs::create_directories(*dir_);
    const std::string node = "NODE_PATH='" VOXTRAV_NODE_MODULES "' node '" VOXTRAV_BAG_TEST_DIR
                             "/node/write_mcap.js' '" +
                             *dir_ + "'";
    ASSERT_EQ(std::system(node.c_str()), 0) << node;
    const std::string py =
        "/usr/bin/python3 '" VOXTRAV_BAG_TEST_DIR "/write_db3.py' '" + *dir_ + "'";
    ASSERT_EQ(std::system(py.c_str()), 0) << py;
  }
  static void TearDownTestSuite() { delete dir_; }

  // Reads `name` (in the writers' folder) and checks every message against the known values.
  static void Check(const std::string& name, bool mcap, bool with_points) {
    SCOPED_TRACE(name);
    std::unique_ptr<voxtrav::bag::BagReader> bag;
    const Status s = voxtrav::bag::BagReader::Open(*dir_ + "/" + name, {}, &bag);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_EQ(bag->topics().size(), with_points ? 3u : 2u);
    for (const char* topic : {"/odom", "/tf", "/points"}) {
      const voxtrav::bag::TopicInfo* t = voxtrav::test::FindTopic(*bag, topic);
      if (!with_points && std::string(topic) == "/points") {
        EXPECT_EQ(t, nullptr);
        continue;
      }
      ASSERT_NE(t, nullptr) << topic;
      EXPECT_EQ(t->serialization_format, "cdr");
      EXPECT_EQ(t->offered_qos_profiles, kQos);
      ASSERT_TRUE(t->message_count.has_value()) << topic;
      EXPECT_EQ(*t->message_count, std::string(topic) == "/points" ? 5u : 20u) << topic;
    }
    EXPECT_EQ(voxtrav::test::FindTopic(*bag, "/odom")->type, "nav_msgs/msg/Odometry");
    EXPECT_EQ(voxtrav::test::FindTopic(*bag, "/tf")->type, "tf2_msgs/msg/TFMessage");
    if (mcap) {
      const voxtrav::bag::TopicInfo* odom = voxtrav::test::FindTopic(*bag, "/odom");
      EXPECT_EQ(odom->definition_encoding, "ros2msg");
      EXPECT_EQ(odom->definition.rfind("std_msgs/Header header\nstring child_frame_id\n", 0), 0u);
      EXPECT_NE(odom->definition.find("MSG: geometry_msgs/TwistWithCovariance"), std::string::npos);
    } else {
      EXPECT_EQ(voxtrav::test::FindTopic(*bag, "/tf")->definition,
                "geometry_msgs/TransformStamped[] transforms\n");
      EXPECT_EQ(voxtrav::test::FindTopic(*bag, "/tf")->definition_encoding, "ros2msg");
      EXPECT_TRUE(voxtrav::test::FindTopic(*bag, "/odom")->definition.empty());
    }

    std::vector<ReadMessage> got;
    const Status rs = ReadAll(*bag, &got);
    ASSERT_TRUE(rs.ok()) << rs.message();
    ASSERT_EQ(got.size(), with_points ? 45u : 40u);
    std::int64_t last = 0;
    int odom_i = 0, tf_i = 0, points_i = 0;
    for (const ReadMessage& m : got) {
      EXPECT_GE(m.log_time_ns, last) << "out of log-time order";
      last = m.log_time_ns;
      EXPECT_EQ(m.publish_time_ns, mcap ? m.log_time_ns - 500 : m.log_time_ns);
      if (m.topic == "/odom") {
        const int i = odom_i++;
        EXPECT_EQ(m.log_time_ns, kT0 + i * 50 * kMs);
        if (mcap) {
          EXPECT_EQ(m.sequence, static_cast<std::uint32_t>(i));
        }
        const nav_msgs::msg::Odometry o = Decode<nav_msgs::msg::OdometryPubSubType>(m);
        EXPECT_EQ(Stamp(o.header().stamp()), m.log_time_ns);
        EXPECT_EQ(o.header().frame_id(), "map");
        EXPECT_EQ(o.child_frame_id(), "base_link");
        EXPECT_EQ(o.pose().pose().position().x(), i);
        EXPECT_EQ(o.pose().pose().position().y(), 2 * i);
        EXPECT_EQ(o.pose().pose().position().z(), -i);
        EXPECT_EQ(o.pose().pose().orientation().w(), 1.0);
        EXPECT_EQ(o.pose().covariance()[0], i);
        EXPECT_EQ(o.pose().covariance()[35], 0.0);
        EXPECT_EQ(o.twist().twist().linear().x(), 0.25 * i);
      } else if (m.topic == "/tf") {
        const int i = tf_i++;
        EXPECT_EQ(m.log_time_ns, kT0 + i * 50 * kMs + 10 * kMs);
        const tf2_msgs::msg::TFMessage t = Decode<tf2_msgs::msg::TFMessagePubSubType>(m);
        ASSERT_EQ(t.transforms().size(), 1u);
        const auto& ts = t.transforms()[0];
        EXPECT_EQ(Stamp(ts.header().stamp()), m.log_time_ns);
        EXPECT_EQ(ts.header().frame_id(), "map");
        EXPECT_EQ(ts.child_frame_id(), "odom");
        EXPECT_EQ(ts.transform().translation().x(), 0.5 * i);
        EXPECT_EQ(ts.transform().rotation().w(), 1.0);
      } else {
        ASSERT_EQ(m.topic, "/points");
        const int i = 4 * points_i++;
        EXPECT_EQ(m.log_time_ns, kT0 + i * 50 * kMs + 20 * kMs);
        EXPECT_EQ(m.sequence, static_cast<std::uint32_t>(i / 4));
        const sensor_msgs::msg::PointCloud2 c = Decode<sensor_msgs::msg::PointCloud2PubSubType>(m);
        EXPECT_EQ(c.header().frame_id(), "velodyne");
        EXPECT_EQ(c.width(), 2u);
        EXPECT_EQ(c.point_step(), 12u);
        ASSERT_EQ(c.fields().size(), 3u);
        EXPECT_EQ(c.fields()[2].name(), "z");
        EXPECT_EQ(c.fields()[2].offset(), 8u);
        ASSERT_EQ(c.data().size(), 24u);
        float v[6];
        std::memcpy(v, c.data().data(), sizeof(v));
        const float want[6] = {static_cast<float>(i),     0.5f, -1.0f,
                               static_cast<float>(i + 1), 1.5f, -2.0f};
        for (int k = 0; k < 6; ++k) EXPECT_EQ(v[k], want[k]) << k;
        EXPECT_TRUE(c.is_dense());
      }
    }
    EXPECT_EQ(odom_i, 20);
    EXPECT_EQ(tf_i, 20);
  }

  static std::string* dir_;
};

std::string* Independent::dir_ = nullptr;

TEST_F(Independent, McapZstdWithSummary) { Check("ref_zstd_summary.mcap", true, true); }
TEST_F(Independent, McapZstdWithoutSummary) { Check("ref_zstd_nosummary.mcap", true, true); }
TEST_F(Independent, McapLz4WithSummary) { Check("ref_lz4_summary.mcap", true, true); }
TEST_F(Independent, McapLz4WithoutSummary) { Check("ref_lz4_nosummary.mcap", true, true); }
TEST_F(Independent, McapWithoutChunks) { Check("ref_unchunked.mcap", true, true); }
TEST_F(Independent, Db3DirectoryWithMetadataYaml) { Check("ref_db3", false, false); }

TEST_F(Independent, TheFilesAreWhatTheyClaim) {
  // The writers' options took effect: summaries and chunks where named, compression per chunk.
  for (const auto& [name, summary, chunks] :
       std::vector<std::tuple<std::string, bool, bool>>{{"ref_zstd_summary.mcap", true, true},
                                                        {"ref_zstd_nosummary.mcap", false, true},
                                                        {"ref_lz4_summary.mcap", true, true},
                                                        {"ref_lz4_nosummary.mcap", false, true},
                                                        {"ref_unchunked.mcap", true, false}}) {
    std::unique_ptr<voxtrav::bag::McapReader> r;
    ASSERT_TRUE(voxtrav::bag::McapReader::Open(*dir_ + "/" + name, {}, &r).ok()) << name;
    EXPECT_EQ(r->has_summary(), summary) << name;
    EXPECT_EQ(r->chunk_count() > 1, chunks) << name;
    EXPECT_EQ(r->library(), "independent-writer");
    const auto bytes = voxtrav::test::ReadBytes(*dir_ + "/" + name);
    const std::string text(bytes.begin(), bytes.end());
    if (chunks) {
      const char* codec = name.find("zstd") != std::string::npos ? "zstd" : "lz4";
      EXPECT_NE(text.find(codec), std::string::npos) << name;
    }
  }
}

}  // namespace

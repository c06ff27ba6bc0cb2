// ddsidl_risk_capture: records the exact bytes a voxtrav daemon publishes on its two risk topics,
// for the ROS 2 .msg decode test (ros2_msg_decode_test.sh, decode_ros2_msg.js).
//
//   ddsidl_risk_capture --domain N --out DIR [--pairs K] [--timeout S]
//
// Subscribes, like a ROS 2 node on rmw_fastrtps with no XML profile would (a participant on Fast
// DDS's default QoS, builtin transports; readers reliable, volatile, keep last 10), to the
// client's topic constants kRiskMapTopic (voxtrav_msgs/RiskMap) and kRiskCloudTopic (the risk
// PointCloud2), under the ROS 2 type names, with a raw type that keeps each serialized payload
// verbatim (4-byte CDR encapsulation header included). It waits for K RiskMap samples that have a
// PointCloud2 of the same stamp (the daemon writes both for every frame), then writes for pair i
//   DIR/risk_map_<i>.cdr, DIR/risk_cloud_<i>.cdr   the payloads, byte for byte
// and DIR/capture.json: per pair, every field of both messages as the project's generated fastcdr
// types decode those bytes, plus what voxtrav::client's decoders make of them; and the code's
// topic names, type names and PipelineConfig defaults the test compares against.
// Exit: 0 with K pairs written; 1 on timeout or a payload the project's decoders reject; 2 on a
// set-up error.
#include <CLI/CLI.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "raw_bytes_type.hpp"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "voxtrav/client/risk_map.hpp"
#include "voxtrav/client/risk_map_subscriber.hpp"
#include "voxtrav/dds/topic_names.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"

namespace {

namespace fdds = eprosima::fastdds::dds;
using nlohmann::json;
using voxtrav::test::RawBytes;
using voxtrav::test::RawBytesType;

struct Sample {
  std::vector<std::uint8_t> bytes;  // serialized payload, encapsulation header included
  std::int32_t sec = 0;
  std::uint32_t nanosec = 0;
};

// Decodes `bytes` with the generated fastcdr type (the counterpart of the daemon's serializer).
template <typename PubSubType, typename Message>
bool GeneratedDecode(const std::vector<std::uint8_t>& bytes, Message* out) {
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(bytes.size()));
  std::memcpy(payload.data, bytes.data(), bytes.size());
  payload.length = static_cast<std::uint32_t>(bytes.size());
  PubSubType type;
  return type.deserialize(&payload, out);
}

json ClientSummary(const voxtrav::client::RiskMap& m) {
  float lo = 1.0f, hi = 0.0f;
  for (std::size_t i = 0; i < m.size(); ++i) {
    for (std::size_t c = 0; c < m.channel_count(); ++c) {
      lo = std::min(lo, m.risk(i, c));
      hi = std::max(hi, m.risk(i, c));
    }
  }
  return {{"frame_id", std::string(m.frame_id())},
          {"stamp_ns", std::to_string(m.stamp_ns())},
          {"sequence", m.sequence()},
          {"resolution_m", m.resolution_m()},
          {"channel_count", m.channel_count()},
          {"voxels", m.size()},
          {"merged_duplicates", m.merged_duplicates()},
          {"risk_min", lo},
          {"risk_max", hi}};
}

// Every field of the RiskMap as the generated type decodes it; sequences flattened.
json RiskMapJson(const voxtrav_msgs::msg::RiskMap& msg) {
  std::vector<std::int32_t> voxels;
  voxels.reserve(msg.voxels().size() * 3);
  for (const auto& v : msg.voxels()) {
    voxels.push_back(v.x());
    voxels.push_back(v.y());
    voxels.push_back(v.z());
  }
  std::vector<std::string> names;
  for (const auto& n : msg.channel_names()) names.emplace_back(n.to_string());
  return {{"stamp", {{"sec", msg.stamp().sec()}, {"nanosec", msg.stamp().nanosec()}}},
          {"frame_id", msg.frame_id().to_string()},
          {"index", msg.index()},
          {"resolution_m", msg.resolution_m()},
          {"origin_x", msg.origin_x()},
          {"origin_y", msg.origin_y()},
          {"origin_z", msg.origin_z()},
          {"base_x", msg.base_x()},
          {"base_y", msg.base_y()},
          {"base_z", msg.base_z()},
          {"base_yaw", msg.base_yaw()},
          {"channel_count", msg.channel_count()},
          {"channel_names", names},
          {"voxels_xyz", voxels},
          {"risk", msg.risk()}};
}

// FNV-1a (32 bit) of the cloud's data bytes: the test recomputes it over what it decoded.
std::uint32_t Fnv1a(const std::vector<std::uint8_t>& data) {
  std::uint32_t h = 2166136261u;
  for (std::uint8_t b : data) h = (h ^ b) * 16777619u;
  return h;
}

json CloudJson(const sensor_msgs::msg::PointCloud2& pc) {
  json fields = json::array();
  for (const auto& f : pc.fields()) {
    fields.push_back({{"name", f.name()}, {"offset", f.offset()}, {"datatype", f.datatype()},
                      {"count", f.count()}});
  }
  return {{"header",
           {{"stamp", {{"sec", pc.header().stamp().sec()}, {"nanosec", pc.header().stamp().nanosec()}}},
            {"frame_id", pc.header().frame_id()}}},
          {"height", pc.height()},
          {"width", pc.width()},
          {"fields", fields},
          {"is_bigendian", pc.is_bigendian()},
          {"point_step", pc.point_step()},
          {"row_step", pc.row_step()},
          {"data_size", pc.data().size()},
          {"data_fnv1a", Fnv1a(pc.data())},
          {"is_dense", pc.is_dense()}};
}

// Stamp of a payload, read with the generated type; false if it does not decode.
bool StampOf(const std::vector<std::uint8_t>& bytes, bool is_map, Sample* s) {
  if (is_map) {
    voxtrav_msgs::msg::RiskMap m;
    if (!GeneratedDecode<voxtrav_msgs::msg::RiskMapPubSubType>(bytes, &m)) return false;
    s->sec = m.stamp().sec();
    s->nanosec = m.stamp().nanosec();
  } else {
    sensor_msgs::msg::PointCloud2 pc;
    if (!GeneratedDecode<sensor_msgs::msg::PointCloud2PubSubType>(bytes, &pc)) return false;
    s->sec = pc.header().stamp().sec();
    s->nanosec = pc.header().stamp().nanosec();
  }
  return true;
}

struct RawReader {
  fdds::DataReader* reader = nullptr;
  std::vector<Sample> samples;
};

bool CreateReader(fdds::DomainParticipant* p, fdds::Subscriber* sub, const std::string& ros_topic,
                  const std::string& type_name, RawReader* out) {
  std::string dds_topic;
  if (const voxtrav::Status s = voxtrav::dds::RosTopicToDds(ros_topic, &dds_topic); !s.ok()) {
    std::fprintf(stderr, "ddsidl_risk_capture: %s\n", s.message());
    return false;
  }
  // Initial payload size only: the reader's history grows payloads as needed (WITH_REALLOC).
  fdds::TypeSupport type(new RawBytesType(type_name, 4096));
  if (type.register_type(p) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) return false;
  fdds::Topic* topic = p->create_topic(dds_topic, type_name, fdds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) return false;
  // rmw_fastrtps's defaults for a reader with ROS 2's default QoS profile.
  fdds::DataReaderQos qos = fdds::DATAREADER_QOS_DEFAULT;
  qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  qos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = 10;
  qos.endpoint().history_memory_policy =
      eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  // Over a transport, not data sharing: the bytes are the same, and Fast DDS 2.9's data-sharing
  // readers can stall (kSharedLatest in dds/include/voxtrav/dds/participant.hpp).
  qos.data_sharing().off();
  out->reader = sub->create_datareader(topic, qos);
  return out->reader != nullptr;
}

void TakeAll(RawReader* r, bool is_map, std::size_t keep) {
  RawBytes raw;
  fdds::SampleInfo info;
  while (r->reader->take_next_sample(&raw, &info) ==
         eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    Sample s;
    s.bytes = raw.bytes;
    if (!StampOf(s.bytes, is_map, &s)) {
      std::fprintf(stderr, "ddsidl_risk_capture: a %s payload of %zu bytes does not decode\n",
                   is_map ? "RiskMap" : "PointCloud2", s.bytes.size());
      continue;
    }
    r->samples.push_back(std::move(s));
    if (r->samples.size() > keep) r->samples.erase(r->samples.begin());
  }
}

// Pairs (map index, cloud index) with equal stamps, oldest first.
std::vector<std::pair<std::size_t, std::size_t>> Pairs(const RawReader& maps, const RawReader& clouds) {
  std::vector<std::pair<std::size_t, std::size_t>> out;
  for (std::size_t i = 0; i < maps.samples.size(); ++i) {
    for (std::size_t j = 0; j < clouds.samples.size(); ++j) {
      if (maps.samples[i].sec == clouds.samples[j].sec &&
          maps.samples[i].nanosec == clouds.samples[j].nanosec) {
        out.emplace_back(i, j);
        break;
      }
    }
  }
  return out;
}

bool WriteFile(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  return static_cast<bool>(f);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ddsidl_risk_capture: the daemon's RiskMap and risk PointCloud2 payloads, verbatim"};
  int domain = 0;
  std::string out_dir;
  std::size_t pairs_wanted = 3;
  double timeout_s = 20.0;
  app.add_option("--domain", domain, "DDS domain")->required();
  app.add_option("--out", out_dir, "output directory (exists)")->required();
  app.add_option("--pairs", pairs_wanted, "RiskMap + PointCloud2 pairs to record")->capture_default_str();
  app.add_option("--timeout", timeout_s, "give up after this many seconds")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  const std::string map_type = voxtrav_msgs::msg::RiskMapPubSubType().getName();
  const std::string cloud_type = sensor_msgs::msg::PointCloud2PubSubType().getName();
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipant* participant =
      factory->create_participant(domain, fdds::PARTICIPANT_QOS_DEFAULT);
  if (participant == nullptr) return 2;
  fdds::Subscriber* sub = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  RawReader maps, clouds;
  if (sub == nullptr ||
      !CreateReader(participant, sub, voxtrav::client::kRiskMapTopic, map_type, &maps) ||
      !CreateReader(participant, sub, voxtrav::client::kRiskCloudTopic, cloud_type, &clouds)) {
    std::fprintf(stderr, "ddsidl_risk_capture: could not create the readers\n");
    return 2;
  }

  const std::size_t keep = 4 * pairs_wanted + 4;
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<std::int64_t>(timeout_s * 1e3));
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  while (std::chrono::steady_clock::now() < deadline) {
    maps.reader->wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 50000000));
    TakeAll(&maps, true, keep);
    TakeAll(&clouds, false, keep);
    pairs = Pairs(maps, clouds);
    if (pairs.size() >= pairs_wanted) break;
  }
  int rc = 0;
  if (pairs.size() < pairs_wanted) {
    std::fprintf(stderr, "ddsidl_risk_capture: %zu of %zu pairs in %.1f s (%zu RiskMaps, %zu clouds)\n",
                 pairs.size(), pairs_wanted, timeout_s, maps.samples.size(), clouds.samples.size());
    rc = 1;
  }
  pairs.resize(std::min(pairs.size(), pairs_wanted));

  const voxtrav::pipeline::PipelineConfig defaults = voxtrav::pipeline::PipelineConfig::Defaults();
  std::string dds_map_topic, dds_cloud_topic;
  (void)voxtrav::dds::RosTopicToDds(voxtrav::client::kRiskMapTopic, &dds_map_topic);
  (void)voxtrav::dds::RosTopicToDds(voxtrav::client::kRiskCloudTopic, &dds_cloud_topic);
  json doc = {{"topics",
               {{"risk_map", voxtrav::client::kRiskMapTopic},
                {"risk_map_dds", dds_map_topic},
                {"risk_map_type", map_type},
                {"risk_cloud", voxtrav::client::kRiskCloudTopic},
                {"risk_cloud_dds", dds_cloud_topic},
                {"risk_cloud_type", cloud_type}}},
              {"defaults",
               {{"odom_frame", defaults.odom_frame},
                {"risk_topic", defaults.risk_topic},
                {"native_risk_topic", defaults.native_risk_topic},
                {"resolution_m", defaults.map.resolution_m}}},
              {"constants",
               {{"MAX_VOXELS", voxtrav_msgs::msg::RiskMap_Constants::MAX_VOXELS},
                {"MAX_CHANNELS", voxtrav_msgs::msg::RiskMap_Constants::MAX_CHANNELS},
                {"MAX_RISK_BYTES", voxtrav_msgs::msg::RiskMap_Constants::MAX_RISK_BYTES}}},
              {"pairs", json::array()}};

  voxtrav::client::RiskMap decoded;
  if (!decoded.Plan(voxtrav::client::kNativeMaxVoxels, voxtrav::client::kMaxChannels).ok()) return 2;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const Sample& ms = maps.samples[pairs[k].first];
    const Sample& cs = clouds.samples[pairs[k].second];
    const std::string map_file = "risk_map_" + std::to_string(k) + ".cdr";
    const std::string cloud_file = "risk_cloud_" + std::to_string(k) + ".cdr";
    if (!WriteFile(out_dir + "/" + map_file, ms.bytes) ||
        !WriteFile(out_dir + "/" + cloud_file, cs.bytes)) {
      std::fprintf(stderr, "ddsidl_risk_capture: cannot write into %s\n", out_dir.c_str());
      return 2;
    }
    // Both decoded once already (StampOf keeps only samples that do).
    voxtrav_msgs::msg::RiskMap msg;
    sensor_msgs::msg::PointCloud2 pc;
    GeneratedDecode<voxtrav_msgs::msg::RiskMapPubSubType>(ms.bytes, &msg);
    GeneratedDecode<sensor_msgs::msg::PointCloud2PubSubType>(cs.bytes, &pc);
    json entry = {{"risk_map", {{"file", map_file}, {"bytes", ms.bytes.size()}, {"fields", RiskMapJson(msg)}}},
                  {"risk_cloud", {{"file", cloud_file}, {"bytes", cs.bytes.size()}, {"fields", CloudJson(pc)}}}};
    if (const voxtrav::Status s = voxtrav::client::DecodeRiskMap(msg, &decoded); !s.ok()) {
      std::fprintf(stderr, "ddsidl_risk_capture: RiskMap %zu: %s\n", k, s.message());
      rc = 1;
    } else {
      entry["risk_map"]["client"] = ClientSummary(decoded);
    }
    voxtrav::client::RiskCloudOptions options;
    options.resolution_m = static_cast<float>(defaults.map.resolution_m);
    if (const voxtrav::Status s = voxtrav::client::DecodeRiskCloud(pc, options, &decoded); !s.ok()) {
      std::fprintf(stderr, "ddsidl_risk_capture: PointCloud2 %zu: %s\n", k, s.message());
      rc = 1;
    } else {
      entry["risk_cloud"]["client"] = ClientSummary(decoded);
    }
    doc["pairs"].push_back(std::move(entry));
  }
  std::ofstream(out_dir + "/capture.json") << doc.dump(1) << "\n";
  std::printf("ddsidl_risk_capture: %zu pairs written to %s\n", pairs.size(), out_dir.c_str());

  participant->delete_contained_entities();
  factory->delete_participant(participant);
  return rc;
}

// voxtrav-echo: subscribe to a ROS 2 topic over DDS and print its rate, message size, age and a
// decoded summary once per second (or one JSON object per period with --json).
// Risk maps are summarised through voxtrav::client: voxtrav_msgs/RiskMap (--type RiskMap or
// risk_map, or found by discovery) and PointCloud2 clouds whose fields are the risk layout
// (x, y, z, risk / risk_*), which get the risk summary after the cloud summary.
#include <CLI/CLI.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/rtps/writer/WriterDiscoveryInfo.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cmath>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "diagnostic_msgs/msg/DiagnosticArrayPubSubTypes.h"
#include "geometry_msgs/msg/PoseStampedPubSubTypes.h"
#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "nav_msgs/msg/PathPubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "tf2_msgs/msg/TFMessagePubSubTypes.h"
#include "voxtrav/client/risk_map.hpp"
#include "voxtrav/codecs/risk_map.hpp"
#include "voxtrav/common/window_geometry.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/subscriber.hpp"
#include "voxtrav/dds/topic_names.hpp"
#include "voxtrav/runtime/input/cloud_decoder.hpp"
#include "voxtrav/runtime/input/point_buffer.hpp"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"

namespace {

namespace fdds = eprosima::fastdds::dds;
using voxtrav::Status;

std::atomic<bool> g_stop{false};
// Voxel size assumed for risk PointCloud2 clouds (they do not carry it); --resolution.
float g_risk_resolution_m = 0.1f;
void OnSignal(int) { g_stop.store(true); }

// Records the type name of the first writer seen on the wanted topic (discovery thread).
class TypeFinder : public fdds::DomainParticipantListener {
 public:
  explicit TypeFinder(std::string dds_topic) : topic_(std::move(dds_topic)) {}
  void on_publisher_discovery(fdds::DomainParticipant*,
                              eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override {
    if (info.status != eprosima::fastrtps::rtps::WriterDiscoveryInfo::DISCOVERED_WRITER) return;
    if (topic_ != info.info.topicName().c_str()) return;
    std::lock_guard<std::mutex> lock(mutex_);
    if (type_.empty()) type_ = info.info.typeName().c_str();
  }
  std::string type() {
    std::lock_guard<std::mutex> lock(mutex_);
    return type_;
  }

 private:
  std::string topic_;
  std::mutex mutex_;
  std::string type_;
};

std::int64_t StampNs(const builtin_interfaces::msg::Time& t) {
  return static_cast<std::int64_t>(t.sec()) * 1000000000LL + t.nanosec();
}

double Yaw(const geometry_msgs::msg::Quaternion& q) {
  return std::atan2(2.0 * (q.w() * q.z() + q.x() * q.y()), 1.0 - 2.0 * (q.y() * q.y() + q.z() * q.z()));
}

// Per-type decoding: header stamp (0 if none) and a one-line summary.
std::int64_t Stamp(const sensor_msgs::msg::PointCloud2& m) { return StampNs(m.header().stamp()); }
std::int64_t Stamp(const nav_msgs::msg::Odometry& m) { return StampNs(m.header().stamp()); }
std::int64_t Stamp(const geometry_msgs::msg::PoseStamped& m) { return StampNs(m.header().stamp()); }
std::int64_t Stamp(const nav_msgs::msg::Path& m) { return StampNs(m.header().stamp()); }
std::int64_t Stamp(const diagnostic_msgs::msg::DiagnosticArray& m) {
  return StampNs(m.header().stamp());
}
std::int64_t Stamp(const voxtrav_msgs::msg::RiskMap& m) { return StampNs(m.stamp()); }
std::int64_t Stamp(const tf2_msgs::msg::TFMessage& m) {
  return m.transforms().empty() ? 0 : StampNs(m.transforms().front().header().stamp());
}

// The risk part of a summary: what voxtrav::client decoded, or why it rejected the message.
std::string RiskSummary(const voxtrav::Status& s, voxtrav::client::RiskDecodeError error,
                        const voxtrav::client::RiskMap& map) {
  if (!s.ok()) {
    return fmt::format("risk REJECTED ({}): {}", voxtrav::client::RiskDecodeErrorName(error),
                       s.message());
  }
  std::string names;
  for (std::size_t c = 0; c < map.channel_count(); ++c) {
    if (c == 3 && map.channel_count() > 4) {
      names += fmt::format(",..,{}", map.channel_name(map.channel_count() - 1));
      break;
    }
    names += fmt::format("{}{}", c == 0 ? "" : ",", map.channel_name(c));
  }
  return fmt::format("risk voxels={} channels={} [{}] stamp={:.3f} traversable={:.3f} merged={}",
                     map.size(), map.channel_count(), names,
                     static_cast<double>(map.stamp_ns()) * 1e-9, map.FractionTraversable(0.5f),
                     map.merged_duplicates());
}

// Planned once: a full window (kWindowCells) of up to 18 channels (the largest risk cloud).
voxtrav::client::RiskMap* PlannedRiskMap() {
  static voxtrav::client::RiskMap map;
  static const bool planned = map.Plan(voxtrav::kWindowCells, voxtrav::client::kMaxChannels).ok();
  return planned ? &map : nullptr;
}

// Clouds are summarised through the runtime's own decoder, so echo shows what voxtrav would keep
// (or why it would reject the cloud). Budget: 1 M points, planned on first use.
std::string Summary(const sensor_msgs::msg::PointCloud2& m) {
  struct Decoder {
    std::unique_ptr<voxtrav::input::CloudDecoder> decoder;
    voxtrav::input::PointBuffer buffer;
    bool ready = false;
  };
  static Decoder d;
  if (!d.ready) {
    voxtrav::input::CloudDecoderConfig config;
    config.max_points = std::size_t{1} << 20;
    d.ready = voxtrav::input::CloudDecoder::Create(config, &d.decoder).ok() &&
              d.decoder->PlanBuffer(&d.buffer).ok();
  }
  std::string fields;
  for (const auto& f : m.fields()) {
    if (!fields.empty()) fields += ",";
    fields += f.name();
  }
  std::string head = fmt::format("frame={} {}x{} point_step={} fields=[{}]", m.header().frame_id(),
                                 m.width(), m.height(), m.point_step(), fields);
  if (voxtrav::client::IsRiskCloudLayout(m)) {
    if (voxtrav::client::RiskMap* map = PlannedRiskMap()) {
      voxtrav::client::RiskCloudOptions options;
      options.resolution_m = g_risk_resolution_m;
      voxtrav::client::RiskDecodeError error{};
      const Status rs = voxtrav::client::DecodeRiskCloud(m, options, map, &error);
      head += " " + RiskSummary(rs, error, *map);
    }
  }
  if (!d.ready) return head;
  voxtrav::input::RejectReason reason{};
  const Status s = d.decoder->Decode(m, &d.buffer, &reason);
  if (!s.ok()) {
    return fmt::format("{} REJECTED ({}): {}", head, voxtrav::input::RejectReasonName(reason),
                       s.message());
  }
  return fmt::format("{} points={} non_finite={} time={} span={:.1f}ms", head, d.buffer.size(),
                     d.buffer.non_finite(), voxtrav::input::TimeFormName(d.buffer.time_form()),
                     static_cast<double>(d.buffer.max_time_ns() - d.buffer.min_time_ns()) * 1e-6);
}
std::string Summary(const voxtrav_msgs::msg::RiskMap& m) {
  std::string head = fmt::format("frame={} index={} res={:.3f} base=({:.2f},{:.2f},{:.2f} yaw {:.1f}deg)",
                                 m.frame_id().c_str(), m.index(), m.resolution_m(), m.base_x(),
                                 m.base_y(), m.base_z(), m.base_yaw() * 180.0 / M_PI);
  voxtrav::client::RiskMap* map = PlannedRiskMap();
  if (map == nullptr) return head;
  voxtrav::client::RiskDecodeError error{};
  const Status s = voxtrav::client::DecodeRiskMap(m, map, &error);
  return head + " " + RiskSummary(s, error, *map);
}
std::string Summary(const nav_msgs::msg::Odometry& m) {
  const auto& p = m.pose().pose().position();
  return fmt::format("frame={} child={} xyz=({:.3f},{:.3f},{:.3f}) yaw={:.1f}deg vx={:.2f}",
                     m.header().frame_id(), m.child_frame_id(), p.x(), p.y(), p.z(),
                     Yaw(m.pose().pose().orientation()) * 180.0 / M_PI,
                     m.twist().twist().linear().x());
}
std::string Summary(const geometry_msgs::msg::PoseStamped& m) {
  const auto& p = m.pose().position();
  return fmt::format("frame={} xyz=({:.3f},{:.3f},{:.3f}) yaw={:.1f}deg", m.header().frame_id(),
                     p.x(), p.y(), p.z(), Yaw(m.pose().orientation()) * 180.0 / M_PI);
}
std::string Summary(const nav_msgs::msg::Path& m) {
  return fmt::format("frame={} poses={}", m.header().frame_id(), m.poses().size());
}
std::string Summary(const tf2_msgs::msg::TFMessage& m) {
  std::string s = fmt::format("transforms={}", m.transforms().size());
  for (const auto& t : m.transforms()) s += fmt::format(" {}->{}", t.header().frame_id(), t.child_frame_id());
  return s;
}
std::string Summary(const diagnostic_msgs::msg::DiagnosticArray& m) {
  std::string s = fmt::format("statuses={}", m.status().size());
  for (const auto& st : m.status()) {
    s += fmt::format(" [{} level={} '{}' values={}]", st.name(), static_cast<int>(st.level()),
                     st.message(), st.values().size());
  }
  return s;
}

void Reserve(sensor_msgs::msg::PointCloud2& m) { m.data().reserve(4u << 20); }
void Reserve(voxtrav_msgs::msg::RiskMap& m) {
  voxtrav::codecs::ReserveRiskMap(voxtrav::codecs::kRiskMapMaxVoxels,
                                  voxtrav::codecs::kRiskMapMaxChannels, &m);
}
template <typename M>
void Reserve(M&) {}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())));
  return v[i];
}

struct EchoArgs {
  std::string topic;
  double period_s = 1.0;
  std::uint64_t count = 0;
  double duration_s = 0.0;
  bool json = false;
};

template <typename PubSubType>
int Run(voxtrav::dds::Participant& participant, const EchoArgs& args, const std::string& type_name) {
  using Sub = voxtrav::dds::Subscriber<PubSubType>;
  std::unique_ptr<Sub> sub;
  voxtrav::dds::SubscriberOptions options;
  options.ring_capacity = 4;
  options.thread_name = "echo-take";
  const Status s = Sub::Create(participant, args.topic, voxtrav::dds::QosKind::kSensorData, options,
                               [](typename PubSubType::type& m) { Reserve(m); }, &sub);
  if (!s.ok()) {
    spdlog::error("{}", s.message());
    return 2;
  }
  PubSubType type_support;
  const auto start = std::chrono::steady_clock::now();
  auto window_start = start;
  std::uint64_t total = 0;
  std::uint64_t window_count = 0;
  std::uint64_t window_bytes = 0;
  std::vector<double> ages_ms;
  std::string last_summary;
  std::uint64_t printed_windows = 0;

  auto print_window = [&](double window_s) {
    const double rate = window_s > 0 ? static_cast<double>(window_count) / window_s : 0.0;
    const double mean_size = window_count ? static_cast<double>(window_bytes) / window_count : 0.0;
    if (args.json) {
      fmt::print("{{\"topic\":\"{}\",\"type\":\"{}\",\"received\":{},\"rate_hz\":{:.2f},"
                 "\"size_bytes\":{:.0f},\"age_ms_p50\":{:.3f},\"age_ms_max\":{:.3f},"
                 "\"dropped\":{},\"undecodable\":{},\"summary\":\"{}\"}}\n",
                 sub->topic_name(), type_name, total, rate, mean_size, Percentile(ages_ms, 0.5),
                 ages_ms.empty() ? 0.0 : *std::max_element(ages_ms.begin(), ages_ms.end()),
                 sub->dropped(), sub->undecodable(), last_summary);
    } else {
      fmt::print("{}  {:.2f} Hz  {:.0f} B  age p50 {:.2f} ms max {:.2f} ms  total {}  dropped {}  "
                 "undecodable {}\n  {}\n",
                 sub->topic_name(), rate, mean_size, Percentile(ages_ms, 0.5),
                 ages_ms.empty() ? 0.0 : *std::max_element(ages_ms.begin(), ages_ms.end()), total,
                 sub->dropped(), sub->undecodable(), last_summary.empty() ? "(nothing received)" : last_summary);
    }
    std::fflush(stdout);
    ++printed_windows;
    window_count = 0;
    window_bytes = 0;
    ages_ms.clear();
  };

  while (!g_stop.load()) {
    sub->WaitForData(std::chrono::milliseconds(50));
    while (auto* sample = sub->Acquire()) {
      ++total;
      ++window_count;
      window_bytes += type_support.getSerializedSizeProvider(&sample->msg)();
      const std::int64_t stamp = Stamp(sample->msg);
      if (stamp != 0) ages_ms.push_back(static_cast<double>(sample->receive_time_ns - stamp) * 1e-6);
      last_summary = Summary(sample->msg);
      if (args.count != 0 && total >= args.count) break;
    }
    const auto now = std::chrono::steady_clock::now();
    const double window_s = std::chrono::duration<double>(now - window_start).count();
    const bool done = (args.count != 0 && total >= args.count) ||
                      (args.duration_s > 0 && std::chrono::duration<double>(now - start).count() >= args.duration_s);
    if (window_s >= args.period_s || done) {
      print_window(window_s);
      window_start = now;
    }
    if (done) break;
  }
  return total > 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"voxtrav-echo: print rate, size, age and a summary of a ROS 2 topic over DDS"};
  EchoArgs args;
  std::string type = "auto";
  std::string transport = "profile";
  double discovery_timeout_s = 10.0;
  int domain = -1;
  app.add_option("topic", args.topic, "ROS 2 topic name, e.g. /lidar/front/points")->required();
  app.add_option("--type", type,
                 "message type: auto (from discovery), PointCloud2, Odometry, PoseStamped, "
                 "TFMessage, Path, DiagnosticArray, RiskMap (alias risk_map)")
      ->capture_default_str();
  app.add_option("--period", args.period_s, "seconds between reports")->capture_default_str();
  app.add_option("--count", args.count, "exit after this many messages (0: run until Ctrl-C)");
  app.add_option("--duration", args.duration_s, "exit after this many seconds (0: no limit)");
  app.add_option("--transport", transport, "profile | shm | udp")->capture_default_str();
  app.add_option("--discovery-timeout", discovery_timeout_s, "seconds to wait for a writer with --type auto")
      ->capture_default_str();
  app.add_option("--domain", domain, "DDS domain (default: ROS_DOMAIN_ID or 0)");
  app.add_flag("--json", args.json, "one JSON object per report");
  app.add_option("--resolution", g_risk_resolution_m,
                 "voxel size (m) assumed for risk PointCloud2 clouds")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  std::string dds_topic;
  if (const Status s = voxtrav::dds::RosTopicToDds(args.topic, &dds_topic); !s.ok()) {
    spdlog::error("{}", s.message());
    return 2;
  }
  TypeFinder finder(dds_topic);
  voxtrav::dds::ParticipantOptions options;
  options.name = "voxtrav_echo";
  options.domain_id = domain;
  options.discovery_listener = &finder;
  if (const Status s = voxtrav::dds::ParseTransport(transport, &options.transport); !s.ok()) {
    spdlog::error("--transport: {}", s.message());
    return 2;
  }
  std::unique_ptr<voxtrav::dds::Participant> participant;
  if (const Status s = voxtrav::dds::Participant::Create(options, &participant); !s.ok()) {
    spdlog::error("{}", s.message());
    return 2;
  }

  if (type == "auto") {
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::duration<double>(discovery_timeout_s);
    while (finder.type().empty() && !g_stop.load() && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    const std::string found = finder.type();
    if (found.empty()) {
      spdlog::error("no writer on {} within {:.0f} s; give --type to wait without discovery",
                    dds_topic, discovery_timeout_s);
      return 1;
    }
    // "pkg::msg::dds_::Name_" -> "Name"
    const auto pos = found.rfind("::");
    type = found.substr(pos == std::string::npos ? 0 : pos + 2);
    if (!type.empty() && type.back() == '_') type.pop_back();
  }
  if (type == "risk_map") type = "RiskMap";
  if (type == "RiskMap") return Run<voxtrav_msgs::msg::RiskMapPubSubType>(*participant, args, type);
  if (type == "PointCloud2") return Run<sensor_msgs::msg::PointCloud2PubSubType>(*participant, args, type);
  if (type == "Odometry") return Run<nav_msgs::msg::OdometryPubSubType>(*participant, args, type);
  if (type == "PoseStamped") return Run<geometry_msgs::msg::PoseStampedPubSubType>(*participant, args, type);
  if (type == "TFMessage") return Run<tf2_msgs::msg::TFMessagePubSubType>(*participant, args, type);
  if (type == "Path") return Run<nav_msgs::msg::PathPubSubType>(*participant, args, type);
  if (type == "DiagnosticArray") {
    return Run<diagnostic_msgs::msg::DiagnosticArrayPubSubType>(*participant, args, type);
  }
  spdlog::error("voxtrav-echo does not decode type '{}'", type);
  return 2;
}

// voxtrav-risk-listener: the example consumer of voxtrav's risk maps. Subscribes to the native
// voxtrav_msgs/RiskMap (/voxtrav/risk_map, default) or to the risk PointCloud2 (/voxtrav/risk,
// --cloud) through client::RiskMapSubscriber and prints, once per second:
//   maps received, rate (Hz), age p50 / p99 (ms; receive wall clock - header stamp), voxels of the
//   newest map, the fraction of its voxels that are traversable (min risk < 0.5)
// --json adds a final line {"bench":"risk_listener","maps":..,"rate_hz":..,"p50_ms":..,"p99_ms":..,
// "voxels":..} (rate over the first to the last map; ages over the whole run; voxels of the last
// map). --save FILE writes the last map as CSV (client/include/voxtrav/client/risk_map_io.hpp).
// --count N exits once N maps have arrived (with --duration as the time limit).
// --bag FILE reads the maps recorded in a ROS 2 bag (MCAP, .db3 or a rosbag2 directory: the output
// of voxtrav-replay --out, or a `ros2 bag record` beside the daemon) instead of subscribing: the
// same decoding, report and --json / --save, with the rate over the messages' log time and age =
// log time - header stamp (0 for voxtrav-replay's output, which logs each map at its stamp).
// Exit code: 0 if at least one map was decoded, 1 if none (or the bag was refused: the reason is
// printed), 2 on a set-up error.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "voxtrav/bag/bag_reader.hpp"
#include "voxtrav/client/risk_map.hpp"
#include "voxtrav/client/risk_map_io.hpp"
#include "voxtrav/client/risk_map_subscriber.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"

namespace {

using voxtrav::Status;
namespace client = voxtrav::client;

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop.store(true); }

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto i = std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())));
  return v[i];
}

// What --json and --save report, for DDS and bag input alike.
struct Summary {
  std::uint64_t maps = 0;
  double rate_hz = 0.0;
  std::vector<double> ages_ms;
};

void PrintJson(const Summary& s, const client::RiskMap& last) {
  fmt::print("{{\"bench\":\"risk_listener\",\"maps\":{},\"rate_hz\":{:.3f},\"p50_ms\":{:.3f},"
             "\"p99_ms\":{:.3f},\"voxels\":{}}}\n",
             s.maps, s.rate_hz, Percentile(s.ages_ms, 0.5), Percentile(s.ages_ms, 0.99), last.size());
  std::fflush(stdout);
}

// Writes `last` to `save` (when set); 2 on a write error, else `rc`.
int Save(const std::string& save, std::uint64_t decoded, const client::RiskMap& last, int rc) {
  if (save.empty()) return rc;
  if (decoded == 0) {
    spdlog::error("--save {}: no map received, nothing written", save);
  } else if (const Status s = client::WriteRiskMapCsv(last, save); !s.ok()) {
    spdlog::error("--save: {}", s.message());
    return 2;
  }
  return rc;
}

// CDR bytes of a bag message into a Fast DDS message; false if they do not deserialize.
template <typename PubSubType>
bool Deserialize(const voxtrav::bag::MessageView& m, typename PubSubType::type* msg) {
  PubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(m.size));
  std::copy(m.data, m.data + m.size, payload.data);
  payload.length = static_cast<std::uint32_t>(m.size);
  return type.deserialize(&payload, msg);
}

// --bag: every map on `options.topic` of the bag, decoded in log-time order (up to `count`).
int RunBag(const std::string& path, const client::RiskMapSubscriberOptions& options,
           std::uint64_t count, bool json, const std::string& save) {
  std::unique_ptr<voxtrav::bag::BagReader> reader;
  if (const Status s = voxtrav::bag::BagReader::Open(path, {}, &reader); !s.ok()) {
    spdlog::error("{}", s.message());
    return 1;
  }
  std::size_t topic = reader->topics().size();
  for (std::size_t i = 0; i < reader->topics().size(); ++i) {
    if (reader->topics()[i].name == options.topic) topic = i;
  }
  if (topic == reader->topics().size()) {
    spdlog::error("{}: no topic {}", path, options.topic);
    return 1;
  }
  client::RiskMap scratch, last;
  if (const Status s = scratch.Plan(options.max_voxels, options.max_channels); !s.ok()) {
    spdlog::error("{}", s.message());
    return 2;
  }
  if (const Status s = last.Plan(options.max_voxels, options.max_channels); !s.ok()) {
    spdlog::error("{}", s.message());
    return 2;
  }
  Summary summary;
  std::uint64_t messages = 0, rejected = 0;
  std::int64_t first_ns = 0, last_ns = 0;
  std::string last_error;
  voxtrav_msgs::msg::RiskMap native;
  sensor_msgs::msg::PointCloud2 cloud;
  voxtrav::bag::MessageView m;
  for (bool more = true; count == 0 || summary.maps < count;) {
    if (const Status s = reader->Next(&m, &more); !s.ok()) {
      spdlog::error("{}", s.message());
      return 1;
    }
    if (!more) break;
    if (m.topic != topic) continue;
    ++messages;
    Status s = Status::Ok();
    if (options.type == client::RiskTopicType::kNative) {
      s = Deserialize<voxtrav_msgs::msg::RiskMapPubSubType>(m, &native)
              ? client::DecodeRiskMap(native, &scratch)
              : Status::Error(voxtrav::StatusCode::kInvalidArgument, "not a voxtrav_msgs/RiskMap");
    } else {
      s = Deserialize<sensor_msgs::msg::PointCloud2PubSubType>(m, &cloud)
              ? client::DecodeRiskCloud(cloud, options.cloud, &scratch)
              : Status::Error(voxtrav::StatusCode::kInvalidArgument, "not a sensor_msgs/PointCloud2");
    }
    if (!s.ok()) {
      ++rejected;
      last_error = fmt::format("message {} at {} ns: {}", messages, m.log_time_ns, s.message());
      continue;
    }
    if (summary.maps == 0) first_ns = m.log_time_ns;
    last_ns = m.log_time_ns;
    summary.ages_ms.push_back(static_cast<double>(m.log_time_ns - scratch.stamp_ns()) * 1e-6);
    ++summary.maps;
    last.swap(scratch);
  }
  const double span_s = static_cast<double>(last_ns - first_ns) * 1e-9;
  summary.rate_hz = span_s > 0 ? static_cast<double>(summary.maps - 1) / span_s : 0.0;
  fmt::print("{} in {}  maps {}  {:.2f} Hz (log time)  age p50 {:.2f} ms p99 {:.2f} ms  voxels {}"
             "  traversable {:.3f}  (rejected {})\n",
             options.topic, path, summary.maps, summary.rate_hz, Percentile(summary.ages_ms, 0.5),
             Percentile(summary.ages_ms, 0.99), last.size(), last.FractionTraversable(0.5f),
             rejected);
  if (!last_error.empty()) fmt::print("  rejected: {}\n", last_error);
  if (json) PrintJson(summary, last);
  return Save(save, summary.maps, last, summary.maps > 0 ? 0 : 1);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"voxtrav-risk-listener: receive voxtrav risk maps and print rate, age and content"};
  bool cloud = false;
  std::string topic;
  double duration_s = 0.0;
  std::uint64_t count = 0;
  double period_s = 1.0;
  bool json = false;
  std::string save;
  std::string transport = "profile";
  int domain = -1;
  float resolution_m = 0.1f;
  std::size_t max_voxels = client::kNativeMaxVoxels;
  app.add_flag("--cloud", cloud, "subscribe to the risk PointCloud2 instead of voxtrav_msgs/RiskMap");
  app.add_option("--topic", topic, "ROS 2 topic (default /voxtrav/risk_map, or /voxtrav/risk with --cloud)");
  app.add_option("--duration", duration_s, "exit after this many seconds (0: until Ctrl-C)");
  app.add_option("--count", count, "exit once this many maps have arrived (0: no limit)");
  app.add_option("--period", period_s, "seconds between report lines")->capture_default_str();
  app.add_flag("--json", json, "print a final JSON line");
  app.add_option("--save", save, "write the last map received to this CSV file at exit");
  app.add_option("--transport", transport, "profile | shm | udp")->capture_default_str();
  app.add_option("--domain", domain, "DDS domain (default: ROS_DOMAIN_ID or 0)");
  app.add_option("--resolution", resolution_m, "voxel size of a PointCloud2 risk map (m)")
      ->capture_default_str();
  app.add_option("--max-voxels", max_voxels, "largest map accepted")->capture_default_str();
  std::string bag;
  app.add_option("--bag", bag, "read the maps recorded in this bag instead of subscribing");
  CLI11_PARSE(app, argc, argv);

  client::RiskMapSubscriberOptions sub_options;
  sub_options.type = cloud ? client::RiskTopicType::kCloud : client::RiskTopicType::kNative;
  sub_options.topic = topic;
  sub_options.max_voxels = max_voxels;
  sub_options.cloud.resolution_m = resolution_m;
  if (!bag.empty()) {
    if (sub_options.topic.empty()) sub_options.topic = cloud ? client::kRiskCloudTopic : client::kRiskMapTopic;
    return RunBag(bag, sub_options, count, json, save);
  }

  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  voxtrav::dds::ParticipantOptions options;
  options.name = "voxtrav_risk_listener";
  options.domain_id = domain;
  if (const Status s = voxtrav::dds::ParseTransport(transport, &options.transport); !s.ok()) {
    spdlog::error("--transport: {}", s.message());
    return 2;
  }
  std::unique_ptr<voxtrav::dds::Participant> participant;
  if (const Status s = voxtrav::dds::Participant::Create(options, &participant); !s.ok()) {
    spdlog::error("{}", s.message());
    return 2;
  }
  std::unique_ptr<client::RiskMapSubscriber> sub;
  if (const Status s = client::RiskMapSubscriber::Create(*participant, sub_options, &sub); !s.ok()) {
    spdlog::error("{}", s.message());
    return 2;
  }
  client::RiskMap scratch;
  client::RiskMap last;
  if (const Status s = sub->PlanMap(&scratch); !s.ok()) {
    spdlog::error("{}", s.message());
    return 2;
  }
  if (const Status s = sub->PlanMap(&last); !s.ok()) {
    spdlog::error("{}", s.message());
    return 2;
  }

  const auto start = std::chrono::steady_clock::now();
  auto window_start = start;
  std::uint64_t window_first = 0;
  std::vector<double> window_ages_ms;
  std::vector<double> ages_ms;
  std::uint64_t decoded = 0;
  std::int64_t first_receive_ns = 0;
  std::int64_t last_receive_ns = 0;
  std::uint64_t first_sequence = 0;
  std::uint64_t last_sequence = 0;
  std::string last_error;

  for (;;) {
    sub->WaitForData(std::chrono::milliseconds(50));
    // Read before taking, so the map taken below is the count-th or a newer one.
    const bool enough = count > 0 && sub->received() >= count;
    bool got = false;
    client::RiskMapReceipt receipt;
    const Status s = sub->TakeNewest(&scratch, &receipt, &got);
    if (got && s.ok()) {
      const double age_ms = static_cast<double>(receipt.receive_time_ns - scratch.stamp_ns()) * 1e-6;
      window_ages_ms.push_back(age_ms);
      ages_ms.push_back(age_ms);
      if (decoded == 0) {
        first_receive_ns = receipt.receive_time_ns;
        first_sequence = receipt.sequence;
      }
      last_receive_ns = receipt.receive_time_ns;
      last_sequence = receipt.sequence;
      ++decoded;
      last.swap(scratch);
    } else if (got) {
      last_error = s.message();
    }
    const auto now = std::chrono::steady_clock::now();
    const double window_s = std::chrono::duration<double>(now - window_start).count();
    const bool done = g_stop.load() || enough ||
                      (duration_s > 0 && std::chrono::duration<double>(now - start).count() >= duration_s);
    if (window_s >= period_s || done) {
      const std::uint64_t received = sub->received();
      const double rate = window_s > 0 ? static_cast<double>(received - window_first) / window_s : 0.0;
      fmt::print("{}  maps {}  {:.2f} Hz  age p50 {:.2f} ms p99 {:.2f} ms  voxels {}  traversable {:.3f}"
                 "  (skipped {} dropped {} rejected {} undecodable {})\n",
                 sub->topic_name(), received, rate, Percentile(window_ages_ms, 0.5),
                 Percentile(window_ages_ms, 0.99), last.size(), last.FractionTraversable(0.5f),
                 sub->skipped(), sub->dropped(), sub->decode_errors(), sub->undecodable());
      if (!last_error.empty()) {
        fmt::print("  rejected: {}\n", last_error);
        last_error.clear();
      }
      std::fflush(stdout);
      window_start = now;
      window_first = received;
      window_ages_ms.clear();
    }
    if (done) break;
  }

  if (json) {
    Summary summary;
    summary.maps = sub->received();
    const double span_s = static_cast<double>(last_receive_ns - first_receive_ns) * 1e-9;
    // Samples taken between the first and the last decoded map, over the time between them.
    summary.rate_hz =
        span_s > 0 ? static_cast<double>(last_sequence - first_sequence) / span_s : 0.0;
    summary.ages_ms = std::move(ages_ms);
    PrintJson(summary, last);
  }
  return Save(save, decoded, last, decoded > 0 ? 0 : 1);
}

#include "voxtrav/replay/bag_replay.hpp"

#include <time.h>

#include <algorithm>
#include <cstdio>
#include <utility>

#include "diagnostic_msgs/msg/DiagnosticArrayPubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "voxtrav/bag/bag_reader.hpp"
#include "voxtrav/bag/dds_record.hpp"
#include "voxtrav/bag/ros2_definitions.hpp"
#include "voxtrav/common/clock.hpp"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"

namespace voxtrav::replay {

namespace {

// rosbag2's offered_qos_profiles for the daemon's outputs: reliable, volatile, keep last 1
// (docs/daemon.md, Topics), automatic liveliness, infinite deadline / lifespan / lease.
constexpr const char* kOutputQosYaml =
    "- history: 1\n  depth: 1\n  reliability: 1\n  durability: 2\n"
    "  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  liveliness: 1\n"
    "  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  avoid_ros_namespace_conventions: false\n";

// Waits until MonotonicNs() >= deadline_ns or *stop (checked every 50 ms).
void SleepUntil(std::int64_t deadline_ns, const std::atomic<bool>* stop) noexcept {
  constexpr std::int64_t kStep = 50000000;
  for (;;) {
    const std::int64_t now = MonotonicNs();
    if (now >= deadline_ns || (stop != nullptr && stop->load(std::memory_order_relaxed))) return;
    const std::int64_t t = std::min(deadline_ns, now + kStep);
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(t / 1000000000LL);
    ts.tv_nsec = static_cast<long>(t % 1000000000LL);
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
  }
}

// The driver's outputs into the MCAP file (or nowhere, without an output path).
class McapSink final : public pipeline::ReplaySink {
 public:
  Status Create(const std::string& path, const pipeline::PipelineConfig& config,
                bag::McapCompression compression) {
    bag::McapWriterOptions wo;
    wo.compression = compression;
    VOXTRAV_RETURN_IF_ERROR(bag::McapWriter::Create(path, wo, &writer_));
    VOXTRAV_RETURN_IF_ERROR(risk_.Create(*writer_, config.risk_topic, kOutputQosYaml));
    if (!config.native_risk_topic.empty()) {
      VOXTRAV_RETURN_IF_ERROR(native_.Create(*writer_, config.native_risk_topic, kOutputQosYaml));
    }
    VOXTRAV_RETURN_IF_ERROR(diag_.Create(*writer_, config.diagnostics_topic, kOutputQosYaml));
    return Status::Ok();
  }

  Status OnRisk(std::int64_t time_ns, const sensor_msgs::msg::PointCloud2& cloud,
                const voxtrav_msgs::msg::RiskMap* native) override {
    if (!writer_) return Status::Ok();
    VOXTRAV_RETURN_IF_ERROR(risk_.Write(*writer_, cloud, time_ns));
    if (native != nullptr) VOXTRAV_RETURN_IF_ERROR(native_.Write(*writer_, *native, time_ns));
    return Status::Ok();
  }
  Status OnDiagnostics(std::int64_t time_ns,
                       const diagnostic_msgs::msg::DiagnosticArray& diagnostics) override {
    if (!writer_) return Status::Ok();
    return diag_.Write(*writer_, diagnostics, time_ns);
  }

  bag::McapWriter* writer() { return writer_.get(); }

 private:
  std::unique_ptr<bag::McapWriter> writer_;
  bag::Ros2Channel<sensor_msgs::msg::PointCloud2PubSubType> risk_;
  bag::Ros2Channel<voxtrav_msgs::msg::RiskMapPubSubType> native_;
  bag::Ros2Channel<diagnostic_msgs::msg::DiagnosticArrayPubSubType> diag_;
};

// Adds a channel copying bag topic `t` unchanged: the built-in ros2msg schema when voxtrav has
// the type (the same text for every file), else the bag's own definition, else no schema.
Status AddInputChannel(bag::McapWriter& writer, const bag::TopicInfo& t, std::uint16_t* id) {
  std::string definition;
  if (t.serialization_format == "cdr" && bag::Ros2MessageDefinition(t.type, &definition).ok()) {
    return writer.AddRos2Channel(t.name, t.type, t.offered_qos_profiles, id);
  }
  std::uint16_t schema = 0;
  if (!t.definition_encoding.empty() && !t.type.empty()) {
    VOXTRAV_RETURN_IF_ERROR(writer.AddSchema(t.type, t.definition_encoding, t.definition, &schema));
  }
  std::vector<std::pair<std::string, std::string>> metadata;
  if (!t.offered_qos_profiles.empty()) {
    metadata.emplace_back("offered_qos_profiles", t.offered_qos_profiles);
  }
  return writer.AddChannel(t.name, t.serialization_format, schema, metadata, id);
}

}  // namespace

struct BagReplay::Impl {
  ReplayOptions options;
  std::unique_ptr<bag::BagReader> bag;
  std::unique_ptr<pipeline::ReplayDriver> driver;
  McapSink sink;
  std::vector<TopicUse> topics;
  std::vector<std::string> missing;
  // Per bag topic: whether it is an input and its route; its output channel when copied.
  std::vector<bool> is_input;
  std::vector<pipeline::InputRoute> routes;
  std::vector<std::uint16_t> copy_channel;
  bool ran = false;
};

BagReplay::BagReplay(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
BagReplay::~BagReplay() = default;

Status BagReplay::Open(const ReplayOptions& options, std::unique_ptr<pipeline::ReplayDriver> driver,
                       std::unique_ptr<BagReplay>* out) {
  if (!(options.rate >= 0.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "--rate {}: must be 0 (as fast as possible) "
                         "or a factor of real time > 0",
                         options.rate);
  }
  auto m = std::make_unique<Impl>();
  m->options = options;
  if (driver == nullptr) {
    return Status::Error(StatusCode::kInvalidArgument, "BagReplay::Open: no driver");
  }
  m->driver = std::move(driver);
  VOXTRAV_RETURN_IF_ERROR(bag::BagReader::Open(options.bag_path, options.reader, &m->bag));
  const pipeline::PipelineConfig& c = m->driver->config();

  const std::vector<bag::TopicInfo>& bag_topics = m->bag->topics();
  m->is_input.assign(bag_topics.size(), false);
  m->routes.resize(bag_topics.size());
  m->copy_channel.assign(bag_topics.size(), 0);
  std::vector<bool> sensor_seen(c.sensors.size(), false);
  bool pose_seen = false, tf_seen = false, tf_static_seen = false;
  for (std::size_t i = 0; i < bag_topics.size(); ++i) {
    const bag::TopicInfo& t = bag_topics[i];
    TopicUse use;
    use.name = t.name;
    use.type = t.type;
    bool input = false;
    pipeline::InputRoute route;
    VOXTRAV_RETURN_IF_ERROR(
        m->driver->Route(t.name, t.type, &input, &route).WithContext(options.bag_path));
    if (input && t.serialization_format != "cdr") {
      return Status::Error(StatusCode::kInvalidArgument,
                           "{}: topic {} is serialized as '{}', the pipeline reads ROS 2 CDR",
                           options.bag_path, t.name, t.serialization_format);
    }
    if (input) {
      switch (route.kind) {
        case pipeline::InputKind::kCloud:
          sensor_seen[route.sensor] = true;
          break;
        case pipeline::InputKind::kOdometry:
          pose_seen = true;
          break;
        case pipeline::InputKind::kTf:
          tf_seen = true;
          break;
        case pipeline::InputKind::kTfStatic:
          tf_static_seen = true;
          break;
        case pipeline::InputKind::kJointState:
          break;  // optional: without it the moving links are not self-filtered (counted)
      }
    }
    use.input = input;
    m->is_input[i] = input;
    m->routes[i] = route;
    m->topics.push_back(std::move(use));
  }
  std::string topics_list;
  for (const bag::TopicInfo& t : bag_topics)
    topics_list += (topics_list.empty() ? "" : ", ") + t.name;
  if (topics_list.empty()) topics_list = "none";
  std::string sensors_list;
  for (std::size_t s = 0; s < c.sensors.size(); ++s) {
    sensors_list += (sensors_list.empty() ? "" : ", ") + c.sensors[s].topic;
    if (!sensor_seen[s]) {
      m->missing.push_back(c.sensors[s].topic + " (sensor " + c.sensors[s].name + ")");
    }
  }
  if (std::none_of(sensor_seen.begin(), sensor_seen.end(), [](bool b) { return b; })) {
    return Status::Error(StatusCode::kNotFound,
                         "{}: none of the configured cloud topics ({}) is in the bag (its topics: "
                         "{}); set sensors[].topic in the configuration",
                         options.bag_path, sensors_list, topics_list);
  }
  if (c.pose_source == pipeline::PoseSource::kOdometry && !pose_seen) {
    return Status::Error(StatusCode::kNotFound,
                         "{}: the pose topic {} (pose.source odom) is not in the bag (its topics: "
                         "{}); set pose.topic, or pose.source tf",
                         options.bag_path, c.pose_topic, topics_list);
  }
  if (c.pose_source == pipeline::PoseSource::kTf && !tf_seen) {
    return Status::Error(StatusCode::kNotFound,
                         "{}: pose.source tf, but {} (tf.topic) is not in the bag (its topics: {})",
                         options.bag_path, c.tf.topic, topics_list);
  }
  if (c.tf.enabled && c.pose_source != pipeline::PoseSource::kTf && !tf_seen) {
    m->missing.push_back(c.tf.topic + " (tf.topic)");
  }
  if (c.tf.enabled && !tf_static_seen) {
    m->missing.push_back(c.tf.static_topic + " (tf.static_topic)");
  }

  if (!options.out_path.empty()) {
    VOXTRAV_RETURN_IF_ERROR(m->sink.Create(options.out_path, c, options.compression));
    if (options.record_inputs) {
      for (std::size_t i = 0; i < bag_topics.size(); ++i) {
        const bag::TopicInfo& t = bag_topics[i];
        if (t.name == c.risk_topic || t.name == c.native_risk_topic ||
            t.name == c.diagnostics_topic) {
          continue;  // an output of this replay (e.g. recorded from a live daemon)
        }
        VOXTRAV_RETURN_IF_ERROR(AddInputChannel(*m->sink.writer(), t, &m->copy_channel[i])
                                    .WithContext(options.out_path));
        m->topics[i].copied = true;
      }
    }
  }
  out->reset(new BagReplay(std::move(m)));
  return Status::Ok();
}

Status BagReplay::Run(const std::atomic<bool>* stop, ReplayResult* result) {
  Impl& m = *impl_;
  if (m.ran) return Status::Error(StatusCode::kInvalidArgument, "BagReplay::Run: called twice");
  m.ran = true;
  *result = ReplayResult{};
  bag::McapWriter* writer = m.sink.writer();
  const std::int64_t wall0 = MonotonicNs();
  auto fail = [&](Status s) {
    if (writer != nullptr) {
      (void)writer->Close();  // the incomplete output is removed, not left as a result
      std::remove(m.options.out_path.c_str());
    }
    return s;
  };
  bag::MessageView msg;
  bool more = false;
  for (;;) {
    if (stop != nullptr && stop->load(std::memory_order_relaxed)) {
      result->stopped = true;
      break;
    }
    if (Status s = m.bag->Next(&msg, &more); !s.ok()) return fail(s);  // names file and record
    if (!more) break;
    if (result->messages == 0) result->first_ns = msg.log_time_ns;
    result->last_ns = msg.log_time_ns;
    ++result->messages;
    ++m.topics[msg.topic].messages;
    if (m.options.rate > 0.0) {
      SleepUntil(
          wall0 + static_cast<std::int64_t>(
                      static_cast<double>(msg.log_time_ns - result->first_ns) / m.options.rate),
          stop);
    }
    if (m.topics[msg.topic].copied) {
      if (Status s = writer->Write(m.copy_channel[msg.topic], msg.log_time_ns, msg.publish_time_ns,
                                   msg.data, msg.size);
          !s.ok()) {
        return fail(s);
      }
    }
    if (!m.is_input[msg.topic]) continue;
    ++result->inputs;
    if (Status s =
            m.driver->Offer(m.routes[msg.topic], msg.log_time_ns, msg.data, msg.size, &m.sink);
        !s.ok()) {
      return fail(s);
    }
  }
  if (Status s = m.driver->Finish(&m.sink); !s.ok()) return fail(s);
  if (writer != nullptr) {
    if (Status s = writer->Close(); !s.ok()) return fail(s);
  }
  result->wall_s = static_cast<double>(MonotonicNs() - wall0) * 1e-9;
  result->sweeps = m.driver->assembler().counters().sweeps.load(std::memory_order_relaxed);
  result->risk_maps = m.driver->counters().risk_maps;
  result->diagnostics = m.driver->counters().diagnostics;
  return Status::Ok();
}

const std::vector<TopicUse>& BagReplay::topics() const { return impl_->topics; }
const std::vector<std::string>& BagReplay::missing_inputs() const { return impl_->missing; }
const pipeline::ReplayDriver& BagReplay::driver() const { return *impl_->driver; }

}  // namespace voxtrav::replay

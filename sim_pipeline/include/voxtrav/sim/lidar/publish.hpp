// Publishing simulated LiDAR sweeps and odometry over DDS the way a robot's drivers do. Shared by
// voxtrav-lidar-sim, bench/runtime/e2e_latency.cpp and tests/runtime/pipeline/pipeline_soak_test.cpp.
//
// Sweep clock: sweep k covers trajectory time [k / rate, (k + 1) / rate) s and is stamped
// start_stamp + k * period (system clock, ns since the Unix epoch, as ROS 2 drivers stamp, or
// SweepPublisherConfig::start_stamp_ns for reproducible runs); the
// per-point `timestamp` fields carry the same clock (trajectory time + (start_stamp in s)). Like a
// real driver, a sweep is published only once complete, at wall time start + (k + 1) * period;
// the odometry (and /tf, if configured) follow at once, stamped with that end time, so a
// subscriber holds poses bracketing every sweep it has received. If simulating a cycle takes
// longer than one period the cycle counts as an overrun and is published at once (the stamps stay
// on the sweep grid).
//
// Frames: the trajectory's world frame is the odometry frame. Odometry = T_odom_base at the
// sweep's end, twist (linear and angular) in the base frame; /tf = odom -> base (T_odom_base) and
// base -> <sensor frame> (the mounts' T_base_sensor) for every sensor.
//
// Ownership: a SweepPublisher holds DataWriters of the participant it was created on and reads the
// scene and trajectory it was given: all three must outlive it (destroy it first).
// Allocation: Create() allocates (sweep buffers sized, cloud messages packed once so their data is
// reserved, /tf frame names set). PublishNext() does not allocate with threads == 1; with more,
// each sweep starts threads (SimulateSweepParallel), which allocates.
// Thread-safety: one thread drives a SweepPublisher.
//
// Header-only: it needs voxtrav::runtime (DDS) as well as voxtrav::sim_pipeline, which does not
// depend on the runtime; every user links both.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "builtin_interfaces/msg/Time.h"
#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "tf2_msgs/msg/TFMessagePubSubTypes.h"
#include "voxtrav/codecs/pose.hpp"
#include "voxtrav/codecs/stamp.hpp"
#include "voxtrav/common/status.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/publisher.hpp"
#include "voxtrav/sim/lidar/lidar.hpp"
#include "voxtrav/sim/lidar/pointcloud2.hpp"
#include "voxtrav/sim/lidar/trajectory.hpp"
#include "voxtrav/sim/scene.hpp"

namespace voxtrav::sim {

// ns since the Unix epoch of a stamp this publisher wrote (not validated: codecs::StampToNs is
// the checking decoder).
inline std::int64_t StampNs(const builtin_interfaces::msg::Time& t) noexcept {
  return static_cast<std::int64_t>(t.sec()) * 1000000000LL + t.nanosec();
}

struct SimulatedLidar {
  LidarMount mount;   // pattern.rate_hz is overwritten with the publisher's rate
  std::string topic;  // ROS topic of its PointCloud2, e.g. /lidar/front/points
};

struct SweepPublisherConfig {
  double rate_hz = 10.0;            // sweeps per second per sensor, (0, 100]
  std::uint64_t seed = 1;           // noise and dropout seed
  // Header stamp of sweep 0, ns since the epoch; 0: the system clock at the first PublishNext.
  // A fixed value makes every message of a run the same bytes run after run (reproducible
  // comparisons, e.g. of two machines' risk maps); stamps then do not follow the wall clock.
  std::int64_t start_stamp_ns = 0;
  // Simulated seconds per wall-clock second, (0, 100]: 0.1 publishes the 10 Hz sweeps one per
  // second (for a slow consumer, e.g. under an emulator) with their stamps unchanged.
  double real_time_factor = 1.0;
  bool new_seed_per_sweep = false;  // true: sweep k uses seed + k
  int threads = 1;                  // ray-casting threads per sweep, 1..64 (> 1 allocates)
  std::string odom_topic = "/odom";
  std::string tf_topic;             // empty: no /tf
  std::string odom_frame = "odom";
  std::string base_frame = "base";
};

// What one PublishNext() did.
struct SweepCycle {
  std::uint64_t index = 0;            // k
  std::int64_t stamp_ns = 0;          // the sweep's header stamp (its start)
  std::int64_t end_stamp_ns = 0;      // its end: the odometry's and /tf's stamp
  std::int64_t written_wall_ns = 0;   // system clock just before the clouds were written
  double sim_ms = 0.0;                // simulating and packing every sensor, wall ms
  bool overrun = false;               // simulation finished after the sweep's end time
  bool stopped = false;               // `stop` was set while waiting: nothing published
  std::size_t returns = 0;            // points with a return, over all sensors
  Eigen::Isometry3d T_odom_base = Eigen::Isometry3d::Identity();  // at end_stamp_ns
};

class SweepPublisher {
 public:
  using CloudWriter = dds::Publisher<sensor_msgs::msg::PointCloud2PubSubType>;
  using OdomWriter = dds::Publisher<nav_msgs::msg::OdometryPubSubType>;
  using TfWriter = dds::Publisher<tf2_msgs::msg::TFMessagePubSubType>;

  // Validates the patterns (at config.rate_hz), sizes the buffers and creates the writers
  // (sensor-data QoS: best effort, keep last 5).
  static Status Create(dds::Participant& participant, const Scene& scene,
                       const Trajectory& trajectory, std::vector<SimulatedLidar> lidars,
                       const SweepPublisherConfig& config, std::unique_ptr<SweepPublisher>* out) {
    if (!(config.rate_hz > 0.0 && config.rate_hz <= 100.0) || config.threads < 1 ||
        config.threads > 64 || lidars.empty() ||
        !(config.real_time_factor > 0.0 && config.real_time_factor <= 100.0)) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "sweep publisher: need a rate in (0, 100] Hz, 1..64 threads, at least "
                           "one sensor and a real-time factor in (0, 100] (got {} Hz, {}, {}, {})",
                           config.rate_hz, config.threads, lidars.size(), config.real_time_factor);
    }
    std::unique_ptr<SweepPublisher> p(new SweepPublisher(scene, trajectory, config));
    for (SimulatedLidar& lidar : lidars) {
      auto sensor = std::make_unique<Sensor>();
      sensor->mount = std::move(lidar.mount);
      sensor->topic = lidar.topic;
      sensor->mount.pattern.rate_hz = config.rate_hz;
      VOXTRAV_RETURN_IF_ERROR(ValidatePattern(sensor->mount.pattern));
      VOXTRAV_RETURN_IF_ERROR(sensor->sweep.Allocate(sensor->mount.pattern));
      VOXTRAV_RETURN_IF_ERROR(
          PackPointCloud2(sensor->sweep, sensor->mount.frame_id, sensor->msg));
      VOXTRAV_RETURN_IF_ERROR(CloudWriter::Create(participant, lidar.topic,
                                                  dds::QosKind::kSensorData, &sensor->writer));
      p->sensors_.push_back(std::move(sensor));
    }
    VOXTRAV_RETURN_IF_ERROR(OdomWriter::Create(participant, config.odom_topic,
                                               dds::QosKind::kSensorData, &p->odom_writer_));
    p->odom_.header().frame_id(config.odom_frame);
    p->odom_.child_frame_id(config.base_frame);
    if (!config.tf_topic.empty()) {
      VOXTRAV_RETURN_IF_ERROR(TfWriter::Create(participant, config.tf_topic,
                                               dds::QosKind::kSensorData, &p->tf_writer_));
      p->tf_.transforms().resize(1 + p->sensors_.size());
      p->tf_.transforms()[0].header().frame_id(config.odom_frame);
      p->tf_.transforms()[0].child_frame_id(config.base_frame);
      for (std::size_t i = 0; i < p->sensors_.size(); ++i) {
        geometry_msgs::msg::TransformStamped& t = p->tf_.transforms()[1 + i];
        t.header().frame_id(config.base_frame);
        t.child_frame_id(p->sensors_[i]->mount.frame_id);
        codecs::EncodeTransform(p->sensors_[i]->mount.T_base_sensor, &t.transform());
      }
    }
    *out = std::move(p);
    return Status::Ok();
  }

  // One cycle: simulates and packs sweep k (k = 0 on the first call, which starts the clock),
  // waits for its end on the wall clock (checking `stop` every 50 ms), then writes every cloud,
  // the odometry and /tf. Fails if a sweep cannot be simulated or packed.
  Status PublishNext(const std::atomic<bool>& stop, SweepCycle* cycle) {
    if (next_ == 0) {
      start_stamp_ns_ = config_.start_stamp_ns != 0 ? config_.start_stamp_ns : SystemNowNs();
      start_wall_ = std::chrono::steady_clock::now();
    }
    SweepCycle c;
    c.index = next_;
    const double rate = config_.rate_hz;
    const double t_start = static_cast<double>(c.index) / rate;  // trajectory time, s
    c.stamp_ns = start_stamp_ns_ + static_cast<std::int64_t>(c.index) * period_ns_;
    c.end_stamp_ns = c.stamp_ns + period_ns_;
    const std::uint64_t seed = config_.seed + (config_.new_seed_per_sweep ? c.index : 0);
    const auto sim_begin = std::chrono::steady_clock::now();
    for (auto& sensor : sensors_) {
      Status s = config_.threads > 1
                     ? SimulateSweepParallel(scene_, trajectory_, sensor->mount, t_start, seed,
                                             config_.threads, &sensor->sweep)
                     : SimulateSweep(scene_, trajectory_, sensor->mount, t_start, seed,
                                     &sensor->sweep);
      if (!s.ok()) return Status::Error(s.code(), "{} sweep: {}", sensor->mount.name, s.message());
      // From trajectory time to ROS (system clock) time.
      const double t_abs = static_cast<double>(c.stamp_ns) * 1e-9;
      const double offset = t_abs - t_start;
      for (LidarPoint& p : sensor->sweep.points) p.timestamp += offset;
      sensor->sweep.t_start = t_abs;
      s = PackPointCloud2(sensor->sweep, sensor->mount.frame_id, sensor->msg);
      if (!s.ok()) return Status::Error(s.code(), "{} pack: {}", sensor->mount.name, s.message());
      c.returns += sensor->sweep.returns;
    }
    c.sim_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() -
                                                         sim_begin)
                   .count();

    const auto due = start_wall_ + std::chrono::nanoseconds(static_cast<std::int64_t>(
                                       static_cast<double>(c.index + 1) *
                                       static_cast<double>(period_ns_) / config_.real_time_factor));
    if (std::chrono::steady_clock::now() > due) {
      c.overrun = true;
    } else {
      while (!stop.load() && std::chrono::steady_clock::now() < due) {
        std::this_thread::sleep_until(std::min(due, std::chrono::steady_clock::now() +
                                                        std::chrono::milliseconds(50)));
      }
    }
    if (stop.load()) {
      c.stopped = true;
      *cycle = c;
      return Status::Ok();
    }
    c.written_wall_ns = SystemNowNs();
    for (auto& sensor : sensors_) sensor->writer->Write(sensor->msg);

    const double t_end = static_cast<double>(c.index + 1) / rate;
    c.T_odom_base = trajectory_.T_world_base(t_end);
    const Eigen::Matrix3d R_base_odom = c.T_odom_base.rotation().transpose();
    const Eigen::Vector3d v_base = R_base_odom * trajectory_.LinearVelocityWorld(t_end);
    const Eigen::Vector3d w_base = R_base_odom * trajectory_.AngularVelocityWorld(t_end);
    codecs::StampFromNs(c.end_stamp_ns, &odom_.header().stamp());
    codecs::EncodePose(c.T_odom_base, &odom_.pose().pose());
    codecs::EncodeVector3(v_base, &odom_.twist().twist().linear());
    codecs::EncodeVector3(w_base, &odom_.twist().twist().angular());
    odom_writer_->Write(odom_);
    if (tf_writer_ != nullptr) {
      codecs::EncodeTransform(c.T_odom_base, &tf_.transforms()[0].transform());
      for (auto& t : tf_.transforms()) codecs::StampFromNs(c.end_stamp_ns, &t.header().stamp());
      tf_writer_->Write(tf_);
    }
    ++next_;
    *cycle = c;
    return Status::Ok();
  }

  std::size_t sensor_count() const noexcept { return sensors_.size(); }
  const LidarMount& mount(std::size_t i) const noexcept { return sensors_[i]->mount; }
  // What the last PublishNext() wrote, for recording it (voxtrav-lidar-sim --record): sensor i's
  // cloud and its ROS topic, the odometry, and /tf (null without a tf topic). The messages are
  // valid until the next PublishNext(); before the first they hold no sweep.
  const sensor_msgs::msg::PointCloud2& cloud(std::size_t i) const noexcept {
    return sensors_[i]->msg;
  }
  const std::string& cloud_topic(std::size_t i) const noexcept { return sensors_[i]->topic; }
  const nav_msgs::msg::Odometry& odometry() const noexcept { return odom_; }
  const tf2_msgs::msg::TFMessage* tf() const noexcept {
    return tf_writer_ != nullptr ? &tf_ : nullptr;
  }
  // Readers matched on sensor i's cloud writer right now.
  int cloud_matched(std::size_t i) const { return sensors_[i]->writer->matched(); }
  // Fewest readers matched on any writer (clouds, odometry, /tf) right now.
  int min_matched() const {
    int m = odom_writer_->matched();
    for (const auto& sensor : sensors_) m = std::min(m, sensor->writer->matched());
    if (tf_writer_ != nullptr) m = std::min(m, tf_writer_->matched());
    return m;
  }
  // Set-up: waits until every cloud writer has `count` readers or the timeout passed; returns
  // the topics still without them (empty: all matched).
  std::vector<std::string> WaitForCloudReaders(int count, std::chrono::milliseconds timeout) const {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    std::vector<std::string> missing;
    for (const auto& sensor : sensors_) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (!sensor->writer->WaitForMatched(count, std::max(left, std::chrono::milliseconds(0)))) {
        missing.push_back(sensor->writer->topic_name());
      }
    }
    return missing;
  }

 private:
  struct Sensor {
    LidarMount mount;
    std::string topic;  // ROS name of the cloud topic
    SweepOutput sweep;
    sensor_msgs::msg::PointCloud2 msg;
    std::unique_ptr<CloudWriter> writer;
  };

  SweepPublisher(const Scene& scene, const Trajectory& trajectory, const SweepPublisherConfig& config)
      : scene_(scene),
        trajectory_(trajectory),
        config_(config),
        period_ns_(static_cast<std::int64_t>(std::llround(1e9 / config.rate_hz))) {}

  static std::int64_t SystemNowNs() noexcept {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::system_clock::now().time_since_epoch())
        .count();
  }

  const Scene& scene_;
  const Trajectory& trajectory_;
  SweepPublisherConfig config_;
  std::int64_t period_ns_;
  std::vector<std::unique_ptr<Sensor>> sensors_;
  std::unique_ptr<OdomWriter> odom_writer_;
  std::unique_ptr<TfWriter> tf_writer_;
  nav_msgs::msg::Odometry odom_;
  tf2_msgs::msg::TFMessage tf_;
  std::uint64_t next_ = 0;
  std::int64_t start_stamp_ns_ = 0;
  std::chrono::steady_clock::time_point start_wall_;
};

}  // namespace voxtrav::sim

// ReplayDriver: the daemon's stages driven on message time, one message at a time, for replaying
// recorded inputs (a ROS 2 bag: replay/, voxtrav-replay). Same configuration, same stage objects
// and the same per-message work as the daemon's threads (pipeline.hpp), but deterministic: the
// output depends only on the messages, their times and their order, never on a clock or on thread
// scheduling.
//
// Theory of operation (message time)
//   - Message time: every input comes with a time in ns (the bag's log time: when the recorder
//     received it). The driver's clock `now` is the latest time offered (times are expected in
//     non-decreasing order, as bag readers yield them; an earlier one does not move `now` back).
//     Nothing in the path reads a clock: the SweepAssembler's sensor_timeout_ms and pose.wait_ms
//     run on `now` against each cloud's own message time (the daemon passes MonotonicNs and the
//     DDS receive time instead), pose lookups, gaps and clock jumps use the messages' stamps (as
//     in the daemon), and temporal fusion ages by the windows' pose stamps (as in the daemon).
//   - Inputs are picked as the daemon subscribes them (Route): each sensors[].topic
//     (sensor_msgs/msg/PointCloud2), pose.topic (nav_msgs/msg/Odometry) for pose.source odom, and
//     tf.topic / tf.static_topic (tf2_msgs/msg/TFMessage) when tf.enabled, and
//     robot.joint_states_topic (sensor_msgs/msg/JointState) when the assembler has the moving self
//     filter (a URDF with collision bodies on moving joints). Offer() deserializes
//     the CDR bytes with the same exception-safe types as the daemon's DDS readers
//     (dds::SafePubSubType); bytes that do not decode are counted per input, never fatal.
//   - Each message is handled whole before the next, in the order the daemon's assemble thread
//     handles a loop. First `now` moves to the message's time and the pump runs, so what fell due
//     in between (a sweep whose sensor_timeout_ms or pose.wait_ms ran out) is emitted with the
//     state as of before the message, as the daemon, which polls its timeouts every few ms, emits
//     it before the next message arrives. Then a pose, transform or joint state goes into the
//     PoseBuffer / TransformBuffer / JointStateBuffer, a cloud into its sensor's queue (rings.cloud deep, as the daemon's intake
//     ring), and the pump runs again. The pump: every sensor whose assembler slot is free takes
//     its oldest queued cloud (SweepAssembler::Offer with the cloud's message time as receive
//     time) and TryAssemble(now) runs, until neither makes progress. Every assembled sweep goes at
//     once through MapStage (integration with map.threads threads, identical to one thread),
//     InferenceStage, the Postprocessor (fusion, islands) and the RiskEncoder to the sink.
//   - No drops (the daemon drops the oldest on every ring when a stage falls behind; a replay
//     waits instead): every window is inferred (the daemon's infer thread takes only the newest),
//     and a cloud arriving while its sensor's queue is full does not push one out: the earliest
//     pending sweep is assembled at once, as if its timeouts had passed (counted as
//     forced_sweeps, a WARN in the diagnostics), until the queue has room. With the daemon's
//     defaults this needs more than rings.cloud clouds of one sensor within about 150 ms of
//     message time.
//   - End of input (Finish): message time advances by max(sensor_timeout_ms, pose.wait_ms), as
//     for a daemon left running without input, so every pending sweep is emitted (or dropped) by
//     the same rules; then a last diagnostics message.
//   - Diagnostics on message time: a DiagnosticArray like the daemon's (same keys where they
//     apply) at the first message at or past each diagnostics_period_s boundary of message time
//     (counted from the first message), stamped with that boundary, and one at the end. Only
//     message-time quantities go in (counters, rates per message-time second, silence in message
//     time): the daemon's wall-clock latencies (<stage>_ms_*) would make two replays differ, so
//     they are not computed; the caller measures throughput around the driver.
//   - Outputs: ReplaySink::OnRisk gets the risk PointCloud2 and the native RiskMap of every frame,
//     exactly as the daemon writes them (the RiskMap index counts frames published before it), at
//     the message time the sweep was assembled at.
//
// Load -> Plan -> Run: Create() validates the configuration, loads the model and plans every
// stage, queue slot, message and the diagnostics (allocates). Offer() and Finish() run the stages
// and never allocate in voxtrav code (a cloud larger than sensors[].max_points x 48 bytes grows
// its slot once, as in the daemon's rings; the sink is the caller's), never lock and never throw.
// Thread-safety: one thread calls everything; the map's worker threads (map.threads - 1) are
// internal to MapStage. counters() and the stage counters are plain reads on that thread.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/input/scan_assembly.hpp"
#include "voxtrav/runtime/pipeline/stages.hpp"

namespace sensor_msgs::msg {
class PointCloud2;
}  // namespace sensor_msgs::msg
namespace voxtrav_msgs::msg {
class RiskMap;
}  // namespace voxtrav_msgs::msg
namespace diagnostic_msgs::msg {
class DiagnosticArray;
}  // namespace diagnostic_msgs::msg

namespace voxtrav::pipeline {

// What an input topic is to the pipeline.
enum class InputKind : std::uint8_t { kCloud = 0, kOdometry, kTf, kTfStatic, kJointState };

struct InputRoute {
  InputKind kind = InputKind::kCloud;
  std::size_t sensor = 0;  // kCloud: index into PipelineConfig::sensors
};

// Where the driver's outputs go. Called on the driver's thread, from inside Offer() / Finish();
// the messages are the driver's and valid only during the call. A non-OK Status (e.g. an output
// file that cannot be written) stops the replay: Offer() / Finish() return it.
class ReplaySink {
 public:
  virtual ~ReplaySink() = default;
  // One frame, at message time time_ns: the risk cloud, and the native risk map (nullptr when
  // outputs.native_risk_topic is empty, or the frame has more voxels than a RiskMap holds, which
  // is counted as native_risk_map_skipped as in the daemon).
  virtual Status OnRisk(std::int64_t time_ns, const sensor_msgs::msg::PointCloud2& cloud,
                        const voxtrav_msgs::msg::RiskMap* native) = 0;
  // One diagnostics message, stamped time_ns (message time).
  virtual Status OnDiagnostics(std::int64_t time_ns,
                               const diagnostic_msgs::msg::DiagnosticArray& diagnostics) = 0;
};

// Counters of the driver itself (the stages keep theirs: assembler().counters(), ...).
struct ReplayCounters {
  std::uint64_t messages = 0;  // inputs offered
  std::array<std::uint64_t, kMaxSensors> undecodable_clouds{};
  std::uint64_t undecodable_poses = 0;  // odometry, or /tf when pose.source tf
  std::uint64_t undecodable_tf = 0;     // /tf and /tf_static (tf.enabled)
  std::uint64_t undecodable_joint_states = 0;  // robot.joint_states_topic (moving self filter)
  std::uint64_t poses_received = 0;     // as the daemon's poses_received
  std::uint64_t poses_rejected = 0;
  std::uint64_t forced_sweeps = 0;  // assembled early because a cloud queue was full
  std::uint64_t map_errors = 0;
  std::uint64_t inference_errors = 0;
  std::uint64_t risk_maps = 0;  // frames handed to the sink
  std::uint64_t native_skipped = 0;
  std::uint64_t fusion_overflow = 0;
  std::uint64_t islands_removed = 0;
  std::uint64_t islands_no_seed = 0;
  std::uint64_t diagnostics = 0;  // diagnostics messages handed to the sink
};

class ReplayDriver {
 public:
  // Load + Plan: validates `config`, loads the model, plans every stage and buffer. The map
  // integrates with `map_threads` threads (0: config.map.threads) but its brick pool is planned
  // for config.map.threads (MapConfig::budget_threads), as the daemon's, so the output does not
  // depend on map_threads. Refuses map.load_shedding with more than one thread (its result
  // depends on scheduling). Errors name the file and the reason, as Pipeline::Create's.
  // Allocates.
  [[nodiscard]] static Status Create(const PipelineConfig& config, int map_threads,
                                     std::unique_ptr<ReplayDriver>* out);
  ~ReplayDriver();
  ReplayDriver(const ReplayDriver&) = delete;
  ReplayDriver& operator=(const ReplayDriver&) = delete;

  // Whether the topic `name` of ROS 2 type `ros2_type` (e.g. "sensor_msgs/msg/PointCloud2") is
  // one of the inputs (see the header comment): *is_input, and *route when it is. kInvalidArgument
  // naming the topic, its type and the key when the configuration reads that topic as another
  // type. Never allocates on success.
  [[nodiscard]] Status Route(std::string_view name, std::string_view ros2_type, bool* is_input,
                             InputRoute* route) const;

  // One input message: `cdr` (size bytes, CDR with its 4-byte encapsulation header, not kept) at
  // message time time_ns, then every stage it makes due; outputs go to `sink`. Returns the sink's
  // first error, else OK (bad input is counted, not an error). Never allocates (see above).
  [[nodiscard]] Status Offer(const InputRoute& route, std::int64_t time_ns, const std::uint8_t* cdr,
                             std::size_t size, ReplaySink* sink) noexcept;

  // End of input (see the header comment): flushes every pending sweep, writes the last
  // diagnostics. Call once, after the last Offer. Never allocates.
  [[nodiscard]] Status Finish(ReplaySink* sink) noexcept;

  // The message time the driver has reached (0 before the first message).
  std::int64_t now_ns() const noexcept;
  const ReplayCounters& counters() const noexcept;
  const PipelineConfig& config() const noexcept;
  const input::SweepAssembler& assembler() const noexcept;
  const ModelIdentity& model() const noexcept;
  const std::vector<std::string>& channel_names() const noexcept;

  struct Impl;

 private:
  explicit ReplayDriver(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace voxtrav::pipeline

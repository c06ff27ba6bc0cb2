// BagReplay: a recorded ROS 2 bag (any storage voxtrav::bag reads: MCAP, .db3, a rosbag2
// directory) through the daemon's pipeline on message time (voxtrav/runtime/pipeline/
// replay_driver.hpp), with the risk maps and diagnostics written to an MCAP file.
//
// Theory of operation
//   Open (Load + Plan): opens the bag (every refusal names the file and the record or row), reads
//   its topics and routes them by the daemon's configuration keys (ReplayDriver::Route: the
//   sensors' cloud topics, pose.topic, tf.topic / tf.static_topic); an input topic of another type
//   or serialization is refused, and so is a bag without any configured cloud topic or without
//   the pose source (pose.topic for pose.source odom, tf.topic for tf). Creates the driver (the
//   model, the map and every buffer) and, with an output path, the MCAP writer and its channels,
//   in a fixed order: the risk PointCloud2 (outputs.risk_topic), the native RiskMap
//   (outputs.native_risk_topic, when set), the DiagnosticArray (outputs.diagnostics_topic), each
//   with its ros2msg schema (voxtrav::bag's built-in definitions) and the daemon's output QoS as
//   offered_qos_profiles; then, with record_inputs, one channel per topic of the bag in the bag's
//   order (the built-in definition when there is one, else the bag's own, else no schema), except
//   topics named like an output (a bag recorded beside a live daemon holds its /voxtrav/risk).
//   Run: takes the bag's messages in log-time order; copies each one to the output (record_inputs,
//   unchanged: same bytes, log and publish time) and offers the routed ones to the driver at
//   message time = log time; the driver writes each risk frame (both topics, log time = publish
//   time = the message time it was produced at) and each diagnostics message through the sink.
//   At the end (or on `stop`) the driver is finished and the file closed with its summary.
//   Pacing: rate 0 runs as fast as the pipeline goes (nothing is ever dropped: the driver waits
//   instead, replay_driver.hpp); rate x > 0 offers each message no earlier than x times real time
//   after the first (monotonic clock, used only to wait; the output does not depend on it).
//   Determinism: the output bytes depend only on the bag's messages, the configuration and the
//   model: two runs, with any map.threads, write identical files (McapWriter writes the same bytes
//   for the same calls).
//   Errors: a bag error during Run (a corrupt chunk found when it is decompressed) or an output
//   write error stops the run and returns the reason; the incomplete output file is deleted.
//
// Allocation: Open allocates; Run allocates only in the bag reader (a chunk larger than any
// before) and the MCAP writer (chunk buffers, a message larger than any before); the driver's
// stages do not. Thread-safety: one thread at a time.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "voxtrav/bag/mcap_writer.hpp"
#include "voxtrav/bag/message.hpp"
#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/pipeline/replay_driver.hpp"

namespace voxtrav::replay {

struct ReplayOptions {
  std::string bag_path;
  std::string out_path;  // the output MCAP file (created, truncated); empty: no output file
  // 0: as fast as possible; x > 0: x times real time (1: real time; 2: twice as fast).
  double rate = 0.0;
  bool record_inputs = false;  // also copy the bag's messages into the output
  bag::McapCompression compression = bag::McapCompression::kZstd;
  bag::ReaderOptions reader;
};

// How one topic of the bag is used.
struct TopicUse {
  std::string name;
  std::string type;
  bool input = false;          // offered to the pipeline
  bool copied = false;         // copied to the output (record_inputs)
  std::uint64_t messages = 0;  // read in Run
};

struct ReplayResult {
  std::uint64_t messages = 0;  // read from the bag
  std::uint64_t inputs = 0;    // offered to the pipeline
  std::uint64_t sweeps = 0;    // assembled with at least one ray
  std::uint64_t risk_maps = 0;
  std::uint64_t diagnostics = 0;
  std::int64_t first_ns = 0;  // log time of the first and last message read
  std::int64_t last_ns = 0;
  double wall_s = 0.0;   // Run's duration (monotonic clock)
  bool stopped = false;  // ended by `stop` before the end of the bag
};

class BagReplay {
 public:
  // Load + Plan (see the header comment) around `driver`, created by ReplayDriver::Create from
  // the daemon's configuration (LoadConfigFile + overrides; map.threads sets the map's integration
  // threads), which fails first on a bad configuration or model. Takes ownership of the driver.
  // Errors name the bag (file, record) or the topic and configuration key. Allocates.
  [[nodiscard]] static Status Open(const ReplayOptions& options,
                                   std::unique_ptr<pipeline::ReplayDriver> driver,
                                   std::unique_ptr<BagReplay>* out);
  ~BagReplay();
  BagReplay(const BagReplay&) = delete;
  BagReplay& operator=(const BagReplay&) = delete;

  // Replays the whole bag (until `stop`, if not null, becomes true; the output is then finished
  // as at the end). Once per object.
  [[nodiscard]] Status Run(const std::atomic<bool>* stop, ReplayResult* result);

  // Every topic of the bag, in the bag's order. Messages counted by Run.
  const std::vector<TopicUse>& topics() const;
  // Configured inputs the bag does not have (a sensor's cloud topic, tf.static_topic, ...): not
  // an error, the pipeline runs without them as the daemon would.
  const std::vector<std::string>& missing_inputs() const;
  const pipeline::ReplayDriver& driver() const;

  struct Impl;

 private:
  explicit BagReplay(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace voxtrav::replay

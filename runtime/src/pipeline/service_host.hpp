// ServiceHost: the voxtrav daemon's ROS 2 services (std_srvs/Trigger, wire-compatible with
// rmw_fastrtps: dds/service.hpp), served on their own non-real-time thread `vt-service`.
//
//   services.reset (/voxtrav/reset)        Pipeline::Reset: the map and the fused risk cleared at
//                                          the stage threads' safe points; the reply names the
//                                          bricks freed.
//   services.save_map (/voxtrav/save_map)  Pipeline::Snapshot, then on this thread: the map as
//                                          OctoMap .bt and the last risk map as PLY (snapshot.hpp),
//                                          written atomically into services.save_directory
//                                          (created when missing) as voxtrav_<UTC time>_<n>.bt and
//                                          voxtrav_<UTC time>_<n>_risk.ply; the reply's message
//                                          names both paths (or why nothing was written).
//
// Theory of operation
//   The thread waits on a WaitSet holding both request readers' data-available conditions and a
//   stop guard (at most 200 ms, to notice Stop), takes every pending request and answers each in
//   turn, so requests are served one at a time in arrival order per service. The pipeline's stage
//   threads are never blocked: a request only posts a generation number the stages acknowledge
//   at their next safe point (pipeline.hpp), and this thread polls for the acknowledgement with a
//   timeout (kAckTimeout), replying with the failure's reason if it does not come. Everything that
//   allocates or touches files (reply strings, encoding, writing) happens here.
//   A request that does not decode is dropped at the DDS boundary and counted (undecodable()),
//   never fatal, and gets no reply (its identity is not known).
//
// Thread-safety: Create/Stop from the pipeline's control thread; counters from any thread.
#pragma once

#include <fastdds/dds/core/condition/GuardCondition.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "std_srvs/srv/TriggerPubSubTypes.h"
#include "voxtrav/common/status.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/service.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"

namespace voxtrav::pipeline {

class Pipeline;

class ServiceHost {
 public:
  using TriggerServer =
      dds::ServiceServer<std_srvs::srv::Trigger_RequestPubSubType, std_srvs::srv::Trigger_ResponsePubSubType>;

  // How long a request waits for the stage threads' acknowledgement.
  static constexpr std::chrono::milliseconds kAckTimeout{2000};
  // How long a reply waits for the requester's reply reader to match (dds/service.hpp).
  static constexpr std::chrono::milliseconds kReplyMatchTimeout{500};

  // Creates both services on `participant` and starts the thread. `pipeline` and `participant`
  // must outlive the host. Allocates.
  static Status Create(Pipeline& pipeline, dds::Participant& participant,
                       const PipelineConfig& config, std::unique_ptr<ServiceHost>* out);
  ~ServiceHost();
  ServiceHost(const ServiceHost&) = delete;
  ServiceHost& operator=(const ServiceHost&) = delete;

  // Joins the thread (a request being served is finished first). Idempotent.
  void Stop();

  // Counters (any thread).
  std::uint64_t requests() const noexcept { return reset_->requests() + save_->requests(); }
  std::uint64_t undecodable() const noexcept {
    return reset_->undecodable() + save_->undecodable();
  }
  std::uint64_t failures() const noexcept { return failures_.load(std::memory_order_relaxed); }
  std::uint64_t saves() const noexcept { return saves_.load(std::memory_order_relaxed); }

 private:
  ServiceHost() = default;
  void Loop();
  // Runs `work` (ResetMap or Save) and fills *response from its result: success and the message
  // on success, else the reason; logged under `service`. Every exception (formatting, strings,
  // std::filesystem) becomes a failed reply, never escapes. Allocates (this thread only).
  void Answer(const std::string& service, Status (ServiceHost::*work)(std::string*),
              std_srvs::srv::Trigger_Response* response) noexcept;
  // Pipeline::Reset; the reply's message (the bricks freed) on success.
  Status ResetMap(std::string* message);
  // Writes the snapshots' files; the reply's message on success.
  Status Save(std::string* message);

  Pipeline* pipeline_ = nullptr;
  PipelineConfig config_;
  std::unique_ptr<TriggerServer> reset_;
  std::unique_ptr<TriggerServer> save_;
  eprosima::fastdds::dds::WaitSet waitset_;
  eprosima::fastdds::dds::GuardCondition stop_;
  std::atomic<bool> running_{true};
  std::thread thread_;
  std::atomic<std::uint64_t> failures_{0};  // replies with success = false
  std::atomic<std::uint64_t> saves_{0};     // save_map calls that wrote the map
};

}  // namespace voxtrav::pipeline

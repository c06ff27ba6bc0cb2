#include "service_host.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <ctime>
#include <exception>
#include <filesystem>
#include <system_error>

#include "voxtrav/common/clock.hpp"
#include "voxtrav/runtime/pipeline/pipeline.hpp"
#include "voxtrav/runtime/pipeline/snapshot.hpp"

namespace voxtrav::pipeline {

Status ServiceHost::Create(Pipeline& pipeline, dds::Participant& participant,
                           const PipelineConfig& config, std::unique_ptr<ServiceHost>* out) {
  std::unique_ptr<ServiceHost> h(new ServiceHost());
  h->pipeline_ = &pipeline;
  h->config_ = config;
  VOXTRAV_RETURN_IF_ERROR(TriggerServer::Create(participant, config.services.reset, &h->reset_)
                              .WithContext("services.reset"));
  VOXTRAV_RETURN_IF_ERROR(TriggerServer::Create(participant, config.services.save_map, &h->save_)
                              .WithContext("services.save_map"));
  h->waitset_.attach_condition(h->reset_->request_condition());
  h->waitset_.attach_condition(h->save_->request_condition());
  h->waitset_.attach_condition(h->stop_);
  h->thread_ = std::thread([raw = h.get()] {
    pthread_setname_np(pthread_self(), "vt-service");
    raw->Loop();
  });
  *out = std::move(h);
  return Status::Ok();
}

ServiceHost::~ServiceHost() {
  Stop();
  if (reset_) (void)waitset_.detach_condition(reset_->request_condition());
  if (save_) (void)waitset_.detach_condition(save_->request_condition());
  (void)waitset_.detach_condition(stop_);
}

void ServiceHost::Stop() {
  if (thread_.joinable()) {
    running_.store(false, std::memory_order_release);
    stop_.set_trigger_value(true);
    thread_.join();
  }
}

void ServiceHost::Loop() {
  eprosima::fastdds::dds::ConditionSeq triggered;
  const eprosima::fastrtps::Duration_t period(0, 200000000);
  std_srvs::srv::Trigger_Request request;
  std_srvs::srv::Trigger_Response response;
  dds::SampleIdentity reply_to;
  while (running_.load(std::memory_order_acquire)) {
    (void)waitset_.wait(triggered, period);
    for (TriggerServer* server : {reset_.get(), save_.get()}) {
      while (running_.load(std::memory_order_acquire) && server->Take(&request, &reply_to)) {
        // The request's single member carries nothing (rosidl's placeholder for an empty request).
        if (server == reset_.get()) {
          Answer(config_.services.reset, &ServiceHost::ResetMap, &response);
        } else {
          Answer(config_.services.save_map, &ServiceHost::Save, &response);
        }
        if (!response.success()) failures_.fetch_add(1, std::memory_order_relaxed);
        if (!server->Reply(reply_to, response, kReplyMatchTimeout)) {
          spdlog::warn("voxtrav: {}: the reply could not be written", server->name());
        }
      }
    }
  }
}

void ServiceHost::Answer(const std::string& service, Status (ServiceHost::*work)(std::string*),
                         std_srvs::srv::Trigger_Response* response) noexcept {
  try {
    std::string message;
    Status s;
    try {
      s = (this->*work)(&message);
    } catch (const std::exception& e) {  // std::filesystem, strings: out of memory and the like
      s = Status::Error(StatusCode::kInternal, "{}: {}", service, e.what());
    }
    response->success(s.ok());
    response->message(s.ok() ? message : std::string(s.message()));
    if (s.ok()) {
      if (work == &ServiceHost::Save) saves_.fetch_add(1, std::memory_order_relaxed);
      spdlog::info("voxtrav: {}: {}", service, message);
    } else {
      spdlog::warn("voxtrav: {}: {}", service, s.message());
    }
  } catch (...) {  // the reply itself could not be built: a failure without text (no allocation)
    response->success(false);
    response->message().clear();
  }
}

Status ServiceHost::ResetMap(std::string* message) {
  std::uint64_t bricks = 0;
  VOXTRAV_RETURN_IF_ERROR(pipeline_->Reset(kAckTimeout, &bricks));
  *message = fmt::format("map and fused risk cleared ({} map bricks freed)", bricks);
  return Status::Ok();
}

Status ServiceHost::Save(std::string* message) {
  const MapSnapshot* map = nullptr;
  const RiskSnapshot* risk = nullptr;
  bool risk_valid = false;
  VOXTRAV_RETURN_IF_ERROR(pipeline_->Snapshot(kAckTimeout, &map, &risk, &risk_valid));

  const std::string& dir = config_.services.save_directory;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    return Status::Error(StatusCode::kIoError,
                         "cannot create services.save_directory '{}': {}", dir, ec.message());
  }
  // voxtrav_<UTC time>_<n>: n counts this run's saves, so two saves within a second differ.
  const std::int64_t now_ns = WallClockNs();
  const std::time_t secs = static_cast<std::time_t>(now_ns / 1000000000);
  std::tm utc{};
  gmtime_r(&secs, &utc);
  char stamp[32];
  std::strftime(stamp, sizeof(stamp), "%Y%m%dT%H%M%SZ", &utc);
  const std::string stem = fmt::format("{}/voxtrav_{}_{}", dir, stamp,
                                       saves_.load(std::memory_order_relaxed) + 1);

  std::string bytes;
  OctomapBtStats bt;
  VOXTRAV_RETURN_IF_ERROR(EncodeOctomapBt(*map, &bytes, &bt));
  const std::string bt_path = stem + ".bt";
  VOXTRAV_RETURN_IF_ERROR(WriteFileAtomically(bt_path, bytes));
  *message = fmt::format("map {} ({} voxels, {} occupied, {} nodes)", bt_path, bt.voxels,
                         map->occupied_voxels(), bt.nodes);
  if (bt.voxels_outside != 0) {
    *message += fmt::format(" [{} voxels outside OctoMap's key range not written]",
                            bt.voxels_outside);
  }
  if (!risk_valid) {
    *message += "; risk map: none published since start or the last reset, no PLY written";
    return Status::Ok();
  }
  VOXTRAV_RETURN_IF_ERROR(
      EncodeRiskPly(*risk, pipeline_->channel_names(), config_.odom_frame, &bytes));
  const std::string ply_path = stem + "_risk.ply";
  VOXTRAV_RETURN_IF_ERROR(WriteFileAtomically(ply_path, bytes));
  *message += fmt::format("; risk map {} ({} voxels)", ply_path, risk->size());
  return Status::Ok();
}

}  // namespace voxtrav::pipeline

// Configuration reload (the daemon's SIGHUP): which keys of a re-read configuration the running
// pipeline takes over and which need a restart.
//
// Applied while running (Pipeline::ApplySettings, and spdlog for log.level):
//   postprocess.fusion.{enabled, time_constant_s, max_weight, max_age_s}
//     (enabled true only if fusion was on at start: its table is planned then)
//   postprocess.islands.{enabled, traversable_risk, seed_radius_m, seed_below_m}
//   outputs.diagnostics_period_s
//   log.level
// Every other key needs a restart: it sizes a buffer planned at start (map.*, rings.*,
// sensors[].max_points, postprocess.fusion.capacity, model.*), names a DDS entity created at start
// (topics, services, dds.*), or is read by a stage that has no safe hand-over for it (frames, pose,
// robot, assembly). Such a key is reported with its running and its new value and left unchanged.
//
// Allocation: builds strings; for the control thread, never a stage thread. Thread-safety: pure.
#pragma once

#include <string>
#include <vector>

#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/pipeline/pipeline.hpp"

namespace voxtrav::pipeline {

struct ReloadPlan {
  RuntimeSettings settings;           // what to hand to Pipeline::ApplySettings
  std::vector<std::string> applied;   // e.g. "postprocess.fusion.enabled (true -> false)"
  std::vector<std::string> restart;   // e.g. "map.memory_budget_mb (40 -> 80)": left unchanged
  bool log_level_changed = false;     // log.level is in `applied`
};

// Compares `running` (what the daemon runs: its start configuration with earlier reloads applied)
// with `next` (the re-read, validated file with the command-line overrides applied).
// `fusion_planned`: Pipeline::fusion_planned().
ReloadPlan PlanReload(const PipelineConfig& running, const PipelineConfig& next,
                      bool fusion_planned);

// Copies the keys `plan` applied from `next` into *running (what the daemon now runs).
void CommitReload(const ReloadPlan& plan, const PipelineConfig& next, PipelineConfig* running);

}  // namespace voxtrav::pipeline

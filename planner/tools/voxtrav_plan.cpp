// voxtrav-plan: plans paths over voxtrav's risk maps and publishes them as nav_msgs/Path.
//
//   in:  the risk map, voxtrav_msgs/RiskMap on /voxtrav/risk_map (default) or the risk PointCloud2
//        on /voxtrav/risk (--cloud); reliable, keep last 10, volatile readers.
//        goals: geometry_msgs/PoseStamped on --goal-topic (default /goal_pose, reliable reader, as
//        RViz's goal tool publishes) and/or a fixed --goal X Y Z (metres, map frame).
//   out: nav_msgs/Path on --path-topic (default /voxtrav/path; reliable, keep last 1): frame and
//        stamp of the map, poses at voxel centres, orientation along the path. A failed plan
//        publishes an empty path, so followers never keep a stale one.
// The active goal is the fixed --goal until a goal message arrives; the newest goal message then
// wins. A plan is made for every new map (when a goal is active) and at once for every goal
// message (when a map is there). One line per plan: length, cost, voxels, expanded, ms.
// Start: --start X Y Z, else the ground below the map's base pose (a PointCloud2 map has none, so
// --cloud needs --start).
// Exit code: 0 if at least one path was planned, 1 if none, 2 on a set-up error.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "geometry_msgs/msg/PoseStampedPubSubTypes.h"
#include "nav_msgs/msg/PathPubSubTypes.h"
#include "voxtrav/client/risk_map.hpp"
#include "voxtrav/client/risk_map_subscriber.hpp"
#include "voxtrav/planner/path_message.hpp"
#include "voxtrav/planner/planner.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/publisher.hpp"
#include "voxtrav/dds/subscriber.hpp"

namespace {

using voxtrav::Status;
namespace client = voxtrav::client;
namespace planner = voxtrav::planner;
namespace vdds = voxtrav::dds;

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop.store(true); }

int Fail(const Status& s) {
  spdlog::error("{}", s.message());
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"voxtrav-plan: paths over voxtrav risk maps, published as nav_msgs/Path"};
  bool cloud = false;
  std::string risk_topic;
  std::string goal_topic = "/goal_pose";
  std::string path_topic = "/voxtrav/path";
  std::vector<float> fixed_goal;
  std::vector<float> fixed_start;
  planner::PlannerConfig config;
  double duration_s = 0.0;
  std::string transport = "profile";
  int domain = -1;
  float resolution_m = 0.1f;
  std::size_t max_voxels = client::kNativeMaxVoxels;
  app.add_flag("--cloud", cloud, "plan on the risk PointCloud2 instead of voxtrav_msgs/RiskMap");
  app.add_option("--topic", risk_topic, "risk map topic (default /voxtrav/risk_map, --cloud: /voxtrav/risk)");
  app.add_option("--goal-topic", goal_topic, "geometry_msgs/PoseStamped goals ('' = none)")
      ->capture_default_str();
  app.add_option("--path-topic", path_topic, "nav_msgs/Path output")->capture_default_str();
  app.add_option("--goal", fixed_goal, "fixed goal X Y Z (m, map frame)")->expected(3);
  app.add_option("--start", fixed_start, "start X Y Z (m, map frame); default: below the base")
      ->expected(3);
  app.add_option("--threshold", config.risk_threshold, "traversable iff min risk < this")
      ->capture_default_str();
  app.add_option("--lambda", config.lambda, "cost per unit of risk (m)")->capture_default_str();
  app.add_option("--start-radius", config.start_radius_m, "start search radius (m)")->capture_default_str();
  app.add_option("--goal-radius", config.goal_radius_m, "goal search radius (m)")->capture_default_str();
  app.add_option("--base-drop", config.base_drop_m, "how far below the base the ground may be (m)")
      ->capture_default_str();
  app.add_option("--duration", duration_s, "exit after this many seconds (0: until Ctrl-C)");
  app.add_option("--transport", transport, "profile | shm | udp")->capture_default_str();
  app.add_option("--domain", domain, "DDS domain (default: ROS_DOMAIN_ID or 0)");
  app.add_option("--resolution", resolution_m, "voxel size of a PointCloud2 risk map (m)")
      ->capture_default_str();
  app.add_option("--max-voxels", max_voxels, "largest map accepted")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (fixed_goal.empty() && goal_topic.empty()) {
    spdlog::error("no goal source: give --goal X Y Z and/or a --goal-topic");
    return 2;
  }

  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  vdds::ParticipantOptions options;
  options.name = "voxtrav_plan";
  options.domain_id = domain;
  if (const Status s = vdds::ParseTransport(transport, &options.transport); !s.ok()) {
    return Fail(s.WithContext("--transport"));
  }
  std::unique_ptr<vdds::Participant> participant;
  if (const Status s = vdds::Participant::Create(options, &participant); !s.ok()) return Fail(s);

  client::RiskMapSubscriberOptions sub_options;
  sub_options.type = cloud ? client::RiskTopicType::kCloud : client::RiskTopicType::kNative;
  sub_options.topic = risk_topic;
  sub_options.max_voxels = max_voxels;
  sub_options.cloud.resolution_m = resolution_m;
  std::unique_ptr<client::RiskMapSubscriber> risk_sub;
  if (const Status s = client::RiskMapSubscriber::Create(*participant, sub_options, &risk_sub); !s.ok()) {
    return Fail(s);
  }
  using GoalSub = vdds::Subscriber<geometry_msgs::msg::PoseStampedPubSubType>;
  std::unique_ptr<GoalSub> goal_sub;
  if (!goal_topic.empty()) {
    vdds::SubscriberOptions goal_options;
    goal_options.thread_name = "goal-take";
    if (const Status s = GoalSub::Create(*participant, goal_topic, vdds::QosKind::kReliable,
                                         goal_options, nullptr, &goal_sub);
        !s.ok()) {
      return Fail(s);
    }
  }
  using PathPub = vdds::Publisher<nav_msgs::msg::PathPubSubType>;
  std::unique_ptr<PathPub> path_pub;
  if (const Status s = PathPub::Create(*participant, path_topic, vdds::QosKind::kReliable, &path_pub);
      !s.ok()) {
    return Fail(s);
  }

  planner::Planner planner;
  if (const Status s = planner.Plan(max_voxels, config); !s.ok()) return Fail(s);
  client::RiskMap map;
  client::RiskMap scratch;
  if (const Status s = risk_sub->PlanMap(&map); !s.ok()) return Fail(s);
  if (const Status s = risk_sub->PlanMap(&scratch); !s.ok()) return Fail(s);
  nav_msgs::msg::Path path;
  planner::PlanPathMessage(4096, &path);

  bool has_map = false;
  bool has_goal = !fixed_goal.empty();
  Eigen::Vector3f goal = has_goal ? Eigen::Vector3f(fixed_goal[0], fixed_goal[1], fixed_goal[2])
                                  : Eigen::Vector3f::Zero();
  std::string goal_frame;  // "" = the map's frame
  const bool has_start = !fixed_start.empty();
  const Eigen::Vector3f start = has_start
                                    ? Eigen::Vector3f(fixed_start[0], fixed_start[1], fixed_start[2])
                                    : Eigen::Vector3f::Zero();
  std::uint64_t maps = 0;
  std::uint64_t plans = 0;
  std::uint64_t paths = 0;
  const auto t0 = std::chrono::steady_clock::now();
  spdlog::info("voxtrav-plan: risk map on {}, goals on {}{}, paths on {}", risk_sub->topic_name(),
               goal_sub ? goal_sub->topic_name() : std::string("(none)"),
               has_goal ? fmt::format(" + fixed ({:.2f}, {:.2f}, {:.2f})", goal.x(), goal.y(), goal.z())
                        : std::string(),
               path_pub->topic_name());

  while (!g_stop.load()) {
    if (duration_s > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() >= duration_s) {
      break;
    }
    risk_sub->WaitForData(std::chrono::milliseconds(20));
    bool replan = false;
    bool got = false;
    const Status ds = risk_sub->TakeNewest(&scratch, nullptr, &got);
    if (got && ds.ok()) {
      map.swap(scratch);
      has_map = true;
      ++maps;
      replan = true;
    } else if (got) {
      spdlog::warn("risk map rejected: {}", ds.message());
    }
    if (goal_sub) {
      while (auto* sample = goal_sub->Acquire()) {
        const auto& p = sample->msg.pose().position();
        goal = Eigen::Vector3f(static_cast<float>(p.x()), static_cast<float>(p.y()),
                               static_cast<float>(p.z()));
        goal_frame = sample->msg.header().frame_id();
        has_goal = true;
        replan = true;
        spdlog::info("goal ({:.2f}, {:.2f}, {:.2f}) in '{}'", goal.x(), goal.y(), goal.z(), goal_frame);
      }
    }
    if (!replan || !has_map || !has_goal) continue;

    ++plans;
    planner::PlanStats stats;
    planner::PlanError error = planner::PlanError::kNone;
    const char* reason = nullptr;  // set below when the plan fails
    Status s;
    const auto t = std::chrono::steady_clock::now();
    if (!goal_frame.empty() && goal_frame != map.frame_id()) {
      s = Status::Error(voxtrav::StatusCode::kInvalidArgument,
                        "goal frame '{}' is not the map frame '{}' (no tf here)", goal_frame,
                        map.frame_id());
      reason = "goal_frame";
    } else if (has_start) {
      s = planner.Run(map, start, goal, &stats, &error);
    } else {
      s = planner.RunFromBase(map, goal, &stats, &error);
    }
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
    const double yaw = map.base().known() ? static_cast<double>(map.base().yaw) : 0.0;
    if (s.ok()) {
      planner::FillPath(map, planner.waypoints(), &path, yaw);
      ++paths;
      fmt::print("plan {} map {}: length {:.3f} m  cost {:.3f}  voxels {}  expanded {}  {:.2f} ms\n",
                 plans, maps, stats.length_m, stats.cost, planner.waypoints().size(), stats.expanded, ms);
    } else {
      planner::FillPath(map, {}, &path, yaw);
      fmt::print("plan {} map {}: FAILED ({}) {}  expanded {}  {:.2f} ms\n", plans, maps,
                 reason != nullptr ? reason : planner::PlanErrorName(error), s.message(),
                 stats.expanded, ms);
    }
    std::fflush(stdout);
    path_pub->Write(path);
  }
  spdlog::info("voxtrav-plan: {} maps, {} plans, {} paths; undecodable samples: {} risk map{}", maps,
               plans, paths, risk_sub->undecodable(),
               goal_sub ? fmt::format(", {} goal", goal_sub->undecodable()) : std::string());
  return paths > 0 ? 0 : 1;
}

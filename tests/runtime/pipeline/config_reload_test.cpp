// SIGHUP reload planning (runtime/include/voxtrav/runtime/pipeline/config_reload.hpp): the keys
// that are safe at run time are applied with their values, every other changed key is named for a
// restart and left out of the settings, fusion cannot be switched on without its table, and every
// key of the shipped voxtrav.yaml is classified one way or the other (so a key added later cannot
// be silently ignored by a reload).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <functional>
#include <string>
#include <vector>

#include "voxtrav/runtime/pipeline/config_reload.hpp"
#include "voxtrav/runtime/pipeline/config_yaml.hpp"

namespace {

using voxtrav::pipeline::CommitReload;
using voxtrav::pipeline::ParseConfig;
using voxtrav::pipeline::PipelineConfig;
using voxtrav::pipeline::PlanReload;
using voxtrav::pipeline::ReloadPlan;

PipelineConfig Parsed(const std::string& yaml) {
  PipelineConfig c;
  const voxtrav::Status s = ParseConfig(yaml, &c);
  EXPECT_TRUE(s.ok()) << s.message() << "\n" << yaml;
  return c;
}

bool Names(const std::vector<std::string>& list, const std::string& key) {
  for (const std::string& e : list) {
    if (e.rfind(key + " (", 0) == 0) return true;
  }
  return false;
}

TEST(ConfigReload, UnchangedFileChangesNothing) {
  const PipelineConfig c = Parsed("");
  const ReloadPlan plan = PlanReload(c, c, true);
  EXPECT_TRUE(plan.applied.empty());
  EXPECT_TRUE(plan.restart.empty());
  EXPECT_FALSE(plan.log_level_changed);
}

TEST(ConfigReload, SafeKeysAreAppliedWithTheirValues) {
  const PipelineConfig running = Parsed("");
  const PipelineConfig next = Parsed(
      "postprocess:\n"
      "  fusion: {enabled: false, time_constant_s: 0.25, max_weight: 2.0, max_age_s: 3.0}\n"
      "  islands: {enabled: false, traversable_risk: 0.4, seed_radius_m: 0.5, seed_below_m: 1.0}\n"
      "outputs: {diagnostics_period_s: 0.5}\n"
      "log: {level: debug}\n");
  const ReloadPlan plan = PlanReload(running, next, true);
  EXPECT_TRUE(plan.restart.empty()) << plan.restart.front();
  EXPECT_EQ(plan.applied.size(), 10u);
  EXPECT_TRUE(Names(plan.applied, "postprocess.fusion.enabled"));
  EXPECT_TRUE(Names(plan.applied, "postprocess.fusion.time_constant_s"));
  EXPECT_TRUE(Names(plan.applied, "postprocess.islands.traversable_risk"));
  EXPECT_TRUE(Names(plan.applied, "outputs.diagnostics_period_s"));
  EXPECT_TRUE(Names(plan.applied, "log.level"));
  EXPECT_NE(std::find(plan.applied.begin(), plan.applied.end(),
                      "postprocess.fusion.time_constant_s (0.5 -> 0.25)"),
            plan.applied.end());
  EXPECT_TRUE(plan.log_level_changed);
  EXPECT_FALSE(plan.settings.fusion.enabled);
  EXPECT_DOUBLE_EQ(plan.settings.fusion.time_constant_s, 0.25);
  EXPECT_DOUBLE_EQ(plan.settings.fusion.max_weight, 2.0);
  EXPECT_DOUBLE_EQ(plan.settings.fusion.max_age_s, 3.0);
  EXPECT_FALSE(plan.settings.islands.enabled);
  EXPECT_DOUBLE_EQ(plan.settings.islands.traversable_risk, 0.4);
  EXPECT_DOUBLE_EQ(plan.settings.islands.seed_radius_m, 0.5);
  EXPECT_DOUBLE_EQ(plan.settings.islands.seed_below_m, 1.0);
  EXPECT_DOUBLE_EQ(plan.settings.diagnostics_period_s, 0.5);

  PipelineConfig now = running;
  CommitReload(plan, next, &now);
  EXPECT_FALSE(now.fusion.enabled);
  EXPECT_DOUBLE_EQ(now.fusion.time_constant_s, 0.25);
  EXPECT_EQ(now.fusion.capacity, running.fusion.capacity);
  EXPECT_DOUBLE_EQ(now.islands.traversable_risk, 0.4);
  EXPECT_DOUBLE_EQ(now.diagnostics_period_s, 0.5);
  EXPECT_EQ(now.log_level, "debug");
  // Committed: the same file again changes nothing.
  EXPECT_TRUE(PlanReload(now, next, true).applied.empty());
}

TEST(ConfigReload, RestartKeysAreNamedAndLeftOut) {
  const PipelineConfig running = Parsed("");
  const PipelineConfig next = Parsed(
      "map: {memory_budget_mb: 80, threads: 1}\n"
      "inference: {threads: 4}\n"
      "outputs: {risk_topic: /other, diagnostics_period_s: 2.0}\n"
      "postprocess: {fusion: {capacity: 1024}}\n"
      "services: {save_directory: /tmp/elsewhere}\n"
      "sensors:\n"
      "  - {name: front, topic: /lidar/front/points, frame_id: lidar_front,\n"
      "     translation: [0.5, 0.0, 0.1], rotation_xyzw: [0.7071067811865476, 0.0, "
      "0.7071067811865476, 0.0]}\n"
      "  - {name: back, topic: /lidar/back/points, frame_id: lidar_back,\n"
      "     translation: [-0.4, 0.0, 0.1], rotation_xyzw: [0.0, -0.7071067811865476, 0.0, "
      "0.7071067811865476]}\n");
  const ReloadPlan plan = PlanReload(running, next, true);
  EXPECT_NE(std::find(plan.restart.begin(), plan.restart.end(), "map.memory_budget_mb (40 -> 80)"),
            plan.restart.end());
  EXPECT_TRUE(Names(plan.restart, "map.threads"));
  EXPECT_TRUE(Names(plan.restart, "inference.threads"));
  EXPECT_TRUE(Names(plan.restart, "outputs.risk_topic"));
  EXPECT_TRUE(Names(plan.restart, "postprocess.fusion.capacity"));
  EXPECT_TRUE(Names(plan.restart, "services.save_directory"));
  EXPECT_TRUE(Names(plan.restart, "sensors[0].translation"));
  EXPECT_EQ(plan.restart.size(), 7u);
  // The safe key in the same file still applies.
  ASSERT_EQ(plan.applied.size(), 1u);
  EXPECT_TRUE(Names(plan.applied, "outputs.diagnostics_period_s"));
  PipelineConfig now = running;
  CommitReload(plan, next, &now);
  EXPECT_EQ(now.map.memory_budget_bytes, running.map.memory_budget_bytes);
  EXPECT_EQ(now.risk_topic, running.risk_topic);
  EXPECT_EQ(now.fusion.capacity, running.fusion.capacity);
  EXPECT_EQ(now.services.save_directory, running.services.save_directory);
  EXPECT_DOUBLE_EQ(now.diagnostics_period_s, 2.0);
}

TEST(ConfigReload, FusionOnNeedsItsTablePlannedAtStart) {
  const PipelineConfig off = Parsed("postprocess: {fusion: {enabled: false}}\n");
  const PipelineConfig on = Parsed("");
  const ReloadPlan unplanned = PlanReload(off, on, false);
  EXPECT_TRUE(unplanned.applied.empty());
  ASSERT_EQ(unplanned.restart.size(), 1u);
  EXPECT_EQ(unplanned.restart[0].rfind("postprocess.fusion.enabled (false -> true", 0), 0u);
  EXPECT_FALSE(unplanned.settings.fusion.enabled);
  // Started with fusion on, switched off by an earlier reload: on again is fine.
  const ReloadPlan planned = PlanReload(off, on, true);
  EXPECT_TRUE(planned.restart.empty());
  EXPECT_TRUE(planned.settings.fusion.enabled);
}

// Every scalar of the shipped file, changed, is either applied or named for a restart.
void ForEachLeaf(YAML::Node node, const std::string& path,
                 const std::function<void(YAML::Node, const std::string&)>& fn) {
  if (node.IsMap()) {
    for (auto kv : node) ForEachLeaf(kv.second, path + (path.empty() ? "" : ".") + kv.first.Scalar(), fn);
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      ForEachLeaf(node[i], path + "[" + std::to_string(i) + "]", fn);
    }
  } else if (node.IsScalar()) {
    fn(node, path);
  }
}

TEST(ConfigReload, EveryShippedKeyIsClassified) {
  const std::string shipped = VOXTRAV_SHIPPED_CONFIG;
  const YAML::Node root = YAML::LoadFile(shipped);
  PipelineConfig running;
  ASSERT_TRUE(voxtrav::pipeline::LoadConfigFile(shipped, &running).ok());
  std::vector<std::string> paths;
  ForEachLeaf(YAML::Clone(root), "", [&](YAML::Node, const std::string& p) { paths.push_back(p); });
  ASSERT_GT(paths.size(), 60u);
  int checked = 0;
  for (const std::string& target : paths) {
    if (target.rfind("window.cells", 0) == 0) continue;  // fixed by the build: refused at parse
    YAML::Node copy = YAML::Clone(root);
    ForEachLeaf(copy, "", [&](YAML::Node leaf, const std::string& p) {
      if (p != target) return;
      const std::string v = leaf.Scalar();
      if (target == "pose.source") {
        leaf = "tf";
      } else if (target == "assembly.time_field") {
        leaf = "none";
      } else if (v == "true" || v == "false") {
        leaf = v == "true" ? "false" : "true";
      } else {
        try {
          leaf = leaf.as<double>() * 1.5 + 0.25;
        } catch (const YAML::Exception&) {
          leaf = v + "x";
        }
      }
    });
    YAML::Emitter out;
    out << copy;
    PipelineConfig next;
    const voxtrav::Status s = ParseConfig(out.c_str(), &next);
    if (!s.ok()) {
      // An integer key given a fraction: use an integer change instead.
      YAML::Node again = YAML::Clone(root);
      ForEachLeaf(again, "", [&](YAML::Node leaf, const std::string& p) {
        if (p == target) leaf = leaf.as<long long>() + 1;
      });
      YAML::Emitter out2;
      out2 << again;
      ASSERT_TRUE(ParseConfig(out2.c_str(), &next).ok()) << target;
    }
    const ReloadPlan plan = PlanReload(running, next, true);
    EXPECT_EQ(plan.applied.size() + plan.restart.size(), 1u) << target;
    ++checked;
  }
  EXPECT_GT(checked, 60);
}

}  // namespace

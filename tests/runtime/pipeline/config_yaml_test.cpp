// Tests of pipeline::ParseConfig / LoadConfigFile (runtime/src/pipeline/config_yaml.cpp): the
// shipped voxtrav.yaml is the defaults, every key reaches its field, and every kind of bad input
// (unknown key, wrong type, wrong list length, bad name, out-of-range, wrong structure, YAML syntax,
// oversize, deep nesting) is an error naming the key and its line, never a crash or exception.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>
#include <utility>

#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/pipeline/config_yaml.hpp"
#include "temp_path.hpp"

namespace {

using voxtrav::Status;
using voxtrav::StatusCode;
using voxtrav::input::TimeFieldMode;
using voxtrav::pipeline::LoadConfigFile;
using voxtrav::pipeline::ParseConfig;
using voxtrav::pipeline::PipelineConfig;
using voxtrav::pipeline::PoseSource;

void ExpectSameConfig(const PipelineConfig& a, const PipelineConfig& b) {
  EXPECT_EQ(a.odom_frame, b.odom_frame);
  EXPECT_EQ(a.base_frame, b.base_frame);
  EXPECT_EQ(a.pose_source, b.pose_source);
  EXPECT_EQ(a.pose_topic, b.pose_topic);
  EXPECT_EQ(a.pose_buffer_samples, b.pose_buffer_samples);
  EXPECT_DOUBLE_EQ(a.pose_wait_ms, b.pose_wait_ms);
  EXPECT_DOUBLE_EQ(a.pose_max_gap_ms, b.pose_max_gap_ms);
  EXPECT_DOUBLE_EQ(a.pose_clock_jump_s, b.pose_clock_jump_s);
  EXPECT_EQ(a.base_aliases, b.base_aliases);
  EXPECT_EQ(a.tf.enabled, b.tf.enabled);
  EXPECT_EQ(a.tf.topic, b.tf.topic);
  EXPECT_EQ(a.tf.static_topic, b.tf.static_topic);
  EXPECT_EQ(a.tf.max_frames, b.tf.max_frames);
  EXPECT_EQ(a.tf.max_dynamic_links, b.tf.max_dynamic_links);
  EXPECT_EQ(a.tf.buffer_samples, b.tf.buffer_samples);
  ASSERT_EQ(a.sensors.size(), b.sensors.size());
  for (std::size_t i = 0; i < a.sensors.size(); ++i) {
    EXPECT_EQ(a.sensors[i].name, b.sensors[i].name);
    EXPECT_EQ(a.sensors[i].topic, b.sensors[i].topic);
    EXPECT_EQ(a.sensors[i].frame_id, b.sensors[i].frame_id);
    EXPECT_EQ(a.sensors[i].max_points, b.sensors[i].max_points);
    EXPECT_EQ(a.sensors[i].extrinsic_from_config, b.sensors[i].extrinsic_from_config);
    EXPECT_TRUE(a.sensors[i].translation.isApprox(b.sensors[i].translation, 1e-15));
    EXPECT_TRUE(a.sensors[i].rotation.coeffs().isApprox(b.sensors[i].rotation.coeffs(), 1e-15))
        << a.sensors[i].name;
  }
  EXPECT_EQ(a.time_field, b.time_field);
  EXPECT_DOUBLE_EQ(a.merge_tolerance_ms, b.merge_tolerance_ms);
  EXPECT_DOUBLE_EQ(a.sensor_timeout_ms, b.sensor_timeout_ms);
  EXPECT_DOUBLE_EQ(a.min_range_m, b.min_range_m);
  EXPECT_DOUBLE_EQ(a.map.resolution_m, b.map.resolution_m);
  EXPECT_EQ(a.map.memory_budget_bytes, b.map.memory_budget_bytes);
  EXPECT_DOUBLE_EQ(a.map.max_range_m, b.map.max_range_m);
  EXPECT_EQ(a.map.num_threads, b.map.num_threads);
  EXPECT_DOUBLE_EQ(a.map.max_origin_spread_m, b.map.max_origin_spread_m);
  EXPECT_DOUBLE_EQ(a.map.prob_hit, b.map.prob_hit);
  EXPECT_DOUBLE_EQ(a.map.prob_miss, b.map.prob_miss);
  EXPECT_DOUBLE_EQ(a.map.clamp_min, b.map.clamp_min);
  EXPECT_DOUBLE_EQ(a.map.clamp_max, b.map.clamp_max);
  EXPECT_DOUBLE_EQ(a.map.occupancy_threshold, b.map.occupancy_threshold);
  EXPECT_EQ(a.model_path, b.model_path);
  EXPECT_EQ(a.max_input_voxels, b.max_input_voxels);
  EXPECT_EQ(a.keep_encoder_sets, b.keep_encoder_sets);
  EXPECT_EQ(a.inference_threads, b.inference_threads);
  EXPECT_EQ(a.robot.urdf_path, b.robot.urdf_path);
  EXPECT_EQ(a.robot.self_filter, b.robot.self_filter);
  EXPECT_DOUBLE_EQ(a.robot.self_filter_padding_m, b.robot.self_filter_padding_m);
  EXPECT_EQ(a.robot.joint_states_topic, b.robot.joint_states_topic);
  EXPECT_EQ(a.robot.joint_buffer_samples, b.robot.joint_buffer_samples);
  EXPECT_DOUBLE_EQ(a.robot.joint_max_gap_ms, b.robot.joint_max_gap_ms);
  EXPECT_DOUBLE_EQ(a.robot.joint_bucket_ms, b.robot.joint_bucket_ms);
  EXPECT_EQ(a.islands.enabled, b.islands.enabled);
  EXPECT_DOUBLE_EQ(a.islands.traversable_risk, b.islands.traversable_risk);
  EXPECT_DOUBLE_EQ(a.islands.seed_radius_m, b.islands.seed_radius_m);
  EXPECT_DOUBLE_EQ(a.islands.seed_below_m, b.islands.seed_below_m);
  EXPECT_EQ(a.fusion.enabled, b.fusion.enabled);
  EXPECT_DOUBLE_EQ(a.fusion.time_constant_s, b.fusion.time_constant_s);
  EXPECT_DOUBLE_EQ(a.fusion.max_weight, b.fusion.max_weight);
  EXPECT_DOUBLE_EQ(a.fusion.max_age_s, b.fusion.max_age_s);
  EXPECT_EQ(a.fusion.capacity, b.fusion.capacity);
  EXPECT_EQ(a.risk_topic, b.risk_topic);
  EXPECT_EQ(a.native_risk_topic, b.native_risk_topic);
  EXPECT_EQ(a.diagnostics_topic, b.diagnostics_topic);
  EXPECT_DOUBLE_EQ(a.diagnostics_period_s, b.diagnostics_period_s);
  EXPECT_EQ(a.cloud_ring, b.cloud_ring);
  EXPECT_EQ(a.pose_ring, b.pose_ring);
  EXPECT_EQ(a.scan_ring, b.scan_ring);
  EXPECT_EQ(a.window_ring, b.window_ring);
  EXPECT_EQ(a.dds_domain, b.dds_domain);
  EXPECT_EQ(a.dds_transport, b.dds_transport);
  EXPECT_EQ(a.dds_profile_file, b.dds_profile_file);
  EXPECT_EQ(a.services.enabled, b.services.enabled);
  EXPECT_EQ(a.services.reset, b.services.reset);
  EXPECT_EQ(a.services.save_map, b.services.save_map);
  EXPECT_EQ(a.services.save_directory, b.services.save_directory);
  EXPECT_EQ(a.log_level, b.log_level);
}

// The error of parsing `yaml`; fails the test if it parses.
std::string ParseError(const std::string& yaml) {
  PipelineConfig c;
  const Status s = ParseConfig(yaml, &c);
  EXPECT_FALSE(s.ok()) << "parsed:\n" << yaml;
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.message();
  return s.message();
}

#define EXPECT_PARSE_ERROR(yaml, substring)                                               \
  do {                                                                                    \
    const std::string msg_ = ParseError(yaml);                                            \
    EXPECT_NE(msg_.find(substring), std::string::npos) << "'" << msg_ << "' lacks '" << (substring) \
                                                       << "'";                            \
  } while (false)

TEST(ConfigYamlTest, ShippedFileIsTheDefaults) {
  PipelineConfig c;
  const Status s = LoadConfigFile(VOXTRAV_SHIPPED_CONFIG, &c);
  ASSERT_TRUE(s.ok()) << s.message();
  ExpectSameConfig(c, PipelineConfig::Defaults());
}

TEST(ConfigYamlTest, EmptyAndCommentOnlyTextGiveTheDefaults) {
  for (const char* text : {"", "# nothing\n", "---\n"}) {
    PipelineConfig c;
    c.odom_frame = "stale";
    const Status s = ParseConfig(text, &c);
    ASSERT_TRUE(s.ok()) << s.message();
    ExpectSameConfig(c, PipelineConfig::Defaults());
  }
}

TEST(ConfigYamlTest, EveryKeyReachesItsField) {
  const char* yaml = R"(
frames: {odom: world, base: body, base_aliases: [trunk, base_link]}
pose: {source: tf, topic: /tf, buffer_samples: 77, wait_ms: 12.5, max_gap_ms: 33, clock_jump_s: 4}
tf: {enabled: true, topic: /robot/tf, static_topic: /robot/tf_static, max_frames: 99,
     max_dynamic_links: 9, buffer_samples: 333}
sensors:
  - name: top
    topic: /top/points
    frame_id: top_link
    translation: [1.5, -2, 0.25]
    rotation_xyzw: [0, 0, 0.6, 0.8]
    max_points: 1234
assembly: {time_field: offset_time, merge_tolerance_ms: 7, sensor_timeout_ms: 99, min_range_m: 0.5}
map:
  resolution_m: 0.05
  memory_budget_mb: 12.5
  max_range_m: 8
  threads: 3
  max_origin_spread_m: 1.5
  prob_hit: 0.8
  prob_miss: 0.3
  clamp_min: 0.1
  clamp_max: 0.95
  occupancy_threshold: 0.6
window: {cells: [80, 80, 40]}
model: {path: /m.vxw, max_input_voxels: 5000, keep_encoder_sets: true}
inference: {threads: 6}
robot: {urdf: /robot.urdf, self_filter: false, self_filter_padding_m: 0.07,
        joint_states_topic: /legs/joint_states, joint_buffer_samples: 64, joint_max_gap_ms: 40,
        joint_bucket_ms: 2}
postprocess:
  islands: {enabled: false, traversable_risk: 0.3, seed_radius_m: 0.9, seed_below_m: 2}
  fusion: {enabled: false, time_constant_s: 2, max_weight: 9, max_age_s: 11, capacity: 4096}
outputs: {risk_topic: /r, native_risk_topic: /n, diagnostics_topic: /d, diagnostics_period_s: 2.5}
rings: {cloud: 5, pose: 6, scan: 7, window: 8}
dds: {domain: 42, transport: udp, profile_file: /p.xml}
services: {enabled: false, reset: /a/reset, save_map: /a/save, save_directory: /srv/maps}
log: {level: debug}
)";
  PipelineConfig c;
  const Status s = ParseConfig(yaml, &c);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(c.odom_frame, "world");
  EXPECT_EQ(c.base_frame, "body");
  EXPECT_EQ(c.base_aliases, (std::vector<std::string>{"trunk", "base_link"}));
  EXPECT_TRUE(c.tf.enabled);
  EXPECT_EQ(c.tf.topic, "/robot/tf");
  EXPECT_EQ(c.tf.static_topic, "/robot/tf_static");
  EXPECT_EQ(c.tf.max_frames, 99u);
  EXPECT_EQ(c.tf.max_dynamic_links, 9u);
  EXPECT_EQ(c.tf.buffer_samples, 333u);
  EXPECT_EQ(c.pose_source, PoseSource::kTf);
  EXPECT_EQ(c.pose_topic, "/tf");
  EXPECT_EQ(c.pose_buffer_samples, 77u);
  EXPECT_DOUBLE_EQ(c.pose_wait_ms, 12.5);
  EXPECT_DOUBLE_EQ(c.pose_max_gap_ms, 33.0);
  EXPECT_DOUBLE_EQ(c.pose_clock_jump_s, 4.0);
  ASSERT_EQ(c.sensors.size(), 1u);
  EXPECT_EQ(c.sensors[0].name, "top");
  EXPECT_EQ(c.sensors[0].topic, "/top/points");
  EXPECT_EQ(c.sensors[0].frame_id, "top_link");
  EXPECT_EQ(c.sensors[0].max_points, 1234u);
  EXPECT_EQ(c.sensors[0].translation, Eigen::Vector3d(1.5, -2.0, 0.25));
  EXPECT_DOUBLE_EQ(c.sensors[0].rotation.x(), 0.0);
  EXPECT_DOUBLE_EQ(c.sensors[0].rotation.z(), 0.6);
  EXPECT_DOUBLE_EQ(c.sensors[0].rotation.w(), 0.8);
  EXPECT_EQ(c.time_field, TimeFieldMode::kOffsetTime);
  EXPECT_DOUBLE_EQ(c.merge_tolerance_ms, 7.0);
  EXPECT_DOUBLE_EQ(c.sensor_timeout_ms, 99.0);
  EXPECT_DOUBLE_EQ(c.min_range_m, 0.5);
  EXPECT_DOUBLE_EQ(c.map.resolution_m, 0.05);
  EXPECT_EQ(c.map.memory_budget_bytes, static_cast<std::size_t>(12.5 * 1048576.0));
  EXPECT_DOUBLE_EQ(c.map.max_range_m, 8.0);
  EXPECT_EQ(c.map.num_threads, 3);
  EXPECT_DOUBLE_EQ(c.map.max_origin_spread_m, 1.5);
  EXPECT_DOUBLE_EQ(c.map.prob_hit, 0.8);
  EXPECT_DOUBLE_EQ(c.map.prob_miss, 0.3);
  EXPECT_DOUBLE_EQ(c.map.clamp_min, 0.1);
  EXPECT_DOUBLE_EQ(c.map.clamp_max, 0.95);
  EXPECT_DOUBLE_EQ(c.map.occupancy_threshold, 0.6);
  EXPECT_EQ(c.model_path, "/m.vxw");
  EXPECT_EQ(c.max_input_voxels, 5000);
  EXPECT_TRUE(c.keep_encoder_sets);
  EXPECT_EQ(c.inference_threads, 6);
  EXPECT_EQ(c.robot.urdf_path, "/robot.urdf");
  EXPECT_FALSE(c.robot.self_filter);
  EXPECT_DOUBLE_EQ(c.robot.self_filter_padding_m, 0.07);
  EXPECT_EQ(c.robot.joint_states_topic, "/legs/joint_states");
  EXPECT_EQ(c.robot.joint_buffer_samples, 64u);
  EXPECT_DOUBLE_EQ(c.robot.joint_max_gap_ms, 40.0);
  EXPECT_DOUBLE_EQ(c.robot.joint_bucket_ms, 2.0);
  EXPECT_FALSE(c.islands.enabled);
  EXPECT_DOUBLE_EQ(c.islands.traversable_risk, 0.3);
  EXPECT_DOUBLE_EQ(c.islands.seed_radius_m, 0.9);
  EXPECT_DOUBLE_EQ(c.islands.seed_below_m, 2.0);
  EXPECT_FALSE(c.fusion.enabled);
  EXPECT_DOUBLE_EQ(c.fusion.time_constant_s, 2.0);
  EXPECT_DOUBLE_EQ(c.fusion.max_weight, 9.0);
  EXPECT_DOUBLE_EQ(c.fusion.max_age_s, 11.0);
  EXPECT_EQ(c.fusion.capacity, 4096u);
  EXPECT_EQ(c.risk_topic, "/r");
  EXPECT_EQ(c.native_risk_topic, "/n");
  EXPECT_EQ(c.diagnostics_topic, "/d");
  EXPECT_DOUBLE_EQ(c.diagnostics_period_s, 2.5);
  EXPECT_EQ(c.cloud_ring, 5u);
  EXPECT_EQ(c.pose_ring, 6u);
  EXPECT_EQ(c.scan_ring, 7u);
  EXPECT_EQ(c.window_ring, 8u);
  EXPECT_EQ(c.dds_domain, 42);
  EXPECT_EQ(c.dds_transport, "udp");
  EXPECT_EQ(c.dds_profile_file, "/p.xml");
  EXPECT_FALSE(c.services.enabled);
  EXPECT_EQ(c.services.reset, "/a/reset");
  EXPECT_EQ(c.services.save_map, "/a/save");
  EXPECT_EQ(c.services.save_directory, "/srv/maps");
  EXPECT_EQ(c.log_level, "debug");
  EXPECT_TRUE(c.Validate().ok()) << c.Validate().message();
}

// inference.threads 0 (the default): one thread up to 4 CPUs, then half of them, at most 4.
TEST(ConfigYamlTest, AutomaticInferenceThreadsFollowTheCpus) {
  EXPECT_EQ(PipelineConfig::Defaults().inference_threads, 0);
  const std::pair<int, int> cases[] = {{-3, 1}, {0, 1}, {1, 1}, {2, 1}, {4, 1}, {6, 3}, {8, 4}, {12, 4}, {64, 4}};
  for (const auto& [cpus, threads] : cases) EXPECT_EQ(voxtrav::pipeline::AutoInferenceThreads(cpus), threads) << cpus;
  EXPECT_GE(voxtrav::pipeline::AvailableCpus(), 1);
}

TEST(ConfigYamlTest, ServicesAndLogLevelAreValidated) {
  EXPECT_PARSE_ERROR("services: {save_dir: /x}\n", "unknown key services.save_dir (line 1)");
  EXPECT_PARSE_ERROR("log: {verbosity: 3}\n", "unknown key log.verbosity (line 1) (known: level)");
  auto invalid = [](const char* yaml, const char* substring) {
    PipelineConfig c;
    ASSERT_TRUE(ParseConfig(yaml, &c).ok()) << yaml;
    const Status s = c.Validate();
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << yaml;
    EXPECT_NE(std::string(s.message()).find(substring), std::string::npos) << s.message();
  };
  invalid("log: {level: loud}\n", "log.level: 'loud' is not trace, debug, info, warn, error");
  invalid("services: {reset: 'rq/x'}\n", "services.reset");
  invalid("services: {save_map: /voxtrav/reset}\n", "services.reset and services.save_map must differ");
  invalid("services: {save_directory: ''}\n", "services.save_directory must name a directory");
  invalid("inference: {threads: -1}\n", "inference.threads must be in 0..16 (0: automatic), got -1");
  invalid("inference: {threads: 17}\n", "inference.threads must be in 0..16 (0: automatic), got 17");
  EXPECT_PARSE_ERROR("inference: {cores: 2}\n", "unknown key inference.cores (line 1) (known: threads)");
  PipelineConfig off;
  ASSERT_TRUE(ParseConfig("services: {enabled: false, reset: 'bad name'}\n", &off).ok());
  EXPECT_TRUE(off.Validate().ok()) << "names of disabled services are not checked";
  for (const char* level : {"trace", "debug", "info", "warn", "error", "critical", "off"}) {
    int v = -1;
    EXPECT_TRUE(voxtrav::pipeline::ParseLogLevel(level, &v).ok()) << level;
    EXPECT_GE(v, 0);
  }
}

TEST(ConfigYamlTest, MissingKeysKeepTheirDefaults) {
  PipelineConfig c;
  ASSERT_TRUE(ParseConfig("map:\n  threads: 1\n", &c).ok());
  PipelineConfig want = PipelineConfig::Defaults();
  want.map.num_threads = 1;
  ExpectSameConfig(c, want);
}

TEST(ConfigYamlTest, EveryTimeFieldNameIsAccepted) {
  const std::pair<const char*, TimeFieldMode> names[] = {
      {"auto", TimeFieldMode::kAuto}, {"none", TimeFieldMode::kNone},
      {"timestamp", TimeFieldMode::kTimestamp}, {"t", TimeFieldMode::kT},
      {"time", TimeFieldMode::kTime}, {"offset_time", TimeFieldMode::kOffsetTime}};
  for (const auto& [name, mode] : names) {
    PipelineConfig c;
    ASSERT_TRUE(ParseConfig(std::string("assembly: {time_field: ") + name + "}", &c).ok()) << name;
    EXPECT_EQ(c.time_field, mode) << name;
  }
}

TEST(ConfigYamlTest, UnknownKeysAreNamedWithTheirLine) {
  EXPECT_PARSE_ERROR("map:\n  resolutoin_m: 0.1\n", "unknown key map.resolutoin_m (line 2)");
  EXPECT_PARSE_ERROR("frames: {odom: o}\nplanner: {}\n", "unknown key (top level).planner (line 2)");
  EXPECT_PARSE_ERROR("sensors:\n  - name: a\n    colour: red\n", "unknown key sensors[0].colour (line 3)");
  EXPECT_PARSE_ERROR("dds:\n  domian: 3\n", "(known: domain, profile_file, transport)");
}

TEST(ConfigYamlTest, WrongTypesAreNamed) {
  EXPECT_PARSE_ERROR("map:\n  threads: two\n", "map.threads (line 2): cannot read 'two' as an integer");
  EXPECT_PARSE_ERROR("map:\n  resolution_m: fine\n", "map.resolution_m (line 2): cannot read 'fine' as a number");
  EXPECT_PARSE_ERROR("model:\n  keep_encoder_sets: maybe\n",
                     "model.keep_encoder_sets (line 2): cannot read 'maybe' as a boolean");
  EXPECT_PARSE_ERROR("frames:\n  odom: [a, b]\n", "frames.odom (line 2): cannot read '(not a scalar)' as a string");
  EXPECT_PARSE_ERROR("rings:\n  scan: -1\n", "rings.scan (line 2): cannot read '-1' as an integer");
  EXPECT_PARSE_ERROR("model:\n  max_input_voxels: 99999999999\n", "model.max_input_voxels (line 2)");
  EXPECT_PARSE_ERROR("map:\n  memory_budget_mb: lots\n", "map.memory_budget_mb (line 2): cannot read 'lots'");
}

TEST(ConfigYamlTest, WrongListsAreNamed) {
  const std::string sensor = "sensors:\n  - name: a\n    topic: /a\n    frame_id: a\n";
  EXPECT_PARSE_ERROR(sensor + "    translation: [0, 0]\n    rotation_xyzw: [0, 0, 0, 1]\n",
                     "sensors[0].translation (line 5): expected a list of 3 numbers");
  EXPECT_PARSE_ERROR(sensor + "    translation: 1\n    rotation_xyzw: [0, 0, 0, 1]\n",
                     "sensors[0].translation (line 5): expected a list of 3 numbers");
  EXPECT_PARSE_ERROR(sensor + "    translation: [0, 0, 0]\n    rotation_xyzw: [0, 0, x, 1]\n",
                     "sensors[0].rotation_xyzw (line 6): 'x' is not a number");
  EXPECT_PARSE_ERROR(sensor + "    translation: [0, [1], 0]\n    rotation_xyzw: [0, 0, 0, 1]\n",
                     "sensors[0].translation (line 5): '(not a scalar)' is not a number");
  EXPECT_PARSE_ERROR("window: {cells: [80, 80]}\n", "window.cells (line 1): expected a list of 3 numbers");
  EXPECT_PARSE_ERROR("window: {cells: [64, 64, 32]}\n", "window.cells (line 1): this build's window is fixed at 80x80x40");
  EXPECT_PARSE_ERROR("frames: {base_aliases: base_link}\n",
                     "frames.base_aliases (line 1): expected a list of names");
  EXPECT_PARSE_ERROR("frames:\n  base_aliases: [[a]]\n", "frames.base_aliases (line 2): expected a name");
}

TEST(ConfigYamlTest, BadNamesAndRangesAreNamed) {
  EXPECT_PARSE_ERROR("pose: {source: gps}\n", "pose.source (line 1): 'gps' is not odom or tf");
  EXPECT_PARSE_ERROR("assembly:\n  time_field: nanos\n",
                     "assembly.time_field (line 2): 'nanos' is not auto, none, timestamp, t, time or offset_time");
  EXPECT_PARSE_ERROR("map: {memory_budget_mb: 0}\n", "map.memory_budget_mb (line 1): must be in (0, 1e6), got 0");
  EXPECT_PARSE_ERROR("map: {memory_budget_mb: .nan}\n", "map.memory_budget_mb (line 1): must be in (0, 1e6)");
  EXPECT_PARSE_ERROR("map: {memory_budget_mb: 1e300}\n", "map.memory_budget_mb (line 1): must be in (0, 1e6)");
}

TEST(ConfigYamlTest, WrongStructureIsNamed) {
  EXPECT_PARSE_ERROR("map: 3\n", "map must be a mapping (line 1)");
  EXPECT_PARSE_ERROR("map:\n", "map must be a mapping");
  EXPECT_PARSE_ERROR("- a\n- b\n", "(top level) must be a mapping (line 1)");
  EXPECT_PARSE_ERROR("plain text\n", "(top level) must be a mapping");
  EXPECT_PARSE_ERROR("sensors: []\n", "sensors (line 1): expected a non-empty list of sensors");
  EXPECT_PARSE_ERROR("sensors: {name: a}\n", "sensors (line 1): expected a non-empty list of sensors");
  EXPECT_PARSE_ERROR("sensors: [{name: a, topic: /a, frame_id: a, translation: [0, 0, 0]}]\n",
                     "sensors[0] (line 1): give translation and rotation_xyzw together");
  EXPECT_PARSE_ERROR("sensors: [3]\n", "sensors[0] must be a mapping (line 1)");
  EXPECT_PARSE_ERROR("postprocess: {islands: {radius: 1}}\n", "unknown key postprocess.islands.radius");
  std::string nine = "sensors:\n";
  for (int i = 0; i < 9; ++i) nine += "  - {}\n";
  EXPECT_PARSE_ERROR(nine, "sensors (line 2): at most 8 sensors, got 9");
  EXPECT_PARSE_ERROR("? [a, b]\n: 1\n", "(top level) (line 1): keys must be plain names");
  EXPECT_PARSE_ERROR("map:\n  ? {x: 1}\n  : 2\n", "map (line 2): keys must be plain names");
}

TEST(ConfigYamlTest, YamlSyntaxErrorsGiveTheLine) {
  EXPECT_PARSE_ERROR("map: [\n", "YAML error at line");
  EXPECT_PARSE_ERROR("frames:\n  odom: a\n  base: {b: c\n", "YAML error at line 4");
  EXPECT_PARSE_ERROR("a: *nowhere\n", "YAML error at line 1");
  EXPECT_PARSE_ERROR("map:\n  threads: 1\n threads: 2\n", "YAML error at line 3");
}

TEST(ConfigYamlTest, OversizeTextIsRefusedBeforeParsing) {
  const std::string big(voxtrav::pipeline::kMaxConfigBytes + 1, '#');
  EXPECT_PARSE_ERROR(big, "more than the 65536 accepted");
  PipelineConfig c;
  const std::string at_limit(voxtrav::pipeline::kMaxConfigBytes, '#');
  EXPECT_TRUE(ParseConfig(at_limit, &c).ok());
}

TEST(ConfigYamlTest, DeepNestingIsAnErrorNotAStackOverflow) {
  // yaml-cpp's depth guard stops at 2000 levels; within kMaxConfigBytes these reach far beyond.
  const int depths[] = {1990, 2100, 30000};
  for (const int depth : depths) {
    EXPECT_PARSE_ERROR("map: " + std::string(static_cast<std::size_t>(depth), '['), "YAML error");
    EXPECT_PARSE_ERROR("map: " + std::string(static_cast<std::size_t>(depth), '{'), "YAML error");
    std::string block = "map:\n";
    for (int i = 0; i < depth && block.size() + 2 < voxtrav::pipeline::kMaxConfigBytes; ++i) block += "- ";
    block += "x\n";
    const std::string msg = ParseError(block);
    EXPECT_FALSE(msg.empty());
  }
}

TEST(ConfigYamlTest, LoadConfigFileNamesTheFile) {
  PipelineConfig c;
  const std::string missing = voxtrav::test::TempPath("no_such_config.yaml");
  Status s = LoadConfigFile(missing, &c);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(s.message()).find("config '" + missing + "': cannot open the file"),
            std::string::npos)
      << s.message();
  // A parse error and a Validate error both carry the file name.
  const std::string path = voxtrav::test::TempPath("voxtrav_config_yaml_test.yaml");
  std::ofstream(path) << "map:\n  threads: two\n";
  s = LoadConfigFile(path, &c);
  EXPECT_EQ(std::string(s.message()),
            "config '" + path + "': map.threads (line 2): cannot read 'two' as an integer");
  std::ofstream(path) << "frames: {odom: same, base: same}\n";
  s = LoadConfigFile(path, &c);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("config '" + path + "': frames.odom and frames.base"),
            std::string::npos)
      << s.message();
  std::ofstream(path) << std::string(voxtrav::pipeline::kMaxConfigBytes + 10, '#');
  s = LoadConfigFile(path, &c);
  EXPECT_NE(std::string(s.message()).find("larger than the 65536 bytes accepted"), std::string::npos)
      << s.message();
  std::remove(path.c_str());
}

}  // namespace

// deploy_topic_names: prints, as one JSON object, the topic and frame names the ROS 2 views and the
// launch file must agree with, taken from the code: the daemon's configuration as it loads CONFIG
// (the shipped runtime/config/voxtrav.yaml in the test: inputs, outputs, frames, map resolution)
// and voxtrav::client's topic constants. Used by views_test.py.
//   deploy_topic_names CONFIG      exit 0, or 1 with the reason if CONFIG does not load
#include <nlohmann/json.hpp>

#include <cstdio>

#include "voxtrav/client/risk_map_subscriber.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/pipeline/config_yaml.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: deploy_topic_names CONFIG\n");
    return 1;
  }
  voxtrav::pipeline::PipelineConfig c;
  if (const voxtrav::Status s = voxtrav::pipeline::LoadConfigFile(argv[1], &c); !s.ok()) {
    std::fprintf(stderr, "deploy_topic_names: %s\n", s.message());
    return 1;
  }
  nlohmann::json sensors = nlohmann::json::array();
  for (const auto& s : c.sensors) sensors.push_back(s.topic);
  const nlohmann::json doc = {{"odom_frame", c.odom_frame},
                              {"base_frame", c.base_frame},
                              {"pose_topic", c.pose_topic},
                              {"sensor_topics", sensors},
                              {"risk_topic", c.risk_topic},
                              {"native_risk_topic", c.native_risk_topic},
                              {"diagnostics_topic", c.diagnostics_topic},
                              {"resolution_m", c.map.resolution_m},
                              {"client_risk_map_topic", voxtrav::client::kRiskMapTopic},
                              {"client_risk_cloud_topic", voxtrav::client::kRiskCloudTopic}};
  std::printf("%s\n", doc.dump(1).c_str());
  return 0;
}

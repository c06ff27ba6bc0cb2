// Test helper of tf_e2e_test.sh / tf_frames_e2e_test.sh: the ROS 2 nodes a robot would run around
// voxtrav, as separate processes.
//
//   tf_helper static DOMAIN SECONDS "parent child tx ty tz qx qy qz qw" ...
//       A static transform broadcaster (tf2_ros::StaticTransformBroadcaster's QoS: reliable,
//       transient local, keep last 1): one TFMessage with every transform given, on /tf_static.
//       With TF_HELPER_WAIT_READERS=N it first waits (up to 20 s) for N matched readers. Prints
//       "published N static transforms" once written, then stays up SECONDS (a transient-local
//       sample lives as long as its writer), or until SIGTERM.
//   tf_helper odom-to-tf DOMAIN SECONDS PARENT CHILD [IN_TOPIC OUT_TOPIC ...]
//       Republishes every nav_msgs/Odometry on /odom as the /tf transform PARENT -> CHILD (the
//       same stamp, position and quaternion), as a state estimator publishing TF would, and relays
//       the clouds of each IN_TOPIC unchanged to OUT_TOPIC.
//   tf_helper register DOMAIN SECONDS ODOM_OUT IN_TOPIC OUT_TOPIC "tx ty tz qx qy qz qw" [IN OUT T ...]
//       A registration node: each cloud on IN_TOPIC (voxtrav-lidar-sim's layout: x, y, z float32
//       and `timestamp` float64 absolute seconds per point) is deskewed into odom with the /odom
//       poses interpolated at each point's time and the sensor's T_base_sensor given, then
//       republished on OUT_TOPIC with header.frame_id "odom" (points without a bracketing pose
//       become NaN: dropped by any reader); /odom is relayed unchanged to ODOM_OUT. Prints one line
//       per cloud republished.
// Both relays create their writers first and wait (up to 20 s) for a reader on each before they
// subscribe to the simulator: the daemon then hears everything from them, the simulator's
// --wait-for-subscribers waits for their cloud readers, and their /odom reader, created with those,
// does not miss the first odometry (discovery on a loaded machine can take seconds).
// Test code: allocates freely.
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "tf2_msgs/msg/TFMessagePubSubTypes.h"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/publisher.hpp"
#include "voxtrav/dds/subscriber.hpp"
#include "voxtrav/runtime/input/pose_buffer.hpp"
#include "voxtrav/runtime/input/pose_decoders.hpp"

namespace {

using voxtrav::Status;
namespace vdds = voxtrav::dds;

volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }

int Fail(const std::string& what) {
  std::fprintf(stderr, "tf_helper: %s\n", what.c_str());
  return 2;
}

bool Parse(const std::string& text, std::size_t n, std::vector<std::string>* out) {
  std::istringstream in(text);
  out->clear();
  for (std::string w; in >> w;) out->push_back(w);
  return out->size() == n;
}

Eigen::Isometry3d ParsePose(const std::vector<std::string>& w, std::size_t first) {
  const auto d = [&](std::size_t i) { return std::strtod(w[first + i].c_str(), nullptr); };
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(d(0), d(1), d(2));
  T.linear() = Eigen::Quaterniond(d(6), d(3), d(4), d(5)).normalized().toRotationMatrix();
  return T;
}

// The end of a run of `seconds`.
std::chrono::steady_clock::time_point End(double seconds) {
  return std::chrono::steady_clock::now() +
         std::chrono::duration_cast<std::chrono::steady_clock::duration>(
             std::chrono::duration<double>(seconds));
}

bool Running(std::chrono::steady_clock::time_point end) {
  return g_stop == 0 && std::chrono::steady_clock::now() < end;
}

int Static(vdds::Participant& participant, double seconds, int argc, char** argv) {
  tf2_msgs::msg::TFMessage msg;
  for (int i = 0; i < argc; ++i) {
    std::vector<std::string> w;
    if (!Parse(argv[i], 9, &w)) return Fail(fmt::format("bad transform '{}'", argv[i]));
    geometry_msgs::msg::TransformStamped t;
    t.header().frame_id(w[0]);
    t.child_frame_id(w[1]);
    // The words as given, not through a rotation matrix: the bits the YAML would hold.
    t.transform().translation().x(std::strtod(w[2].c_str(), nullptr));
    t.transform().translation().y(std::strtod(w[3].c_str(), nullptr));
    t.transform().translation().z(std::strtod(w[4].c_str(), nullptr));
    t.transform().rotation().x(std::strtod(w[5].c_str(), nullptr));
    t.transform().rotation().y(std::strtod(w[6].c_str(), nullptr));
    t.transform().rotation().z(std::strtod(w[7].c_str(), nullptr));
    t.transform().rotation().w(std::strtod(w[8].c_str(), nullptr));
    msg.transforms().push_back(t);
  }
  using Pub = vdds::Publisher<tf2_msgs::msg::TFMessagePubSubType>;
  std::unique_ptr<Pub> pub;
  if (const Status s = Pub::Create(participant, "/tf_static", vdds::QosKind::kStaticTransforms, &pub);
      !s.ok()) {
    return Fail(s.message());
  }
  if (const char* n = std::getenv("TF_HELPER_WAIT_READERS"); n != nullptr) {
    if (!pub->WaitForMatched(std::atoi(n), std::chrono::seconds(20))) {
      return Fail(fmt::format("no {} readers on /tf_static within 20 s", n));
    }
  }
  if (!pub->Write(msg)) return Fail("write failed");
  std::printf("published %zu static transforms\n", msg.transforms().size());
  std::fflush(stdout);
  const auto end = End(seconds);
  while (Running(end)) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  return 0;
}

int OdomToTf(vdds::Participant& participant, double seconds, const std::string& parent,
             const std::string& child, int argc, char** argv) {
  using Sub = vdds::Subscriber<nav_msgs::msg::OdometryPubSubType>;
  using Pub = vdds::Publisher<tf2_msgs::msg::TFMessagePubSubType>;
  using CloudSub = vdds::Subscriber<sensor_msgs::msg::PointCloud2PubSubType>;
  using CloudPub = vdds::Publisher<sensor_msgs::msg::PointCloud2PubSubType>;
  std::unique_ptr<Sub> sub;
  std::unique_ptr<Pub> pub;
  vdds::SubscriberOptions so;
  so.ring_capacity = 16;
  if (argc % 2 != 0) return Fail("odom-to-tf: cloud topics come in IN OUT pairs");
  std::vector<std::unique_ptr<CloudSub>> cloud_in(static_cast<std::size_t>(argc / 2));
  std::vector<std::unique_ptr<CloudPub>> cloud_out(cloud_in.size());
  for (std::size_t i = 0; i < cloud_in.size(); ++i) {
    if (Status s = CloudPub::Create(participant, argv[2 * i + 1], vdds::QosKind::kSensorData,
                                    &cloud_out[i]);
        !s.ok()) {
      return Fail(s.message());
    }
  }
  if (Status s = Pub::Create(participant, "/tf", vdds::QosKind::kSensorData, &pub); !s.ok()) {
    return Fail(s.message());
  }
  for (const auto& out : cloud_out) {
    if (!out->WaitForMatched(1, std::chrono::seconds(20))) return Fail("no reader of the relay");
  }
  if (!pub->WaitForMatched(1, std::chrono::seconds(20))) return Fail("no reader on /tf");
  for (std::size_t i = 0; i < cloud_in.size(); ++i) {
    if (Status s = CloudSub::Create(participant, argv[2 * i], vdds::QosKind::kSensorData, so,
                                    nullptr, &cloud_in[i]);
        !s.ok()) {
      return Fail(s.message());
    }
  }
  if (Status s = Sub::Create(participant, "/odom", vdds::QosKind::kSensorData, so, nullptr, &sub);
      !s.ok()) {
    return Fail(s.message());
  }
  tf2_msgs::msg::TFMessage msg;
  msg.transforms().resize(1);
  auto& t = msg.transforms()[0];
  t.header().frame_id(parent);
  t.child_frame_id(child);
  const auto end = End(seconds);
  std::uint64_t n = 0;
  while (Running(end)) {
    sub->WaitForData(std::chrono::milliseconds(2));
    for (std::size_t i = 0; i < cloud_in.size(); ++i) {
      while (auto* smp = cloud_in[i]->Acquire()) cloud_out[i]->Write(smp->msg);
      cloud_in[i]->Release();
    }
    while (auto* smp = sub->Acquire()) {
      t.header().stamp() = smp->msg.header().stamp();
      const auto& p = smp->msg.pose().pose();
      t.transform().translation().x(p.position().x());
      t.transform().translation().y(p.position().y());
      t.transform().translation().z(p.position().z());
      t.transform().rotation() = p.orientation();
      pub->Write(msg);
      ++n;
    }
    sub->Release();
  }
  std::printf("republished %llu odometry messages as %s -> %s\n",
              static_cast<unsigned long long>(n), parent.c_str(), child.c_str());
  return 0;
}

struct Registration {
  std::unique_ptr<vdds::Subscriber<sensor_msgs::msg::PointCloud2PubSubType>> in;
  std::unique_ptr<vdds::Publisher<sensor_msgs::msg::PointCloud2PubSubType>> out;
  Eigen::Isometry3d T_base_sensor;
  std::vector<sensor_msgs::msg::PointCloud2> pending;
};

std::uint32_t Offset(const sensor_msgs::msg::PointCloud2& c, const char* name, std::uint8_t type) {
  for (const auto& f : c.fields()) {
    if (f.name() == name && f.datatype() == type) return f.offset();
  }
  return std::numeric_limits<std::uint32_t>::max();
}

// Deskews `c` into odom in place; false when the poses do not yet reach its newest point.
bool RegisterCloud(const voxtrav::input::PoseBuffer& poses, const Eigen::Isometry3d& T_base_sensor,
                   sensor_msgs::msg::PointCloud2* c) {
  const std::uint32_t ox = Offset(*c, "x", 7), oy = Offset(*c, "y", 7), oz = Offset(*c, "z", 7);
  const std::uint32_t ot = Offset(*c, "timestamp", 8);
  if (ox == std::numeric_limits<std::uint32_t>::max() || ot == std::numeric_limits<std::uint32_t>::max()) {
    return true;  // not the simulator's layout: passed on unchanged (the daemon counts it)
  }
  const std::size_t n = static_cast<std::size_t>(c->width()) * c->height();
  std::uint8_t* data = c->data().data();
  double newest = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    double ts;
    std::memcpy(&ts, data + i * c->point_step() + ot, 8);
    newest = std::max(newest, ts);
  }
  if (poses.empty() || static_cast<double>(poses.newest_ns()) * 1e-9 < newest - 1e-6) return false;
  for (std::size_t i = 0; i < n; ++i) {
    std::uint8_t* p = data + i * c->point_step();
    float x, y, z;
    double ts;
    std::memcpy(&x, p + ox, 4);
    std::memcpy(&y, p + oy, 4);
    std::memcpy(&z, p + oz, 4);
    std::memcpy(&ts, p + ot, 8);
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) continue;
    Eigen::Isometry3d T_odom_base;
    const auto t_ns = static_cast<std::int64_t>(std::llround(ts * 1e9));
    Eigen::Vector3f q = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
    if (poses.Query(t_ns, &T_odom_base).ok()) {
      q = (T_odom_base * T_base_sensor * Eigen::Vector3d(x, y, z)).cast<float>();
    }
    std::memcpy(p + ox, &q.x(), 4);
    std::memcpy(p + oy, &q.y(), 4);
    std::memcpy(p + oz, &q.z(), 4);
  }
  c->header().frame_id("odom");
  return true;
}

int Register(vdds::Participant& participant, double seconds, int argc, char** argv) {
  if (argc < 4 || (argc - 1) % 3 != 0) {
    return Fail("register needs ODOM_OUT IN OUT \"tx ty tz qx qy qz qw\" ...");
  }
  const char* odom_out_topic = argv[0];
  ++argv;
  --argc;
  using CloudSub = vdds::Subscriber<sensor_msgs::msg::PointCloud2PubSubType>;
  using CloudPub = vdds::Publisher<sensor_msgs::msg::PointCloud2PubSubType>;
  using OdomSub = vdds::Subscriber<nav_msgs::msg::OdometryPubSubType>;
  using OdomPub = vdds::Publisher<nav_msgs::msg::OdometryPubSubType>;
  std::vector<Registration> regs(static_cast<std::size_t>(argc / 3));
  vdds::SubscriberOptions so;
  so.ring_capacity = 8;
  std::unique_ptr<OdomPub> odom_out;
  if (Status s = OdomPub::Create(participant, odom_out_topic, vdds::QosKind::kSensorData, &odom_out);
      !s.ok()) {
    return Fail(s.message());
  }
  for (std::size_t r = 0; r < regs.size(); ++r) {
    std::vector<std::string> w;
    if (!Parse(argv[3 * r + 2], 7, &w)) return Fail(fmt::format("bad extrinsic '{}'", argv[3 * r + 2]));
    regs[r].T_base_sensor = ParsePose(w, 0);
    if (Status s = CloudPub::Create(participant, argv[3 * r + 1], vdds::QosKind::kSensorData,
                                    &regs[r].out);
        !s.ok()) {
      return Fail(s.message());
    }
  }
  if (!odom_out->WaitForMatched(1, std::chrono::seconds(20))) return Fail("no odometry reader");
  for (Registration& reg : regs) {
    if (!reg.out->WaitForMatched(1, std::chrono::seconds(20))) return Fail("no cloud reader");
  }
  for (std::size_t r = 0; r < regs.size(); ++r) {
    if (Status s = CloudSub::Create(participant, argv[3 * r], vdds::QosKind::kSensorData, so,
                                    nullptr, &regs[r].in);
        !s.ok()) {
      return Fail(s.message());
    }
  }
  std::unique_ptr<OdomSub> odom;
  so.ring_capacity = 64;
  if (Status s = OdomSub::Create(participant, "/odom", vdds::QosKind::kSensorData, so, nullptr, &odom);
      !s.ok()) {
    return Fail(s.message());
  }
  voxtrav::input::PoseBuffer poses;
  if (Status s = poses.Plan(1024); !s.ok()) return Fail(s.message());
  const auto end = End(seconds);
  while (Running(end)) {
    odom->WaitForData(std::chrono::milliseconds(5));
    while (auto* smp = odom->Acquire()) {
      (void)voxtrav::input::PoseDecoder::Decode(smp->msg, &poses).ok();
      odom_out->Write(smp->msg);
    }
    odom->Release();
    for (Registration& reg : regs) {
      while (auto* smp = reg.in->Acquire()) reg.pending.push_back(smp->msg);
      reg.in->Release();
      while (!reg.pending.empty() && RegisterCloud(poses, reg.T_base_sensor, &reg.pending.front())) {
        reg.out->Write(reg.pending.front());
        std::printf("registered a cloud of %s into odom\n", reg.out->topic_name().c_str());
        std::fflush(stdout);
        reg.pending.erase(reg.pending.begin());
      }
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: tf_helper static|odom-to-tf|register DOMAIN SECONDS ...\n");
    return 64;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const std::string mode = argv[1];
  vdds::ParticipantOptions po;
  po.name = "tf_helper";
  po.domain_id = std::atoi(argv[2]);
  const double seconds = std::atof(argv[3]);
  std::unique_ptr<vdds::Participant> participant;
  if (const Status s = vdds::Participant::Create(po, &participant); !s.ok()) return Fail(s.message());
  if (mode == "static") return Static(*participant, seconds, argc - 4, argv + 4);
  if (mode == "odom-to-tf" && argc >= 6) {
    return OdomToTf(*participant, seconds, argv[4], argv[5], argc - 6, argv + 6);
  }
  if (mode == "register") return Register(*participant, seconds, argc - 4, argv + 4);
  std::fprintf(stderr, "tf_helper: unknown mode or arguments\n");
  return 64;
}

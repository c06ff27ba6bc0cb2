// Tests of input/transform_buffer.hpp and input/tf_decoder.hpp: chains composed across static and
// dynamic links (against the same chain multiplied out by hand), interpolation of /tf links,
// static links valid at any time and replaced by the latest, the bounded frame table and link
// pool (drop and count), every rejection reason, base aliases, the TFMessage decoder with its
// pose feed (T_odom_base composed from odom -> base_footprint -> base), and no allocation in the
// insert, lookup and decode paths.
#include "voxtrav/runtime/input/transform_buffer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "alloc_counter.hpp"
#include "tf2_msgs/msg/TFMessage.h"
#include "voxtrav/runtime/input/tf_decoder.hpp"

namespace voxtrav::input {
namespace {

constexpr std::int64_t kSec = 1'000'000'000;

TransformBufferConfig Config() {
  TransformBufferConfig c;
  c.max_frames = 16;
  c.max_dynamic_links = 4;
  c.history_samples = 64;
  c.frames = {"odom", "base"};
  c.aliases = {{"base_link", "base"}};
  return c;
}

void Plan(TransformBuffer* b, const TransformBufferConfig& c = Config()) {
  const Status s = b->Plan(c);
  ASSERT_TRUE(s.ok()) << s.message();
}

Eigen::Quaterniond Yaw(double rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(rad, Eigen::Vector3d::UnitZ()));
}
Eigen::Quaterniond Pitch(double rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(rad, Eigen::Vector3d::UnitY()));
}

Eigen::Isometry3d Iso(const Eigen::Vector3d& t, const Eigen::Quaterniond& q) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.normalized().toRotationMatrix();
  T.translation() = t;
  return T;
}

void Insert(TransformBuffer* b, const char* parent, const char* child, std::int64_t t_ns,
            const Eigen::Vector3d& t, const Eigen::Quaterniond& q, LinkKind kind) {
  const Status s = b->Insert(parent, child, t_ns, t, q, kind);
  ASSERT_TRUE(s.ok()) << s.message();
}

Eigen::Isometry3d Lookup(const TransformBuffer& b, const char* target, const char* source,
                         std::int64_t t_ns, bool* all_static = nullptr) {
  RigidTransform T;
  const Status s = b.Lookup(b.Find(target), b.Find(source), t_ns, &T, all_static);
  EXPECT_TRUE(s.ok()) << s.message();
  return T.ToIsometry();
}

TEST(TransformBufferTest, ComposesStaticChainsUpDownAndAcrossBranches) {
  TransformBuffer b;
  Plan(&b);
  const auto q1 = Yaw(0.3), q2 = Pitch(-0.7), q3 = Yaw(1.1) * Pitch(0.2);
  const Eigen::Vector3d t1(0.4, 0.0, 0.1), t2(0.05, -0.02, 0.3), t3(1.0, 2.0, 3.0);
  Insert(&b, "base", "lidar_mount", 0, t1, q1, LinkKind::kStatic);
  Insert(&b, "lidar_mount", "lidar", 0, t2, q2, LinkKind::kStatic);
  Insert(&b, "base", "camera", 0, t3, q3, LinkKind::kStatic);
  const Eigen::Isometry3d T_base_lidar = Iso(t1, q1) * Iso(t2, q2);
  bool all_static = false;
  EXPECT_TRUE(Lookup(b, "base", "lidar", 0, &all_static).isApprox(T_base_lidar, 1e-12));
  EXPECT_TRUE(all_static);
  // Any time: static links do not depend on it.
  EXPECT_TRUE(Lookup(b, "base", "lidar", 123 * kSec).isApprox(T_base_lidar, 1e-12));
  EXPECT_TRUE(Lookup(b, "lidar", "base", 0).isApprox(T_base_lidar.inverse(), 1e-12));
  // Sibling branches meet at base: T_camera_lidar = T_base_camera^-1 * T_base_lidar.
  EXPECT_TRUE(
      Lookup(b, "camera", "lidar", 0).isApprox(Iso(t3, q3).inverse() * T_base_lidar, 1e-12));
  RigidTransform T;
  ASSERT_TRUE(b.LookupStatic(b.Find("base"), b.Find("lidar"), &T).ok());
  EXPECT_TRUE(T.ToIsometry().isApprox(T_base_lidar, 1e-12));
  ASSERT_TRUE(b.Lookup(b.Find("lidar"), b.Find("lidar"), 0, &T).ok());
  EXPECT_TRUE(T.ToIsometry().isApprox(Eigen::Isometry3d::Identity()));
  // Not connected: odom has no link yet.
  const Status s = b.Lookup(b.Find("odom"), b.Find("lidar"), 0, &T);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(s.message()).find("not connected"), std::string::npos) << s.message();
  EXPECT_EQ(b.counters().static_links.load(), 3u);
  EXPECT_EQ(b.counters().frames.load(), 5u);
}

// A mount split into a pure translation and a pure rotation composes without rounding: the chain
// gives the very bits of the single transform (what the daemon's /tf_static extrinsics rely on
// to equal the YAML ones).
TEST(TransformBufferTest, TranslationThenRotationComposesExactly) {
  TransformBuffer b;
  Plan(&b);
  const Eigen::Quaterniond q(0.0, std::sqrt(0.5), 0.0, std::sqrt(0.5));  // w, x, y, z
  const Eigen::Vector3d t(0.4, 0.0, 0.1);
  Insert(&b, "base", "mount", 0, t, Eigen::Quaterniond::Identity(), LinkKind::kStatic);
  Insert(&b, "mount", "housing", 0, Eigen::Vector3d::Zero(), q, LinkKind::kStatic);
  Insert(&b, "housing", "lidar", 0, Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity(),
         LinkKind::kStatic);
  RigidTransform T;
  ASSERT_TRUE(b.LookupStatic(b.Find("base"), b.Find("lidar"), &T).ok());
  const Eigen::Isometry3d direct = Iso(t, q);
  const Eigen::Isometry3d chain = T.ToIsometry();
  EXPECT_EQ(chain.matrix(), direct.matrix());
}

TEST(TransformBufferTest, InterpolatesDynamicLinksAndIsExactAtSamples) {
  TransformBuffer b;
  Plan(&b);
  Insert(&b, "odom", "base_footprint", 10 * kSec, Eigen::Vector3d(0, 0, 0), Yaw(0.0),
         LinkKind::kDynamic);
  Insert(&b, "odom", "base_footprint", 11 * kSec, Eigen::Vector3d(1, 2, 0), Yaw(M_PI / 2),
         LinkKind::kDynamic);
  Insert(&b, "base_footprint", "base", 0, Eigen::Vector3d(0, 0, 0.3), Eigen::Quaterniond::Identity(),
         LinkKind::kStatic);
  bool all_static = true;
  const Eigen::Isometry3d mid = Lookup(b, "odom", "base", 10 * kSec + kSec / 2, &all_static);
  EXPECT_FALSE(all_static);
  EXPECT_TRUE(mid.translation().isApprox(Eigen::Vector3d(0.5, 1.0, 0.3), 1e-12));
  EXPECT_TRUE(mid.linear().isApprox(Yaw(M_PI / 4).toRotationMatrix(), 1e-12));
  const Eigen::Isometry3d at = Lookup(b, "odom", "base", 11 * kSec);
  EXPECT_EQ(at.translation(), Eigen::Vector3d(1, 2, 0.3));
  // "base_link" is an alias of base: the same chain.
  EXPECT_TRUE(Lookup(b, "odom", "base_link", 11 * kSec).isApprox(at));
  // Outside the history: refused, naming the link.
  RigidTransform T;
  const Status s = b.Lookup(b.Find("odom"), b.Find("base"), 9 * kSec, &T);
  EXPECT_EQ(s.code(), StatusCode::kOutOfRange);
  EXPECT_NE(std::string(s.message()).find("'odom' -> 'base_footprint'"), std::string::npos)
      << s.message();
  // Not rigid: a static lookup refuses a chain with a /tf link.
  EXPECT_EQ(b.LookupStatic(b.Find("odom"), b.Find("base"), &T).code(), StatusCode::kUnsupported);
}

TEST(TransformBufferTest, GapsInADynamicLinkAreNotInterpolated) {
  TransformBufferConfig c = Config();
  c.max_gap_ns = kSec / 2;
  TransformBuffer b;
  Plan(&b, c);
  Insert(&b, "odom", "base", 0, Eigen::Vector3d::Zero(), Yaw(0), LinkKind::kDynamic);
  Insert(&b, "odom", "base", kSec, Eigen::Vector3d::UnitX(), Yaw(0), LinkKind::kDynamic);
  RigidTransform T;
  EXPECT_EQ(b.Lookup(b.Find("odom"), b.Find("base"), kSec / 2, &T).code(), StatusCode::kOutOfRange);
}

TEST(TransformBufferTest, StaticLinksTakeTheLatestAndKindsDoNotMix) {
  TransformBuffer b;
  Plan(&b);
  Insert(&b, "base", "lidar", 0, Eigen::Vector3d(1, 0, 0), Yaw(0), LinkKind::kStatic);
  const std::uint64_t g1 = b.static_generation();
  const std::uint64_t topo = b.topology_generation();
  Insert(&b, "base", "lidar", 5 * kSec, Eigen::Vector3d(1, 0, 0), Yaw(0), LinkKind::kStatic);
  EXPECT_EQ(b.static_generation(), g1) << "the same value again changes nothing";
  Insert(&b, "base", "lidar", 0, Eigen::Vector3d(2, 0, 0), Yaw(0), LinkKind::kStatic);
  EXPECT_GT(b.static_generation(), g1);
  EXPECT_EQ(b.topology_generation(), topo);
  EXPECT_EQ(Lookup(b, "base", "lidar", 0).translation(), Eigen::Vector3d(2, 0, 0));
  TfReject why = TfReject::kCount;
  EXPECT_FALSE(b.Insert("base", "lidar", kSec, Eigen::Vector3d::Zero(), Yaw(0), LinkKind::kDynamic,
                        &why)
                   .ok());
  EXPECT_EQ(why, TfReject::kKindConflict);
  Insert(&b, "odom", "base", kSec, Eigen::Vector3d::Zero(), Yaw(0), LinkKind::kDynamic);
  EXPECT_FALSE(
      b.Insert("odom", "base", 0, Eigen::Vector3d::Zero(), Yaw(0), LinkKind::kStatic, &why).ok());
  EXPECT_EQ(why, TfReject::kKindConflict);
  EXPECT_EQ(b.counters().Rejected(TfReject::kKindConflict), 2u);
  EXPECT_EQ(b.counters().accepted_static.load(), 3u);
  EXPECT_EQ(b.counters().accepted_dynamic.load(), 1u);
}

TEST(TransformBufferTest, EveryBadTransformIsDroppedAndCountedByReason) {
  TransformBuffer b;
  Plan(&b);
  Insert(&b, "odom", "base", kSec, Eigen::Vector3d::Zero(), Yaw(0), LinkKind::kDynamic);
  Insert(&b, "base", "a", 0, Eigen::Vector3d::Zero(), Yaw(0), LinkKind::kStatic);
  Insert(&b, "a", "b", 0, Eigen::Vector3d::Zero(), Yaw(0), LinkKind::kStatic);
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  const double nan = std::nan("");
  struct Case {
    std::string parent, child;
    Eigen::Vector3d t;
    Eigen::Quaterniond q;
    LinkKind kind;
    std::int64_t t_ns;
    TfReject want;
  };
  const Case cases[] = {
      {"", "x", zero, Yaw(0), LinkKind::kStatic, 0, TfReject::kBadName},
      {"base", std::string(200, 'x'), zero, Yaw(0), LinkKind::kStatic, 0, TfReject::kBadName},
      {"base", "x", Eigen::Vector3d(nan, 0, 0), Yaw(0), LinkKind::kStatic, 0, TfReject::kNotFinite},
      {"base", "x", zero, Eigen::Quaterniond(0, 0, 0, 0), LinkKind::kStatic, 0,
       TfReject::kZeroQuaternion},
      {"base_link", "base", zero, Yaw(0), LinkKind::kStatic, 0, TfReject::kSelfLink},
      {"x", "x", zero, Yaw(0), LinkKind::kStatic, 0, TfReject::kSelfLink},
      {"b", "odom", zero, Yaw(0), LinkKind::kStatic, 0, TfReject::kCycle},
      {"odom", "a", zero, Yaw(0), LinkKind::kStatic, 0, TfReject::kReparent},
      {"odom", "base", zero, Yaw(0), LinkKind::kDynamic, 0, TfReject::kHistory},  // out of order
  };
  std::uint64_t expected[kTfRejectCount] = {};
  for (const Case& c : cases) {
    TfReject why = TfReject::kCount;
    const Status s = b.Insert(c.parent, c.child, c.t_ns, c.t, c.q, c.kind, &why);
    EXPECT_FALSE(s.ok()) << c.parent << " -> " << c.child;
    EXPECT_EQ(why, c.want) << c.parent << " -> " << c.child << ": " << s.message();
    ++expected[static_cast<std::size_t>(c.want)];
    EXPECT_EQ(b.counters().Rejected(c.want), expected[static_cast<std::size_t>(c.want)])
        << TfRejectName(c.want);
  }
  EXPECT_EQ(b.counters().TotalRejected(), 9u);
  // The tree is unchanged: a -> b still hangs from base, odom -> base keeps its sample.
  EXPECT_EQ(b.Parent(b.Find("a")), b.Find("base"));
  EXPECT_EQ(b.Find("x"), TransformBuffer::kNoFrame);
  EXPECT_EQ(b.counters().frames.load(), 4u);
}

TEST(TransformBufferTest, FullTablesDropNewFramesAndLinksAndCountThem) {
  TransformBufferConfig c = Config();
  c.max_frames = 4;  // odom, base and two more
  c.max_dynamic_links = 1;
  c.history_samples = 4;
  TransformBuffer b;
  Plan(&b, c);
  Insert(&b, "odom", "base", kSec, Eigen::Vector3d::Zero(), Yaw(0), LinkKind::kDynamic);
  TfReject why = TfReject::kCount;
  EXPECT_EQ(b.Insert("base", "wheel", 0, Eigen::Vector3d::Zero(), Yaw(0), LinkKind::kDynamic, &why)
                .code(),
            StatusCode::kBudgetExceeded);
  EXPECT_EQ(why, TfReject::kLinksFull);
  EXPECT_EQ(b.Find("wheel"), TransformBuffer::kNoFrame) << "nothing added for a dropped link";
  Insert(&b, "base", "lidar", 0, Eigen::Vector3d::UnitX(), Yaw(0), LinkKind::kStatic);
  Insert(&b, "lidar", "lens", 0, Eigen::Vector3d::UnitY(), Yaw(0), LinkKind::kStatic);
  EXPECT_EQ(b.Insert("lens", "dust", 0, Eigen::Vector3d::Zero(), Yaw(0), LinkKind::kStatic, &why)
                .code(),
            StatusCode::kBudgetExceeded);
  EXPECT_EQ(why, TfReject::kFramesFull);
  EXPECT_EQ(b.counters().Rejected(TfReject::kFramesFull), 1u);
  EXPECT_EQ(b.counters().Rejected(TfReject::kLinksFull), 1u);
  EXPECT_EQ(b.frame_count(), 4u);
  // What is in still composes.
  EXPECT_EQ(Lookup(b, "base", "lens", 0).translation(), Eigen::Vector3d(1, 1, 0));
  // A full history evicts its oldest samples: the first second is gone.
  for (int i = 2; i <= 6; ++i) {
    Insert(&b, "odom", "base", i * kSec, Eigen::Vector3d(i, 0, 0), Yaw(0), LinkKind::kDynamic);
  }
  RigidTransform T;
  EXPECT_EQ(b.Lookup(b.Find("odom"), b.Find("base"), kSec, &T).code(), StatusCode::kOutOfRange);
  EXPECT_EQ(Lookup(b, "odom", "lens", 3 * kSec).translation(), Eigen::Vector3d(4, 1, 0));
}

TEST(TransformBufferTest, ConfigIsValidated) {
  TransformBufferConfig c = Config();
  EXPECT_TRUE(c.Validate().ok());
  c.max_frames = 1;
  EXPECT_FALSE(c.Validate().ok());
  c = Config();
  c.aliases.emplace_back("odom", "base");  // an alias that is also a frame
  EXPECT_FALSE(c.Validate().ok());
  c = Config();
  c.aliases.emplace_back("base_link", "odom");  // twice
  EXPECT_FALSE(c.Validate().ok());
  c = Config();
  c.max_frames = 2;
  c.max_dynamic_links = 1;
  c.frames = {"odom", "base", "lidar"};
  const Status s = c.Validate();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(std::string(s.message()).find("3 frames named"), std::string::npos) << s.message();
}

// Finding: tf.buffer_samples x max_dynamic_links was unbounded, so a large configuration made
// Plan allocate without limit (std::bad_alloc out of Create). The product has a budget now.
TEST(TransformBufferTest, HistoriesOverTheBudgetAreRefusedBeforeAnyAllocation) {
  TransformBufferConfig c = Config();
  c.max_frames = TransformBuffer::kMaxFrames;
  c.max_dynamic_links = TransformBuffer::kMaxFrames;
  c.history_samples = 65536;  // 4096 x 65536 x 64 bytes = 16 GiB
  Status s = c.Validate();
  EXPECT_EQ(s.code(), StatusCode::kBudgetExceeded) << s.message();
  EXPECT_NE(std::string(s.message()).find("history samples"), std::string::npos) << s.message();
  // 64 x 65536 = 2^22 samples (256 MiB): over the budget too, refused by Plan with the reason.
  c.max_dynamic_links = 64;
  TransformBuffer b;
  s = b.Plan(c);
  EXPECT_EQ(s.code(), StatusCode::kBudgetExceeded) << s.message();
  // At the budget (32 x 65536 = 2^21 samples) it is valid.
  c.max_dynamic_links = 32;
  EXPECT_TRUE(c.Validate().ok());
}

// Finding: per-point lookups formatted a Status on every failure. TryLookup gives the same
// transforms bit for bit and the failures as a TfLookup.
TEST(TransformBufferTest, TryLookupIsLookupWithoutTheReasonText) {
  TransformBufferConfig c = Config();
  c.max_gap_ns = kSec / 2;
  TransformBuffer b;
  Plan(&b, c);
  Insert(&b, "odom", "base_footprint", 10 * kSec, Eigen::Vector3d(0, 0, 0), Yaw(0.0),
         LinkKind::kDynamic);
  Insert(&b, "odom", "base_footprint", 10 * kSec + kSec / 4, Eigen::Vector3d(1, 2, 0),
         Yaw(M_PI / 2), LinkKind::kDynamic);
  Insert(&b, "odom", "base_footprint", 12 * kSec, Eigen::Vector3d(3, 2, 0), Yaw(M_PI / 3),
         LinkKind::kDynamic);
  Insert(&b, "base_footprint", "base", 0, Eigen::Vector3d(0, 0, 0.3), Pitch(0.2), LinkKind::kStatic);
  Insert(&b, "base", "lidar", 0, Eigen::Vector3d(0.4, 0, 0.1), Yaw(0.1), LinkKind::kStatic);
  const auto odom = b.Find("odom"), base = b.Find("base"), lidar = b.Find("lidar");
  for (const std::int64_t t : {10 * kSec, 10 * kSec + kSec / 8, 10 * kSec + kSec / 4}) {
    RigidTransform a, tried;
    bool st_a = true, st_t = true;
    ASSERT_TRUE(b.Lookup(lidar, odom, t, &a, &st_a).ok());
    ASSERT_EQ(b.TryLookup(lidar, odom, t, &tried, &st_t), TfLookup::kOk);
    EXPECT_EQ(tried.rotation.coeffs(), a.rotation.coeffs());
    EXPECT_EQ(tried.translation, a.translation);
    EXPECT_EQ(st_t, st_a);
  }
  RigidTransform T, untouched;
  untouched.translation = Eigen::Vector3d(7, 7, 7);
  T = untouched;
  EXPECT_EQ(b.TryLookup(odom, base, 9 * kSec, &T), TfLookup::kNoSample);   // before the history
  EXPECT_EQ(b.TryLookup(odom, base, 13 * kSec, &T), TfLookup::kNoSample);  // after it
  EXPECT_EQ(b.TryLookup(odom, base, 11 * kSec, &T), TfLookup::kNoSample);  // in its gap
  EXPECT_EQ(T.translation, untouched.translation);
  EXPECT_EQ(b.TryLookup(odom, 999, 11 * kSec, &T), TfLookup::kNotFound);
  Insert(&b, "elsewhere", "nowhere", 0, Eigen::Vector3d::Zero(), Yaw(0), LinkKind::kStatic);
  EXPECT_EQ(b.TryLookup(odom, b.Find("nowhere"), 0, &T), TfLookup::kNotFound);
  EXPECT_EQ(b.TryLookupStatic(odom, base, &T), TfLookup::kNotRigid);
  const auto footprint = b.Find("base_footprint");
  ASSERT_EQ(b.TryLookupStatic(footprint, lidar, &T), TfLookup::kOk);
  RigidTransform S;
  ASSERT_TRUE(b.LookupStatic(footprint, lidar, &S).ok());
  EXPECT_EQ(T.translation, S.translation);
  // The Status forms keep their reasons.
  const Status gap = b.Lookup(odom, base, 11 * kSec, &T);
  EXPECT_EQ(gap.code(), StatusCode::kOutOfRange);
  EXPECT_NE(std::string(gap.message()).find("'odom' -> 'base_footprint'"), std::string::npos)
      << gap.message();
  EXPECT_NE(std::string(gap.message()).find("gap"), std::string::npos) << gap.message();
  const Status rigid = b.LookupStatic(odom, base, &T);
  EXPECT_EQ(rigid.code(), StatusCode::kUnsupported);
  EXPECT_NE(std::string(rigid.message()).find("is a /tf link"), std::string::npos)
      << rigid.message();
}

// Finding: a dynamic link that stops being published kept its slot forever, so new links were
// refused. Links beyond the horizon are reclaimed when the pool is empty, and counted.
TEST(TransformBufferTest, StaleDynamicLinksGiveTheirSlotsToNewLinks) {
  TransformBufferConfig c = Config();  // 4 dynamic links
  c.link_horizon_ns = 2 * kSec;
  TransformBuffer b;
  Plan(&b, c);
  for (const char* child : {"wheel_a", "wheel_b", "wheel_c", "wheel_d"}) {
    Insert(&b, "base", child, kSec, Eigen::Vector3d::UnitX(), Yaw(0), LinkKind::kDynamic);
  }
  TfReject why = TfReject::kCount;
  // Every link is recent: a fifth is refused as before.
  EXPECT_EQ(b.Insert("base", "arm", kSec, Eigen::Vector3d::Zero(), Yaw(0), LinkKind::kDynamic, &why)
                .code(),
            StatusCode::kBudgetExceeded);
  EXPECT_EQ(why, TfReject::kLinksFull);
  // wheel_a keeps being published; the others stop.
  for (int i = 2; i <= 4; ++i) {
    Insert(&b, "base", "wheel_a", i * kSec, Eigen::Vector3d::UnitX(), Yaw(0), LinkKind::kDynamic);
  }
  const std::uint64_t topo = b.topology_generation();
  Insert(&b, "base", "arm", 4 * kSec, Eigen::Vector3d::UnitY(), Yaw(0), LinkKind::kDynamic);
  EXPECT_EQ(b.counters().reclaimed_links.load(), 3u);
  EXPECT_EQ(b.counters().dynamic_links.load(), 2u);
  EXPECT_GT(b.topology_generation(), topo);
  EXPECT_EQ(b.Parent(b.Find("wheel_b")), TransformBuffer::kNoFrame);
  RigidTransform T;
  EXPECT_EQ(b.TryLookup(b.Find("base"), b.Find("wheel_b"), kSec, &T), TfLookup::kNotFound);
  EXPECT_EQ(Lookup(b, "base", "arm", 4 * kSec).translation(), Eigen::Vector3d::UnitY());
  EXPECT_EQ(Lookup(b, "base", "wheel_a", 3 * kSec).translation(), Eigen::Vector3d::UnitX());
  // A reclaimed link published again is a new link with a fresh history (not its old samples).
  Insert(&b, "base", "wheel_b", 5 * kSec, Eigen::Vector3d::UnitZ(), Yaw(0), LinkKind::kDynamic);
  EXPECT_EQ(b.TryLookup(b.Find("base"), b.Find("wheel_b"), kSec, &T), TfLookup::kNoSample);
  EXPECT_EQ(Lookup(b, "base", "wheel_b", 5 * kSec).translation(), Eigen::Vector3d::UnitZ());
  EXPECT_EQ(b.counters().dynamic_links.load(), 3u);
  // Without a horizon nothing is reclaimed.
  TransformBufferConfig never = Config();
  TransformBuffer n;
  Plan(&n, never);
  for (const char* child : {"wheel_a", "wheel_b", "wheel_c", "wheel_d"}) {
    Insert(&n, "base", child, kSec, Eigen::Vector3d::UnitX(), Yaw(0), LinkKind::kDynamic);
  }
  Insert(&n, "base", "wheel_a", 100 * kSec, Eigen::Vector3d::UnitX(), Yaw(0), LinkKind::kDynamic);
  EXPECT_EQ(n.Insert("base", "arm", 100 * kSec, Eigen::Vector3d::Zero(), Yaw(0), LinkKind::kDynamic)
                .code(),
            StatusCode::kBudgetExceeded);
  EXPECT_EQ(n.counters().reclaimed_links.load(), 0u);
}

TEST(TransformBufferTest, OnPathFindsTheLinksBetweenTwoFrames) {
  TransformBuffer b;
  Plan(&b);
  Insert(&b, "map", "odom", 0, Eigen::Vector3d::Zero(), Yaw(0), LinkKind::kStatic);
  Insert(&b, "odom", "base_footprint", kSec, Eigen::Vector3d::Zero(), Yaw(0), LinkKind::kDynamic);
  Insert(&b, "base_footprint", "base", 0, Eigen::Vector3d::Zero(), Yaw(0), LinkKind::kStatic);
  Insert(&b, "base", "lidar", 0, Eigen::Vector3d::Zero(), Yaw(0), LinkKind::kStatic);
  const auto id = [&](const char* n) { return b.Find(n); };
  bool top = false;
  EXPECT_TRUE(b.OnPath(id("odom"), id("base"), id("base_footprint"), &top));
  EXPECT_FALSE(top);
  EXPECT_TRUE(b.OnPath(id("odom"), id("base"), id("odom"), &top));
  EXPECT_TRUE(top);
  EXPECT_FALSE(b.OnPath(id("odom"), id("base"), id("lidar")));
  EXPECT_FALSE(b.OnPath(id("odom"), id("base"), id("map")));
  EXPECT_TRUE(b.OnPath(id("lidar"), id("map"), id("odom")));
  EXPECT_TRUE(b.Connected(id("lidar"), id("map")));
}

geometry_msgs::msg::TransformStamped Tf(const std::string& parent, const std::string& child,
                                        std::int64_t t_ns, const Eigen::Vector3d& t,
                                        const Eigen::Quaterniond& q) {
  geometry_msgs::msg::TransformStamped m;
  m.header().frame_id(parent);
  m.header().stamp().sec(static_cast<std::int32_t>(t_ns / kSec));
  m.header().stamp().nanosec(static_cast<std::uint32_t>(t_ns % kSec));
  m.child_frame_id(child);
  m.transform().translation().x(t.x());
  m.transform().translation().y(t.y());
  m.transform().translation().z(t.z());
  m.transform().rotation().x(q.x());
  m.transform().rotation().y(q.y());
  m.transform().rotation().z(q.z());
  m.transform().rotation().w(q.w());
  return m;
}

TEST(TfDecoderTest, InsertsEveryTransformAndCountsTheBadOnes) {
  TransformBuffer b;
  Plan(&b);
  tf2_msgs::msg::TFMessage msg;
  msg.transforms().push_back(Tf("base", "mount", 0, Eigen::Vector3d(0.4, 0, 0.1), Yaw(0)));
  msg.transforms().push_back(Tf("mount", "lidar", 0, Eigen::Vector3d::Zero(), Pitch(1.0)));
  msg.transforms().push_back(Tf("mount", "mount", 0, Eigen::Vector3d::Zero(), Yaw(0)));
  auto bad_stamp = Tf("base", "imu", 0, Eigen::Vector3d::Zero(), Yaw(0));
  bad_stamp.header().stamp().nanosec(1'000'000'000u);
  msg.transforms().push_back(bad_stamp);
  TfDecodeStats st;
  const Status s = DecodeTf(msg, LinkKind::kStatic, &b, nullptr, &st);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(std::string(s.message()).find("same frame"), std::string::npos) << s.message();
  EXPECT_EQ(st.inserted, 2u);
  EXPECT_EQ(st.rejected, 2u);
  EXPECT_EQ(b.counters().Rejected(TfReject::kInvalidStamp), 1u);
  EXPECT_EQ(b.counters().Rejected(TfReject::kSelfLink), 1u);
  EXPECT_TRUE(Lookup(b, "base", "lidar", 0)
                  .isApprox(Iso(Eigen::Vector3d(0.4, 0, 0.1), Yaw(0)) *
                                Iso(Eigen::Vector3d::Zero(), Pitch(1.0)),
                            1e-12));
}

TEST(TfDecoderTest, FeedsPosesComposedAlongTheOdomBaseChain) {
  TransformBuffer b;
  Plan(&b);
  PoseBuffer poses;
  ASSERT_TRUE(poses.Plan(16).ok());
  TfPoseFeed feed;
  feed.odom = b.Find("odom");
  feed.base = b.Find("base");
  feed.poses = &poses;
  // The dynamic link arrives before the static part of the chain: odom and base are not
  // connected yet, so there is no pose to feed.
  tf2_msgs::msg::TFMessage dyn;
  dyn.transforms().push_back(
      Tf("odom", "base_footprint", 10 * kSec, Eigen::Vector3d(1, 0, 0), Yaw(0.5)));
  dyn.transforms().push_back(Tf("base", "lidar", 10 * kSec, Eigen::Vector3d::Zero(), Yaw(0)));
  TfDecodeStats st;
  EXPECT_TRUE(DecodeTf(dyn, LinkKind::kDynamic, &b, &feed, &st).ok());
  EXPECT_EQ(st.inserted, 2u);
  EXPECT_EQ(st.poses, 0u);
  EXPECT_EQ(st.pose_failures, 0u);
  tf2_msgs::msg::TFMessage stat;
  stat.transforms().push_back(
      Tf("base_footprint", "base_link", 0, Eigen::Vector3d(0, 0, 0.4), Eigen::Quaterniond::Identity()));
  ASSERT_TRUE(DecodeTf(stat, LinkKind::kStatic, &b, &feed, &st).ok());
  EXPECT_EQ(st.poses, 0u) << "static messages feed nothing";
  dyn.transforms().clear();
  dyn.transforms().push_back(
      Tf("odom", "base_footprint", 11 * kSec, Eigen::Vector3d(2, 0, 0), Yaw(0.5)));
  dyn.transforms().push_back(Tf("base", "lidar", 11 * kSec, Eigen::Vector3d::Zero(), Yaw(0)));
  ASSERT_TRUE(DecodeTf(dyn, LinkKind::kDynamic, &b, &feed, &st).ok());
  EXPECT_EQ(st.poses, 1u) << "base -> lidar is not on the odom -> base chain";
  ASSERT_EQ(poses.size(), 1u);
  EXPECT_EQ(poses.At(0).t_ns, 11 * kSec);
  EXPECT_TRUE(poses.At(0).position.isApprox(Eigen::Vector3d(2, 0, 0.4)));
  EXPECT_TRUE(poses.At(0).orientation.isApprox(Yaw(0.5)));
  // A second /tf link on the chain that does not cover the stamp: the lookup fails, counted.
  tf2_msgs::msg::TFMessage wobble;
  wobble.transforms().push_back(
      Tf("base_link", "base_inertia", 20 * kSec, Eigen::Vector3d::Zero(), Yaw(0)));
  ASSERT_TRUE(DecodeTf(wobble, LinkKind::kDynamic, &b, &feed, &st).ok()) << "not on the chain";
  EXPECT_EQ(st.poses + st.pose_failures, 0u);
}

TEST(TfDecoderTest, APoseLookupThatFailsIsCounted) {
  TransformBuffer b;
  Plan(&b);
  PoseBuffer poses;
  ASSERT_TRUE(poses.Plan(16).ok());
  TfPoseFeed feed{b.Find("odom"), b.Find("base"), &poses};
  tf2_msgs::msg::TFMessage msg;
  msg.transforms().push_back(Tf("odom", "base_footprint", 10 * kSec, Eigen::Vector3d::Zero(), Yaw(0)));
  msg.transforms().push_back(Tf("base_footprint", "base", 12 * kSec, Eigen::Vector3d::Zero(), Yaw(0)));
  TfDecodeStats st;
  const Status s = DecodeTf(msg, LinkKind::kDynamic, &b, &feed, &st);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(std::string(s.message()).find("'base_footprint' -> 'base'"), std::string::npos)
      << s.message();
  EXPECT_EQ(st.inserted, 2u);
  EXPECT_EQ(st.pose_failures, 2u) << "neither link covers the other's stamp";
  EXPECT_EQ(st.poses, 0u);
}

TEST(TfDecoderTest, ADirectOdomBaseTransformGivesItsOwnPose) {
  TransformBuffer b;
  Plan(&b);
  PoseBuffer poses;
  ASSERT_TRUE(poses.Plan(16).ok());
  TfPoseFeed feed{b.Find("odom"), b.Find("base"), &poses};
  tf2_msgs::msg::TFMessage msg;
  const Eigen::Quaterniond q = Yaw(0.25) * Pitch(0.1);
  msg.transforms().push_back(Tf("odom", "base_link", 5 * kSec, Eigen::Vector3d(1, 2, 3), q));
  TfDecodeStats st;
  ASSERT_TRUE(DecodeTf(msg, LinkKind::kDynamic, &b, &feed, &st).ok());
  ASSERT_EQ(poses.size(), 1u);
  EXPECT_EQ(poses.At(0).position, Eigen::Vector3d(1, 2, 3));
  EXPECT_TRUE(poses.At(0).orientation.isApprox(q, 1e-15));
}

TEST(TransformBufferTest, InsertLookupAndDecodeDoNotAllocate) {
  TransformBuffer b;
  Plan(&b);
  PoseBuffer poses;
  ASSERT_TRUE(poses.Plan(64).ok());
  TfPoseFeed feed{b.Find("odom"), b.Find("base"), &poses};
  std::vector<tf2_msgs::msg::TFMessage> msgs(20);
  for (int i = 0; i < 20; ++i) {
    msgs[static_cast<std::size_t>(i)].transforms().push_back(
        Tf("odom", "base_footprint", (10 + i) * kSec, Eigen::Vector3d(i, 0, 0), Yaw(0.1 * i)));
    msgs[static_cast<std::size_t>(i)].transforms().push_back(
        Tf("a_frame_name_longer_than_any_small_string_buffer", "lidar", (10 + i) * kSec,
           Eigen::Vector3d::Zero(), Yaw(0)));
  }
  tf2_msgs::msg::TFMessage statics;
  statics.transforms().push_back(Tf("base_footprint", "base", 0, Eigen::Vector3d(0, 0, 0.3), Yaw(0)));
  statics.transforms().push_back(
      Tf("base", "a_frame_name_longer_than_any_small_string_buffer", 0, Eigen::Vector3d::UnitX(),
         Pitch(0.3)));
  std::uint64_t allocations = 0;
  bool ok = true;
  {
    test::AllocScope scope;
    TfDecodeStats st;
    ok &= DecodeTf(statics, LinkKind::kStatic, &b, &feed, &st).ok();
    for (const auto& m : msgs) ok &= DecodeTf(m, LinkKind::kDynamic, &b, &feed, &st).ok();
    RigidTransform T;
    for (int i = 0; i < 100; ++i) {
      ok &= b.Lookup(b.Find("lidar"), b.Find("odom"), 12 * kSec + i * (kSec / 10), &T).ok();
      ok &= b.LookupStatic(b.Find("base"), b.Find("base_link"), &T).ok();
    }
    ok &= !b.Lookup(b.Find("lidar"), b.Find("odom"), 0, &T).ok();  // error messages too
    allocations = scope.allocations();
  }
  EXPECT_TRUE(ok);
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(poses.size(), 20u);
}

}  // namespace
}  // namespace voxtrav::input

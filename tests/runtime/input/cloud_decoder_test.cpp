#include "voxtrav/runtime/input/cloud_decoder.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>

#include "alloc_counter.hpp"
#include "test_cloud.hpp"

namespace voxtrav::input {
namespace {

using test::Field;
using test::kF32;
using test::kF64;
using test::kI16;
using test::kI32;
using test::kStampNs;
using test::kU16;
using test::kU32;
using test::kU8;
using test::TestCloud;
using test::XyziFields;

std::unique_ptr<CloudDecoder> MakeDecoder(std::size_t max_points = 1000,
                                          TimeFieldMode mode = TimeFieldMode::kAuto,
                                          BigEndianPolicy be = BigEndianPolicy::kSwap) {
  CloudDecoderConfig config;
  config.max_points = max_points;
  config.time_mode = mode;
  config.big_endian = be;
  std::unique_ptr<CloudDecoder> decoder;
  const Status s = CloudDecoder::Create(config, &decoder);
  EXPECT_TRUE(s.ok()) << s.message();
  return decoder;
}

PointBuffer Planned(const CloudDecoder& decoder) {
  PointBuffer buffer;
  const Status s = decoder.PlanBuffer(&buffer);
  EXPECT_TRUE(s.ok()) << s.message();
  return buffer;
}

// A 3-point unorganized xyzi cloud with distinct values.
TestCloud ThreePoints() {
  TestCloud c(3, 1, 16, XyziFields());
  for (std::uint32_t i = 0; i < 3; ++i) {
    c.SetXyz(0, i, 1.0 + i, -2.0 - i, 0.5 * i);
    c.Set(0, i, "intensity", 10.0 * i);
  }
  return c;
}

TEST(CloudDecoderConfig, ValidatesBudgetAndEnums) {
  CloudDecoderConfig config;
  EXPECT_EQ(config.Validate().code(), StatusCode::kInvalidArgument);  // max_points 0
  config.max_points = PointBuffer::kMaxCapacity + 1;
  EXPECT_EQ(config.Validate().code(), StatusCode::kInvalidArgument);
  config.max_points = PointBuffer::kMaxCapacity;
  EXPECT_TRUE(config.Validate().ok());
  config.time_mode = static_cast<TimeFieldMode>(99);
  EXPECT_EQ(config.Validate().code(), StatusCode::kInvalidArgument);
  config.time_mode = TimeFieldMode::kAuto;
  config.big_endian = static_cast<BigEndianPolicy>(7);
  EXPECT_EQ(config.Validate().code(), StatusCode::kInvalidArgument);

  std::unique_ptr<CloudDecoder> decoder;
  config.max_points = 0;
  config.big_endian = BigEndianPolicy::kSwap;
  EXPECT_FALSE(CloudDecoder::Create(config, &decoder).ok());
  EXPECT_EQ(decoder, nullptr);
}

TEST(CloudDecoder, PlanBufferSizesForBudget) {
  auto decoder = MakeDecoder(1234);
  PointBuffer buffer = Planned(*decoder);
  EXPECT_EQ(buffer.capacity(), 1234u);
  EXPECT_EQ(buffer.size(), 0u);
  EXPECT_FALSE(PointBuffer().Plan(0).ok());
}

TEST(CloudDecoder, DecodesUnorganizedFloat32) {
  auto decoder = MakeDecoder();
  PointBuffer buffer = Planned(*decoder);
  TestCloud c = ThreePoints();
  const Status s = decoder->Decode(c.View(), &buffer);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(buffer.size(), 3u);
  for (std::uint32_t i = 0; i < 3; ++i) {
    EXPECT_EQ(buffer[i].x, 1.0f + i);
    EXPECT_EQ(buffer[i].y, -2.0f - i);
    EXPECT_EQ(buffer[i].z, 0.5f * i);
    EXPECT_EQ(buffer[i].intensity, 10.0f * i);
    EXPECT_EQ(buffer[i].t_ns, kStampNs);
  }
  EXPECT_EQ(buffer.frame_id(), "lidar");
  EXPECT_EQ(buffer.stamp_ns(), kStampNs);
  EXPECT_EQ(buffer.min_time_ns(), kStampNs);
  EXPECT_EQ(buffer.max_time_ns(), kStampNs);
  EXPECT_EQ(buffer.time_form(), TimeForm::kNone);
  EXPECT_EQ(buffer.non_finite(), 0u);
  EXPECT_EQ(buffer.width(), 3u);
  EXPECT_EQ(buffer.height(), 1u);
  EXPECT_EQ(decoder->counters().accepted_clouds.load(), 1u);
  EXPECT_EQ(decoder->counters().points_decoded.load(), 3u);
  EXPECT_EQ(decoder->counters().TotalRejected(), 0u);
}

TEST(CloudDecoder, MessageOverloadMatchesView) {
  auto decoder = MakeDecoder();
  PointBuffer from_view = Planned(*decoder);
  PointBuffer from_msg = Planned(*decoder);
  TestCloud c = ThreePoints();
  ASSERT_TRUE(decoder->Decode(c.View(), &from_view).ok());
  const Status s = decoder->Decode(c.Message(), &from_msg);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(from_msg.size(), from_view.size());
  for (std::size_t i = 0; i < from_msg.size(); ++i) {
    EXPECT_EQ(std::memcmp(&from_msg[i], &from_view[i], sizeof(Point)), 0) << i;
  }
  EXPECT_EQ(from_msg.frame_id(), "lidar");
  EXPECT_EQ(from_msg.stamp_ns(), kStampNs);
}

TEST(CloudDecoder, DecodesFloat64XyzPerField) {
  // x float64, y float32, z float64: each coordinate's datatype is independent.
  TestCloud c(2, 1, 24, {{"x", 0, kF64}, {"y", 8, kF32}, {"z", 16, kF64}});
  c.SetXyz(0, 0, 1.25, -3.5, 100.125);
  c.SetXyz(0, 1, -0.1, 0.2, 0.3);
  auto decoder = MakeDecoder();
  PointBuffer buffer = Planned(*decoder);
  const Status s = decoder->Decode(c.View(), &buffer);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(buffer.size(), 2u);
  EXPECT_EQ(buffer[0].x, 1.25f);
  EXPECT_EQ(buffer[0].y, -3.5f);
  EXPECT_EQ(buffer[0].z, 100.125f);
  EXPECT_EQ(buffer[1].x, static_cast<float>(-0.1));
  EXPECT_EQ(buffer[1].y, 0.2f);
  EXPECT_EQ(buffer[1].z, static_cast<float>(0.3));
  EXPECT_EQ(buffer[0].intensity, 0.0f);  // no intensity field
}

TEST(CloudDecoder, IntensityOfAnyNumericDatatype) {
  for (const std::uint8_t dt : {test::kI8, kU8, kI16, kU16, kI32, kU32, kF32, kF64}) {
    TestCloud c(1, 1, 24, {{"x", 0, kF32}, {"y", 4, kF32}, {"z", 8, kF32}, {"intensity", 16, dt}});
    c.SetXyz(0, 0, 1, 2, 3);
    c.Set(0, 0, "intensity", 100);
    auto decoder = MakeDecoder();
    PointBuffer buffer = Planned(*decoder);
    const Status s = decoder->Decode(c.View(), &buffer);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_EQ(buffer.size(), 1u);
    EXPECT_EQ(buffer[0].intensity, 100.0f) << "datatype " << int(dt);
  }
}

// ---- Per-point time forms ----

TEST(CloudDecoderTime, TimestampIsAbsoluteFloat64Seconds) {
  TestCloud c(3, 1, 24, {{"x", 0, kF32}, {"y", 4, kF32}, {"z", 8, kF32}, {"timestamp", 16, kF64}});
  const double t[3] = {1700000000.25, 1700000000.5, 1700000000.0625};  // exact in float64
  for (std::uint32_t i = 0; i < 3; ++i) {
    c.SetXyz(0, i, 1, 1, 1);
    c.Set(0, i, "timestamp", t[i]);
  }
  auto decoder = MakeDecoder();
  PointBuffer buffer = Planned(*decoder);
  ASSERT_TRUE(decoder->Decode(c.View(), &buffer).ok());
  ASSERT_EQ(buffer.size(), 3u);
  EXPECT_EQ(buffer[0].t_ns, 1'700'000'000'250'000'000);
  EXPECT_EQ(buffer[1].t_ns, 1'700'000'000'500'000'000);
  EXPECT_EQ(buffer[2].t_ns, 1'700'000'000'062'500'000);
  EXPECT_EQ(buffer.min_time_ns(), 1'700'000'000'062'500'000);
  EXPECT_EQ(buffer.max_time_ns(), 1'700'000'000'500'000'000);
  EXPECT_EQ(buffer.time_form(), TimeForm::kAbsoluteSeconds);
}

TEST(CloudDecoderTime, TimestampNonIntegralSecondsWithinFloat64Precision) {
  TestCloud c(1, 1, 24, {{"x", 0, kF32}, {"y", 4, kF32}, {"z", 8, kF32}, {"timestamp", 16, kF64}});
  c.SetXyz(0, 0, 1, 1, 1);
  c.Set(0, 0, "timestamp", 1700000000.123456);
  auto decoder = MakeDecoder();
  PointBuffer buffer = Planned(*decoder);
  ASSERT_TRUE(decoder->Decode(c.View(), &buffer).ok());
  // float64 resolves ~240 ns at 1.7e9 s.
  EXPECT_NEAR(static_cast<double>(buffer[0].t_ns - 1'700'000'000'123'456'000), 0.0, 300.0);
}

TEST(CloudDecoderTime, OusterTIsUint32NanosecondsAfterStamp) {
  TestCloud c(3, 1, 24, {{"x", 0, kF32}, {"y", 4, kF32}, {"z", 8, kF32}, {"t", 20, kU32}});
  const std::uint32_t t[3] = {0, 48'828, 99'951'172};
  for (std::uint32_t i = 0; i < 3; ++i) {
    c.SetXyz(0, i, 1, 1, 1);
    c.Set(0, i, "t", t[i]);
  }
  auto decoder = MakeDecoder();
  PointBuffer buffer = Planned(*decoder);
  ASSERT_TRUE(decoder->Decode(c.View(), &buffer).ok());
  for (int i = 0; i < 3; ++i) EXPECT_EQ(buffer[i].t_ns, kStampNs + t[i]);
  EXPECT_EQ(buffer.min_time_ns(), kStampNs);
  EXPECT_EQ(buffer.max_time_ns(), kStampNs + 99'951'172);
  EXPECT_EQ(buffer.time_form(), TimeForm::kRelativeNanoseconds);
}

TEST(CloudDecoderTime, VelodyneTimeIsFloat32SecondsAfterStamp) {
  TestCloud c(3, 1, 20, {{"x", 0, kF32}, {"y", 4, kF32}, {"z", 8, kF32}, {"time", 16, kF32}});
  const double t[3] = {-0.05, 0.0, 0.025};
  for (std::uint32_t i = 0; i < 3; ++i) {
    c.SetXyz(0, i, 1, 1, 1);
    c.Set(0, i, "time", t[i]);
  }
  auto decoder = MakeDecoder();
  PointBuffer buffer = Planned(*decoder);
  ASSERT_TRUE(decoder->Decode(c.View(), &buffer).ok());
  // float32 seconds resolve a few ns at these magnitudes.
  EXPECT_NEAR(static_cast<double>(buffer[0].t_ns - (kStampNs - 50'000'000)), 0.0, 10.0);
  EXPECT_EQ(buffer[1].t_ns, kStampNs);
  EXPECT_NEAR(static_cast<double>(buffer[2].t_ns - (kStampNs + 25'000'000)), 0.0, 10.0);
  EXPECT_EQ(buffer.min_time_ns(), buffer[0].t_ns);
  EXPECT_EQ(buffer.max_time_ns(), buffer[2].t_ns);
  EXPECT_EQ(buffer.time_form(), TimeForm::kRelativeSeconds);
}

TEST(CloudDecoderTime, LivoxOffsetTimeIsUint32NanosecondsAfterStamp) {
  TestCloud c(2, 1, 24,
              {{"x", 0, kF32}, {"y", 4, kF32}, {"z", 8, kF32}, {"offset_time", 12, kU32}});
  c.SetXyz(0, 0, 1, 1, 1);
  c.SetXyz(0, 1, 1, 1, 1);
  c.Set(0, 0, "offset_time", 1'000);
  c.Set(0, 1, "offset_time", 4'000'000'000.0);  // near uint32 max
  auto decoder = MakeDecoder();
  PointBuffer buffer = Planned(*decoder);
  ASSERT_TRUE(decoder->Decode(c.View(), &buffer).ok());
  EXPECT_EQ(buffer[0].t_ns, kStampNs + 1'000);
  EXPECT_EQ(buffer[1].t_ns, kStampNs + 4'000'000'000);
  EXPECT_EQ(buffer.time_form(), TimeForm::kRelativeOffsetNanoseconds);
}

TEST(CloudDecoderTime, OtherNumericDatatypesUseTheFormsUnit) {
  {  // "t" as float64 nanoseconds
    TestCloud c(1, 1, 24, {{"x", 0, kF32}, {"y", 4, kF32}, {"z", 8, kF32}, {"t", 16, kF64}});
    c.SetXyz(0, 0, 1, 1, 1);
    c.Set(0, 0, "t", 1234.0);
    auto decoder = MakeDecoder();
    PointBuffer buffer = Planned(*decoder);
    ASSERT_TRUE(decoder->Decode(c.View(), &buffer).ok());
    EXPECT_EQ(buffer[0].t_ns, kStampNs + 1234);
  }
  {  // "time" as int16 seconds
    TestCloud c(1, 1, 16, {{"x", 0, kF32}, {"y", 4, kF32}, {"z", 8, kF32}, {"time", 12, kI16}});
    c.SetXyz(0, 0, 1, 1, 1);
    c.Set(0, 0, "time", -2);
    auto decoder = MakeDecoder();
    PointBuffer buffer = Planned(*decoder);
    ASSERT_TRUE(decoder->Decode(c.View(), &buffer).ok());
    EXPECT_EQ(buffer[0].t_ns, kStampNs - 2'000'000'000);
  }
  {  // "timestamp" as uint32 absolute seconds
    TestCloud c(1, 1, 16,
                {{"x", 0, kF32}, {"y", 4, kF32}, {"z", 8, kF32}, {"timestamp", 12, kU32}});
    c.SetXyz(0, 0, 1, 1, 1);
    c.Set(0, 0, "timestamp", 1'600'000'000);
    auto decoder = MakeDecoder();
    PointBuffer buffer = Planned(*decoder);
    ASSERT_TRUE(decoder->Decode(c.View(), &buffer).ok());
    EXPECT_EQ(buffer[0].t_ns, 1'600'000'000'000'000'000);
  }
}

TEST(CloudDecoderTime, AutoPrefersTimestampThenTThenTimeThenOffsetTime) {
  // All four present: timestamp wins; remove it and t wins; and so on.
  std::vector<Field> fields = {{"x", 0, kF32},        {"y", 4, kF32},  {"z", 8, kF32},
                               {"offset_time", 12, kU32}, {"time", 16, kF32}, {"t", 20, kU32},
                               {"timestamp", 24, kF64}};
  const TimeForm expected[4] = {TimeForm::kAbsoluteSeconds, TimeForm::kRelativeNanoseconds,
                                TimeForm::kRelativeSeconds, TimeForm::kRelativeOffsetNanoseconds};
  const std::int64_t expected_t[4] = {1'000'000'000'000'000'000, kStampNs + 7, kStampNs + 2'000'000'000,
                                      kStampNs + 3};
  for (int round = 0; round < 4; ++round) {
    TestCloud c(1, 1, 32, fields);
    c.SetXyz(0, 0, 1, 1, 1);
    for (const Field& f : c.fields) {
      if (f.name == "timestamp") c.Set(0, 0, "timestamp", 1e9);
      if (f.name == "t") c.Set(0, 0, "t", 7);
      if (f.name == "time") c.Set(0, 0, "time", 2.0);
      if (f.name == "offset_time") c.Set(0, 0, "offset_time", 3);
    }
    auto decoder = MakeDecoder();
    PointBuffer buffer = Planned(*decoder);
    const Status s = decoder->Decode(c.View(), &buffer);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(buffer.time_form(), expected[round]) << round;
    EXPECT_EQ(buffer[0].t_ns, expected_t[round]) << round;
    fields.pop_back();
  }
}

TEST(CloudDecoderTime, ExplicitModeUsesItsFieldAndRequiresIt) {
  TestCloud c(1, 1, 24,
              {{"x", 0, kF32}, {"y", 4, kF32}, {"z", 8, kF32}, {"t", 12, kU32}, {"time", 16, kF32}});
  c.SetXyz(0, 0, 1, 1, 1);
  c.Set(0, 0, "t", 5);
  c.Set(0, 0, "time", 1.0);
  {
    auto decoder = MakeDecoder(10, TimeFieldMode::kTime);  // auto would pick "t"
    PointBuffer buffer = Planned(*decoder);
    ASSERT_TRUE(decoder->Decode(c.View(), &buffer).ok());
    EXPECT_EQ(buffer[0].t_ns, kStampNs + 1'000'000'000);
  }
  {
    auto decoder = MakeDecoder(10, TimeFieldMode::kOffsetTime);
    PointBuffer buffer = Planned(*decoder);
    RejectReason reason = RejectReason::kCount;
    const Status s = decoder->Decode(c.View(), &buffer, &reason);
    EXPECT_EQ(s.code(), StatusCode::kNotFound);
    EXPECT_EQ(reason, RejectReason::kMissingTimeField);
    EXPECT_NE(std::string(s.message()).find("'offset_time'"), std::string::npos) << s.message();
    EXPECT_EQ(decoder->counters().Rejected(RejectReason::kMissingTimeField), 1u);
  }
  {
    auto decoder = MakeDecoder(10, TimeFieldMode::kNone);  // ignores t and time
    PointBuffer buffer = Planned(*decoder);
    ASSERT_TRUE(decoder->Decode(c.View(), &buffer).ok());
    EXPECT_EQ(buffer[0].t_ns, kStampNs);
    EXPECT_EQ(buffer.time_form(), TimeForm::kNone);
  }
}

TEST(CloudDecoderTime, UnrepresentableTimeSkipsThePoint) {
  TestCloud c(3, 1, 24, {{"x", 0, kF32}, {"y", 4, kF32}, {"z", 8, kF32}, {"timestamp", 16, kF64}});
  for (std::uint32_t i = 0; i < 3; ++i) c.SetXyz(0, i, 1, 1, 1);
  c.Set(0, 0, "timestamp", std::numeric_limits<double>::quiet_NaN());
  c.Set(0, 1, "timestamp", 1e300);
  c.Set(0, 2, "timestamp", 5.0);
  auto decoder = MakeDecoder();
  PointBuffer buffer = Planned(*decoder);
  ASSERT_TRUE(decoder->Decode(c.View(), &buffer).ok());
  ASSERT_EQ(buffer.size(), 1u);
  EXPECT_EQ(buffer[0].t_ns, 5'000'000'000);
  EXPECT_EQ(buffer.non_finite(), 2u);
}

// ---- Byte order, layout, non-finite, budget ----

TestCloud MixedCloud(bool big_endian) {
  TestCloud c(4, 2, 40,
              {{"x", 0, kF64}, {"y", 8, kF32}, {"z", 12, kF32}, {"intensity", 16, kU16},
               {"ring", 18, kU16}, {"t", 20, kU32}},
              4, big_endian);
  for (std::uint32_t r = 0; r < 2; ++r) {
    for (std::uint32_t col = 0; col < 4; ++col) {
      c.SetXyz(r, col, 0.1 * col - r, 2.5 + r, -0.75 * col);
      c.Set(r, col, "intensity", 300 + col + 10 * r);
      c.Set(r, col, "ring", r);
      c.Set(r, col, "t", 1000 * (col + 4 * r) + 17);
    }
  }
  return c;
}

TEST(CloudDecoder, BigEndianSwapGivesIdenticalPoints) {
  auto decoder = MakeDecoder();
  PointBuffer le = Planned(*decoder);
  PointBuffer be = Planned(*decoder);
  const TestCloud le_cloud = MixedCloud(false);
  const TestCloud be_cloud = MixedCloud(true);
  ASSERT_NE(le_cloud.data, be_cloud.data);  // the bytes really differ
  ASSERT_TRUE(decoder->Decode(le_cloud.View(), &le).ok());
  const Status s = decoder->Decode(be_cloud.View(), &be);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(le.size(), 8u);
  ASSERT_EQ(be.size(), 8u);
  for (std::size_t i = 0; i < 8; ++i) {
    EXPECT_EQ(std::memcmp(&le[i], &be[i], sizeof(Point)), 0) << i;
  }
  EXPECT_EQ(le[5].intensity, 311.0f);
  EXPECT_EQ(le[5].t_ns, kStampNs + 5017);
  EXPECT_EQ(le[5].x, static_cast<float>(0.1 * 1 - 1));
}

TEST(CloudDecoder, BigEndianRejectPolicy) {
  auto decoder = MakeDecoder(100, TimeFieldMode::kAuto, BigEndianPolicy::kReject);
  PointBuffer buffer = Planned(*decoder);
  RejectReason reason = RejectReason::kCount;
  const Status s = decoder->Decode(MixedCloud(true).View(), &buffer, &reason);
  EXPECT_EQ(s.code(), StatusCode::kUnsupported);
  EXPECT_EQ(reason, RejectReason::kBigEndianRejected);
  EXPECT_EQ(decoder->counters().Rejected(RejectReason::kBigEndianRejected), 1u);
  EXPECT_TRUE(decoder->Decode(MixedCloud(false).View(), &buffer).ok());
}

TEST(CloudDecoder, OrganizedCloudWithRowPadding) {
  // 3 rows x 4 columns, 16-byte points, 12 bytes of padding per row filled with 0xFF (NaN bit
  // patterns): reading the padding would surface as skipped or wrong points.
  TestCloud c(4, 3, 16, XyziFields(), 12);
  std::fill(c.data.begin(), c.data.end(), 0xFF);
  for (std::uint32_t r = 0; r < 3; ++r) {
    for (std::uint32_t col = 0; col < 4; ++col) {
      c.SetXyz(r, col, r, col, r * 10 + col);
      c.Set(r, col, "intensity", 1);
    }
  }
  ASSERT_EQ(c.row_step, 76u);
  auto decoder = MakeDecoder();
  PointBuffer buffer = Planned(*decoder);
  const Status s = decoder->Decode(c.View(), &buffer);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(buffer.size(), 12u);
  EXPECT_EQ(buffer.non_finite(), 0u);
  EXPECT_EQ(buffer.height(), 3u);
  EXPECT_EQ(buffer.width(), 4u);
  for (std::uint32_t r = 0; r < 3; ++r) {
    for (std::uint32_t col = 0; col < 4; ++col) {
      const Point& p = buffer[r * 4 + col];  // row-major
      EXPECT_EQ(p.x, static_cast<float>(r));
      EXPECT_EQ(p.y, static_cast<float>(col));
      EXPECT_EQ(p.z, static_cast<float>(r * 10 + col));
    }
  }
}

TEST(CloudDecoder, NonFinitePointsAreSkippedAndCounted) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  TestCloud c(3, 2, 16, XyziFields());
  for (std::uint32_t r = 0; r < 2; ++r) {
    for (std::uint32_t col = 0; col < 3; ++col) c.SetXyz(r, col, r, col, 1);
  }
  c.Set(0, 0, "x", nan);
  c.Set(0, 2, "y", inf);
  c.Set(1, 1, "z", -inf);
  auto decoder = MakeDecoder();
  PointBuffer buffer = Planned(*decoder);
  ASSERT_TRUE(decoder->Decode(c.View(), &buffer).ok());
  ASSERT_EQ(buffer.size(), 3u);
  EXPECT_EQ(buffer.non_finite(), 3u);
  EXPECT_EQ(buffer[0].y, 1.0f);  // (0,1)
  EXPECT_EQ(buffer[1].x, 1.0f);  // (1,0)
  EXPECT_EQ(buffer[2].y, 2.0f);  // (1,2)
  for (const Point& p : buffer) {
    EXPECT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
  }
  EXPECT_EQ(decoder->counters().non_finite_skipped.load(), 3u);
  EXPECT_EQ(decoder->counters().points_decoded.load(), 3u);

  // float64 beyond the float range is not representable either.
  TestCloud big(2, 1, 24, {{"x", 0, kF64}, {"y", 8, kF32}, {"z", 12, kF32}});
  big.SetXyz(0, 0, 1e300, 0, 0);
  big.SetXyz(0, 1, 1, 0, 0);
  ASSERT_TRUE(decoder->Decode(big.View(), &buffer).ok());
  EXPECT_EQ(buffer.size(), 1u);
  EXPECT_EQ(buffer.non_finite(), 1u);
}

TEST(CloudDecoder, AllNonFiniteReportsStampAsTimeSpan) {
  TestCloud c(2, 1, 16, XyziFields());
  c.SetXyz(0, 0, std::nan(""), 0, 0);
  c.SetXyz(0, 1, 0, std::nan(""), 0);
  auto decoder = MakeDecoder();
  PointBuffer buffer = Planned(*decoder);
  ASSERT_TRUE(decoder->Decode(c.View(), &buffer).ok());
  EXPECT_TRUE(buffer.empty());
  EXPECT_EQ(buffer.min_time_ns(), kStampNs);
  EXPECT_EQ(buffer.max_time_ns(), kStampNs);
}

TEST(CloudDecoder, BudgetIsInclusive) {
  auto decoder = MakeDecoder(10);
  PointBuffer buffer = Planned(*decoder);
  TestCloud fits(5, 2, 16, XyziFields());
  EXPECT_TRUE(decoder->Decode(fits.View(), &buffer).ok());
  EXPECT_EQ(buffer.size(), 10u);
  TestCloud over(11, 1, 16, XyziFields());
  RejectReason reason = RejectReason::kCount;
  const Status s = decoder->Decode(over.View(), &buffer, &reason);
  EXPECT_EQ(s.code(), StatusCode::kBudgetExceeded);
  EXPECT_EQ(reason, RejectReason::kOverBudget);
  EXPECT_NE(std::string(s.message()).find("11 points"), std::string::npos) << s.message();
  EXPECT_EQ(decoder->counters().Rejected(RejectReason::kOverBudget), 1u);
  EXPECT_TRUE(buffer.empty());  // the previous cloud is cleared
  EXPECT_EQ(buffer.frame_id(), "");
}

TEST(CloudDecoder, EmptyCloudIsAccepted) {
  TestCloud c(0, 0, 16, XyziFields());
  auto decoder = MakeDecoder();
  PointBuffer buffer = Planned(*decoder);
  EXPECT_TRUE(decoder->Decode(c.View(), &buffer).ok());
  EXPECT_TRUE(buffer.empty());
}

TEST(CloudDecoder, UnusedFieldsAreNotValidated) {
  // "ring" with an unknown datatype and "junk" far outside the point are ignored.
  TestCloud c(1, 1, 16,
              {{"x", 0, kF32}, {"y", 4, kF32}, {"z", 8, kF32}, {"ring", 12, 42},
               {"junk", 0xFFFFFFF0u, kF64, 0}});
  c.SetXyz(0, 0, 1, 2, 3);
  auto decoder = MakeDecoder();
  PointBuffer buffer = Planned(*decoder);
  const Status s = decoder->Decode(c.View(), &buffer);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(buffer.size(), 1u);
}

TEST(CloudDecoder, CountAboveOneReadsFirstElement) {
  TestCloud c(1, 1, 20, {{"x", 0, kF32, 2}, {"y", 8, kF32}, {"z", 12, kF32}, {"intensity", 16, kF32}});
  c.SetXyz(0, 0, 4, 5, 6);
  auto decoder = MakeDecoder();
  PointBuffer buffer = Planned(*decoder);
  ASSERT_TRUE(decoder->Decode(c.View(), &buffer).ok());
  EXPECT_EQ(buffer[0].x, 4.0f);
}

// ---- Malformed clouds: each is rejected with its reason, counted, and never read out of bounds.

struct MalformedCase {
  const char* name;
  std::function<void(TestCloud*)> mutate;
  RejectReason reason;
  StatusCode code;
  const char* message_part;  // expected in the Status message
};

// The base cloud: 4 x 2 points of 32 bytes, x y z intensity float32 and t uint32 at 16.
TestCloud BaseCloud() {
  TestCloud c(4, 2, 32,
              {{"x", 0, kF32}, {"y", 4, kF32}, {"z", 8, kF32}, {"intensity", 12, kF32},
               {"t", 16, kU32}, {"ring", 20, kU16}});
  for (std::uint32_t r = 0; r < 2; ++r) {
    for (std::uint32_t col = 0; col < 4; ++col) c.SetXyz(r, col, 1, 2, 3);
  }
  return c;
}

Field& FieldNamed(TestCloud* c, const std::string& name) {
  for (Field& f : c->fields) {
    if (f.name == name) return f;
  }
  throw std::invalid_argument("no field " + name);
}

void RemoveField(TestCloud* c, const std::string& name) {
  c->fields.erase(std::remove_if(c->fields.begin(), c->fields.end(),
                                 [&](const Field& f) { return f.name == name; }),
                  c->fields.end());
}

class MalformedCloud : public ::testing::TestWithParam<MalformedCase> {};

TEST_P(MalformedCloud, IsRejectedWithItsReason) {
  const MalformedCase& mc = GetParam();
  TestCloud c = BaseCloud();
  {  // sanity: the unmodified base cloud decodes
    auto decoder = MakeDecoder(8);
    PointBuffer buffer = Planned(*decoder);
    ASSERT_TRUE(decoder->Decode(c.View(), &buffer).ok());
  }
  mc.mutate(&c);
  for (const bool via_message : {false, true}) {
    auto decoder = MakeDecoder(8);
    PointBuffer buffer = Planned(*decoder);
    RejectReason reason = RejectReason::kCount;
    const Status s = via_message ? decoder->Decode(c.Message(), &buffer, &reason)
                                 : decoder->Decode(c.View(), &buffer, &reason);
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(reason, mc.reason) << RejectReasonName(reason) << ": " << s.message();
    EXPECT_EQ(s.code(), mc.code) << s.message();
    EXPECT_NE(std::string(s.message()).find(mc.message_part), std::string::npos)
        << "message: " << s.message();
    EXPECT_EQ(decoder->counters().Rejected(mc.reason), 1u);
    EXPECT_EQ(decoder->counters().TotalRejected(), 1u);
    EXPECT_EQ(decoder->counters().accepted_clouds.load(), 0u);
    EXPECT_TRUE(buffer.empty());
  }
}

const MalformedCase kMalformed[] = {
    {"MissingX", [](TestCloud* c) { RemoveField(c, "x"); }, RejectReason::kMissingXyz,
     StatusCode::kNotFound, "no field 'x'"},
    {"MissingY", [](TestCloud* c) { RemoveField(c, "y"); }, RejectReason::kMissingXyz,
     StatusCode::kNotFound, "no field 'y'"},
    {"MissingZ", [](TestCloud* c) { RemoveField(c, "z"); }, RejectReason::kMissingXyz,
     StatusCode::kNotFound, "no field 'z'"},
    {"FieldEndsBeyondPointStep", [](TestCloud* c) { FieldNamed(c, "z").offset = 30; },
     RejectReason::kFieldOutsidePoint, StatusCode::kInvalidArgument,
     "field 'z' (offset 30, 4 bytes) ends beyond point_step 32"},
    {"CountPushesFieldBeyondPointStep", [](TestCloud* c) { FieldNamed(c, "x").count = 9; },
     RejectReason::kFieldOutsidePoint, StatusCode::kInvalidArgument,
     "field 'x' (offset 0, 36 bytes)"},
    {"OffsetPlusSizeOverflowsUint32",
     [](TestCloud* c) { FieldNamed(c, "y").offset = 0xFFFFFFFEu; },
     RejectReason::kFieldOutsidePoint, StatusCode::kInvalidArgument, "offset 4294967294"},
    {"HugeCountOverflowsUint32",
     [](TestCloud* c) {
       FieldNamed(c, "intensity").count = 0xFFFFFFFFu;
       FieldNamed(c, "intensity").offset = 0xFFFFFFFFu;
     },
     RejectReason::kFieldOutsidePoint, StatusCode::kInvalidArgument, "17179869180 bytes"},
    {"TimeFieldBeyondPointStep", [](TestCloud* c) { FieldNamed(c, "t").offset = 29; },
     RejectReason::kFieldOutsidePoint, StatusCode::kInvalidArgument, "field 't' (offset 29"},
    {"UnknownDatatypeZeroOnX", [](TestCloud* c) { FieldNamed(c, "x").datatype = 0; },
     RejectReason::kUnknownDatatype, StatusCode::kInvalidArgument,
     "field 'x' has unknown datatype 0"},
    {"UnknownDatatypeNineOnIntensity",
     [](TestCloud* c) { FieldNamed(c, "intensity").datatype = 9; },
     RejectReason::kUnknownDatatype, StatusCode::kInvalidArgument, "'intensity' has unknown datatype 9"},
    {"NonNumericTimeField", [](TestCloud* c) { FieldNamed(c, "t").datatype = 200; },
     RejectReason::kUnknownDatatype, StatusCode::kInvalidArgument, "'t' has unknown datatype 200"},
    {"IntegerXyz", [](TestCloud* c) { FieldNamed(c, "y").datatype = kI16; },
     RejectReason::kUnsupportedXyzDatatype, StatusCode::kUnsupported, "'y' has datatype 3 (int16)"},
    {"ZeroCountOnZ", [](TestCloud* c) { FieldNamed(c, "z").count = 0; }, RejectReason::kZeroCount,
     StatusCode::kInvalidArgument, "field 'z' has count 0"},
    {"ZeroCountOnIntensity", [](TestCloud* c) { FieldNamed(c, "intensity").count = 0; },
     RejectReason::kZeroCount, StatusCode::kInvalidArgument, "'intensity' has count 0"},
    {"DataOneByteShort", [](TestCloud* c) { c->data.pop_back(); },
     RejectReason::kDataSizeMismatch, StatusCode::kInvalidArgument,
     "data size 255 != row_step 128 * height 2 = 256"},
    {"DataOneByteLong", [](TestCloud* c) { c->data.push_back(0); },
     RejectReason::kDataSizeMismatch, StatusCode::kInvalidArgument, "data size 257"},
    {"DataEmpty", [](TestCloud* c) { c->data.clear(); }, RejectReason::kDataSizeMismatch,
     StatusCode::kInvalidArgument, "data size 0"},
    {"RowStepTooSmall", [](TestCloud* c) { c->row_step = 127; }, RejectReason::kRowStepTooSmall,
     StatusCode::kInvalidArgument, "row_step 127 is less than point_step 32 * width 4 = 128"},
    {"RowStepTooSmallWithMatchingDataSize",
     [](TestCloud* c) {
       c->row_step = 64;  // data would fit 64 * 2, but a row needs 128
       c->data.resize(128);
     },
     RejectReason::kRowStepTooSmall, StatusCode::kInvalidArgument, "row_step 64"},
    {"ZeroPointStepWithPoints",
     [](TestCloud* c) {
       c->point_step = 0;
       c->row_step = 0;
       c->data.clear();
     },
     RejectReason::kZeroPointStep, StatusCode::kInvalidArgument, "point_step is 0 with 8 points"},
    {"PointCountOverflow",
     [](TestCloud* c) {
       c->width = 0x10000;
       c->height = 0x10001;
     },
     RejectReason::kPointCountOverflow, StatusCode::kInvalidArgument, "overflows uint32"},
    {"MaxWidthTimesMaxHeight",
     [](TestCloud* c) {
       c->width = 0xFFFFFFFFu;
       c->height = 0xFFFFFFFFu;
     },
     RejectReason::kPointCountOverflow, StatusCode::kInvalidArgument, "18446744065119617025"},
    {"OverBudget",
     [](TestCloud* c) {
       c->width = 9;
       c->row_step = 9 * 32;
       c->height = 1;
       c->data.assign(9 * 32, 0);
     },
     RejectReason::kOverBudget, StatusCode::kBudgetExceeded, "9 points (width 9 * height 1)"},
    {"DuplicateX", [](TestCloud* c) { c->fields.push_back({"x", 24, kF32}); },
     RejectReason::kDuplicateField, StatusCode::kInvalidArgument, "field 'x' appears twice"},
    {"TooManyFields",
     [](TestCloud* c) {
       for (int i = 0; i < 70; ++i) c->fields.push_back({"pad" + std::to_string(i), 28, kU8});
     },
     RejectReason::kTooManyFields, StatusCode::kInvalidArgument, "76 fields, more than 64"},
    {"StampNanosecOneSecond", [](TestCloud* c) { c->stamp_nanosec = 1'000'000'000u; },
     RejectReason::kInvalidStamp, StatusCode::kInvalidArgument, "nanosec 1000000000"},
    {"FrameIdTooLong", [](TestCloud* c) { c->frame_id = std::string(200, 'f'); },
     RejectReason::kFrameIdTooLong, StatusCode::kInvalidArgument, "frame_id of 200 bytes"},
};

INSTANTIATE_TEST_SUITE_P(Matrix, MalformedCloud, ::testing::ValuesIn(kMalformed),
                         [](const ::testing::TestParamInfo<MalformedCase>& param_info) {
                           return std::string(param_info.param.name);
                         });

TEST(CloudDecoder, RejectsUnplannedOrNullBufferAndNullViewPointers) {
  auto decoder = MakeDecoder(8);
  const TestCloud c = BaseCloud();
  PointBuffer unplanned;
  RejectReason reason = RejectReason::kCount;
  EXPECT_FALSE(decoder->Decode(c.View(), &unplanned, &reason).ok());
  EXPECT_EQ(reason, RejectReason::kBufferNotPlanned);
  PointBuffer small;
  ASSERT_TRUE(small.Plan(7).ok());
  EXPECT_FALSE(decoder->Decode(c.View(), &small, &reason).ok());
  EXPECT_EQ(reason, RejectReason::kBufferNotPlanned);
  EXPECT_FALSE(decoder->Decode(c.View(), nullptr, &reason).ok());
  EXPECT_EQ(decoder->counters().Rejected(RejectReason::kBufferNotPlanned), 3u);

  PointBuffer buffer = Planned(*decoder);
  CloudView v = c.View();
  v.data = nullptr;
  EXPECT_FALSE(decoder->Decode(v, &buffer, &reason).ok());
  EXPECT_EQ(reason, RejectReason::kInvalidView);
  v = c.View();
  v.fields = nullptr;
  EXPECT_FALSE(decoder->Decode(v, &buffer, &reason).ok());
  EXPECT_EQ(reason, RejectReason::kInvalidView);
  EXPECT_EQ(decoder->counters().Rejected(RejectReason::kInvalidView), 2u);
}

TEST(CloudDecoder, RejectReasonNamesAreStableAndDistinct) {
  std::set<std::string> names;
  for (std::size_t i = 0; i < kRejectReasonCount; ++i) {
    const std::string name = RejectReasonName(static_cast<RejectReason>(i));
    EXPECT_NE(name, "unknown") << i;
    names.insert(name);
  }
  EXPECT_EQ(names.size(), kRejectReasonCount);
  EXPECT_STREQ(RejectReasonName(RejectReason::kFieldOutsidePoint), "field_outside_point_step");
  EXPECT_STREQ(RejectReasonName(RejectReason::kOverBudget), "over_budget");
  EXPECT_STREQ(RejectReasonName(RejectReason::kCount), "unknown");
}

// ---- Run path: no allocation ----

// 32 rows x 1800 columns, 32 bytes per point, Ouster-like fields.
TestCloud OusterLike() {
  TestCloud c(1800, 32, 32,
              {{"x", 0, kF32}, {"y", 4, kF32}, {"z", 8, kF32}, {"intensity", 16, kF32},
               {"t", 20, kU32}, {"reflectivity", 24, kU16}, {"ring", 26, kU16}});
  for (std::uint32_t r = 0; r < 32; ++r) {
    for (std::uint32_t col = 0; col < 1800; ++col) {
      c.SetXyz(r, col, col * 0.01, r * 0.1, 1.0);
      c.Set(r, col, "t", col * 55'555);
    }
  }
  c.Set(5, 5, "x", std::nan(""));
  return c;
}

TEST(CloudDecoder, DecodeDoesNotAllocateFor57600PointCloud) {
  const TestCloud c = OusterLike();
  ASSERT_EQ(c.data.size(), 57'600u * 32u);
  auto decoder = MakeDecoder(57'600);
  PointBuffer buffer = Planned(*decoder);
  const CloudView view = c.View();
  const sensor_msgs::msg::PointCloud2 msg = c.Message();
  TestCloud bad = OusterLike();
  bad.fields[2].offset = 30;
  const CloudView bad_view = bad.View();

  std::uint64_t allocations = 0;
  Status s_view, s_msg, s_bad;
  {
    ::voxtrav::test::AllocScope scope;
    s_view = decoder->Decode(view, &buffer);
    s_msg = decoder->Decode(msg, &buffer);
    s_bad = decoder->Decode(bad_view, &buffer);
    allocations = scope.allocations();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_TRUE(s_view.ok()) << s_view.message();
  EXPECT_TRUE(s_msg.ok()) << s_msg.message();
  EXPECT_FALSE(s_bad.ok());
  ASSERT_TRUE(decoder->Decode(view, &buffer).ok());
  EXPECT_EQ(buffer.size(), 57'599u);
  EXPECT_EQ(buffer.non_finite(), 1u);
  EXPECT_EQ(buffer.max_time_ns(), kStampNs + 1799 * 55'555);
}

}  // namespace
}  // namespace voxtrav::input

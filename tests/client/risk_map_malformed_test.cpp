// Malformed-input matrix for the client decoders: every way a risk PointCloud2 or a
// voxtrav_msgs/RiskMap can be wrong yields the expected RiskDecodeError, StatusCode and a reason
// naming the fault, and leaves the map empty (never a crash, never a partial map).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "risk_test_util.hpp"
#include "voxtrav/client/risk_map.hpp"

namespace voxtrav::client {
namespace {

using test::CloudSpec;
using test::MakeNativeMap;
using test::MakeRiskCloud;

struct CloudCase {
  const char* name;
  std::function<void(CloudSpec&, RiskCloudOptions&)> mutate;
  RiskDecodeError error;
  StatusCode code;
  const char* reason;  // substring of the Status message
};

// A valid 3-channel, 4-voxel cloud; each case breaks one thing.
CloudSpec ValidCloud() {
  return MakeRiskCloud({{0, 0, 0, {0.1f, 0.2f, 0.3f}},
                        {1, 0, 0, {0.4f, 0.5f, 0.6f}},
                        {2, 1, 0, {0.7f, 0.8f, 0.9f}},
                        {-3, -2, -1, {1.0f, 0.0f, 0.5f}}},
                       3);
}

void SetRisk(CloudSpec& s, std::size_t point, std::size_t channel, float v) {
  s.SetFloat(point, 3 + channel, v);
}

const std::vector<CloudCase>& CloudCases() {
  using E = RiskDecodeError;
  using C = StatusCode;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  static const std::vector<CloudCase> cases = {
      {"bad_resolution", [](CloudSpec&, RiskCloudOptions& o) { o.resolution_m = 0.0f; },
       E::kInvalidOptions, C::kInvalidArgument, "resolution_m 0"},
      {"nan_resolution", [nan](CloudSpec&, RiskCloudOptions& o) { o.resolution_m = nan; },
       E::kInvalidOptions, C::kInvalidArgument, "resolution_m nan"},
      {"stamp_nanosec", [](CloudSpec& s, RiskCloudOptions&) { s.nanosec = 1000000000u; },
       E::kInvalidStamp, C::kInvalidArgument, "nanosec 1000000000"},
      {"frame_id_too_long", [](CloudSpec& s, RiskCloudOptions&) { s.frame_id.assign(64, 'f'); },
       E::kFrameIdTooLong, C::kInvalidArgument, "frame_id of 64 bytes"},
      {"too_many_fields",
       [](CloudSpec& s, RiskCloudOptions&) {
         for (int k = 0; k < 62; ++k) s.fields.push_back({"pad" + std::to_string(k), 0, 7, 1});
       },
       E::kTooManyFields, C::kInvalidArgument, "68 fields"},
      {"unexpected_field",
       [](CloudSpec& s, RiskCloudOptions&) { s.fields.push_back({"intensity", 0, 7, 1}); },
       E::kUnexpectedField, C::kInvalidArgument, "unexpected field 'intensity'"},
      {"duplicate_x", [](CloudSpec& s, RiskCloudOptions&) { s.fields.push_back({"x", 0, 7, 1}); },
       E::kDuplicateName, C::kInvalidArgument, "field 'x' appears twice"},
      {"duplicate_channel",
       [](CloudSpec& s, RiskCloudOptions&) { s.fields[5].name = "risk_orientation_1"; },
       E::kDuplicateName, C::kInvalidArgument, "field 'risk_orientation_1' appears twice"},
      {"channel_ordinal",
       [](CloudSpec& s, RiskCloudOptions&) { s.fields[3].name = "risk_orientation_7"; },
       E::kBadChannelName, C::kInvalidArgument, "3 channels but no 'risk_orientation_0'"},
      {"channel_without_ordinal",
       [](CloudSpec& s, RiskCloudOptions&) { s.fields[3].name = "risk_orientation"; },
       E::kBadChannelName, C::kInvalidArgument, "'risk_orientation' is not 'risk' or 'risk_<meaning>_<c>'"},
      {"channel_meaning_differs",
       [](CloudSpec& s, RiskCloudOptions&) { s.fields[4].name = "risk_total_1"; },
       E::kBadChannelName, C::kInvalidArgument, "has meaning 'total', other channels 'orientation'"},
      {"risk_not_alone", [](CloudSpec& s, RiskCloudOptions&) { s.fields[3].name = "risk"; },
       E::kBadChannelName, C::kInvalidArgument, "'risk' must be the only channel"},
      {"channel_name_too_long",
       [](CloudSpec& s, RiskCloudOptions&) { s.fields[3].name = "risk_" + std::string(30, 'm') + "_0"; },
       E::kBadChannelName, C::kInvalidArgument, "longer than 31 bytes"},
      {"missing_z", [](CloudSpec& s, RiskCloudOptions&) { s.fields.erase(s.fields.begin() + 2); },
       E::kMissingXyz, C::kInvalidArgument, "no 'z' field"},
      {"no_channels", [](CloudSpec& s, RiskCloudOptions&) { s.fields.resize(3); }, E::kNoChannels,
       C::kInvalidArgument, "no risk channel"},
      {"too_many_channels",
       [](CloudSpec& s, RiskCloudOptions&) {
         for (int c = 3; c < 5; ++c) {
           s.fields.push_back({"risk_orientation_" + std::to_string(c), 24, 7, 1});
         }
       },
       E::kTooManyChannels, C::kBudgetExceeded, "5 channels, the map is planned for 4"},
      {"point_count_overflow",
       [](CloudSpec& s, RiskCloudOptions&) {
         s.width = 0x10000;
         s.height = 0x10000;
       },
       E::kPointCountOverflow, C::kInvalidArgument, "overflows uint32"},
      {"over_budget",
       [](CloudSpec& s, RiskCloudOptions&) {
         s.width = 17;
         s.row_step = s.point_step * 17;
         s.data.resize(s.row_step);
       },
       E::kOverBudget, C::kBudgetExceeded, "17 points, the map is planned for 16 voxels"},
      {"zero_point_step", [](CloudSpec& s, RiskCloudOptions&) { s.point_step = 0; },
       E::kZeroPointStep, C::kInvalidArgument, "point_step is 0"},
      {"row_step_too_small", [](CloudSpec& s, RiskCloudOptions&) { s.row_step -= 1; },
       E::kRowStepTooSmall, C::kInvalidArgument, "row_step 95 < point_step 24 x width 4"},
      {"data_short", [](CloudSpec& s, RiskCloudOptions&) { s.data.pop_back(); },
       E::kDataSizeMismatch, C::kInvalidArgument, "data holds 95 bytes, row_step 96 x height 1 = 96"},
      {"data_long", [](CloudSpec& s, RiskCloudOptions&) { s.data.push_back(0); },
       E::kDataSizeMismatch, C::kInvalidArgument, "data holds 97 bytes"},
      {"float64_z", [](CloudSpec& s, RiskCloudOptions&) { s.fields[2].datatype = 8; },
       E::kBadDatatype, C::kInvalidArgument, "field 'z' has datatype 8"},
      {"uint8_risk", [](CloudSpec& s, RiskCloudOptions&) { s.fields[4].datatype = 2; },
       E::kBadDatatype, C::kInvalidArgument, "field 'risk_orientation_1' has datatype 2"},
      {"unknown_datatype", [](CloudSpec& s, RiskCloudOptions&) { s.fields[0].datatype = 0; },
       E::kBadDatatype, C::kInvalidArgument, "field 'x' has datatype 0"},
      {"count_two", [](CloudSpec& s, RiskCloudOptions&) { s.fields[1].count = 2; }, E::kBadCount,
       C::kInvalidArgument, "field 'y' has count 2"},
      {"count_zero", [](CloudSpec& s, RiskCloudOptions&) { s.fields[5].count = 0; }, E::kBadCount,
       C::kInvalidArgument, "has count 0"},
      {"field_outside_point", [](CloudSpec& s, RiskCloudOptions&) { s.fields[5].offset = 21; },
       E::kFieldOutsidePoint, C::kInvalidArgument, "offset 21 + 4 bytes exceeds point_step 24"},
      {"field_offset_huge", [](CloudSpec& s, RiskCloudOptions&) { s.fields[0].offset = 0xFFFFFFFFu; },
       E::kFieldOutsidePoint, C::kInvalidArgument, "offset 4294967295"},
      {"overlapping_fields", [](CloudSpec& s, RiskCloudOptions&) { s.fields[1].offset = 2; },
       E::kOverlappingFields, C::kInvalidArgument, "'x' (offset 0) and 'y' (offset 2) overlap"},
      {"nan_x", [nan](CloudSpec& s, RiskCloudOptions&) { s.SetFloat(2, 0, nan); }, E::kNonFinite,
       C::kInvalidArgument, "point 2 has x = nan"},
      {"inf_z", [inf](CloudSpec& s, RiskCloudOptions&) { s.SetFloat(1, 2, -inf); }, E::kNonFinite,
       C::kInvalidArgument, "point 1 has z = -inf"},
      {"nan_risk", [nan](CloudSpec& s, RiskCloudOptions&) { SetRisk(s, 3, 2, nan); }, E::kNonFinite,
       C::kInvalidArgument, "point 3 has risk_orientation_2 = nan"},
      {"risk_above_one", [](CloudSpec& s, RiskCloudOptions&) { SetRisk(s, 0, 1, 1.5f); },
       E::kRiskOutOfRange, C::kInvalidArgument, "point 0 has risk_orientation_1 = 1.5, outside [0, 1]"},
      {"risk_negative", [](CloudSpec& s, RiskCloudOptions&) { SetRisk(s, 2, 0, -0.01f); },
       E::kRiskOutOfRange, C::kInvalidArgument, "risk_orientation_0 = -0.01"},
      {"not_a_centre", [](CloudSpec& s, RiskCloudOptions&) { s.SetFloat(1, 1, 0.03f); },
       E::kNotVoxelCentre, C::kInvalidArgument, "point 1 y = 0.03 m is not a voxel centre"},
      {"wrong_resolution", [](CloudSpec&, RiskCloudOptions& o) { o.resolution_m = 0.05f; },
       E::kNotVoxelCentre, C::kInvalidArgument, "at resolution 0.05 m"},
      {"index_out_of_range", [](CloudSpec& s, RiskCloudOptions&) { s.SetFloat(3, 0, 1e30f); },
       E::kIndexOutOfRange, C::kInvalidArgument, "point 3 x = 1e+30 m"},
  };
  return cases;
}

class CloudMatrix : public testing::TestWithParam<std::size_t> {};

TEST_P(CloudMatrix, RejectsWithThePreciseReason) {
  const CloudCase& c = CloudCases()[GetParam()];
  SCOPED_TRACE(c.name);
  CloudSpec spec = ValidCloud();
  RiskCloudOptions options;
  RiskMap map;
  ASSERT_TRUE(map.Plan(16, 4).ok());
  // The unmodified cloud decodes (so the case, not the fixture, is what fails) ...
  ASSERT_TRUE(DecodeRiskCloud(spec.View(), options, &map).ok());
  ASSERT_EQ(map.size(), 4u);
  c.mutate(spec, options);
  // ... and the broken one fails through both entry points, leaving the map empty.
  for (int entry = 0; entry < 2; ++entry) {
    ASSERT_TRUE(DecodeRiskCloud(ValidCloud().View(), RiskCloudOptions{}, &map).ok());
    RiskDecodeError error = RiskDecodeError::kNone;
    const Status s = entry == 0 ? DecodeRiskCloud(spec.View(), options, &map, &error)
                                : DecodeRiskCloud(spec.Message(), options, &map, &error);
    EXPECT_FALSE(s.ok());
    EXPECT_EQ(error, c.error) << RiskDecodeErrorName(error) << " vs " << RiskDecodeErrorName(c.error)
                              << ": " << s.message();
    EXPECT_EQ(s.code(), c.code) << s.message();
    EXPECT_NE(std::string(s.message()).find(c.reason), std::string::npos)
        << "reason '" << s.message() << "' lacks '" << c.reason << "'";
    EXPECT_EQ(map.size(), 0u);
    EXPECT_EQ(map.channel_count(), 0u);
    EXPECT_EQ(map.source(), RiskSource::kNone);
    EXPECT_EQ(map.Find({0, 0, 0}), -1);
  }
}

INSTANTIATE_TEST_SUITE_P(Cases, CloudMatrix, testing::Range<std::size_t>(0, CloudCases().size()),
                         [](const testing::TestParamInfo<std::size_t>& p) {
                           return std::string(CloudCases()[p.param].name);
                         });

TEST(CloudMalformed, NullPointersWithSizesAreRejected) {
  RiskMap map;
  ASSERT_TRUE(map.Plan(16, 4).ok());
  CloudSpec spec = ValidCloud();
  codecs::CloudView view = spec.View();
  view.data = nullptr;
  RiskDecodeError error{};
  EXPECT_FALSE(DecodeRiskCloud(view, {}, &map, &error).ok());
  EXPECT_EQ(error, RiskDecodeError::kInvalidView);
  view = spec.View();
  view.fields = nullptr;
  EXPECT_FALSE(DecodeRiskCloud(view, {}, &map, &error).ok());
  EXPECT_EQ(error, RiskDecodeError::kInvalidView);
}

TEST(CloudMalformed, UnplannedOrNullMapIsRejected) {
  CloudSpec spec = ValidCloud();
  RiskMap unplanned;
  RiskDecodeError error{};
  const Status s = DecodeRiskCloud(spec.View(), {}, &unplanned, &error);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(error, RiskDecodeError::kNotPlanned);
  EXPECT_EQ(DecodeRiskCloud(spec.View(), {}, nullptr, &error).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodeRiskMap(MakeNativeMap({}, 1), nullptr, &error).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(error, RiskDecodeError::kNotPlanned);
}

TEST(CloudMalformed, EmptyCloudIsAValidEmptyMap) {
  CloudSpec spec = MakeRiskCloud({}, 2);
  RiskMap map;
  ASSERT_TRUE(map.Plan(4, 2).ok());
  const Status s = DecodeRiskCloud(spec.Message(), {}, &map);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(map.size(), 0u);
  EXPECT_EQ(map.channel_count(), 2u);
  EXPECT_EQ(map.source(), RiskSource::kPointCloud2);
}

TEST(CloudMalformed, LayoutDetection) {
  EXPECT_TRUE(IsRiskCloudLayout(ValidCloud().Message()));
  CloudSpec lidar = ValidCloud();
  lidar.fields.resize(3);
  lidar.fields.push_back({"intensity", 12, 7, 1});
  EXPECT_FALSE(IsRiskCloudLayout(lidar.Message()));
  lidar.fields.resize(3);
  EXPECT_FALSE(IsRiskCloudLayout(lidar.Message()));
}

// ---- voxtrav_msgs/RiskMap ----

struct NativeCase {
  const char* name;
  std::function<void(voxtrav_msgs::msg::RiskMap&)> mutate;
  RiskDecodeError error;
  StatusCode code;
  const char* reason;
};

voxtrav_msgs::msg::RiskMap ValidNative() {
  return MakeNativeMap({{0, 0, 0, {0, 10}}, {1, 2, 3, {20, 30}}, {4, 5, 6, {40, 250}}}, 2);
}

const std::vector<NativeCase>& NativeCases() {
  using E = RiskDecodeError;
  using C = StatusCode;
  using M = voxtrav_msgs::msg::RiskMap;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  static const std::vector<NativeCase> cases = {
      {"stamp_nanosec", [](M& m) { m.stamp().nanosec(1000000001u); }, E::kInvalidStamp,
       C::kInvalidArgument, "nanosec 1000000001"},
      {"zero_resolution", [](M& m) { m.resolution_m(0.0f); }, E::kInvalidResolution,
       C::kInvalidArgument, "resolution_m 0"},
      {"nan_resolution", [nan](M& m) { m.resolution_m(nan); }, E::kInvalidResolution,
       C::kInvalidArgument, "resolution_m nan"},
      {"negative_resolution", [](M& m) { m.resolution_m(-0.1f); }, E::kInvalidResolution,
       C::kInvalidArgument, "resolution_m -0.1"},
      {"zero_channels", [](M& m) { m.channel_count(0); }, E::kNoChannels, C::kInvalidArgument,
       "channel_count is 0"},
      {"channels_over_plan", [](M& m) { m.channel_count(5); }, E::kTooManyChannels,
       C::kBudgetExceeded, "channel_count 5, the map is planned for 4"},
      {"channels_over_idl", [](M& m) { m.channel_count(19); }, E::kTooManyChannels,
       C::kBudgetExceeded, "channel_count 19"},
      {"names_missing", [](M& m) { m.channel_names().pop_back(); }, E::kChannelCountMismatch,
       C::kInvalidArgument, "channel_count 2 but 1 channel_names"},
      {"names_extra", [](M& m) { m.channel_names().push_back("risk_x_2"); }, E::kChannelCountMismatch,
       C::kInvalidArgument, "channel_count 2 but 3 channel_names"},
      {"empty_name", [](M& m) { m.channel_names()[1] = ""; }, E::kBadChannelName,
       C::kInvalidArgument, "channel 1 name of 0 bytes"},
      {"duplicate_name", [](M& m) { m.channel_names()[1] = m.channel_names()[0]; },
       E::kDuplicateName, C::kInvalidArgument, "'risk_orientation_0' appears twice (channels 0 and 1)"},
      {"over_budget",
       [](M& m) {
         for (int k = 0; k < 14; ++k) {
           m.voxels().push_back(m.voxels()[0]);
           m.risk().push_back(0);
           m.risk().push_back(0);
         }
       },
       E::kOverBudget, C::kBudgetExceeded, "17 voxels, the map is planned for 16"},
      {"risk_short", [](M& m) { m.risk().pop_back(); }, E::kRiskSizeMismatch, C::kInvalidArgument,
       "risk has 5 bytes, voxels 3 x channel_count 2 = 6"},
      {"risk_long", [](M& m) { m.risk().push_back(1); }, E::kRiskSizeMismatch, C::kInvalidArgument,
       "risk has 7 bytes"},
      {"base_partly_nan", [nan](M& m) { m.base_yaw(nan); }, E::kInvalidBasePose,
       C::kInvalidArgument, "must be all finite or all NaN"},
      {"base_infinite", [inf](M& m) { m.base_x(inf); }, E::kInvalidBasePose, C::kInvalidArgument,
       "base pose (inf"},
      {"index_overflow", [](M& m) { m.origin_y(INT32_MAX - 2); }, E::kIndexOutOfRange,
       C::kInvalidArgument, "voxel 2 index 2147483650 on axis 1"},
      {"index_underflow",
       [](M& m) {
         m.origin_z(INT32_MIN);
         m.voxels()[1].z(-1);
       },
       E::kIndexOutOfRange, C::kInvalidArgument, "voxel 1 index -2147483649 on axis 2"},
  };
  return cases;
}

class NativeMatrix : public testing::TestWithParam<std::size_t> {};

TEST_P(NativeMatrix, RejectsWithThePreciseReason) {
  const NativeCase& c = NativeCases()[GetParam()];
  SCOPED_TRACE(c.name);
  voxtrav_msgs::msg::RiskMap msg = ValidNative();
  RiskMap map;
  ASSERT_TRUE(map.Plan(16, 4).ok());
  ASSERT_TRUE(DecodeRiskMap(msg, &map).ok());
  ASSERT_EQ(map.size(), 3u);
  c.mutate(msg);
  RiskDecodeError error = RiskDecodeError::kNone;
  const Status s = DecodeRiskMap(msg, &map, &error);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(error, c.error) << RiskDecodeErrorName(error) << ": " << s.message();
  EXPECT_EQ(s.code(), c.code) << s.message();
  EXPECT_NE(std::string(s.message()).find(c.reason), std::string::npos)
      << "reason '" << s.message() << "' lacks '" << c.reason << "'";
  EXPECT_EQ(map.size(), 0u);
  EXPECT_EQ(map.source(), RiskSource::kNone);
  EXPECT_EQ(map.Find({-40, -40, -20}), -1);
}

INSTANTIATE_TEST_SUITE_P(Cases, NativeMatrix, testing::Range<std::size_t>(0, NativeCases().size()),
                         [](const testing::TestParamInfo<std::size_t>& p) {
                           return std::string(NativeCases()[p.param].name);
                         });

TEST(RiskDecodeErrorNames, AreDistinctAndNamed) {
  std::vector<std::string> names;
  for (std::size_t e = 0; e < static_cast<std::size_t>(RiskDecodeError::kCount); ++e) {
    const std::string n = RiskDecodeErrorName(static_cast<RiskDecodeError>(e));
    EXPECT_NE(n, "unknown") << e;
    EXPECT_EQ(std::find(names.begin(), names.end(), n), names.end()) << n;
    names.push_back(n);
  }
}

}  // namespace
}  // namespace voxtrav::client

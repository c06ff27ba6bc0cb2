// codecs/pointcloud2.hpp: the view of a generated message, the field tables, the datatypes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <iterator>
#include <vector>

#include "alloc_counter.hpp"
#include "sensor_msgs/msg/PointCloud2.h"
#include "voxtrav/codecs/pointcloud2.hpp"

namespace voxtrav::codecs {
namespace {

constexpr FieldSpec kXyzi[] = {{"x", 0, PointDatatype::kFloat32},
                               {"y", 4, PointDatatype::kFloat32},
                               {"z", 8, PointDatatype::kFloat32},
                               {"intensity", 12, PointDatatype::kUint8}};

sensor_msgs::msg::PointCloud2 Cloud() {
  sensor_msgs::msg::PointCloud2 m;
  m.header().stamp().sec(-3);
  m.header().stamp().nanosec(999999999u);
  m.header().frame_id("lidar_front");
  m.height(2);
  m.width(3);
  m.is_bigendian(true);
  m.point_step(13);
  m.row_step(40);
  m.data().assign(80, 7);
  SetFields(kXyzi, std::size(kXyzi), &m);
  return m;
}

TEST(PointCloud2, DatatypeSizesAndNamesFollowPointField) {
  const std::uint32_t sizes[] = {0, 1, 1, 2, 2, 4, 4, 4, 8, 0};
  const char* names[] = {"unknown", "int8",   "uint8",   "int16",   "uint16",
                         "int32",   "uint32", "float32", "float64", "unknown"};
  for (std::uint8_t t = 0; t < 10; ++t) {
    EXPECT_EQ(DatatypeSize(t), sizes[t]) << int{t};
    EXPECT_STREQ(DatatypeName(t), names[t]) << int{t};
  }
  EXPECT_EQ(DatatypeSize(255), 0u);
}

TEST(PointCloud2, ViewOfMirrorsEveryFieldWithoutAllocating) {
  const sensor_msgs::msg::PointCloud2 m = Cloud();
  CloudFieldView fields[8];
  CloudView v;
  {
    test::AllocScope scope;
    ASSERT_TRUE(ViewOf(m, fields, std::size(fields), &v));
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_EQ(v.stamp_sec, -3);
  EXPECT_EQ(v.stamp_nanosec, 999999999u);
  EXPECT_EQ(v.frame_id, "lidar_front");
  EXPECT_EQ(v.height, 2u);
  EXPECT_EQ(v.width, 3u);
  EXPECT_TRUE(v.is_bigendian);
  EXPECT_EQ(v.point_step, 13u);
  EXPECT_EQ(v.row_step, 40u);
  EXPECT_EQ(v.data, m.data().data());
  EXPECT_EQ(v.data_size, 80u);
  ASSERT_EQ(v.field_count, 4u);
  EXPECT_EQ(v.fields, fields);
  EXPECT_EQ(fields[3].name, "intensity");
  EXPECT_EQ(fields[3].offset, 12u);
  EXPECT_EQ(fields[3].datatype, 2);
  EXPECT_EQ(fields[3].count, 1u);
}

TEST(PointCloud2, ViewOfRefusesMoreFieldsThanTheCallerHasRoomFor) {
  const sensor_msgs::msg::PointCloud2 m = Cloud();
  CloudFieldView fields[3];
  CloudView v;
  EXPECT_FALSE(ViewOf(m, fields, std::size(fields), &v));
  EXPECT_EQ(v.field_count, 0u);
}

TEST(PointCloud2, EmptyDataIsANullView) {
  sensor_msgs::msg::PointCloud2 m = Cloud();
  m.data().clear();
  m.data().shrink_to_fit();
  CloudFieldView fields[4];
  CloudView v;
  ASSERT_TRUE(ViewOf(m, fields, std::size(fields), &v));
  EXPECT_EQ(v.data, nullptr);
  EXPECT_EQ(v.data_size, 0u);
}

TEST(PointCloud2, SetFieldsRewritesOnlyADifferentTable) {
  sensor_msgs::msg::PointCloud2 m = Cloud();
  EXPECT_TRUE(FieldsMatch(m, kXyzi, std::size(kXyzi)));
  {
    test::AllocScope scope;
    SetFields(kXyzi, std::size(kXyzi), &m);  // same layout: untouched
    EXPECT_EQ(scope.allocations(), 0u);
  }
  // Any difference (name, offset, datatype, count, number of fields) is a mismatch.
  EXPECT_FALSE(FieldsMatch(m, kXyzi, 3));
  FieldSpec other[std::size(kXyzi)];
  std::copy(std::begin(kXyzi), std::end(kXyzi), other);
  other[3].datatype = PointDatatype::kFloat32;
  EXPECT_FALSE(FieldsMatch(m, other, std::size(other)));
  m.fields()[0].count(2);
  EXPECT_FALSE(FieldsMatch(m, kXyzi, std::size(kXyzi)));
  SetFields(other, std::size(other), &m);
  EXPECT_TRUE(FieldsMatch(m, other, std::size(other)));
  EXPECT_EQ(m.fields()[0].count(), 1u);
  EXPECT_EQ(m.fields()[3].datatype(), 7);
}

}  // namespace
}  // namespace voxtrav::codecs

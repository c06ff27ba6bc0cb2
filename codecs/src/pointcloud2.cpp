#include "voxtrav/codecs/pointcloud2.hpp"

#include <string>
#include <utility>
#include <vector>

#include "sensor_msgs/msg/PointCloud2.h"

namespace voxtrav::codecs {

std::uint32_t DatatypeSize(std::uint8_t datatype) noexcept {
  constexpr std::uint32_t kSizes[9] = {0, 1, 1, 2, 2, 4, 4, 4, 8};
  return datatype < 9 ? kSizes[datatype] : 0;
}

const char* DatatypeName(std::uint8_t datatype) noexcept {
  switch (datatype) {
    case 1: return "int8";
    case 2: return "uint8";
    case 3: return "int16";
    case 4: return "uint16";
    case 5: return "int32";
    case 6: return "uint32";
    case 7: return "float32";
    case 8: return "float64";
    default: return "unknown";
  }
}

bool ViewOf(const sensor_msgs::msg::PointCloud2& cloud, CloudFieldView* fields,
            std::size_t capacity, CloudView* view) noexcept {
  const auto& f = cloud.fields();
  if (f.size() > capacity) return false;
  for (std::size_t i = 0; i < f.size(); ++i) {
    fields[i].name = f[i].name();
    fields[i].offset = f[i].offset();
    fields[i].datatype = f[i].datatype();
    fields[i].count = f[i].count();
  }
  view->stamp_sec = cloud.header().stamp().sec();
  view->stamp_nanosec = cloud.header().stamp().nanosec();
  view->frame_id = cloud.header().frame_id();
  view->height = cloud.height();
  view->width = cloud.width();
  view->fields = fields;
  view->field_count = f.size();
  view->is_bigendian = cloud.is_bigendian();
  view->point_step = cloud.point_step();
  view->row_step = cloud.row_step();
  view->data = cloud.data().empty() ? nullptr : cloud.data().data();
  view->data_size = cloud.data().size();
  return true;
}

bool FieldsMatch(const sensor_msgs::msg::PointCloud2& cloud, const FieldSpec* spec,
                 std::size_t count) noexcept {
  const auto& f = cloud.fields();
  if (f.size() != count) return false;
  for (std::size_t i = 0; i < count; ++i) {
    if (std::string_view(f[i].name()) != spec[i].name || f[i].offset() != spec[i].offset ||
        f[i].datatype() != static_cast<std::uint8_t>(spec[i].datatype) || f[i].count() != 1) {
      return false;
    }
  }
  return true;
}

void SetFields(const FieldSpec* spec, std::size_t count, sensor_msgs::msg::PointCloud2* cloud) {
  if (FieldsMatch(*cloud, spec, count)) return;
  std::vector<sensor_msgs::msg::PointField> fields(count);
  for (std::size_t i = 0; i < count; ++i) {
    fields[i].name(std::string(spec[i].name));
    fields[i].offset(spec[i].offset);
    fields[i].datatype(static_cast<std::uint8_t>(spec[i].datatype));
    fields[i].count(1);
  }
  cloud->fields(std::move(fields));
}

}  // namespace voxtrav::codecs

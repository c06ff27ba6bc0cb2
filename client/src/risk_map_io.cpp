// CSV snapshot writer; the format is specified in risk_map_io.hpp.
#include "voxtrav/client/risk_map_io.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>

namespace voxtrav::client {
namespace {

// "%.6f", or exactly "nan" for an unknown value (printf may print "-nan").
std::string Fixed6(float v) {
  if (std::isnan(v)) return "nan";
  return fmt::format("{:.6f}", static_cast<double>(v));
}

}  // namespace

std::string RiskMapCsvHeader(const RiskMap& map) {
  const BasePose& b = map.base();
  return fmt::format("# voxtrav risk map frame={} stamp_ns={} resolution_m={} base_x={} "
                     "base_y={} base_z={} base_yaw={}",
                     map.frame_id(), map.stamp_ns(), map.resolution_m(),
                     Fixed6(b.x), Fixed6(b.y), Fixed6(b.z), Fixed6(b.yaw));
}

Status WriteRiskMapCsv(const RiskMap& map, const std::string& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "w"), &std::fclose);
  if (file == nullptr) {
    return Status::Error(StatusCode::kIoError, "cannot write '{}': {}", path, std::strerror(errno));
  }
  std::FILE* f = file.get();
  std::fprintf(f, "%s\nx,y,z", RiskMapCsvHeader(map).c_str());
  for (std::size_t c = 0; c < map.channel_count(); ++c) {
    const std::string_view name = map.channel_name(c);
    std::fprintf(f, ",%.*s", static_cast<int>(name.size()), name.data());
  }
  std::fputc('\n', f);
  for (std::size_t i = 0; i < map.size(); ++i) {
    const Eigen::Vector3f& p = map.position(i);
    std::fprintf(f, "%.3f,%.3f,%.3f", static_cast<double>(p.x()), static_cast<double>(p.y()),
                 static_cast<double>(p.z()));
    for (std::size_t c = 0; c < map.channel_count(); ++c) {
      std::fprintf(f, ",%.4f", static_cast<double>(map.risk(i, c)));
    }
    std::fputc('\n', f);
  }
  if (std::ferror(f) != 0) {
    return Status::Error(StatusCode::kIoError, "writing '{}' failed", path);
  }
  std::FILE* raw = file.release();
  if (std::fclose(raw) != 0) {
    return Status::Error(StatusCode::kIoError, "closing '{}': {}", path, std::strerror(errno));
  }
  return Status::Ok();
}

}  // namespace voxtrav::client

// The CSV snapshot of one risk map, as written by voxtrav-risk-listener --save and read by the
// offline renderer. Exactly:
//   line 1: "# voxtrav risk map frame=<frame> stamp_ns=<int> resolution_m=<float> base_x=<f>
//            base_y=<f> base_z=<f> base_yaw=<f>"   (one line; base_* are "nan" when unknown)
//   line 2: "x,y,z,<channel name 0>,...,<channel name C-1>"
//   then one row per voxel in the map's order: x, y, z with "%.3f" (metres, frame), each risk
//   with "%.4f".
// In line 1, resolution_m is the shortest decimal that reads back as the same float (e.g. "0.1")
// and base_* use "%.6f". Lines end with "\n".
//
// Not for a Run path: writes a file (allocates, blocks on I/O). Thread-safety: reads the map only.
#pragma once

#include <string>

#include "voxtrav/client/risk_map.hpp"
#include "voxtrav/common/status.hpp"

namespace voxtrav::client {

// Writes `map` to `path` (created or truncated). kIoError naming the path and errno text.
Status WriteRiskMapCsv(const RiskMap& map, const std::string& path);

// The first line of the format above, without the newline. Allocates.
std::string RiskMapCsvHeader(const RiskMap& map);

}  // namespace voxtrav::client

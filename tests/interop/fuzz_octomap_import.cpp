// libFuzzer target for ImportOctomapFromMemory: arbitrary bytes go through the validator
// (voxtrav::octomap_format) and, when accepted, liboctomap's reader and the map's merge. They must
// be accepted or refused with a Status, never crash, read out of bounds (AddressSanitizer),
// overflow or convert out of range (UBSan), hang, or leak.
// Properties:
//   - the import refuses exactly what ValidateOctomap refuses, with the same code, and then leaves
//     the map untouched;
//   - liboctomap never disagrees with the validator (the importer reports kInternal if its tree
//     has another node or leaf count, or its reader fails on a validated stream);
//   - an accepted file fails only on the map's own limits (kBudgetExceeded, kOutOfRange), and
//     otherwise reports the validator's node and leaf counts and the header's resolution;
//   - the walk's counts are bounded by the input: nodes <= 1 + 4 bytes, end offset <= size.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "voxtrav/interop/octomap_format.hpp"
#include "voxtrav/interop/octomap_interop.hpp"
#include "voxtrav/runtime/map/occupancy_map.hpp"

namespace {

voxtrav::map::OccupancyMap* Map() {
  static voxtrav::map::OccupancyMap* map = [] {
    auto* m = new voxtrav::map::OccupancyMap;
    voxtrav::map::MapConfig c;
    c.num_threads = 1;
    c.resolution_m = 0.1;
    c.max_rays_per_scan = 1024;  // no scans: a small integration scratch
    c.max_range_m = 1.0;
    c.max_origin_spread_m = 0.1;
    // A small pool (a few hundred bricks): a huge leaf ends quickly and Clear() is cheap.
    c.memory_budget_bytes = std::size_t{512} << 10;
    if (!m->Plan(c).ok()) std::abort();
    return m;
  }();
  return map;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace vi = voxtrav::interop;
  using voxtrav::StatusCode;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  vi::OctomapLimits limits;
  limits.max_nodes = 1 << 16;  // liboctomap's tree stays small
  vi::OctomapHeader header;
  vi::OctomapTreeSummary summary;
  const voxtrav::Status valid = vi::ValidateOctomap(bytes, limits, &header, &summary);
  if (valid.ok()) {
    if (summary.nodes > 1 + 4 * static_cast<std::uint64_t>(size)) std::abort();
    if (summary.end_offset > size || summary.leaves > summary.nodes) std::abort();
    if (summary.occupied_leaves > summary.leaves) std::abort();
    if (!(header.resolution_m >= limits.min_resolution_m &&
          header.resolution_m <= limits.max_resolution_m)) {
      std::abort();
    }
  }
  voxtrav::map::OccupancyMap* map = Map();
  if (map->bricks_used() != 0) map->Clear();
  vi::ImportStats stats;
  const voxtrav::Status st = vi::ImportOctomapFromMemory(bytes, map, &stats, limits);
  if (st.code() == StatusCode::kInternal) std::abort();
  if (!valid.ok()) {
    if (st.code() != valid.code() || map->bricks_used() != 0) std::abort();
    return 0;
  }
  if (st.ok()) {
    if (stats.nodes != summary.nodes || stats.leaves != summary.leaves) std::abort();
    if (stats.file_resolution_m != header.resolution_m) std::abort();
    if (summary.leaves > 0 && map->bricks_used() == 0) std::abort();
  } else if (st.code() != StatusCode::kBudgetExceeded && st.code() != StatusCode::kOutOfRange) {
    std::abort();
  }
  return 0;
}

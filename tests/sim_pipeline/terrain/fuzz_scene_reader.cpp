// libFuzzer target for the scene-file reader (ParseScene, the `voxtrav-scene 1` text format):
// arbitrary bytes must be accepted or refused with a Status, never crash, read out of bounds
// (AddressSanitizer), overflow (UBSan), hang or allocate beyond what the text can describe.
// Properties of an accepted scene:
//   - it round-trips exactly: FormatScene then ParseScene gives the same text again;
//   - the ground grid, objects and primitives fit in the input (at least 2 bytes per height,
//     20 per object and 34 per primitive);
//   - every object's primitive range and every primitive's object index lie inside the scene,
//     every rotation is proper, every size >= 0.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "voxtrav/sim/terrain/terrain.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace vl = voxtrav::sim::labels;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  vl::TerrainScene s;
  if (!vl::ParseScene(text, &s, "fuzz").ok()) return 0;
  const std::size_t heights = s.ground.empty() ? 0 : static_cast<std::size_t>(s.ground.nx()) * static_cast<std::size_t>(s.ground.ny());
  if (2 * heights + 20 * s.objects.size() + 34 * s.primitives.size() > size) std::abort();
  for (const vl::PlacedObject& o : s.objects) {
    if (static_cast<std::uint64_t>(o.first_primitive) + o.primitive_count > s.primitives.size()) std::abort();
  }
  for (const vl::Primitive& p : s.primitives) {
    if (!s.objects.empty() && p.object >= s.objects.size()) std::abort();
    if (!(p.T_world_prim.linear().determinant() > 0.0) || (p.size.array() < 0.0).any()) std::abort();
  }
  const std::string once = vl::FormatScene(s);
  vl::TerrainScene back;
  if (!vl::ParseScene(once, &back, "fuzz round trip").ok()) std::abort();
  if (vl::FormatScene(back) != once) std::abort();
  return 0;
}

// Terrain patches for labelling: a heightfield ground plus analytic primitives, the procedural
// object library built from them, the generator (`voxtrav-sim terrain`) and the scene file.
//
// Frames and units: world frame, metres, +z up. A primitive's T_world_prim and size follow the
// conventions of voxtrav/sim/scene.hpp (box: full edge lengths; cylinder: radius, full height along
// its z; sphere: radius; capsule: radius, straight-segment length along z).
//
// Determinism: GenerateTerrain() is a pure function of (config, seed): it uses its own SplitMix64
// generator and no std:: distributions, so the same seed gives bit-identical scenes on every
// platform and thread count.
//
// Allocation: everything here allocates (offline set-up code); nothing runs on a real-time path.
//
// Namespace: voxtrav::sim::labels, shared with the labelling code (labels/), which names these
// types unqualified.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/sim/heightfield.hpp"
#include "voxtrav/sim/scene.hpp"

namespace voxtrav::sim::labels {

enum class Shape : std::uint8_t { kBox = 0, kCylinder = 1, kSphere = 2, kCapsule = 3 };
const char* ShapeName(Shape s) noexcept;

struct Primitive {
  Shape shape = Shape::kBox;
  Eigen::Isometry3d T_world_prim = Eigen::Isometry3d::Identity();
  // box: (sx, sy, sz) full sizes; cylinder: (radius, height, -); sphere: (radius, -, -);
  // capsule: (radius, length, -).
  Eigen::Vector3d size = Eigen::Vector3d::Ones();
  // Which library object it belongs to (index into TerrainScene::objects), for diagnostics.
  std::uint32_t object = 0;

  // Radius of a sphere around T_world_prim.translation() that contains the primitive.
  double BoundingRadius() const noexcept;
  // World-frame axis-aligned bounds.
  Eigen::AlignedBox3d WorldBounds() const noexcept;
  // Signed distance (negative inside) from a world point; exact for box/sphere/capsule/cylinder.
  double SignedDistance(const Eigen::Vector3d& p_world) const noexcept;
};

// The library's object kinds (each built from primitives).
enum class ObjectType : std::uint8_t {
  kBox, kCylinder, kSphere, kCapsule, kRock, kTable, kArch, kRamp, kStairs, kWallWithDoor, kPipe,
  kBar, kLowCeiling, kTunnel, kCount
};
const char* ObjectTypeName(ObjectType t) noexcept;

struct PlacedObject {
  ObjectType type = ObjectType::kBox;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // footprint centre on the ground (+ float)
  double yaw = 0.0;                                    // rad
  double scale = 1.0;
  double diameter = 0.0;  // bounding-box diameter after scaling, metres
  double float_height = 0.0;  // 0 if resting on the ground
  std::uint32_t first_primitive = 0;
  std::uint32_t primitive_count = 0;
};

struct TerrainScene {
  Heightfield ground;                 // may be empty: then the ground is the plane z = 0
  std::vector<Primitive> primitives;  // all objects' primitives
  std::vector<PlacedObject> objects;
  std::uint64_t seed = 0;
  double size_x = 0.0;  // patch extent, metres, centred on the origin
  double size_y = 0.0;

  double GroundHeight(double x, double y) const noexcept {
    return ground.empty() ? 0.0 : ground.HeightAt(x, y);
  }
  // A ray-casting sim::Scene (ground + primitives) for LiDAR simulation and probes.
  Status BuildRaycastScene(Scene* out) const;
};

enum class GroundMode : std::uint8_t { kSmooth, kStepped };

// Which object library a patch draws from. Training and validation use disjoint libraries, as the
// paper uses separate asset sets, so validation measures generalisation to unseen objects:
//   kAll      every object type, every parameter range (the demo, tests, older label files);
//   kTrain    every type but capsule, arch and tunnel; each continuous shape parameter of
//             AppendObject (box proportions, radii, heights, angles, rises, ...) drawn from the even
//             eighths of its range;
//   kHeldOut  every type (capsule, arch and tunnel are seen only here); each shape parameter drawn
//             from the odd eighths of its range.
// Diameter, scale, yaw, position and floating height keep the paper's distributions in all three.
enum class ObjectLibrary : std::uint8_t { kAll, kTrain, kHeldOut };
const char* ObjectLibraryName(ObjectLibrary l) noexcept;
// Whether `type` is in `library`.
bool LibraryHas(ObjectLibrary library, ObjectType type) noexcept;

struct TerrainConfig {
  double size_x = 32.0;  // metres
  double size_y = 32.0;
  double ground_spacing = 0.1;  // heightfield vertex spacing, metres
  GroundMode ground_mode = GroundMode::kSmooth;
  double perlin_amplitude = 0.5;    // metres, peak of the Perlin ground
  double perlin_wavelength = 8.0;   // metres, of the base octave
  int perlin_octaves = 3;
  double step_height = 0.15;        // stepped mode: heights quantised to this, metres
  int min_objects = 300;            // per 32 x 32 m, scaled with area
  int max_objects = 1000;
  double min_diameter = 0.1;        // bounding-box diameter range, metres (before scale)
  double max_diameter = 6.0;
  double min_scale = 0.5;
  double max_scale = 1.5;
  double floating_fraction = 0.1;   // objects floating 0..max_float above the ground
  double max_float = 3.0;
  double clear_radius = 0.0;        // keep objects out of this radius around the origin
  ObjectLibrary library = ObjectLibrary::kAll;
};

// Generates a patch centred on the origin. Validates the config (kInvalidArgument).
Status GenerateTerrain(const TerrainConfig& config, std::uint64_t seed, TerrainScene* out);

// Appends the primitives of one library object (diameter ~ `diameter` metres at scale 1) placed
// at `position` (ground contact point) with `yaw`, to *out. Returns the bounding diameter actually
// produced. Deterministic given `rng_state`; `library` picks the parameter bands (ObjectLibrary).
double AppendObject(ObjectType type, double diameter, double scale, double yaw,
                    const Eigen::Vector3d& position, std::uint64_t* rng_state,
                    std::vector<Primitive>* out, ObjectLibrary library = ObjectLibrary::kAll);

// Scene file (text, line-based, versioned "voxtrav-scene 1"): the ground grid and every
// primitive with full double precision; round-trips exactly. SaveScene writes FormatScene's text
// atomically (temporary file + rename); LoadScene reads the file and parses it with ParseScene.
Status SaveScene(const TerrainScene& scene, const std::string& path);
Status LoadScene(const std::string& path, TerrainScene* out);
std::string FormatScene(const TerrainScene& scene);
// Parses scene text (any bytes: a malformed text is refused with kCorrupt, another version with
// kUnsupported, naming `name` and what was wrong). Validated: every number finite (hexadecimal or
// decimal), counts within what the remaining text can hold (memory stays proportional to the
// input), ground extent finite, rotations proper orthonormal (1e-6), sizes >= 0, object
// primitive ranges and primitive object indices inside the scene.
Status ParseScene(std::string_view text, TerrainScene* out, std::string_view name = "scene");

// SplitMix64: the deterministic generator used across labelling.
inline std::uint64_t SplitMix64(std::uint64_t* state) noexcept {
  std::uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
// Uniform in [0, 1).
inline double Uniform01(std::uint64_t* state) noexcept {
  return static_cast<double>(SplitMix64(state) >> 11) * (1.0 / 9007199254740992.0);
}
inline double UniformRange(std::uint64_t* state, double lo, double hi) noexcept {
  return lo + (hi - lo) * Uniform01(state);
}
// Mixes several ids into one seed.
inline std::uint64_t MixSeed(std::uint64_t a, std::uint64_t b) noexcept {
  std::uint64_t s = a ^ (b * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull);
  return SplitMix64(&s);
}

// Directory of the bundled assets (robot models, policies): $VOXTRAV_SIM_ASSETS if set, else the
// source tree's sim_pipeline/assets compiled in.
std::string DefaultAssetDir();

}  // namespace voxtrav::sim::labels

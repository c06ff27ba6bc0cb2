// Shared helpers for the kernel tests: random coordinate sets of the shapes that matter (empty,
// one voxel, window borders, dense blocks, sparse surfaces) and brute-force references.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <set>
#include <tuple>
#include <vector>

#include "voxtrav/kernels/coords.hpp"
#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/kernels/rulebook.hpp"

namespace voxtrav::kernels::testing {

inline const GridBounds kWindow{80, 80, 40};

enum class SetShape { kEmpty, kOne, kBorders, kDenseBlock, kSurface, kUniform };

inline std::vector<SetShape> AllShapes() {
  return {SetShape::kEmpty, SetShape::kOne, SetShape::kBorders, SetShape::kDenseBlock, SetShape::kSurface,
          SetShape::kUniform};
}

inline CoordSet Finish(const std::set<Coord>& s, int level) {
  const std::vector<Coord> v(s.begin(), s.end());
  return CoordSet::Copy(level, v.data(), v.size());
}

// A set holding exactly `coords` (in the given order).
inline CoordSet SetOf(int level, const std::vector<Coord>& coords) {
  return CoordSet::Copy(level, coords.data(), coords.size());
}

// Outputs with room for anything the tests build: a whole level-0 window of coordinates, a million
// rulebook pairs, a window's rows of map entries.
inline CoordSet Room() { return CoordSet::Owning(0, std::size_t{1} << 18); }
inline Rulebook RoomRb() { return Rulebook::Owning(std::size_t{1} << 20); }
inline FixedBuffer<std::int32_t> Rows() { return FixedBuffer<std::int32_t>::Owning(std::size_t{1} << 18); }

// A deep copy of a rulebook (Rulebooks are move-only).
inline Rulebook Clone(const Rulebook& rb) {
  Rulebook c = Rulebook::Owning(rb.in.size());
  c.kind = rb.kind;
  c.kernel = rb.kernel;
  c.kvol = rb.kvol;
  c.in_level = rb.in_level;
  c.out_level = rb.out_level;
  c.n_in = rb.n_in;
  c.n_out = rb.n_out;
  c.offset_begin = rb.offset_begin;
  const bool fits = c.in.Assign(rb.in.data(), rb.in.size()) && c.out.Assign(rb.out.data(), rb.out.size());
  (void)fits;  // sized above
  return c;
}

// The elements in use, as a vector (for comparisons with references).
template <typename T>
std::vector<T> Vec(const FixedBuffer<T>& b) {
  return std::vector<T>(b.begin(), b.end());
}

// A random set at `level` of `bounds` (bounded), roughly `n` voxels for the random shapes.
inline CoordSet RandomSet(SetShape shape, const GridBounds& bounds, int level, int n, std::mt19937& rng) {
  const GridBounds e = bounds.AtLevel(level);
  std::set<Coord> s;
  auto rnd = [&](int hi) { return std::uniform_int_distribution<int>(0, hi - 1)(rng); };
  switch (shape) {
    case SetShape::kEmpty: break;
    case SetShape::kOne: s.insert(Coord{rnd(e.nx), rnd(e.ny), rnd(e.nz)}); break;
    case SetShape::kBorders:
      // The 8 corners, plus random voxels on the 6 faces.
      for (int cx : {0, e.nx - 1}) {
        for (int cy : {0, e.ny - 1}) {
          for (int cz : {0, e.nz - 1}) s.insert(Coord{cx, cy, cz});
        }
      }
      for (int i = 0; i < n; ++i) {
        Coord c{rnd(e.nx), rnd(e.ny), rnd(e.nz)};
        switch (i % 6) {
          case 0: c.x = 0; break;
          case 1: c.x = e.nx - 1; break;
          case 2: c.y = 0; break;
          case 3: c.y = e.ny - 1; break;
          case 4: c.z = 0; break;
          default: c.z = e.nz - 1; break;
        }
        s.insert(c);
      }
      break;
    case SetShape::kDenseBlock: {
      const int side = std::max(1, std::min({e.nx, e.ny, e.nz, 1 + rnd(10)}));
      const Coord o{rnd(e.nx - side + 1), rnd(e.ny - side + 1), rnd(e.nz - side + 1)};
      for (int x = 0; x < side; ++x) {
        for (int y = 0; y < side; ++y) {
          for (int z = 0; z < side; ++z) s.insert(Coord{o.x + x, o.y + y, o.z + z});
        }
      }
      break;
    }
    case SetShape::kSurface: {
      // A bumpy ground surface, 1-2 voxels thick, like a LiDAR terrain crop.
      const double fx = 0.05 + 0.2 * rnd(100) / 100.0, fy = 0.05 + 0.2 * rnd(100) / 100.0;
      for (int x = 0; x < e.nx; ++x) {
        for (int y = 0; y < e.ny; ++y) {
          if (static_cast<int>(s.size()) >= n) break;
          const int h = static_cast<int>((e.nz / 3.0) * (1.0 + 0.5 * std::sin(fx * x) * std::cos(fy * y)));
          const int z = std::min(e.nz - 1, std::max(0, h));
          s.insert(Coord{x, y, z});
          if (rnd(3) == 0 && z + 1 < e.nz) s.insert(Coord{x, y, z + 1});
        }
      }
      break;
    }
    case SetShape::kUniform:
      for (int i = 0; i < n; ++i) s.insert(Coord{rnd(e.nx), rnd(e.ny), rnd(e.nz)});
      break;
  }
  return Finish(std::move(s), level);
}

// (offset, in row, out row) triples, sorted: a rulebook as a set.
using Triples = std::vector<std::tuple<int, std::int32_t, std::int32_t>>;

inline Triples TriplesOf(const Rulebook& rb) {
  Triples t;
  for (int k = 0; k < rb.kvol; ++k) {
    for (std::int32_t p = rb.offset_begin[static_cast<std::size_t>(k)]; p < rb.offset_begin[static_cast<std::size_t>(k) + 1]; ++p) {
      t.emplace_back(k, rb.in[static_cast<std::size_t>(p)], rb.out[static_cast<std::size_t>(p)]);
    }
  }
  std::sort(t.begin(), t.end());
  return t;
}

inline std::map<Coord, std::int32_t> RowMap(const CoordSet& s) {
  std::map<Coord, std::int32_t> m;
  for (std::size_t i = 0; i < s.coords.size(); ++i) m[s.coords[i]] = static_cast<std::int32_t>(i);
  return m;
}

inline int FloorDiv2(int v) { return v >= 0 ? v / 2 : -((-v + 1) / 2); }

// Brute force: output set and pairs by the definitions in rulebook.hpp.
inline void BruteStrided(const CoordSet& in, int k, CoordSet* out, Triples* t) {
  std::set<Coord> o;
  for (const Coord& c : in.coords) o.insert(Coord{FloorDiv2(c.x), FloorDiv2(c.y), FloorDiv2(c.z)});
  *out = Finish(o, in.level + 1);
  const auto rows = RowMap(in);
  t->clear();
  const int lo = KernelOffsetMin(k);
  for (std::size_t oi = 0; oi < out->coords.size(); ++oi) {
    const Coord c = out->coords[oi];
    for (int dx = lo; dx < lo + k; ++dx)
      for (int dy = lo; dy < lo + k; ++dy)
        for (int dz = lo; dz < lo + k; ++dz) {
          const auto it = rows.find(Coord{2 * c.x + dx, 2 * c.y + dy, 2 * c.z + dz});
          if (it != rows.end()) t->emplace_back(KernelOffsetIndex(k, dx, dy, dz), it->second, static_cast<std::int32_t>(oi));
        }
  }
  std::sort(t->begin(), t->end());
}

inline void BruteTransposed(const CoordSet& in, int k, const GridBounds& bounds, CoordSet* out, Triples* t) {
  const GridBounds e = bounds.AtLevel(in.level - 1);
  const int lo = KernelOffsetMin(k);
  std::set<Coord> o;
  for (const Coord& c : in.coords)
    for (int dx = lo; dx < lo + k; ++dx)
      for (int dy = lo; dy < lo + k; ++dy)
        for (int dz = lo; dz < lo + k; ++dz) {
          const Coord f{2 * c.x + dx, 2 * c.y + dy, 2 * c.z + dz};
          if (e.Contains(f)) o.insert(f);
        }
  *out = Finish(o, in.level - 1);
  const auto rows = RowMap(*out);
  t->clear();
  for (std::size_t i = 0; i < in.coords.size(); ++i) {
    const Coord c = in.coords[i];
    for (int dx = lo; dx < lo + k; ++dx)
      for (int dy = lo; dy < lo + k; ++dy)
        for (int dz = lo; dz < lo + k; ++dz) {
          const auto it = rows.find(Coord{2 * c.x + dx, 2 * c.y + dy, 2 * c.z + dz});
          if (it != rows.end()) t->emplace_back(KernelOffsetIndex(k, dx, dy, dz), static_cast<std::int32_t>(i), it->second);
        }
  }
  std::sort(t->begin(), t->end());
}

inline void BruteSubmanifold(const CoordSet& in, int k, Triples* t) {
  const auto rows = RowMap(in);
  const int lo = KernelOffsetMin(k);
  t->clear();
  for (std::size_t o = 0; o < in.coords.size(); ++o) {
    const Coord c = in.coords[o];
    for (int dx = lo; dx < lo + k; ++dx)
      for (int dy = lo; dy < lo + k; ++dy)
        for (int dz = lo; dz < lo + k; ++dz) {
          const auto it = rows.find(Coord{c.x + dx, c.y + dy, c.z + dz});
          if (it != rows.end()) t->emplace_back(KernelOffsetIndex(k, dx, dy, dz), it->second, static_cast<std::int32_t>(o));
        }
  }
  std::sort(t->begin(), t->end());
}

// Variants this machine can run, scalar first.
inline std::vector<Variant> RunnableVariants() {
  std::vector<Variant> v;
  const CpuFeatures cpu = DetectCpuFeatures();
  for (int i = 0; i < kVariantCount; ++i) {
    if (VariantRunnable(static_cast<Variant>(i), cpu)) v.push_back(static_cast<Variant>(i));
  }
  return v;
}

// The variant whose sparse convolution code runs for `v` (the registry's table).
inline Variant ConvCodeOf(Variant v) { return FamilyVariant(Family::kSparseConv, v); }

// The variant whose code runs fp32 for `v` (neondot shares neon's, avx512vnni avx2's fp32 code).
inline Variant F32CodeOf(Variant v) {
  const Variant c = ConvCodeOf(v);
  if (c == Variant::kNeondot) return Variant::kNeon;
  if (c == Variant::kAvx512vnni) return Variant::kAvx2;
  return c;
}

}  // namespace voxtrav::kernels::testing

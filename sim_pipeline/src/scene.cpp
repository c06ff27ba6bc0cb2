// Scene storage, BVH construction (binned SAH, collapsed into a 4-wide BVH) and traversal (SIMD
// slab tests of four children at once, ordered near-first, fixed stack, early exit on the closest
// hit so far).
#include "voxtrav/sim/scene.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <utility>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "intersect.hpp"

namespace voxtrav::sim {

const char* ObjectKindName(ObjectKind kind) noexcept {
  switch (kind) {
    case ObjectKind::kGround: return "ground";
    case ObjectKind::kBox: return "box";
    case ObjectKind::kCylinder: return "cylinder";
    case ObjectKind::kSphere: return "sphere";
    case ObjectKind::kCapsule: return "capsule";
    case ObjectKind::kMesh: return "mesh";
  }
  return "unknown";
}

namespace {

using detail::Analytic;
using detail::Triangle;

constexpr float kFInf = std::numeric_limits<float>::infinity();
constexpr std::uint32_t kAnalyticBit = 0x80000000u;
constexpr int kBins = 16;
constexpr std::uint32_t kMaxLeafItems = 4;
// Below this depth splits use SAH; deeper subtrees split at the object median, which bounds the
// binary depth by kSahDepthLimit + log2(items) (< 72).
constexpr int kSahDepthLimit = 40;
// Traversal stack of the 4-wide BVH: each level pushes at most 3 entries. Build() checks that
// 3 * depth + 1 fits, so the bound is never hit at run time.
constexpr int kStackSize = 256;

struct Aabb {
  float lo[3] = {kFInf, kFInf, kFInf};
  float hi[3] = {-kFInf, -kFInf, -kFInf};
  void Grow(const float p[3]) noexcept {
    for (int i = 0; i < 3; ++i) {
      lo[i] = std::min(lo[i], p[i]);
      hi[i] = std::max(hi[i], p[i]);
    }
  }
  void Grow(const Aabb& b) noexcept {
    for (int i = 0; i < 3; ++i) {
      lo[i] = std::min(lo[i], b.lo[i]);
      hi[i] = std::max(hi[i], b.hi[i]);
    }
  }
  float HalfArea() const noexcept {
    const float ex = hi[0] - lo[0];
    const float ey = hi[1] - lo[1];
    const float ez = hi[2] - lo[2];
    if (!(ex >= 0.0f)) return 0.0f;
    return ex * ey + ey * ez + ez * ex;
  }
};

// Binary BVH node of the build, 32 bytes. count == 0: internal, children at `first` and
// `first + 1`. count > 0: leaf over items [first, first + count).
struct Node {
  float lo[3];
  std::uint32_t first;
  float hi[3];
  std::uint32_t count;
};
static_assert(sizeof(Node) == 32, "Node must stay 32 bytes");

// Traversal node of the 4-wide BVH, 128 bytes, the children's boxes in SoA layout so one SIMD
// slab test covers all four. Slot i: count[i] == 0 and child[i] != kEmptySlot: an inner child
// (wide node child[i]); count[i] > 0: a leaf over items [child[i], child[i] + count[i]); an empty
// slot has lo = hi = +inf on every axis: its slab distances are all +inf (or all -inf), so the
// entry exceeds the exit and no ray enters it, whichever way the slab test orders the planes.
constexpr std::uint32_t kEmptySlot = 0xFFFFFFFFu;
struct alignas(64) WideNode {
  float lo[3][4];
  float hi[3][4];
  std::uint32_t child[4];
  std::uint32_t count[4];
};
static_assert(sizeof(WideNode) == 128, "WideNode must stay 128 bytes");

// Leaf item, 48 bytes: a triangle stored inline (its float vertices), or (ref & kAnalyticBit) an
// analytic index.
struct Item {
  float v0[3];
  std::uint32_t ref;
  float v1[3];
  ObjectId object;
  float v2[3];
  std::uint32_t pad;
};
static_assert(sizeof(Item) == 48, "Item must stay 48 bytes");

struct BuildRef {
  Aabb box;
  float centroid[3];
  std::uint32_t ref;
};

// Rounds a double bound outward to float with a small margin so float traversal never culls a
// primitive whose double-precision test would hit.
float Down(double v) { return static_cast<float>(v - 1e-5 - 1e-6 * std::fabs(v)); }
float Up(double v) { return static_cast<float>(v + 1e-5 + 1e-6 * std::fabs(v)); }

// The ray as the box tests see it: float origin and reciprocal direction (tiny components clamped
// so it stays finite: slab distances are then never NaN), broadcast once per ray.
struct RayF {
#if defined(__SSE2__)
  __m128 o[3];
  __m128 inv[3];
#else
  float o[3];
  float inv[3];
#endif
};

inline RayF MakeRay(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir) noexcept {
  RayF r;
  for (int i = 0; i < 3; ++i) {
    const float o = static_cast<float>(origin[i]);
    float di = static_cast<float>(dir[i]);
    if (std::fabs(di) < 1e-20f) di = std::copysign(1e-20f, di);
    const float inv = 1.0f / di;
#if defined(__SSE2__)
    r.o[i] = _mm_set1_ps(o);
    r.inv[i] = _mm_set1_ps(inv);
#else
    r.o[i] = o;
    r.inv[i] = inv;
#endif
  }
  return r;
}

// Slab test of the four children of `n`: bit i of the result is set if the ray enters child i's box
// within [t_min, t_less]; t_entry[i] is then its entry distance.
#if defined(__SSE2__)
inline int TestChildren(const WideNode& n, const RayF& r, __m128 t_min, __m128 t_less,
                        float t_entry[4]) noexcept {
  // Both planes per axis, then min / max: fixed offsets (folded into the loads), no per-ray plane
  // selection, so everything stays in registers.
  const __m128 tlx = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(n.lo[0]), r.o[0]), r.inv[0]);
  const __m128 thx = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(n.hi[0]), r.o[0]), r.inv[0]);
  const __m128 tly = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(n.lo[1]), r.o[1]), r.inv[1]);
  const __m128 thy = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(n.hi[1]), r.o[1]), r.inv[1]);
  const __m128 tlz = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(n.lo[2]), r.o[2]), r.inv[2]);
  const __m128 thz = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(n.hi[2]), r.o[2]), r.inv[2]);
  const __m128 t0 = _mm_max_ps(_mm_max_ps(_mm_min_ps(tlx, thx), _mm_min_ps(tly, thy)),
                               _mm_max_ps(_mm_min_ps(tlz, thz), t_min));
  const __m128 t1 = _mm_min_ps(_mm_min_ps(_mm_max_ps(tlx, thx), _mm_max_ps(tly, thy)),
                               _mm_min_ps(_mm_max_ps(tlz, thz), t_less));
  _mm_storeu_ps(t_entry, t0);
  return _mm_movemask_ps(_mm_cmple_ps(t0, t1));
}
#else
inline int TestChildren(const WideNode& n, const RayF& r, float t_min, float t_less,
                        float t_entry[4]) noexcept {
  int mask = 0;
  for (int i = 0; i < 4; ++i) {
    float t0 = t_min;
    float t1 = t_less;
    for (int a = 0; a < 3; ++a) {
      const float tl = (n.lo[a][i] - r.o[a]) * r.inv[a];
      const float th = (n.hi[a][i] - r.o[a]) * r.inv[a];
      t0 = std::max(t0, std::min(tl, th));
      t1 = std::min(t1, std::max(tl, th));
    }
    t_entry[i] = t0;
    mask |= (t0 <= t1 ? 1 : 0) << i;
  }
  return mask;
}
#endif

// A float no larger than the distance t >= 0 (a conservative float lower bound).
inline float FloatBelow(double t) noexcept {
  const float f = static_cast<float>(t);
  if (static_cast<double>(f) <= t) return f;  // exact (e.g. 0) or rounded down
  if (!(f > 0.0f) || !(f < kFInf)) return std::nextafter(f, -kFInf);
  std::uint32_t bits;
  std::memcpy(&bits, &f, sizeof(bits));
  --bits;
  float down;
  std::memcpy(&down, &bits, sizeof(down));
  return down;
}

// The smallest float above the non-negative distance t (a conservative float bound for culling).
inline float FloatAbove(double t) noexcept {
  const float f = static_cast<float>(t);
  if (!(f >= 0.0f) || !(f < kFInf)) return std::nextafter(f, kFInf);
  std::uint32_t bits;
  std::memcpy(&bits, &f, sizeof(bits));
  ++bits;
  float up;
  std::memcpy(&up, &bits, sizeof(up));
  return up;
}

}  // namespace

struct Scene::Impl {
  std::vector<ObjectKind> kinds;
  std::vector<Triangle> triangles;
  std::vector<Analytic> analytics;
  bool has_ground = false;
  Heightfield ground;
  Eigen::AlignedBox3d bounds;

  bool is_built = false;
  std::vector<Node> nodes;       // binary BVH, only during Build()
  std::vector<WideNode> wide;    // the traversal BVH; wide[0] is the root
  std::vector<Item> items;
  int depth = 0;       // of the binary BVH
  int wide_depth = 0;  // of the 4-wide BVH (root = 1)

  Status CheckMutable(const char* what) const {
    if (is_built) {
      return Status::Error(StatusCode::kInvalidArgument, "{}: scene is built and immutable", what);
    }
    if (kinds.size() >= 0x7FFFFFFFu) {
      return Status::Error(StatusCode::kBudgetExceeded, "{}: too many objects", what);
    }
    return Status::Ok();
  }

  ObjectId NewObject(ObjectKind kind) {
    kinds.push_back(kind);
    return static_cast<ObjectId>(kinds.size() - 1);
  }

  void AddTriangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                   ObjectId id) {
    Triangle t;
    for (int i = 0; i < 3; ++i) {
      t.v0[i] = static_cast<float>(a[i]);
      t.v1[i] = static_cast<float>(b[i]);
      t.v2[i] = static_cast<float>(c[i]);
    }
    t.object = id;
    triangles.push_back(t);
    bounds.extend(a);
    bounds.extend(b);
    bounds.extend(c);
  }

  Status AddAnalytic(const char* what, ObjectKind kind, const Eigen::Isometry3d& T_world_prim,
                     const Eigen::Vector3d& dims, const Eigen::Vector3d& local_half_extent,
                     ObjectId* id) {
    VOXTRAV_RETURN_IF_ERROR(CheckMutable(what));
    if (!T_world_prim.matrix().allFinite()) {
      return Status::Error(StatusCode::kInvalidArgument, "{}: pose is not finite", what);
    }
    const Eigen::Matrix3d R = T_world_prim.linear();
    if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 ||
        R.determinant() < 0.0) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "{}: pose rotation is not a proper rotation (scale or shear?)", what);
    }
    Analytic a;
    a.R_prim_world = R.transpose();
    a.p_world_prim = T_world_prim.translation();
    a.dims = dims;
    a.kind = kind;
    a.object = NewObject(kind);
    analytics.push_back(a);
    const Eigen::Vector3d ext = R.cwiseAbs() * local_half_extent;
    bounds.extend(a.p_world_prim - ext);
    bounds.extend(a.p_world_prim + ext);
    if (id != nullptr) *id = a.object;
    return Status::Ok();
  }

  Aabb AnalyticBounds(const Analytic& a) const {
    Eigen::Vector3d local = Eigen::Vector3d::Zero();
    switch (a.kind) {
      case ObjectKind::kBox: local = a.dims; break;
      case ObjectKind::kCylinder: local = {a.dims.x(), a.dims.x(), a.dims.y()}; break;
      case ObjectKind::kCapsule: local = {a.dims.x(), a.dims.x(), a.dims.y() + a.dims.x()}; break;
      case ObjectKind::kSphere:
      case ObjectKind::kGround:
      case ObjectKind::kMesh: local = Eigen::Vector3d::Constant(a.dims.x()); break;
    }
    const Eigen::Vector3d ext = a.R_prim_world.transpose().cwiseAbs() * local;
    Aabb b;
    for (int i = 0; i < 3; ++i) {
      b.lo[i] = Down(a.p_world_prim[i] - ext[i]);
      b.hi[i] = Up(a.p_world_prim[i] + ext[i]);
    }
    return b;
  }

  // Recursive build over refs[begin, end) into nodes[node_index].
  void BuildNode(std::vector<BuildRef>& refs, std::uint32_t node_index, std::uint32_t begin,
                 std::uint32_t end, int level) {
    depth = std::max(depth, level);
    Aabb box;
    Aabb cbox;
    for (std::uint32_t i = begin; i < end; ++i) {
      box.Grow(refs[i].box);
      cbox.Grow(refs[i].centroid);
    }
    Node& node = nodes[node_index];
    std::memcpy(node.lo, box.lo, sizeof(node.lo));
    std::memcpy(node.hi, box.hi, sizeof(node.hi));
    const std::uint32_t n = end - begin;
    auto make_leaf = [&]() {
      nodes[node_index].first = begin;
      nodes[node_index].count = n;
    };
    if (n <= 1) {
      make_leaf();
      return;
    }

    int best_axis = -1;
    int best_split = 0;
    float best_cost = kFInf;
    if (level < kSahDepthLimit) {
      for (int axis = 0; axis < 3; ++axis) {
        const float extent = cbox.hi[axis] - cbox.lo[axis];
        if (!(extent > 0.0f)) continue;
        Aabb bin_box[kBins];
        std::uint32_t bin_count[kBins] = {};
        const float scale = static_cast<float>(kBins) / extent;
        for (std::uint32_t i = begin; i < end; ++i) {
          int b = static_cast<int>((refs[i].centroid[axis] - cbox.lo[axis]) * scale);
          b = std::min(std::max(b, 0), kBins - 1);
          bin_box[b].Grow(refs[i].box);
          ++bin_count[b];
        }
        float right_area[kBins] = {};
        std::uint32_t right_count[kBins] = {};
        Aabb acc;
        std::uint32_t cnt = 0;
        for (int b = kBins - 1; b > 0; --b) {
          acc.Grow(bin_box[b]);
          cnt += bin_count[b];
          right_area[b] = acc.HalfArea();
          right_count[b] = cnt;
        }
        Aabb left;
        std::uint32_t left_count = 0;
        for (int b = 0; b < kBins - 1; ++b) {
          left.Grow(bin_box[b]);
          left_count += bin_count[b];
          if (left_count == 0 || right_count[b + 1] == 0) continue;
          const float cost = left.HalfArea() * static_cast<float>(left_count) +
                             right_area[b + 1] * static_cast<float>(right_count[b + 1]);
          if (cost < best_cost) {
            best_cost = cost;
            best_axis = axis;
            best_split = b + 1;
          }
        }
      }
    }

    std::uint32_t mid = begin;
    if (best_axis >= 0) {
      // Traversal step ~ one box test; leaf cost ~ n item tests.
      const float parent_area = box.HalfArea();
      const float split_cost = 1.0f + best_cost / std::max(parent_area, 1e-12f);
      if (n <= kMaxLeafItems && split_cost >= static_cast<float>(n)) {
        make_leaf();
        return;
      }
      const float extent = cbox.hi[best_axis] - cbox.lo[best_axis];
      const float scale = static_cast<float>(kBins) / extent;
      const auto it = std::partition(
          refs.begin() + begin, refs.begin() + end, [&](const BuildRef& r) {
            int b = static_cast<int>((r.centroid[best_axis] - cbox.lo[best_axis]) * scale);
            b = std::min(std::max(b, 0), kBins - 1);
            return b < best_split;
          });
      mid = static_cast<std::uint32_t>(it - refs.begin());
    }
    if (mid == begin || mid == end) {
      if (n <= kMaxLeafItems) {
        make_leaf();
        return;
      }
      // Object median along the widest centroid axis (or any order if all centroids coincide).
      int axis = 0;
      for (int i = 1; i < 3; ++i) {
        if (cbox.hi[i] - cbox.lo[i] > cbox.hi[axis] - cbox.lo[axis]) axis = i;
      }
      mid = begin + n / 2;
      std::nth_element(refs.begin() + begin, refs.begin() + mid, refs.begin() + end,
                       [axis](const BuildRef& a, const BuildRef& b) {
                         return a.centroid[axis] < b.centroid[axis];
                       });
    }
    const auto left_index = static_cast<std::uint32_t>(nodes.size());
    nodes.emplace_back();
    nodes.emplace_back();
    nodes[node_index].first = left_index;
    nodes[node_index].count = 0;
    BuildNode(refs, left_index, begin, mid, level + 1);
    BuildNode(refs, left_index + 1, mid, end, level + 1);
  }

  // Converts the binary subtree under nodes[binary] (an inner node, or the root leaf) into a wide
  // node; returns its index in `wide`. Each wide node takes up to four binary descendants,
  // expanding the inner one with the largest surface area first.
  std::uint32_t Collapse(std::uint32_t binary, int level) {
    wide_depth = std::max(wide_depth, level);
    const auto index = static_cast<std::uint32_t>(wide.size());
    wide.emplace_back();
    std::uint32_t slots[4];
    int n = 0;
    if (nodes[binary].count > 0) {
      slots[n++] = binary;
    } else {
      slots[n++] = nodes[binary].first;
      slots[n++] = nodes[binary].first + 1;
    }
    auto area = [&](std::uint32_t b) {
      const Node& nd = nodes[b];
      const float ex = nd.hi[0] - nd.lo[0];
      const float ey = nd.hi[1] - nd.lo[1];
      const float ez = nd.hi[2] - nd.lo[2];
      return ex * ey + ey * ez + ez * ex;
    };
    while (n < 4) {
      int best = -1;
      for (int i = 0; i < n; ++i) {
        if (nodes[slots[i]].count == 0 && (best < 0 || area(slots[i]) > area(slots[best]))) {
          best = i;
        }
      }
      if (best < 0) break;
      const std::uint32_t first = nodes[slots[best]].first;
      slots[best] = first;
      slots[n++] = first + 1;
    }
    WideNode w;
    for (int i = 0; i < 4; ++i) {
      for (int a = 0; a < 3; ++a) {
        w.lo[a][i] = kFInf;
        w.hi[a][i] = kFInf;
      }
      w.child[i] = kEmptySlot;
      w.count[i] = 0;
    }
    for (int i = 0; i < n; ++i) {
      const Node nd = nodes[slots[i]];
      for (int a = 0; a < 3; ++a) {
        w.lo[a][i] = nd.lo[a];
        w.hi[a][i] = nd.hi[a];
      }
      if (nd.count > 0) {
        w.child[i] = nd.first;
        w.count[i] = nd.count;
      } else {
        w.child[i] = Collapse(slots[i], level + 1);
      }
    }
    wide[index] = w;
    return index;
  }

  // Closest hit of the ray in [t_min, t_max]; with kUseBvh through the BVH, otherwise by testing
  // every triangle and analytic solid. Allocation-free; the traversal stack is fixed and Build()
  // guarantees it cannot overflow (3 * wide_depth + 1 <= kStackSize).
  template <bool kUseBvh>
  bool Cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double t_min,
            double t_max, Hit* out) const noexcept {
    if (!is_built || !(t_max >= t_min)) return false;
    const double o[3] = {origin.x(), origin.y(), origin.z()};
    const double d[3] = {dir.x(), dir.y(), dir.z()};
    // best_t: the closest hit so far (or t_max); a closer hit must have t < best_t, the first one
    // t <= t_max. t_less: float bound for box culling, never below best_t.
    double best_t = t_max;
    bool have = false;
    bool best_analytic = false;
    std::uint32_t best_index = 0;
    Eigen::Vector3d best_normal = Eigen::Vector3d::UnitZ();
    float t_less = FloatAbove(t_max);

    auto accept = [&](double t) { return have ? t < best_t : t <= best_t; };
    auto test_triangle = [&](const float v0[3], const float v1[3], const float v2[3],
                             std::uint32_t index) {
      double t = 0.0;
      if (detail::IntersectTriangle(o, d, v0, v1, v2, t_min, best_t, &t) && accept(t)) {
        best_t = t;
        t_less = FloatAbove(t);
        have = true;
        best_analytic = false;
        best_index = index;
      }
    };
    auto test_analytic = [&](std::uint32_t index) {
      double t = 0.0;
      Eigen::Vector3d n;
      if (detail::IntersectAnalytic(analytics[index], origin, dir, t_min, best_t, &t, &n) &&
          accept(t)) {
        best_t = t;
        t_less = FloatAbove(t);
        have = true;
        best_analytic = true;
        best_index = index;
        best_normal = n;
      }
    };

    if (kUseBvh) {
      const RayF ray = MakeRay(origin, dir);
#if defined(__SSE2__)
      const __m128 tf_min = _mm_set1_ps(FloatBelow(t_min));
#else
      const float tf_min = FloatBelow(t_min);
#endif
      struct Entry {
        std::uint32_t child;
        std::uint32_t count;  // 0: a wide node, > 0: a leaf
        float t;              // entry distance of its box
      };
      Entry stack[kStackSize];
      int sp = 0;
      std::uint32_t cur = 0;
      std::uint32_t cur_count = 0;
      for (;;) {
        if (cur_count == 0) {
          const WideNode& node = wide[cur];
          float t_entry[4];
#if defined(__SSE2__)
          int mask = TestChildren(node, ray, tf_min, _mm_set1_ps(t_less), t_entry);
#else
          int mask = TestChildren(node, ray, tf_min, t_less, t_entry);
#endif
          if (mask != 0 && (mask & (mask - 1)) == 0) {  // one child hit: descend, nothing to sort
            const int i = __builtin_ctz(static_cast<unsigned>(mask));
            cur = node.child[i];
            cur_count = node.count[i];
            continue;
          }
          // Hit children sorted by entry distance, farthest first; the nearest is visited next
          // and the others pushed so that they pop nearest first.
          Entry hit[4];
          int k = 0;
          while (mask != 0) {
            const int i = __builtin_ctz(static_cast<unsigned>(mask));
            mask &= mask - 1;
            Entry e{node.child[i], node.count[i], t_entry[i]};
            int j = k++;
            while (j > 0 && hit[j - 1].t < e.t) {
              hit[j] = hit[j - 1];
              --j;
            }
            hit[j] = e;
          }
          if (k > 0) {
            // Unrolled (k <= 4): a loop here compiles to a memcpy call per node.
            switch (k) {
              case 4: stack[sp + 2] = hit[2]; [[fallthrough]];
              case 3: stack[sp + 1] = hit[1]; [[fallthrough]];
              case 2: stack[sp] = hit[0]; break;
              default: break;
            }
            sp += k - 1;
            cur = hit[k - 1].child;
            cur_count = hit[k - 1].count;
            continue;
          }
        } else {
          for (std::uint32_t i = cur, e = cur + cur_count; i < e; ++i) {
            const Item& it = items[i];
            if (it.ref & kAnalyticBit) {
              test_analytic(it.ref & ~kAnalyticBit);
            } else {
              test_triangle(it.v0, it.v1, it.v2, i);
            }
          }
        }
        // Pop the nearest pending subtree that can still hold a closer hit.
        bool found = false;
        while (sp > 0) {
          --sp;
          if (stack[sp].t <= t_less) {
            cur = stack[sp].child;
            cur_count = stack[sp].count;
            found = true;
            break;
          }
        }
        if (!found) break;
      }
    } else {
      for (std::uint32_t i = 0; i < triangles.size(); ++i) {
        test_triangle(triangles[i].v0, triangles[i].v1, triangles[i].v2, i);
      }
      for (std::uint32_t i = 0; i < analytics.size(); ++i) test_analytic(i);
    }

    if (!have) return false;
    out->distance = best_t;
    out->point = origin + best_t * dir;
    if (best_analytic) {
      out->normal = best_normal;
      out->object = analytics[best_index].object;
    } else if (kUseBvh) {
      const Item& it = items[best_index];
      out->normal = detail::TriangleNormal(it.v0, it.v1, it.v2, dir);
      out->object = it.object;
    } else {
      const Triangle& tri = triangles[best_index];
      out->normal = detail::TriangleNormal(tri.v0, tri.v1, tri.v2, dir);
      out->object = tri.object;
    }
    return true;
  }
};

Scene::Scene() : impl_(std::make_unique<Impl>()) {}
Scene::~Scene() = default;
Scene::Scene(Scene&&) noexcept = default;
Scene& Scene::operator=(Scene&&) noexcept = default;

Status Scene::SetGround(Heightfield ground, ObjectId* id) {
  VOXTRAV_RETURN_IF_ERROR(impl_->CheckMutable("set ground"));
  if (impl_->has_ground) {
    return Status::Error(StatusCode::kInvalidArgument, "set ground: the scene already has a ground");
  }
  if (ground.empty()) {
    return Status::Error(StatusCode::kInvalidArgument, "set ground: heightfield is empty");
  }
  const ObjectId oid = impl_->NewObject(ObjectKind::kGround);
  const double s = ground.spacing();
  for (int iy = 0; iy + 1 < ground.ny(); ++iy) {
    for (int ix = 0; ix + 1 < ground.nx(); ++ix) {
      const double x = ground.x0() + ix * s;
      const double y = ground.y0() + iy * s;
      const Eigen::Vector3d v00(x, y, ground.vertex(ix, iy));
      const Eigen::Vector3d v10(x + s, y, ground.vertex(ix + 1, iy));
      const Eigen::Vector3d v01(x, y + s, ground.vertex(ix, iy + 1));
      const Eigen::Vector3d v11(x + s, y + s, ground.vertex(ix + 1, iy + 1));
      impl_->AddTriangle(v00, v10, v11, oid);
      impl_->AddTriangle(v00, v11, v01, oid);
    }
  }
  impl_->ground = std::move(ground);
  impl_->has_ground = true;
  if (id != nullptr) *id = oid;
  return Status::Ok();
}

namespace {
bool PositiveFinite(double v) { return v > 0.0 && std::isfinite(v); }
}  // namespace

Status Scene::AddBox(const Eigen::Isometry3d& T_world_prim, const Eigen::Vector3d& size,
                     ObjectId* id) {
  if (!PositiveFinite(size.x()) || !PositiveFinite(size.y()) || !PositiveFinite(size.z())) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "add box: size must be positive and finite, got ({}, {}, {})", size.x(),
                         size.y(), size.z());
  }
  const Eigen::Vector3d half = 0.5 * size;
  return impl_->AddAnalytic("add box", ObjectKind::kBox, T_world_prim, half, half, id);
}

Status Scene::AddCylinder(const Eigen::Isometry3d& T_world_prim, double radius, double height,
                          ObjectId* id) {
  if (!PositiveFinite(radius) || !PositiveFinite(height)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "add cylinder: radius and height must be positive, got {} and {}",
                         radius, height);
  }
  return impl_->AddAnalytic("add cylinder", ObjectKind::kCylinder, T_world_prim,
                            {radius, 0.5 * height, 0.0}, {radius, radius, 0.5 * height}, id);
}

Status Scene::AddSphere(const Eigen::Isometry3d& T_world_prim, double radius, ObjectId* id) {
  if (!PositiveFinite(radius)) {
    return Status::Error(StatusCode::kInvalidArgument, "add sphere: radius must be positive, got {}",
                         radius);
  }
  return impl_->AddAnalytic("add sphere", ObjectKind::kSphere, T_world_prim, {radius, 0.0, 0.0},
                            Eigen::Vector3d::Constant(radius), id);
}

Status Scene::AddCapsule(const Eigen::Isometry3d& T_world_prim, double radius, double length,
                         ObjectId* id) {
  if (!PositiveFinite(radius) || !(length >= 0.0) || !std::isfinite(length)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "add capsule: need radius > 0 and length >= 0, got {} and {}", radius,
                         length);
  }
  return impl_->AddAnalytic("add capsule", ObjectKind::kCapsule, T_world_prim,
                            {radius, 0.5 * length, 0.0}, {radius, radius, 0.5 * length + radius},
                            id);
}

Status Scene::AddTriangleMesh(const Eigen::Isometry3d& T_world_mesh,
                              const std::vector<Eigen::Vector3d>& vertices_mesh,
                              const std::vector<std::array<std::uint32_t, 3>>& triangles,
                              ObjectId* id) {
  VOXTRAV_RETURN_IF_ERROR(impl_->CheckMutable("add mesh"));
  if (!T_world_mesh.matrix().allFinite()) {
    return Status::Error(StatusCode::kInvalidArgument, "add mesh: pose is not finite");
  }
  for (std::size_t i = 0; i < vertices_mesh.size(); ++i) {
    if (!vertices_mesh[i].allFinite()) {
      return Status::Error(StatusCode::kInvalidArgument, "add mesh: vertex {} is not finite", i);
    }
  }
  for (std::size_t i = 0; i < triangles.size(); ++i) {
    for (const std::uint32_t v : triangles[i]) {
      if (v >= vertices_mesh.size()) {
        return Status::Error(StatusCode::kInvalidArgument,
                             "add mesh: triangle {} references vertex {} of {}", i, v,
                             vertices_mesh.size());
      }
    }
  }
  const std::size_t before = impl_->triangles.size();
  const auto oid = static_cast<ObjectId>(impl_->kinds.size());
  for (const auto& tri : triangles) {
    const Eigen::Vector3d a = T_world_mesh * vertices_mesh[tri[0]];
    const Eigen::Vector3d b = T_world_mesh * vertices_mesh[tri[1]];
    const Eigen::Vector3d c = T_world_mesh * vertices_mesh[tri[2]];
    if ((b - a).cross(c - a).squaredNorm() < 1e-24) continue;  // degenerate
    impl_->AddTriangle(a, b, c, oid);
  }
  if (impl_->triangles.size() == before) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "add mesh: no valid (non-degenerate) triangles among {}", triangles.size());
  }
  impl_->NewObject(ObjectKind::kMesh);
  if (id != nullptr) *id = oid;
  return Status::Ok();
}

Status Scene::Build() {
  Impl& m = *impl_;
  if (m.is_built) return Status::Error(StatusCode::kInvalidArgument, "build: scene is already built");
  const std::size_t total = m.triangles.size() + m.analytics.size();
  if (total == 0) return Status::Error(StatusCode::kInvalidArgument, "build: scene is empty");
  if (total >= kAnalyticBit) {
    return Status::Error(StatusCode::kBudgetExceeded, "build: {} primitives is too many", total);
  }
  std::vector<BuildRef> refs(total);
  for (std::size_t i = 0; i < m.triangles.size(); ++i) {
    const Triangle& t = m.triangles[i];
    BuildRef& r = refs[i];
    for (int k = 0; k < 3; ++k) {
      const float a = t.v0[k];
      const float b = t.v1[k];
      const float c = t.v2[k];
      r.box.lo[k] = Down(std::min(a, std::min(b, c)));
      r.box.hi[k] = Up(std::max(a, std::max(b, c)));
    }
    r.ref = static_cast<std::uint32_t>(i);
  }
  for (std::size_t i = 0; i < m.analytics.size(); ++i) {
    BuildRef& r = refs[m.triangles.size() + i];
    r.box = m.AnalyticBounds(m.analytics[i]);
    r.ref = static_cast<std::uint32_t>(i) | kAnalyticBit;
  }
  for (BuildRef& r : refs) {
    for (int k = 0; k < 3; ++k) r.centroid[k] = 0.5f * (r.box.lo[k] + r.box.hi[k]);
  }
  m.nodes.clear();
  m.nodes.reserve(2 * total);
  m.nodes.emplace_back();
  m.depth = 0;
  m.BuildNode(refs, 0, 0, static_cast<std::uint32_t>(total), 0);
  m.wide.clear();
  m.wide.reserve(m.nodes.size() / 2 + 1);
  m.wide_depth = 0;
  m.Collapse(0, 1);
  m.nodes.clear();
  m.nodes.shrink_to_fit();
  m.wide.shrink_to_fit();
  if (3 * m.wide_depth + 1 > kStackSize) {
    return Status::Error(StatusCode::kInternal, "build: BVH depth {} exceeds the traversal stack",
                         m.wide_depth);
  }
  m.items.resize(total);
  for (std::size_t i = 0; i < total; ++i) {
    Item& it = m.items[i];
    std::memset(&it, 0, sizeof(it));
    it.ref = refs[i].ref;
    if (refs[i].ref & kAnalyticBit) {
      it.object = m.analytics[refs[i].ref & ~kAnalyticBit].object;
    } else {
      const Triangle& t = m.triangles[refs[i].ref];
      std::memcpy(it.v0, t.v0, sizeof(it.v0));
      std::memcpy(it.v1, t.v1, sizeof(it.v1));
      std::memcpy(it.v2, t.v2, sizeof(it.v2));
      it.object = t.object;
      it.ref = 0;
    }
  }
  m.is_built = true;
  return Status::Ok();
}

bool Scene::built() const noexcept { return impl_->is_built; }

bool Scene::Raycast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double t_min,
                    double t_max, Hit* out) const noexcept {
  return impl_->Cast<true>(origin, dir, t_min, t_max, out);
}

bool Scene::RaycastBruteForce(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                              double t_min, double t_max, Hit* out) const noexcept {
  return impl_->Cast<false>(origin, dir, t_min, t_max, out);
}

std::size_t Scene::object_count() const noexcept { return impl_->kinds.size(); }
ObjectKind Scene::kind(ObjectId id) const noexcept { return impl_->kinds[id]; }
const Heightfield* Scene::ground() const noexcept {
  return impl_->has_ground ? &impl_->ground : nullptr;
}
double Scene::GroundHeight(double x, double y) const noexcept {
  return impl_->has_ground ? impl_->ground.HeightAt(x, y) : 0.0;
}
Eigen::AlignedBox3d Scene::bounds() const noexcept { return impl_->bounds; }
std::size_t Scene::triangle_count() const noexcept { return impl_->triangles.size(); }
std::size_t Scene::bvh_node_count() const noexcept { return impl_->wide.size(); }
int Scene::bvh_depth() const noexcept { return impl_->wide_depth; }

}  // namespace voxtrav::sim

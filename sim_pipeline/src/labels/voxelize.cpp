#include "voxtrav/sim/labels/voxelize.hpp"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <istream>
#include <thread>

#include "voxtrav/interop/octomap_format.hpp"

namespace voxtrav::sim::labels {
namespace {

constexpr double kSqrt3 = 1.7320508075688772;

// Cube (axis-aligned, centre c, half h) against an oriented box (centre t, axes R columns,
// half extents e): separating axis theorem over the 3 + 3 face normals and 9 edge cross products.
bool CubeBox(const Eigen::Vector3d& c, double h, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
             const Eigen::Vector3d& e) {
  const Eigen::Vector3d d = t - c;
  const Eigen::Matrix3d A = R.cwiseAbs().array() + 1e-12;
  for (int i = 0; i < 3; ++i) {  // cube axes
    if (std::fabs(d[i]) > h + A.row(i).dot(e)) return false;
  }
  for (int j = 0; j < 3; ++j) {  // box axes
    if (std::fabs(R.col(j).dot(d)) > h * A.col(j).sum() + e[j]) return false;
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      const Eigen::Vector3d axis = Eigen::Vector3d::Unit(i).cross(R.col(j));
      const double len = axis.norm();
      if (len < 1e-9) continue;
      const double ra = h * axis.cwiseAbs().sum();
      double rb = 0.0;
      for (int k = 0; k < 3; ++k) rb += e[k] * std::fabs(axis.dot(R.col(k)));
      if (std::fabs(axis.dot(d)) > ra + rb) return false;
    }
  }
  return true;
}

double PointCubeDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& c, double h) {
  const Eigen::Vector3d q = ((p - c).cwiseAbs().array() - h).max(0.0);
  return q.norm();
}

// Distance from segment a-b to the cube: convex in the segment parameter, golden-section search.
double SegmentCubeDistance(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                           double h) {
  double lo = 0.0, hi = 1.0;
  const double g = 0.6180339887498949;
  double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
  double f1 = PointCubeDistance(a + x1 * (b - a), c, h), f2 = PointCubeDistance(a + x2 * (b - a), c, h);
  for (int it = 0; it < 90 && hi - lo > 1e-12; ++it) {
    if (f1 <= f2) {
      hi = x2; x2 = x1; f2 = f1; x1 = hi - g * (hi - lo); f1 = PointCubeDistance(a + x1 * (b - a), c, h);
    } else {
      lo = x1; x1 = x2; f1 = f2; x2 = lo + g * (hi - lo); f2 = PointCubeDistance(a + x2 * (b - a), c, h);
    }
  }
  return std::min({f1, f2, PointCubeDistance(a, c, h), PointCubeDistance(b, c, h)});
}

// Subdivision against a signed distance: true if some point of the cube is within the solid (to
// the bound of the finest level).
bool SubdivideSdf(const Primitive& p, const Eigen::Vector3d& c, double h, int depth) {
  const double d = p.SignedDistance(c);
  if (d <= 0.0) return true;
  if (d > h * kSqrt3) return false;
  if (depth == 0) return true;
  const double q = 0.5 * h;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d cc = c + Eigen::Vector3d((k & 1) ? q : -q, (k & 2) ? q : -q, (k & 4) ? q : -q);
    if (SubdivideSdf(p, cc, q, depth - 1)) return true;
  }
  return false;
}

}  // namespace

std::size_t VoxelGrid::CountOccupied() const noexcept {
  std::size_t n = 0;
  for (std::uint8_t v : occupancy) n += v != 0;
  return n;
}

bool CubeIntersectsPrimitive(const Primitive& p, const Eigen::Vector3d& c, double h) noexcept {
  const Eigen::Matrix3d R = p.T_world_prim.rotation();
  const Eigen::Vector3d t = p.T_world_prim.translation();
  switch (p.shape) {
    case Shape::kBox: return CubeBox(c, h, R, t, 0.5 * p.size);
    case Shape::kSphere: return PointCubeDistance(t, c, h) <= p.size.x();
    case Shape::kCapsule: {
      const Eigen::Vector3d ax = R.col(2) * (0.5 * p.size.y());
      return SegmentCubeDistance(t - ax, t + ax, c, h) <= p.size.x();
    }
    case Shape::kCylinder: {
      // Quick accept / reject, then subdivision to h / 32.
      const Eigen::Vector3d he(p.size.x(), p.size.x(), 0.5 * p.size.y());
      if (!CubeBox(c, h, R, t, he)) return false;
      return SubdivideSdf(p, c, h, 5);
    }
  }
  return false;
}

bool CubeIntersectsTriangle(const Eigen::Vector3d& c, double h, const Eigen::Vector3d& a0,
                            const Eigen::Vector3d& b0, const Eigen::Vector3d& c0) noexcept {
  const Eigen::Vector3d v0 = a0 - c, v1 = b0 - c, v2 = c0 - c;
  const Eigen::Vector3d e[3] = {v1 - v0, v2 - v1, v0 - v2};
  // 9 edge cross axes.
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d axis = Eigen::Vector3d::Unit(i).cross(e[k]);
      if (axis.squaredNorm() < 1e-24) continue;
      const double p0 = axis.dot(v0), p1 = axis.dot(v1), p2 = axis.dot(v2);
      const double r = h * axis.cwiseAbs().sum();
      if (std::min({p0, p1, p2}) > r || std::max({p0, p1, p2}) < -r) return false;
    }
  }
  // Cube face normals.
  for (int i = 0; i < 3; ++i) {
    if (std::min({v0[i], v1[i], v2[i]}) > h || std::max({v0[i], v1[i], v2[i]}) < -h) return false;
  }
  // Triangle plane.
  const Eigen::Vector3d n = e[0].cross(e[1]);
  const double r = h * n.cwiseAbs().sum();
  return std::fabs(n.dot(v0)) <= r;
}

Status Voxelize(const TerrainScene& scene, const VoxelizeOptions& o, VoxelGrid* out) {
  if (!(o.resolution >= 0.01) || !(o.z_margin >= 0.0) || o.threads < 1 || o.threads > 256) {
    return Status::Error(StatusCode::kInvalidArgument, "voxelize: resolution >= 0.01 m, threads 1..256");
  }
  const Heightfield& g = scene.ground;
  double x0, y0, x1, y1;
  if (!g.empty()) {
    x0 = g.x0(); y0 = g.y0(); x1 = g.x_max(); y1 = g.y_max();
  } else {
    if (!(scene.size_x > 0.0 && scene.size_y > 0.0)) {
      return Status::Error(StatusCode::kInvalidArgument, "voxelize: scene has neither ground nor size");
    }
    x0 = -0.5 * scene.size_x; y0 = -0.5 * scene.size_y; x1 = -x0; y1 = -y0;
  }
  double zlo = 0.0, zhi = 0.0;
  if (!g.empty()) {
    zlo = 1e300; zhi = -1e300;
    for (int iy = 0; iy < g.ny(); ++iy) {
      for (int ix = 0; ix < g.nx(); ++ix) { zlo = std::min(zlo, g.vertex(ix, iy)); zhi = std::max(zhi, g.vertex(ix, iy)); }
    }
  }
  for (const Primitive& p : scene.primitives) {
    const Eigen::AlignedBox3d b = p.WorldBounds();
    zlo = std::min(zlo, b.min().z());
    zhi = std::max(zhi, b.max().z());
  }
  const double res = o.resolution;
  VoxelGrid v;
  v.resolution = res;
  v.origin = Eigen::Vector3d(x0, y0, std::floor((zlo - o.z_margin) / res) * res);
  v.nx = static_cast<int>(std::ceil((x1 - x0) / res - 1e-9));
  v.ny = static_cast<int>(std::ceil((y1 - y0) / res - 1e-9));
  v.nz = static_cast<int>(std::ceil((zhi + o.z_margin - v.origin.z()) / res));
  if (static_cast<double>(v.nx) * v.ny * v.nz > 2e9 || v.nx < 1 || v.ny < 1 || v.nz < 1) {
    return Status::Error(StatusCode::kBudgetExceeded, "voxelize: grid {} x {} x {} too large", v.nx, v.ny, v.nz);
  }
  v.occupancy.assign(static_cast<std::size_t>(v.nx) * static_cast<std::size_t>(v.ny) * static_cast<std::size_t>(v.nz), 0);

  auto work = [&](int y_begin, int y_end) {
    // Ground: min / max of the bilinear surface over each column's footprint.
    if (!g.empty()) {
      for (int iy = y_begin; iy < y_end; ++iy) {
        const double fy0 = v.origin.y() + iy * res, fy1 = fy0 + res;
        for (int ix = 0; ix < v.nx; ++ix) {
          const double fx0 = v.origin.x() + ix * res, fx1 = fx0 + res;
          double lo = std::min({g.HeightAt(fx0, fy0), g.HeightAt(fx1, fy0), g.HeightAt(fx0, fy1), g.HeightAt(fx1, fy1)});
          double hi = std::max({g.HeightAt(fx0, fy0), g.HeightAt(fx1, fy0), g.HeightAt(fx0, fy1), g.HeightAt(fx1, fy1)});
          const int gx0 = std::max(0, static_cast<int>(std::ceil((fx0 - g.x0()) / g.spacing())));
          const int gx1 = std::min(g.nx() - 1, static_cast<int>(std::floor((fx1 - g.x0()) / g.spacing())));
          const int gy0 = std::max(0, static_cast<int>(std::ceil((fy0 - g.y0()) / g.spacing())));
          const int gy1 = std::min(g.ny() - 1, static_cast<int>(std::floor((fy1 - g.y0()) / g.spacing())));
          for (int gy = gy0; gy <= gy1; ++gy) {
            for (int gx = gx0; gx <= gx1; ++gx) { lo = std::min(lo, g.vertex(gx, gy)); hi = std::max(hi, g.vertex(gx, gy)); }
          }
          const int iz0 = std::max(0, static_cast<int>(std::floor((lo - v.origin.z()) / res)));
          const int iz1 = std::min(v.nz - 1, static_cast<int>(std::floor((hi - v.origin.z()) / res)));
          for (int iz = iz0; iz <= iz1; ++iz) v.occupancy[v.Index(ix, iy, iz)] = 1;
        }
      }
    }
    // Primitives, clipped to this thread's rows.
    for (const Primitive& p : scene.primitives) {
      const Eigen::AlignedBox3d b = p.WorldBounds();
      const int ax0 = std::max(0, static_cast<int>(std::floor((b.min().x() - v.origin.x()) / res)));
      const int ax1 = std::min(v.nx - 1, static_cast<int>(std::floor((b.max().x() - v.origin.x()) / res)));
      const int ay0 = std::max(y_begin, static_cast<int>(std::floor((b.min().y() - v.origin.y()) / res)));
      const int ay1 = std::min(y_end - 1, static_cast<int>(std::floor((b.max().y() - v.origin.y()) / res)));
      const int az0 = std::max(0, static_cast<int>(std::floor((b.min().z() - v.origin.z()) / res)));
      const int az1 = std::min(v.nz - 1, static_cast<int>(std::floor((b.max().z() - v.origin.z()) / res)));
      for (int iz = az0; iz <= az1; ++iz) {
        for (int iy = ay0; iy <= ay1; ++iy) {
          for (int ix = ax0; ix <= ax1; ++ix) {
            std::uint8_t& cell = v.occupancy[v.Index(ix, iy, iz)];
            if (cell) continue;
            const Eigen::Vector3d c = v.Center(ix, iy, iz);
            const double sd = p.SignedDistance(c);
            if (sd <= 0.0) { cell = 1; continue; }
            if (sd > 0.5 * res * kSqrt3) continue;
            if (CubeIntersectsPrimitive(p, c, 0.5 * res)) cell = 1;
          }
        }
      }
    }
  };
  const int threads = std::min(o.threads, v.ny);
  if (threads <= 1) {
    work(0, v.ny);
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(work, v.ny * t / threads, v.ny * (t + 1) / threads);
    for (auto& th : pool) th.join();
  }
  *out = std::move(v);
  return Status::Ok();
}

void VoxelizeTriangles(const std::vector<Eigen::Vector3d>& vs, const std::vector<std::array<std::uint32_t, 3>>& tris,
                       VoxelGrid* v) {
  const double res = v->resolution;
  for (const auto& t : tris) {
    const Eigen::Vector3d& a = vs[t[0]];
    const Eigen::Vector3d& b = vs[t[1]];
    const Eigen::Vector3d& c = vs[t[2]];
    const Eigen::Vector3d lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
    const Eigen::Vector3i i0 = ((lo - v->origin) / res).array().floor().cast<int>().max(0);
    const Eigen::Vector3i i1 = ((hi - v->origin) / res).array().floor().cast<int>().min(Eigen::Array3i(v->nx - 1, v->ny - 1, v->nz - 1));
    for (int iz = i0.z(); iz <= i1.z(); ++iz) {
      for (int iy = i0.y(); iy <= i1.y(); ++iy) {
        for (int ix = i0.x(); ix <= i1.x(); ++ix) {
          std::uint8_t& cell = v->occupancy[v->Index(ix, iy, iz)];
          if (!cell && CubeIntersectsTriangle(v->Center(ix, iy, iz), 0.5 * res, a, b, c)) cell = 1;
        }
      }
    }
  }
}

Status LoadMeshTriangles(const std::string& path, const Eigen::Isometry3d& T_world_mesh, double scale,
                         std::vector<Eigen::Vector3d>* vertices, std::vector<std::array<std::uint32_t, 3>>* triangles) {
  if (!std::ifstream(path)) return Status::Error(StatusCode::kNotFound, "cannot open mesh {}", path);
  Assimp::Importer importer;
  const aiScene* s = importer.ReadFile(path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices);
  if (s == nullptr || s->mRootNode == nullptr) {
    return Status::Error(StatusCode::kCorrupt, "{}: {}", path, importer.GetErrorString());
  }
  vertices->clear();
  triangles->clear();
  struct Item { const aiNode* node; aiMatrix4x4 T; };
  std::vector<Item> stack{{s->mRootNode, s->mRootNode->mTransformation}};
  while (!stack.empty()) {
    const Item it = stack.back();
    stack.pop_back();
    for (unsigned m = 0; m < it.node->mNumMeshes; ++m) {
      const aiMesh* mesh = s->mMeshes[it.node->mMeshes[m]];
      const std::uint32_t base = static_cast<std::uint32_t>(vertices->size());
      for (unsigned k = 0; k < mesh->mNumVertices; ++k) {
        const aiVector3D p = it.T * mesh->mVertices[k];
        vertices->push_back(T_world_mesh * (scale * Eigen::Vector3d(p.x, p.y, p.z)));
      }
      for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
        if (mesh->mFaces[f].mNumIndices != 3) continue;
        triangles->push_back({base + mesh->mFaces[f].mIndices[0], base + mesh->mFaces[f].mIndices[1],
                              base + mesh->mFaces[f].mIndices[2]});
      }
    }
    for (unsigned c = 0; c < it.node->mNumChildren; ++c) {
      stack.push_back({it.node->mChildren[c], it.T * it.node->mChildren[c]->mTransformation});
    }
  }
  if (triangles->empty()) return Status::Error(StatusCode::kInvalidArgument, "{}: no triangles", path);
  return Status::Ok();
}

namespace {

// The cube of a leaf, its centre summed level by level from the root (centred on the origin, half
// edge 2^15 res) as a recursive descent would: child centre = parent centre +- half the parent's half.
OctoLeaf LeafCube(const interop::OctomapLeaf& leaf, double res) {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double half = 32768.0 * res;
  for (int d = 1; d <= leaf.depth; ++d) {
    const double q = 0.5 * half;
    for (int a = 0; a < 3; ++a) {
      centre[a] += ((leaf.key[a] >> (interop::kOcTreeDepth - d)) & 1u) ? q : -q;
    }
    half = q;
  }
  return OctoLeaf{centre, half};
}

}  // namespace

Status ReadOctomapBinary(const std::string& path, std::vector<OctoLeaf>* occupied, double* resolution) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::Error(StatusCode::kNotFound, "cannot open octomap {}", path);
  return ReadOctomapBinary(in, occupied, resolution, path);
}

Status ReadOctomapBinary(std::istream& in, std::vector<OctoLeaf>* occupied, double* resolution, std::string_view name) {
  // The whole stream (memory grows with the input only), checked by the validator the runtime
  // map's importer uses (voxtrav::octomap_format): header, then every tree record, iteratively.
  std::string bytes;
  char chunk[4096];
  while (in.read(chunk, sizeof(chunk)) || in.gcount() > 0) {
    bytes.append(chunk, static_cast<std::size_t>(in.gcount()));
  }
  interop::OctomapLimits limits;
  limits.require_size = false;  // hand-made trees may omit it; when present it must match
  interop::OctomapHeader header;
  interop::OctomapTreeSummary summary;
  VOXTRAV_RETURN_IF_ERROR(interop::ValidateOctomap(bytes, limits, &header, &summary).WithContext(name));
  if (header.encoding != interop::OctomapEncoding::kBinary) {
    return Status::Error(StatusCode::kCorrupt, "{}: not an OctoMap binary file (an .ot full tree)", name);
  }
  std::vector<OctoLeaf> leaves;
  leaves.reserve(static_cast<std::size_t>(summary.occupied_leaves));  // no allocation in the walk
  const double res = header.resolution_m;
  VOXTRAV_RETURN_IF_ERROR(interop::WalkOctomapTree(bytes, header, nullptr, [&](const interop::OctomapLeaf& l) {
                            if (l.occupied) leaves.push_back(LeafCube(l, res));
                          }).WithContext(name));
  *occupied = std::move(leaves);
  *resolution = res;
  return Status::Ok();
}

Status VoxelizeOctomap(const std::vector<OctoLeaf>& leaves, double res, VoxelGrid* out) {
  if (leaves.empty() || !(res >= 0.01)) return Status::Error(StatusCode::kInvalidArgument, "octomap voxelize: no leaves");
  Eigen::AlignedBox3d box;
  for (const OctoLeaf& l : leaves) {
    box.extend(l.centre - Eigen::Vector3d::Constant(l.half));
    box.extend(l.centre + Eigen::Vector3d::Constant(l.half));
  }
  VoxelGrid g;
  g.resolution = res;
  g.origin = box.min();
  const Eigen::Vector3d ext = box.max() - box.min();
  g.nx = std::max(1, static_cast<int>(std::ceil(ext.x() / res - 1e-9)));
  g.ny = std::max(1, static_cast<int>(std::ceil(ext.y() / res - 1e-9)));
  g.nz = std::max(1, static_cast<int>(std::ceil(ext.z() / res - 1e-9)));
  if (static_cast<double>(g.nx) * g.ny * g.nz > 2e9) return Status::Error(StatusCode::kBudgetExceeded, "octomap grid too large");
  g.occupancy.assign(static_cast<std::size_t>(g.nx) * static_cast<std::size_t>(g.ny) * static_cast<std::size_t>(g.nz), 0);
  const double eps = 1e-9;
  for (const OctoLeaf& l : leaves) {
    const Eigen::Vector3d lo = (l.centre.array() - l.half - g.origin.array()) / res;
    const Eigen::Vector3d hi = (l.centre.array() + l.half - g.origin.array()) / res;
    const int x0 = std::max(0, static_cast<int>(std::floor(lo.x() + eps))), x1 = std::min(g.nx - 1, static_cast<int>(std::ceil(hi.x() - eps)) - 1);
    const int y0 = std::max(0, static_cast<int>(std::floor(lo.y() + eps))), y1 = std::min(g.ny - 1, static_cast<int>(std::ceil(hi.y() - eps)) - 1);
    const int z0 = std::max(0, static_cast<int>(std::floor(lo.z() + eps))), z1 = std::min(g.nz - 1, static_cast<int>(std::ceil(hi.z() - eps)) - 1);
    for (int iz = z0; iz <= z1; ++iz) {
      for (int iy = y0; iy <= y1; ++iy) {
        for (int ix = x0; ix <= x1; ++ix) g.occupancy[g.Index(ix, iy, iz)] = 1;
      }
    }
  }
  *out = std::move(g);
  return Status::Ok();
}

}  // namespace voxtrav::sim::labels

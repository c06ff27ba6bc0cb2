// HDF5 label files (C API). Layout: docs/sim_pipeline.md, "Label files".
#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "voxtrav/sim/labels/labels.hpp"

namespace voxtrav::sim::labels {
namespace {

// Closes an HDF5 handle on scope exit.
class H {
 public:
  H(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~H() {
    if (id_ >= 0) close_(id_);
  }
  H(const H&) = delete;
  H& operator=(const H&) = delete;
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

Status Write(hid_t loc, const char* name, hid_t type, const std::vector<hsize_t>& dims, const void* data) {
  H space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  H plist(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  hsize_t total = 1;
  for (hsize_t d : dims) total *= d;
  if (total >= 4096 && total > 0) {
    std::vector<hsize_t> chunk = dims;
    // Chunk along the first axis so a chunk holds about 1 MiB of elements.
    hsize_t row = total / std::max<hsize_t>(dims[0], 1);
    chunk[0] = std::max<hsize_t>(1, std::min<hsize_t>(dims[0], (1u << 20) / std::max<hsize_t>(row, 1)));
    H5Pset_chunk(plist.get(), static_cast<int>(chunk.size()), chunk.data());
    H5Pset_deflate(plist.get(), 4);
  }
  H ds(H5Dcreate2(loc, name, type, space.get(), H5P_DEFAULT, plist.get(), H5P_DEFAULT), H5Dclose);
  if (!ds.ok()) return Status::Error(StatusCode::kIoError, "hdf5: cannot create dataset {}", name);
  if (total > 0 && H5Dwrite(ds.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0) {
    return Status::Error(StatusCode::kIoError, "hdf5: cannot write dataset {}", name);
  }
  return Status::Ok();
}

template <typename T>
Status Read(hid_t loc, const char* name, hid_t type, std::vector<T>* out, std::vector<hsize_t>* dims_out = nullptr) {
  if (H5Lexists(loc, name, H5P_DEFAULT) <= 0) return Status::Error(StatusCode::kCorrupt, "hdf5: no dataset {}", name);
  H ds(H5Dopen2(loc, name, H5P_DEFAULT), H5Dclose);
  if (!ds.ok()) return Status::Error(StatusCode::kCorrupt, "hdf5: cannot open {}", name);
  H space(H5Dget_space(ds.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 1 || rank > 8) return Status::Error(StatusCode::kCorrupt, "hdf5: {} has rank {}", name, rank);
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  hsize_t total = 1;
  for (hsize_t d : dims) total *= d;
  out->resize(total);
  if (total > 0 && H5Dread(ds.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out->data()) < 0) {
    return Status::Error(StatusCode::kCorrupt, "hdf5: cannot read {}", name);
  }
  if (dims_out) *dims_out = dims;
  return Status::Ok();
}

void AttrScalar(hid_t loc, const char* name, hid_t type, const void* v) {
  H space(H5Screate(H5S_SCALAR), H5Sclose);
  H a(H5Acreate2(loc, name, type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  H5Awrite(a.get(), type, v);
}

void AttrArray(hid_t loc, const char* name, const double* v, hsize_t n) {
  H space(H5Screate_simple(1, &n, nullptr), H5Sclose);
  H a(H5Acreate2(loc, name, H5T_NATIVE_DOUBLE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  H5Awrite(a.get(), H5T_NATIVE_DOUBLE, v);
}

void AttrString(hid_t loc, const char* name, const std::string& s) {
  H type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), std::max<std::size_t>(1, s.size()));
  H5Tset_strpad(type.get(), H5T_STR_NULLPAD);
  H space(H5Screate(H5S_SCALAR), H5Sclose);
  H a(H5Acreate2(loc, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  H5Awrite(a.get(), type.get(), s.empty() ? "" : s.data());
}

bool ReadAttr(hid_t loc, const char* name, hid_t type, void* v) {
  if (H5Aexists(loc, name) <= 0) return false;
  H a(H5Aopen(loc, name, H5P_DEFAULT), H5Aclose);
  return a.ok() && H5Aread(a.get(), type, v) >= 0;
}

bool ReadAttrString(hid_t loc, const char* name, std::string* s) {
  if (H5Aexists(loc, name) <= 0) return false;
  H a(H5Aopen(loc, name, H5P_DEFAULT), H5Aclose);
  H type(H5Aget_type(a.get()), H5Tclose);
  const std::size_t n = H5Tget_size(type.get());
  std::vector<char> buf(n + 1, '\0');
  H mem(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(mem.get(), n);
  H5Tset_strpad(mem.get(), H5T_STR_NULLPAD);
  if (H5Aread(a.get(), mem.get(), buf.data()) < 0) return false;
  s->assign(buf.data(), strnlen(buf.data(), n));
  return true;
}

}  // namespace

Status WriteLabels(const PatchLabels& L, const std::string& path) {
  const std::string tmp = path + ".tmp";
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  {
    H f(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
    if (!f.ok()) return Status::Error(StatusCode::kIoError, "cannot create {}", tmp);
    const hid_t r = f.get();
    const VoxelGrid& g = L.grid;
    const hsize_t nz = static_cast<hsize_t>(g.nz), ny = static_cast<hsize_t>(g.ny), nx = static_cast<hsize_t>(g.nx);
    VOXTRAV_RETURN_IF_ERROR(Write(r, "occupancy", H5T_NATIVE_UINT8, {nz, ny, nx}, g.occupancy.data()));
    std::vector<std::uint8_t> mask(g.occupancy.size(), 0);
    const std::size_t n = L.support.size();
    std::vector<std::int32_t> sup(n * 3);
    for (std::size_t v = 0; v < n; ++v) {
      sup[3 * v] = L.support[v].ix;
      sup[3 * v + 1] = L.support[v].iy;
      sup[3 * v + 2] = L.support[v].iz;
      if (L.evaluated[v]) mask[g.Index(L.support[v].ix, L.support[v].iy, L.support[v].iz)] = 1;
    }
    VOXTRAV_RETURN_IF_ERROR(Write(r, "evaluated_mask", H5T_NATIVE_UINT8, {nz, ny, nx}, mask.data()));
    const hsize_t N = n, Hh = static_cast<hsize_t>(L.headings);
    VOXTRAV_RETURN_IF_ERROR(Write(r, "support", H5T_NATIVE_INT32, {N, 3}, sup.data()));
    VOXTRAV_RETURN_IF_ERROR(Write(r, "support_evaluated", H5T_NATIVE_UINT8, {N}, L.evaluated.data()));
    VOXTRAV_RETURN_IF_ERROR(Write(r, "pose_status", H5T_NATIVE_UINT8, {N, Hh}, L.pose_status.data()));
    VOXTRAV_RETURN_IF_ERROR(Write(r, "successes", H5T_NATIVE_UINT8, {N, Hh, static_cast<hsize_t>(kNumCommands)}, L.successes.data()));
    const Aggregates a = Aggregate(L);
    VOXTRAV_RETURN_IF_ERROR(Write(r, "labels_c1", H5T_NATIVE_FLOAT, {N}, a.c1.data()));
    VOXTRAV_RETURN_IF_ERROR(Write(r, "labels_c18", H5T_NATIVE_FLOAT, {N, 18}, a.c18.data()));
    VOXTRAV_RETURN_IF_ERROR(Write(r, "labels_c4", H5T_NATIVE_FLOAT, {N, 4}, a.c4.data()));
    if (!L.limit_set_successes.empty()) {
      const hsize_t S = L.limit_set_successes.size() / std::max<std::size_t>(1, n * L.headings * kNumCommands);
      VOXTRAV_RETURN_IF_ERROR(Write(r, "limit_set_successes", H5T_NATIVE_UINT8,
                                    {S, N, Hh, static_cast<hsize_t>(kNumCommands)}, L.limit_set_successes.data()));
      AttrString(r, "limit_sets", L.limit_sets_json);
    }
    const double origin[3] = {g.origin.x(), g.origin.y(), g.origin.z()};
    AttrArray(r, "origin", origin, 3);
    AttrScalar(r, "resolution", H5T_NATIVE_DOUBLE, &g.resolution);
    AttrScalar(r, "seed", H5T_NATIVE_UINT64, &L.seed);
    AttrScalar(r, "policy_hash", H5T_NATIVE_UINT64, &L.policy_hash);
    AttrScalar(r, "headings", H5T_NATIVE_INT32, &L.headings);
    AttrScalar(r, "trials", H5T_NATIVE_INT32, &L.trials);
    AttrScalar(r, "shard_index", H5T_NATIVE_INT32, &L.shard_index);
    AttrScalar(r, "shard_count", H5T_NATIVE_INT32, &L.shard_count);
    AttrScalar(r, "trials_run", H5T_NATIVE_UINT64, &L.trials_run);
    AttrScalar(r, "seconds", H5T_NATIVE_DOUBLE, &L.seconds);
    AttrString(r, "backend", BackendName(L.backend));
    AttrString(r, "config", L.config_json);
    AttrString(r, "source", L.source);
    AttrString(r, "commands", "forward,backward,left,right,yaw_left,yaw_right");
    AttrString(r, "format", "voxtrav-labels 1");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) return Status::Error(StatusCode::kIoError, "cannot rename {}", tmp);
  return Status::Ok();
}

Status ReadLabels(const std::string& path, PatchLabels* out) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  if (H5Fis_hdf5(path.c_str()) <= 0) return Status::Error(StatusCode::kNotFound, "{} is not an HDF5 file", path);
  H f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!f.ok()) return Status::Error(StatusCode::kIoError, "cannot open {}", path);
  const hid_t r = f.get();
  PatchLabels L;
  std::string format, backend;
  if (!ReadAttrString(r, "format", &format) || format != "voxtrav-labels 1") {
    return Status::Error(StatusCode::kCorrupt, "{}: not a voxtrav label file", path);
  }
  std::vector<hsize_t> dims;
  VOXTRAV_RETURN_IF_ERROR(Read(r, "occupancy", H5T_NATIVE_UINT8, &L.grid.occupancy, &dims).WithContext(path));
  if (dims.size() != 3) return Status::Error(StatusCode::kCorrupt, "{}: occupancy rank", path);
  L.grid.nz = static_cast<int>(dims[0]);
  L.grid.ny = static_cast<int>(dims[1]);
  L.grid.nx = static_cast<int>(dims[2]);
  double origin[3] = {0, 0, 0};
  bool ok = ReadAttr(r, "origin", H5T_NATIVE_DOUBLE, origin) && ReadAttr(r, "resolution", H5T_NATIVE_DOUBLE, &L.grid.resolution) &&
            ReadAttr(r, "seed", H5T_NATIVE_UINT64, &L.seed) && ReadAttr(r, "policy_hash", H5T_NATIVE_UINT64, &L.policy_hash) &&
            ReadAttr(r, "headings", H5T_NATIVE_INT32, &L.headings) && ReadAttr(r, "trials", H5T_NATIVE_INT32, &L.trials) &&
            ReadAttr(r, "shard_index", H5T_NATIVE_INT32, &L.shard_index) &&
            ReadAttr(r, "shard_count", H5T_NATIVE_INT32, &L.shard_count) &&
            ReadAttr(r, "trials_run", H5T_NATIVE_UINT64, &L.trials_run) && ReadAttr(r, "seconds", H5T_NATIVE_DOUBLE, &L.seconds) &&
            ReadAttrString(r, "backend", &backend) && ReadAttrString(r, "config", &L.config_json);
  if (!ok || L.headings < 1 || L.headings > 360) return Status::Error(StatusCode::kCorrupt, "{}: attributes missing", path);
  if (H5Aexists(r, "source") > 0 && !ReadAttrString(r, "source", &L.source)) {
    return Status::Error(StatusCode::kCorrupt, "{}: attribute source unreadable", path);
  }
  L.grid.origin = Eigen::Vector3d(origin[0], origin[1], origin[2]);
  L.backend = backend == "mujoco" ? Backend::kMujoco : Backend::kKinematic;
  std::vector<std::int32_t> sup;
  VOXTRAV_RETURN_IF_ERROR(Read(r, "support", H5T_NATIVE_INT32, &sup).WithContext(path));
  VOXTRAV_RETURN_IF_ERROR(Read(r, "support_evaluated", H5T_NATIVE_UINT8, &L.evaluated).WithContext(path));
  VOXTRAV_RETURN_IF_ERROR(Read(r, "pose_status", H5T_NATIVE_UINT8, &L.pose_status).WithContext(path));
  VOXTRAV_RETURN_IF_ERROR(Read(r, "successes", H5T_NATIVE_UINT8, &L.successes).WithContext(path));
  const std::size_t n = sup.size() / 3;
  const std::size_t H = static_cast<std::size_t>(L.headings);
  if (sup.size() != 3 * n || L.evaluated.size() != n || L.pose_status.size() != n * H ||
      L.successes.size() != n * H * kNumCommands) {
    return Status::Error(StatusCode::kCorrupt, "{}: dataset sizes disagree", path);
  }
  L.support.resize(n);
  for (std::size_t v = 0; v < n; ++v) {
    L.support[v] = {sup[3 * v], sup[3 * v + 1], sup[3 * v + 2]};
    if (!L.grid.Inside(L.support[v].ix, L.support[v].iy, L.support[v].iz)) {
      return Status::Error(StatusCode::kCorrupt, "{}: support voxel {} outside the grid", path, v);
    }
  }
  *out = std::move(L);
  return Status::Ok();
}

}  // namespace voxtrav::sim::labels

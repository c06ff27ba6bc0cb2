// _voxtrav_native: the C++ coordinate rules, executor and quantizer, exposed to the training code
// (sim_pipeline/python/voxtrav_train) so that training, export and the robot share one
// implementation of every coordinate decision.
//
//   RulebookBuilder((nx, ny, nz))      kernels::RulebookBuilder over a bounded level-0 grid
//     .strided(coords, level, kernel)  -> (out_coords, offset_begin, in_rows, out_rows)
//     .transposed(coords, level, kernel) -> same (out_coords at level - 1)
//   union_coords(a, b)                 -> (u, map_a, map_b)   (kernels::UnionCoords)
//   Network(path, max_input_voxels=40000, keep_encoder_sets=False)
//     .run(coords)                     -> (kept_coords int32 [M, 3], traversability f32 [M, C])
//     .record_ranges(on), .ranges()    calibration of an fp32 network (model_export::RangeRecorder)
//   quantize(fp32_path, ranges, out_path)   model_export::QuantizeModel, written with ModelWriter
//   layer_names(path)                  weights::LayerNames of a model file's architecture
//   window_cell_voxel(resolution, p_world_base, yaw, i, j, k) -> (x, y, z) map voxel of a window
//                                      cell (map::WindowCellVoxel: the crops' convention)
//   LidarWindow(scene_path, sweeps=5, approach_speed=0.5)   sim::LidarWindowSampler on a scene
//     .sample(p_world_base, yaw, seed) -> int32 [N, 3] window cells (i, j, k), sorted, that the
//                                      robot's LiDARs put in the runtime's map (crops "lidar")
//     .last_rays, .last_no_return, .last_bricks_dropped
//
// Arrays: coordinates are C-contiguous int32 [N, 3] (x, y, z cells at the given level, sorted
// ascending and unique where the C++ side requires it; it validates and refuses otherwise). Every
// call copies its inputs and returns freshly allocated NumPy arrays: this is set-up / training code,
// not the real-time path. Errors come back as RuntimeError carrying the C++ Status message.
// Thread-safety: a RulebookBuilder or Network object is used by one Python thread at a time (the
// GIL is held throughout).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "voxtrav/kernels/rulebook.hpp"
#include "voxtrav/model_export/calibration.hpp"
#include "voxtrav/model_export/quantize.hpp"
#include "voxtrav/runtime/map/window.hpp"
#include "voxtrav/runtime/network/network.hpp"
#include "voxtrav/sim/inputs/lidar_window.hpp"
#include "voxtrav/sim/terrain/terrain.hpp"
#include "voxtrav/weights_format/model_file.hpp"

namespace py = pybind11;
namespace k = voxtrav::kernels;

namespace {

using I32Array = py::array_t<std::int32_t, py::array::c_style | py::array::forcecast>;

void Check(const voxtrav::Status& s) {
  if (!s.ok()) throw std::runtime_error(s.message());
}

k::CoordSet ToCoordSet(const I32Array& a, int level) {
  if (a.ndim() != 2 || a.shape(1) != 3) throw std::invalid_argument("coords must have shape [N, 3]");
  static_assert(sizeof(k::Coord) == 3 * sizeof(std::int32_t), "Coord is three packed int32");
  return k::CoordSet::Copy(level, reinterpret_cast<const k::Coord*>(a.data()), static_cast<std::size_t>(a.shape(0)));
}

I32Array CoordsToArray(const k::Coord* c, std::size_t n) {
  I32Array out({static_cast<py::ssize_t>(n), py::ssize_t{3}});
  if (n > 0) std::memcpy(out.mutable_data(), c, n * sizeof(k::Coord));
  return out;
}

I32Array ToArray(const std::int32_t* v, std::size_t n) {
  I32Array out(static_cast<py::ssize_t>(n));
  if (n > 0) std::memcpy(out.mutable_data(), v, n * sizeof(std::int32_t));
  return out;
}

using RulebookTuple = std::tuple<I32Array, I32Array, I32Array, I32Array>;

RulebookTuple ToTuple(const k::CoordSet& out, const k::Rulebook& rb) {
  return {CoordsToArray(out.coords.data(), out.coords.size()),
          ToArray(rb.offset_begin.data(), static_cast<std::size_t>(rb.kvol) + 1), ToArray(rb.in.data(), rb.in.size()),
          ToArray(rb.out.data(), rb.out.size())};
}

// Rulebooks of one grid for Python. Every call sizes its outputs (and, when the input is larger
// than any before, the builder) for the map's worst case: an offline tool, it allocates per call.
class PyRulebookBuilder {
 public:
  explicit PyRulebookBuilder(std::array<std::int32_t, 3> dims) : bounds_{dims[0], dims[1], dims[2]} {
    if (dims[0] <= 0 || dims[1] <= 0 || dims[2] <= 0) {
      throw std::invalid_argument("grid dims must be positive");
    }
  }
  RulebookTuple Strided(const I32Array& coords, int level, int kernel) {
    const k::CoordSet in = ToCoordSet(coords, level);
    const k::MapCapacity c = k::StridedCapacity(in.coords.size(), kernel, Cells(level + 1));
    k::CoordSet out = k::CoordSet::Owning(level + 1, c.out_voxels);
    k::Rulebook rb = k::Rulebook::Owning(c.pairs);
    Check(Builder(in.coords.size(), c.pairs).Strided(in, kernel, &out, &rb));
    return ToTuple(out, rb);
  }
  RulebookTuple Transposed(const I32Array& coords, int level, int kernel) {
    const k::CoordSet in = ToCoordSet(coords, level);
    const k::MapCapacity c = k::TransposedCapacity(in.coords.size(), kernel, Cells(level - 1));
    k::CoordSet out = k::CoordSet::Owning(level - 1, c.out_voxels);
    k::Rulebook rb = k::Rulebook::Owning(c.pairs);
    Check(Builder(in.coords.size(), c.pairs).Transposed(in, kernel, &out, &rb));
    return ToTuple(out, rb);
  }

 private:
  std::size_t Cells(int level) const {
    const k::GridBounds g = bounds_.AtLevel(std::max(level, 0));
    return static_cast<std::size_t>(g.nx) * static_cast<std::size_t>(g.ny) * static_cast<std::size_t>(g.nz);
  }
  k::RulebookBuilder& Builder(std::size_t voxels, std::size_t pairs) {
    if (!builder_ || builder_->max_pairs() < pairs || voxels > voxels_) {
      voxels_ = std::max<std::size_t>(voxels, 16384);
      builder_ = std::make_unique<k::RulebookBuilder>(bounds_, static_cast<std::int32_t>(voxels_),
                                                       std::max<std::size_t>(pairs, 1));
    }
    return *builder_;
  }

  k::GridBounds bounds_;
  std::unique_ptr<k::RulebookBuilder> builder_;
  std::size_t voxels_ = 0;
};

std::tuple<I32Array, I32Array, I32Array> UnionCoords(const I32Array& a, const I32Array& b) {
  const k::CoordSet sa = ToCoordSet(a, 0), sb = ToCoordSet(b, 0);
  k::CoordSet u = k::CoordSet::Owning(0, sa.coords.size() + sb.coords.size());
  auto map_a = voxtrav::FixedBuffer<std::int32_t>::Owning(sa.coords.size());
  auto map_b = voxtrav::FixedBuffer<std::int32_t>::Owning(sb.coords.size());
  Check(k::UnionCoords(sa, sb, &u, &map_a, &map_b));
  return {CoordsToArray(u.coords.data(), u.coords.size()), ToArray(map_a.data(), map_a.size()),
          ToArray(map_b.data(), map_b.size())};
}

class PyNetwork {
 public:
  PyNetwork(const std::string& path, std::int32_t max_input_voxels, bool keep_encoder_sets) {
    Check(voxtrav::weights::ModelFile::Open(path, &file_));
    Check(voxtrav::network::Network::Load(*file_, &net_));
    voxtrav::network::NetworkConfig config;
    config.max_input_voxels = max_input_voxels;
    config.keep_encoder_sets = keep_encoder_sets;
    Check(net_->Plan(config));
  }
  std::tuple<I32Array, py::array_t<float>> Run(const I32Array& coords) {
    const k::CoordSet in = ToCoordSet(coords, 0);
    voxtrav::network::NetworkOutput out;
    Check(net_->Run(in.coords.data(), in.size(), &out));
    py::array_t<float> trav({static_cast<py::ssize_t>(out.size), static_cast<py::ssize_t>(out.channels)});
    if (out.size > 0) {
      std::memcpy(trav.mutable_data(), out.traversability,
                  static_cast<std::size_t>(out.size) * static_cast<std::size_t>(out.channels) * sizeof(float));
    }
    return {CoordsToArray(out.coords, static_cast<std::size_t>(out.size)), trav};
  }
  // Ranges accumulate over every Run while on, across on/off toggles; none for int8 files.
  void RecordRanges(bool on) {
    if (on && !net_->int8() && !recorder_) {
      recorder_ = std::make_unique<voxtrav::model_export::RangeRecorder>(net_->architecture());
    }
    net_->SetObserver(on ? recorder_.get() : nullptr);
  }
  std::vector<float> Ranges() const { return recorder_ ? recorder_->ranges() : std::vector<float>{}; }
  bool Int8() const { return net_->int8(); }

 private:
  std::unique_ptr<voxtrav::weights::ModelFile> file_;
  std::unique_ptr<voxtrav::network::Network> net_;
  std::unique_ptr<voxtrav::model_export::RangeRecorder> recorder_;
};

void Quantize(const std::string& fp32_path, const std::vector<float>& ranges, const std::string& out_path) {
  std::unique_ptr<voxtrav::weights::ModelFile> f;
  Check(voxtrav::weights::ModelFile::Open(fp32_path, &f));
  voxtrav::weights::ModelWriter w;
  Check(voxtrav::model_export::QuantizeModel(*f, ranges, &w));
  Check(w.WriteFile(out_path));
}

std::vector<std::string> LayerNames(const std::string& path) {
  std::unique_ptr<voxtrav::weights::ModelFile> f;
  Check(voxtrav::weights::ModelFile::Open(path, &f));
  return voxtrav::weights::LayerNames(f->architecture());
}

std::array<std::int32_t, 3> WindowCellVoxel(double resolution, std::array<double, 3> p_world_base, double yaw,
                                           int i, int j, int k) {
  const voxtrav::map::VoxelKey v = voxtrav::map::WindowCellVoxel(
      resolution, Eigen::Vector3d(p_world_base[0], p_world_base[1], p_world_base[2]), yaw, i, j, k);
  return {v.x, v.y, v.z};
}

class PyLidarWindow {
 public:
  PyLidarWindow(const std::string& scene_path, int sweeps, double approach_speed) {
    voxtrav::sim::labels::TerrainScene scene;
    Check(voxtrav::sim::labels::LoadScene(scene_path, &scene));
    voxtrav::sim::LidarWindowConfig config;
    config.sweeps = sweeps;
    config.approach_speed_mps = approach_speed;
    Check(voxtrav::sim::LidarWindowSampler::Create(scene, config, &sampler_));
  }

  I32Array Sample(std::array<double, 3> p_world_base, double yaw, std::uint64_t seed) {
    Check(sampler_->Sample(Eigen::Vector3d(p_world_base[0], p_world_base[1], p_world_base[2]), yaw,
                           seed, &packed_));
    std::sort(packed_.begin(), packed_.end());  // packed i, j, k: numeric order is (i, j, k)
    I32Array out({static_cast<py::ssize_t>(packed_.size()), py::ssize_t{3}});
    auto o = out.mutable_unchecked<2>();
    for (std::size_t n = 0; n < packed_.size(); ++n) {
      const auto i = static_cast<py::ssize_t>(n);
      o(i, 0) = static_cast<std::int32_t>(voxtrav::map::WindowI(packed_[n]));
      o(i, 1) = static_cast<std::int32_t>(voxtrav::map::WindowJ(packed_[n]));
      o(i, 2) = static_cast<std::int32_t>(voxtrav::map::WindowK(packed_[n]));
    }
    return out;
  }
  std::uint64_t LastRays() const { return sampler_->last_rays(); }
  std::uint64_t LastNoReturn() const { return sampler_->last_no_return(); }
  std::uint64_t LastBricksDropped() const { return sampler_->last_bricks_dropped(); }

 private:
  std::unique_ptr<voxtrav::sim::LidarWindowSampler> sampler_;
  std::vector<std::uint32_t> packed_;
};

}  // namespace

PYBIND11_MODULE(_voxtrav_native, m) {
  m.doc() = "voxtrav's C++ rulebooks, network executor and quantizer (training support)";
  py::class_<PyRulebookBuilder>(m, "RulebookBuilder")
      .def(py::init<std::array<std::int32_t, 3>>(), py::arg("dims"))
      .def("strided", &PyRulebookBuilder::Strided, py::arg("coords"), py::arg("level"), py::arg("kernel"))
      .def("transposed", &PyRulebookBuilder::Transposed, py::arg("coords"), py::arg("level"),
           py::arg("kernel"));
  m.def("union_coords", &UnionCoords, py::arg("a"), py::arg("b"));
  py::class_<PyNetwork>(m, "Network")
      .def(py::init<const std::string&, std::int32_t, bool>(), py::arg("path"),
           py::arg("max_input_voxels") = 40000, py::arg("keep_encoder_sets") = false)
      .def("run", &PyNetwork::Run, py::arg("coords"))
      .def("record_ranges", &PyNetwork::RecordRanges, py::arg("on"))
      .def("ranges", &PyNetwork::Ranges)
      .def_property_readonly("int8", &PyNetwork::Int8);
  m.def("quantize", &Quantize, py::arg("fp32_path"), py::arg("ranges"), py::arg("out_path"));
  m.def("layer_names", &LayerNames, py::arg("path"));
  py::class_<PyLidarWindow>(m, "LidarWindow")
      .def(py::init<const std::string&, int, double>(), py::arg("scene_path"), py::arg("sweeps") = 5,
           py::arg("approach_speed") = 0.5)
      .def("sample", &PyLidarWindow::Sample, py::arg("p_world_base"), py::arg("yaw"), py::arg("seed"))
      .def_property_readonly("last_rays", &PyLidarWindow::LastRays)
      .def_property_readonly("last_no_return", &PyLidarWindow::LastNoReturn)
      .def_property_readonly("last_bricks_dropped", &PyLidarWindow::LastBricksDropped);
  m.def("window_cell_voxel", &WindowCellVoxel, py::arg("resolution"), py::arg("p_world_base"), py::arg("yaw"),
        py::arg("i"), py::arg("j"), py::arg("k"));
}

// bench_network: the full traversability network, fp32 and int8, on 1..N threads, random well-formed
// weights of the paper's architecture, on (a) a 12k-voxel synthetic terrain window (ground with
// slopes and a step, box-like columns in the 80 x 80 x 40 window) and (b) 8 x 8 x 4 m windows cut
// from the real building in data/octomap/geb079.bt (occupied leaves resampled to 0.1 m). With random weights pruning is
// meaningless, so each decoder level keeps the encoder's occupied set at its resolution
// (NetworkConfig::keep_encoder_sets), as a trained network would.
// One JSON line per mode and thread count (--threads, NetworkConfig::threads): bench, input, mode,
// threads, input_voxels, ms_p50, ms_p99, variant, layers (per-layer p50 ms and output voxels), for
// decoder kernels 2 and 4; the thread counts of one case run in the same loop, in turns of --block
// frames each, so that they see the same machine state. ms_p50 / ms_p99 / layers are over the warm
// frames (back to back, as at a high frame rate), cold_ms_p50 over the first frame of each turn
// (the workers parked and the caches full of the other network's data, as at 10 Hz in the
// daemon). Lines past the first count carry speedup_vs_threads_<first> (its warm p50 over theirs),
// cold_speedup_vs_threads_<first> and whether their output equals the first's bit for bit
// (identical_to_threads_<first>). And the MinkowskiEngine
// reference compared against: its figure, where and when it was measured (never this run: the
// bench cannot run MinkowskiEngine), and the ratio. The defaults are ../shared/REFERENCE.md's; on
// another machine pass that machine's figures (--minkowski-ms-k2/-k4, --minkowski-source).
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <random>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <octomap/OcTree.h>

#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/runtime/network/network.hpp"

namespace {

using voxtrav::kernels::Coord;

// A terrain-like occupied set of about `target` voxels in the 80 x 80 x 40 window.
std::vector<Coord> SyntheticTerrain(std::size_t target, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::set<std::tuple<int, int, int>> cells;
  for (int x = 0; x < 80; ++x) {
    for (int y = 0; y < 80; ++y) {
      const double h = 10.0 + 3.0 * std::sin(x * 0.08) + 2.0 * std::cos(y * 0.11) + (x > 50 ? 4 : 0);
      const int top = static_cast<int>(h);
      for (int z = top - 1; z <= top; ++z) cells.insert({x, y, z});
    }
  }
  std::uniform_int_distribution<int> pos(2, 77);
  while (cells.size() < target) {
    const int x = pos(rng), y = pos(rng);
    const int h = 12 + static_cast<int>(rng() % 12);
    const int w = 1 + static_cast<int>(rng() % 4);
    for (int dx = 0; dx < w; ++dx) {
      for (int dy = 0; dy < w; ++dy) {
        for (int z = 11; z < 11 + h && cells.size() < target; ++z) {
          if (dx == 0 || dy == 0 || dx == w - 1 || dy == w - 1) cells.insert({std::min(79, x + dx), std::min(79, y + dy), z});
        }
      }
    }
  }
  std::vector<Coord> out;
  for (const auto& [x, y, z] : cells) out.push_back({x, y, z});
  return out;
}

// Occupied cells of the 80 x 80 x 40 window (0.1 m) whose min corner is `origin` (world, metres).
std::vector<Coord> OctomapWindow(const octomap::OcTree& tree, double ox, double oy, double oz) {
  std::set<std::tuple<int, int, int>> cells;
  for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    const double half = it.getSize() / 2.0;
    const octomap::point3d c = it.getCoordinate();
    // Sample the leaf's cube at 0.05 m so leaves larger than a cell fill all the cells they cover.
    for (double x = c.x() - half + 0.025; x < c.x() + half; x += 0.05) {
      for (double y = c.y() - half + 0.025; y < c.y() + half; y += 0.05) {
        for (double z = c.z() - half + 0.025; z < c.z() + half; z += 0.05) {
          const int ix = static_cast<int>(std::floor((x - ox) / 0.1));
          const int iy = static_cast<int>(std::floor((y - oy) / 0.1));
          const int iz = static_cast<int>(std::floor((z - oz) / 0.1));
          if (ix >= 0 && ix < 80 && iy >= 0 && iy < 80 && iz >= 0 && iz < 40) cells.insert({ix, iy, iz});
        }
      }
    }
  }
  std::vector<Coord> out;
  for (const auto& [x, y, z] : cells) out.push_back({x, y, z});
  return out;
}

double Percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

// MinkowskiEngine 0.5's CPU build, one thread, on bench_network's shapes (../shared/REFERENCE.md).
struct Reference {
  double ms_k2 = 10.8;  // 12.8k-voxel synthetic terrain, decoder keeping the encoder sets
  double ms_k4 = 43.3;  // generative transposed kernel 4
  std::string source =
      "REFERENCE.md, not this run: k2 10.8 ms on a 2-vCPU AMD EPYC guest (2026-12-23, side by side with "
      "bench_network); k4 43.3 ms on an earlier, slower-per-core Xeon guest (undated)";
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_network: the traversability network, fp32 and int8, on 1..N threads"};
  int iterations = 50;
  std::size_t voxels = 12000;
  app.add_option("--iterations", iterations)->capture_default_str();
  app.add_option("--voxels", voxels)->capture_default_str();
  std::string octomap_path = VOXTRAV_DATA_DIR "/octomap/geb079.bt";
  app.add_option("--octomap", octomap_path, "building to cut windows from ('' to skip)")->capture_default_str();
  Reference ref;
  app.add_option("--minkowski-ms-k2", ref.ms_k2, "MinkowskiEngine CPU ms, decoder kernel 2, this machine")
      ->capture_default_str();
  app.add_option("--minkowski-ms-k4", ref.ms_k4, "the same, decoder kernel 4")->capture_default_str();
  app.add_option("--minkowski-source", ref.source, "where and when those figures were measured");
  std::vector<std::string> modes{"fp32", "int8"};
  std::vector<int> decoder_kernels{2, 4};
  app.add_option("--modes", modes, "precisions to run (fp32, int8)")->capture_default_str();
  app.add_option("--decoder-kernels", decoder_kernels, "decoder kernels to run (2, 4)")->capture_default_str();
  std::vector<int> thread_counts{1, 2};
  app.add_option("--threads", thread_counts, "inference thread counts to run side by side (the first is the baseline)")
      ->capture_default_str();
  int block = 5;
  app.add_option("--block", block,
                 "frames each network runs back to back before the next count's turn; the first of a block is "
                 "'cold' (the workers parked, the other network's data in the caches), the rest 'warm'")
      ->check(CLI::Range(2, 1000))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (thread_counts.empty()) {
    fmt::print(stderr, "bench_network: --threads needs at least one count\n");
    return 2;
  }

  std::vector<std::pair<std::string, std::vector<Coord>>> inputs;
  inputs.emplace_back("synthetic_terrain", SyntheticTerrain(voxels, 1));
  if (!octomap_path.empty()) {
    octomap::OcTree tree(0.1);
    if (!tree.readBinary(octomap_path)) {
      fmt::print(stderr, "bench_network: cannot read {}\n", octomap_path);
      return 1;
    }
    double minx, miny, minz, maxx, maxy, maxz;
    tree.getMetricMin(minx, miny, minz);
    tree.getMetricMax(maxx, maxy, maxz);
    int k = 0;
    for (double ox = minx; ox + 8.0 <= maxx + 4.0 && k < 4; ox += 8.0, ++k) {
      inputs.emplace_back(fmt::format("geb079_window{}", k),
                          OctomapWindow(tree, ox, 0.5 * (miny + maxy) - 4.0, minz - 0.5));
    }
  }
  for (const auto& [name, input] : inputs) {
    for (const int dec_kernel : decoder_kernels) {
    for (const std::string& mode : modes) {
      voxtrav::weights::Architecture arch;
      arch.mode = mode;
      arch.decoder_kernel.assign(arch.decoder_kernel.size(), dec_kernel);
      voxtrav::weights::ModelWriter writer;
      std::vector<std::uint8_t> bytes;
      std::unique_ptr<voxtrav::weights::ModelFile> file;
      voxtrav::Status s = voxtrav::weights::GenerateRandomModel(arch, 7, &writer);
      if (s.ok()) s = writer.Serialize(&bytes);
      if (s.ok()) s = voxtrav::weights::ModelFile::FromBytes(bytes.data(), bytes.size(), &file);
      // One network per thread count, all on the same file.
      const std::size_t nt = thread_counts.size();
      std::vector<std::unique_ptr<voxtrav::network::Network>> nets(nt);
      for (std::size_t t = 0; t < nt && s.ok(); ++t) {
        voxtrav::network::NetworkConfig config;
        config.keep_encoder_sets = true;
        config.threads = thread_counts[t];
        s = voxtrav::network::Network::Load(*file, &nets[t]);
        if (s.ok()) s = nets[t]->Plan(config);
      }
      if (!s.ok()) {
        fmt::print(stderr, "bench_network: {}\n", s.message());
        return 1;
      }
      // Rounds of `block` frames per network in turn (the same machine state for every count):
      // the first frame of a block is cold, the others warm (back to back, as at a high frame
      // rate). One warm-up round is dropped. `iterations` counts warm frames per network.
      std::vector<std::vector<double>> total(nt), cold(nt);
      std::vector<std::vector<std::vector<double>>> layer_ms(nt);
      for (std::size_t t = 0; t < nt; ++t) layer_ms[t].resize(nets[t]->timings().size());
      std::vector<voxtrav::network::NetworkOutput> out(nt);
      const int rounds = 1 + (iterations + block - 2) / (block - 1);
      for (int round = 0; round < rounds; ++round) {
        for (std::size_t t = 0; t < nt; ++t) {
          for (int f = 0; f < block; ++f) {
            const auto t0 = std::chrono::steady_clock::now();
            s = nets[t]->Run(input.data(), static_cast<std::int32_t>(input.size()), &out[t]);
            const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
            if (!s.ok()) {
              fmt::print(stderr, "bench_network: {}\n", s.message());
              return 1;
            }
            if (round == 0) continue;  // warm-up
            if (f == 0) {
              cold[t].push_back(ms);
              continue;
            }
            total[t].push_back(ms);
            for (std::size_t l = 0; l < layer_ms[t].size(); ++l) layer_ms[t][l].push_back(nets[t]->timings()[l].ns * 1e-6);
          }
        }
      }
      const double baseline = dec_kernel == 2 ? ref.ms_k2 : ref.ms_k4;
      const double p50_first = Percentile(total[0], 0.5);
      const double cold_first = Percentile(cold[0], 0.5);
      for (std::size_t t = 0; t < nt; ++t) {
        const voxtrav::network::Network& net = *nets[t];
        std::string layers;
        for (std::size_t l = 0; l < layer_ms[t].size(); ++l) {
          layers += fmt::format("{}{{\"layer\":\"{}\",\"ms_p50\":{:.3f},\"out_voxels\":{}}}", l ? "," : "",
                                net.timings()[l].name, Percentile(layer_ms[t][l], 0.5), net.timings()[l].out_voxels);
        }
        std::string vs_first;
        if (t > 0) {
          const auto values = static_cast<std::size_t>(out[0].size) * static_cast<std::size_t>(out[0].channels);
          const bool same = out[t].size == out[0].size && out[t].channels == out[0].channels &&
                            std::memcmp(out[t].coords, out[0].coords, static_cast<std::size_t>(out[0].size) *
                                                                          sizeof(Coord)) == 0 &&
                            std::memcmp(out[t].traversability, out[0].traversability, values * sizeof(float)) == 0;
          vs_first = fmt::format(
              ",\"speedup_vs_threads_{0}\":{1:.2f},\"cold_speedup_vs_threads_{0}\":{2:.2f},\"identical_to_threads_{0}\":{3}",
              thread_counts[0], p50_first / Percentile(total[t], 0.5), cold_first / Percentile(cold[t], 0.5),
              same ? "true" : "false");
        }
        const double p50 = Percentile(total[t], 0.5);
        fmt::print("{{\"bench\":\"network\",\"input\":\"{}\",\"mode\":\"{}\",\"decoder_kernel\":{},\"threads\":{},"
                   "\"input_voxels\":{},\"output_voxels\":{},\"ms_p50\":{:.3f},\"ms_p99\":{:.3f},\"cold_ms_p50\":{:.3f}{},\"variant\":\"{}\","
                   "\"planned_mb\":{:.1f},\"baseline_minkowski_cpu_ms\":{},\"baseline_same_run\":false,"
                   "\"baseline_source\":\"{}\",\"speedup_vs_baseline\":{:.2f},\"layers\":[{}]}}\n",
                   name, mode, dec_kernel, thread_counts[t], input.size(), out[t].size, p50,
                   Percentile(total[t], 0.99), Percentile(cold[t], 0.5), vs_first,
                   voxtrav::kernels::VariantName(voxtrav::kernels::ActiveVariant()),
                   static_cast<double>(net.planned_bytes()) / 1e6, baseline, ref.source, baseline / p50, layers);
      }
      std::fflush(stdout);
    }
    }
  }
  return 0;
}

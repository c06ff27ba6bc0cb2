// kernels: the sparse convolution kernels on the layer shapes of the paper's network (Frey et al.
// 2022, after GSDN) for one synthetic 12k-voxel terrain frame in the 80 x 80 x 40 window:
//   encoder   strided k4 stride 2: 1->8, 8->16, 16->32, 32->64, 64->128 (levels 0->1 ... 4->5)
//   decoder   generative transposed k2 and k4 stride 2: 128->64, 64->32, 32->16, 16->8, 8->8
//   heads     1x1x1 (submanifold k1): 8->1 at level 0 and the pruning heads 16->1 .. 64->1
// every compiled variant the CPU runs, int8 and fp32, and rulebook construction (strided k4 per
// level, transposed k2/k4, submanifold k3). One JSON line per case:
//   {"bench":"kernels","kernel":"conv_i8","variant":"avx2","shape":"enc1 L0->L1 k4 1->8 ...",
//    "ms_p50":..,"gops":..,"ran":"avx2","macs":..,"int8_speedup_vs_fp32":..,"ms_min":..,
//    "int8_speedup_vs_fp32_min":..}
// "variant" is the variant family planned, "ran" the code that executed (avx512vnni and neondot
// run their family's fp32 on avx2 / neon code).
// gops counts 2 ops per multiply-accumulate of the real (unpadded) pairs x cin x cout; it is null
// for rulebook lines. int8 runs include requantization and the ELU table; fp32 runs are the
// convolution alone (no activation: a scalar expm1 per output would dominate the small layers and
// flatter int8). Summary lines ("kernel":"summary_*") give per-variant totals.
// The fp32 activations (activation.hpp) on 12,800 x 8 floats, in place, against the loop they
// replaced (std::expm1 / std::exp per value, "variant":"std"), in the same run:
//   {"bench":"kernels","kernel":"activation_elu","variant":"avx2","ran":"avx2","shape":"12800x8 floats",
//    "ms_p50":..,"ms_min":..,"ns_per_float":..,"speedup_vs_std":..}
// Every timed call first restores the input (a 400 KB copy, "kernel":"activation_restore", included
// in every line's time).
//   bench_kernels [--reps N] [--variant NAME]
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/kernels/activation.hpp"
#include "voxtrav/kernels/rulebook.hpp"
#include "voxtrav/kernels/sparse_conv.hpp"

namespace {

using namespace voxtrav::kernels;
using Clock = std::chrono::steady_clock;

const GridBounds kWindow{80, 80, 40};

// Rough LiDAR-like terrain: a rolling ground surface (filled down to the slope so neighbouring
// columns connect), a few boxes and poles seen as shells, ~12k voxels.
CoordSet SyntheticFrame() {
  std::vector<Coord> v;
  auto ground = [](int x, int y) {
    return static_cast<int>(12.0 + 4.0 * std::sin(x / 9.0) * std::cos(y / 11.0) + 2.0 * std::sin((x + y) / 5.0));
  };
  for (int x = 0; x < 80; ++x) {
    for (int y = 0; y < 80; ++y) {
      const int h = ground(x, y);
      int lo = h;
      for (int n : {ground(std::max(0, x - 1), y), ground(x, std::max(0, y - 1))}) lo = std::min(lo, n + 1);
      for (int z = lo; z <= h; ++z) v.push_back(Coord{x, y, z});
    }
  }
  std::mt19937 rng(42);
  constexpr int kBoxes = 28;  // gives ~12k voxels, the paper's frame size
  for (int box = 0; box < kBoxes; ++box) {
    const int x0 = static_cast<int>(rng() % 70), y0 = static_cast<int>(rng() % 70);
    const int sx = 3 + static_cast<int>(rng() % 8), sy = 3 + static_cast<int>(rng() % 8), sz = 3 + static_cast<int>(rng() % 15);
    const int z0 = ground(x0, y0) + 1;
    for (int x = x0; x < std::min(80, x0 + sx); ++x)
      for (int y = y0; y < std::min(80, y0 + sy); ++y)
        for (int z = z0; z < std::min(40, z0 + sz); ++z) {
          const bool shell = x == x0 || y == y0 || x == x0 + sx - 1 || y == y0 + sy - 1 || z == z0 + sz - 1;
          if (shell) v.push_back(Coord{x, y, z});
        }
  }
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return CoordSet::Copy(0, v.data(), v.size());
}

std::size_t Cells(int level) {
  const GridBounds g = kWindow.AtLevel(level);
  return static_cast<std::size_t>(g.nx) * static_cast<std::size_t>(g.ny) * static_cast<std::size_t>(g.nz);
}

// An output set and rulebook with room for the worst case of a map (allocates; before timing).
void Room(const MapCapacity& c, CoordSet* out, Rulebook* rb) {
  if (out != nullptr) *out = CoordSet::Owning(0, c.out_voxels);
  *rb = Rulebook::Owning(c.pairs);
}

struct Timing {
  double p50 = 0, min = 0;
};

// Median and minimum wall time of `reps` calls after one warm-up call. The minimum is the better
// estimate on a shared machine; the median is what the JSON key ms_p50 reports.
template <typename F>
Timing TimeMs(int reps, F&& f) {
  std::vector<double> t;
  f();
  for (int i = 0; i < reps; ++i) {
    const auto a = Clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - a).count());
  }
  std::sort(t.begin(), t.end());
  return Timing{t[t.size() / 2], t.front()};
}

struct LayerSpec {
  std::string name;
  const Rulebook* rb;
  int cin, cout;
};

// The activation lines (see the top): ELU and sigmoid on 12,800 x 8 pre-activations (normal,
// sigma 2: half negative, like a conv output before ELU), the std:: loops first, then every
// runnable variant (`only`: just that one).
void BenchActivation(int reps, const std::string& only) {
  constexpr std::size_t kN = 12800 * 8;
  std::vector<float> src(kN), buf(kN);
  std::mt19937 rng(7);
  std::normal_distribution<float> pre(0.0f, 2.0f);
  for (float& v : src) v = pre(rng);
  const std::string shape = "12800x8 floats";
  auto timed = [&](auto&& f) {
    return TimeMs(reps * 5, [&] {
      std::memcpy(buf.data(), src.data(), kN * sizeof(float));
      f(buf.data());
    });
  };
  auto line = [&](const char* kernel, const char* variant, const char* ran, Timing t, double std_ms) {
    fmt::print("{{\"bench\":\"kernels\",\"kernel\":\"{}\",\"variant\":\"{}\",\"ran\":\"{}\",\"shape\":\"{}\","
               "\"ms_p50\":{:.4f},\"ms_min\":{:.4f},\"ns_per_float\":{:.3f},\"speedup_vs_std\":{:.2f}}}\n",
               kernel, variant, ran, shape, t.p50, t.min, t.p50 * 1e6 / kN, std_ms / t.p50);
  };
  const Timing restore = timed([](float*) {});
  line("activation_restore", "std", "std", restore, restore.p50);
  const Timing std_elu = timed([](float* x) {
    for (std::size_t i = 0; i < kN; ++i) x[i] = x[i] > 0.0f ? x[i] : std::expm1(x[i]);
  });
  line("activation_elu", "std", "std", std_elu, std_elu.p50);
  const Timing std_sig = timed([](float* x) {
    for (std::size_t i = 0; i < kN; ++i) x[i] = 1.0f / (1.0f + std::exp(-x[i]));
  });
  line("activation_sigmoid", "std", "std", std_sig, std_sig.p50);
  for (int i = 0; i < kVariantCount; ++i) {
    const auto v = static_cast<Variant>(i);
    ActivationKernel k;
    if ((!only.empty() && only != VariantName(v)) || !ResolveActivation(v, &k).ok()) continue;
    Variant ran = Variant::kScalar;
    const Timing elu = timed([&](float* x) { k.elu(x, kN, &ran); });
    line("activation_elu", VariantName(v), VariantName(ran), elu, std_elu.p50);
    const Timing sig = timed([&](float* x) { k.sigmoid(x, kN, &ran); });
    line("activation_sigmoid", VariantName(v), VariantName(ran), sig, std_sig.p50);
  }
}

}  // namespace

int main(int argc, char** argv) {
  int reps = 21;
  std::string only;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--reps") == 0 && i + 1 < argc) reps = std::max(1, std::atoi(argv[++i]));
    else if (std::strcmp(argv[i], "--variant") == 0 && i + 1 < argc) only = argv[++i];
    else {
      std::fprintf(stderr, "usage: bench_kernels [--reps N] [--variant NAME]\n");
      return 2;
    }
  }

  const CoordSet frame = SyntheticFrame();
  RulebookBuilder builder(kWindow, 20000, Cells(0) * 8);
  CoordSet levels[6];
  Rulebook enc[5];
  levels[0] = CoordSet::Copy(0, frame.coords.data(), frame.coords.size());
  for (int l = 0; l < 5; ++l) {
    Room(StridedCapacity(levels[l].coords.size(), 4, Cells(l + 1)), &levels[l + 1], &enc[l]);
    if (!builder.Strided(levels[l], 4, &levels[l + 1], &enc[l]).ok()) return 1;
  }
  Rulebook dec2[5], dec4[5], head0, sub3;
  CoordSet tmp = CoordSet::Owning(0, Cells(0));
  for (int l = 5; l >= 1; --l) {
    for (int k : {2, 4}) {
      Rulebook* rb = k == 2 ? &dec2[l - 1] : &dec4[l - 1];
      Room(TransposedCapacity(levels[l].coords.size(), k, Cells(l - 1)), nullptr, rb);
      if (!builder.Transposed(levels[l], k, &tmp, rb).ok()) return 1;
    }
  }
  Room(SubmanifoldCapacity(levels[0].coords.size(), 1), nullptr, &head0);
  Room(SubmanifoldCapacity(levels[0].coords.size(), 3), nullptr, &sub3);
  if (!builder.Submanifold(levels[0], 1, &head0).ok() || !builder.Submanifold(levels[0], 3, &sub3).ok()) return 1;
  Rulebook heads[4];
  for (int l = 1; l <= 4; ++l) {
    Room(SubmanifoldCapacity(levels[l].coords.size(), 1), nullptr, &heads[l - 1]);
    if (!builder.Submanifold(levels[l], 1, &heads[l - 1]).ok()) return 1;
  }

  // ---- rulebook construction (no ISA variants: reported as scalar) ----
  auto rb_line = [&](const std::string& kernel, const std::string& shape, Timing ms) {
    fmt::print("{{\"bench\":\"kernels\",\"kernel\":\"{}\",\"variant\":\"{}\",\"shape\":\"{}\",\"ms_p50\":{:.4f},\"gops\":null,"
               "\"ms_min\":{:.4f}}}\n",
               kernel, "scalar", shape, ms.p50, ms.min);
  };
  {
    CoordSet out = CoordSet::Owning(0, Cells(0));
    Rulebook rb = Rulebook::Owning(Cells(0) * 8);  // a transposed k4 map onto the whole window
    const Timing ms = TimeMs(reps * 3, [&] { (void)builder.Strided(levels[0], 4, &out, &rb); });
    rb_line("rulebook_strided", fmt::format("L0->L1 k4 n_in={} n_out={} pairs={}", levels[0].size(), out.size(), rb.pairs()), ms);
    const Timing ms_all = TimeMs(reps * 3, [&] {
      for (int l = 0; l < 5; ++l) (void)builder.Strided(levels[l], 4, &out, &rb);
    });
    rb_line("rulebook_encoder", "all 5 strided k4 levels from 12k voxels", ms_all);
    for (int k : {2, 4}) {
      const Timing mt = TimeMs(reps, [&] { (void)builder.Transposed(levels[1], k, &out, &rb); });
      rb_line("rulebook_transposed", fmt::format("L1->L0 k{} n_in={} n_out={} pairs={}", k, levels[1].size(), out.size(), rb.pairs()), mt);
    }
    const Timing ms3 = TimeMs(reps, [&] { (void)builder.Submanifold(levels[0], 3, &rb); });
    rb_line("rulebook_submanifold", fmt::format("L0 k3 n={} pairs={}", levels[0].size(), rb.pairs()), ms3);
    RulebookBuilder hash(GridBounds{}, 20000, Cells(0) * 8);
    const Timing mh = TimeMs(reps, [&] { (void)hash.Strided(levels[0], 4, &out, &rb); });
    rb_line("rulebook_strided_hash", fmt::format("L0->L1 k4 n_in={} (hash index, unbounded grid)", levels[0].size()), mh);
  }

  // ---- convolutions ----
  std::vector<LayerSpec> layers;
  const int ch[6] = {1, 8, 16, 32, 64, 128};
  for (int l = 0; l < 5; ++l) {
    layers.push_back({fmt::format("enc{} L{}->L{} strided k4 {}->{} n_in={} n_out={} pairs={}", l + 1, l, l + 1, ch[l], ch[l + 1],
                                  enc[l].n_in, enc[l].n_out, enc[l].pairs()),
                      &enc[l], ch[l], ch[l + 1]});
  }
  for (int l = 4; l >= 0; --l) {
    const int cout = l == 0 ? 8 : ch[l];
    for (int k : {2, 4}) {
      const Rulebook* rb = k == 2 ? &dec2[l] : &dec4[l];
      layers.push_back({fmt::format("dec L{}->L{} transposed k{} {}->{} n_in={} n_out={} pairs={}", l + 1, l, k, ch[l + 1], cout,
                                    rb->n_in, rb->n_out, rb->pairs()),
                        rb, ch[l + 1], cout});
    }
  }
  layers.push_back({fmt::format("head L0 1x1 8->1 n={}", head0.n_out), &head0, 8, 1});
  for (int l = 1; l <= 4; ++l) {
    layers.push_back({fmt::format("prune head L{} 1x1 {}->1 n={}", l, ch[l], heads[l - 1].n_out), &heads[l - 1], ch[l], 1});
  }
  layers.push_back({fmt::format("sub L0 k3 8->8 n={} pairs={}", sub3.n_out, sub3.pairs()), &sub3, 8, 8});

  std::mt19937 rng(7);
  std::map<std::string, double> tot_i8, tot_f32;
  const CpuFeatures cpu = DetectCpuFeatures();
  for (const LayerSpec& L : layers) {
    const Rulebook& rb = *L.rb;
    const double macs = static_cast<double>(rb.pairs()) * L.cin * L.cout;
    std::vector<float> wf(static_cast<std::size_t>(rb.kvol) * L.cin * L.cout), bf(static_cast<std::size_t>(L.cout));
    std::uniform_real_distribution<float> d(-0.5f, 0.5f);
    for (auto& v : wf) v = d(rng);
    for (auto& v : bf) v = d(rng);
    QuantizedConv q;
    if (!QuantizeConv(wf.data(), bf.data(), rb.kvol, L.cin, L.cout, 0.05f, 0.05f, &q).ok()) return 1;
    q.has_lut = true;
    q.lut = BuildActivationLut(Activation::kElu, 0.05f, 0.05f);
    std::vector<std::int8_t> x8(static_cast<std::size_t>(rb.n_in) * L.cin), y8(static_cast<std::size_t>(rb.n_out) * L.cout);
    std::vector<float> xf(x8.size()), yf(y8.size());
    for (std::size_t i = 0; i < x8.size(); ++i) {
      x8[i] = static_cast<std::int8_t>(static_cast<int>(rng() % 255) - 127);
      xf[i] = x8[i] * 0.05f;
    }
    for (int vi = 0; vi < kVariantCount; ++vi) {
      const auto v = static_cast<Variant>(vi);
      if (!VariantRunnable(v, cpu) || (!only.empty() && only != VariantName(v))) continue;
      SparseConvI8 c8;
      SparseConvF32 cf;
      if (!c8.Plan(q, rb.n_out, v).ok() || !cf.Plan(wf.data(), bf.data(), rb.kvol, L.cin, L.cout, Activation::kNone, rb.n_out, v).ok()) {
        return 1;
      }
      const Timing t8 = TimeMs(reps, [&] { (void)c8.Run(rb, x8.data(), y8.data()); });
      const Timing tf = TimeMs(reps, [&] { (void)cf.Run(rb, xf.data(), yf.data()); });
      const double m8 = t8.p50, mf = tf.p50;
      tot_i8[VariantName(v)] += m8;
      tot_f32[VariantName(v)] += mf;
      fmt::print("{{\"bench\":\"kernels\",\"kernel\":\"conv_i8\",\"variant\":\"{}\",\"shape\":\"{}\",\"ms_p50\":{:.4f},\"gops\":{:.2f},"
                 "\"ran\":\"{}\",\"macs\":{:.0f},\"int8_speedup_vs_fp32\":{:.2f},\"ms_min\":{:.4f},\"int8_speedup_vs_fp32_min\":{:.2f}}}\n",
                 VariantName(v), L.name, m8, 2 * macs / (m8 * 1e6), VariantName(c8.last_ran()), macs, mf / m8, t8.min, tf.min / t8.min);
      fmt::print("{{\"bench\":\"kernels\",\"kernel\":\"conv_f32\",\"variant\":\"{}\",\"shape\":\"{}\",\"ms_p50\":{:.4f},\"gops\":{:.2f},"
                 "\"ran\":\"{}\",\"macs\":{:.0f},\"ms_min\":{:.4f}}}\n",
                 VariantName(v), L.name, mf, 2 * macs / (mf * 1e6), VariantName(cf.last_ran()), macs, tf.min);
    }
  }
  for (const auto& [v, ms] : tot_i8) {
    fmt::print("{{\"bench\":\"kernels\",\"kernel\":\"summary_all_layers\",\"variant\":\"{}\",\"shape\":\"sum of the layer medians above "
               "({} voxels)\",\"ms_p50\":{:.4f},\"gops\":null,\"ms_p50_f32\":{:.4f},\"int8_speedup_vs_fp32\":{:.2f}}}\n",
               v, frame.size(), ms, tot_f32[v], tot_f32[v] / ms);
  }
  BenchActivation(reps, only);
  return 0;
}

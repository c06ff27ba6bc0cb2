#include "voxtrav/runtime/map/scan_integrator.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <new>

#include "voxtrav/kernels/worker_pool.hpp"
#include "voxtrav/runtime/map/voxel_traversal.hpp"

namespace voxtrav::map {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "the scratch bitmaps are read as bytes and as 64-bit words: little endian only");

namespace {

// Rays prepared per ray-walk kernel call (each thread's chain buffer).
constexpr std::size_t kChainBatch = 256;
// Claim sizes of the parallel phases (WorkParts: halving from the largest to the smallest as a
// part empties): rays of the walk, touched bricks of the apply.
constexpr std::uint32_t kRayClaimMax = 2048;
constexpr std::uint32_t kRayClaimMin = kChainBatch;
constexpr std::uint32_t kBrickClaimMax = 64;
constexpr std::uint32_t kBrickClaimMin = 8;
// Largest scratch cube edge, voxels.
constexpr std::int32_t kMaxScratchEdge = 4096;

inline bool Finite3(float x, float y, float z) noexcept {
  return std::isfinite(x) && std::isfinite(y) && std::isfinite(z);
}

std::size_t RoundUp(std::size_t v, std::size_t m) noexcept { return (v + m - 1) / m * m; }

// Per-thread counters, one cache line each.
struct alignas(64) ThreadStats {
  std::uint64_t skipped = 0;
  std::uint64_t cut = 0;
  std::uint64_t no_return_cleared = 0;
  std::uint64_t hits = 0;
  std::uint64_t misses = 0;
  std::uint64_t shed_rays = 0;
  std::uint64_t shed_voxels = 0;
  // Box of every voxel this thread marked, scratch voxel coordinates (empty: lo > hi).
  std::int32_t box_lo[3] = {INT32_MAX, INT32_MAX, INT32_MAX};
  std::int32_t box_hi[3] = {INT32_MIN, INT32_MIN, INT32_MIN};
};

static_assert(kernels::WorkParts::kMaxParts >= MapConfig::kMaxThreads,
              "one work part per integration thread");

}  // namespace

static_assert(SegmentWalker::kNever == kernels::kNeverSteps,
              "the ray-walk kernels take SegmentWalker's never-stepping t as is");

// Scratch of the threaded integration (see "threaded integration" in the header).
struct ScanIntegrator::Scratch {
  MapConfig config;
  UpdateParams update;
  double inv_res = 10.0;
  // Scratch cube, voxels per axis; nx is a multiple of 64, ny and nz of 8.
  std::int32_t nx = 0, ny = 0, nz = 0;
  std::int32_t nbx = 0, nby = 0, nbz = 0;  // bricks per axis
  std::size_t words = 0;                   // 64-bit words per bitmap (one guard word more is
                                           // allocated: the ray-walk kernel's junk bit)
  std::size_t scratch_bricks = 0;
  std::int32_t range_vox = 0;
  int threads = 1;

  std::unique_ptr<std::uint64_t[]> miss[MapConfig::kMaxThreads];
  std::unique_ptr<std::uint64_t[]> hit[MapConfig::kMaxThreads];
  std::unique_ptr<kernels::WalkChain[]> chains[MapConfig::kMaxThreads];  // kChainBatch each
  kernels::RayWalkKernel walk;
  // Touched bricks found in phase 2, per z slab of bricks: slab bz writes entries
  // [bz * nbx * nby, ...) and its count into slab_count[bz]; slab_mask has, per entry, bit t set
  // if thread t marked a voxel of the brick.
  std::unique_ptr<std::int32_t[]> slab_touched;
  std::unique_ptr<std::uint16_t[]> slab_mask;
  std::unique_ptr<std::uint32_t[]> slab_count;
  // Chunk counter of phase 2 (see WorkerPool::Run).
  alignas(64) std::atomic<std::size_t> next_chunk{0};
  // Work of phases 1 and 4: rays, then touched bricks (see "threaded integration").
  kernels::WorkParts parts;
  std::unique_ptr<ThreadStats[]> stats;
  // Touched bricks, scratch order: scratch brick index, the threads that marked it (slab_mask),
  // pool index (-1: dropped). order lists them in apply order (see phase 3).
  std::unique_ptr<std::int32_t[]> touched;
  std::unique_ptr<std::uint16_t[]> mask;
  std::unique_ptr<std::int32_t[]> target;
  std::unique_ptr<std::uint32_t[]> order;
  std::size_t touched_count = 0;

  kernels::WorkerPool pool;

  // The scan being integrated.
  BrickStore* store = nullptr;
  const ScanRay* rays = nullptr;
  std::size_t ray_count = 0;
  std::int32_t lo[3] = {0, 0, 0};  // scratch origin, voxels (multiple of 8)
  // Scratch bricks that can hold marks this scan (the union of the threads' boxes), inclusive.
  std::int32_t brick_lo[3] = {0, 0, 0};
  std::int32_t brick_hi[3] = {-1, -1, -1};

  static void WalkJob(void* ctx, int t) noexcept;
  static void FindTouchedJob(void* ctx, int t) noexcept;
  static void ApplyJob(void* ctx, int t) noexcept;

  void WalkRange(std::size_t begin, std::size_t end, int t) noexcept;
  // Brick key of scratch brick `sb` (its index in the scratch cube) in this scan.
  std::uint64_t BrickKey(std::int32_t sb) const noexcept {
    return BrickStore::PackBrick(sb % nbx + (lo[0] >> kBrickShift),
                                 (sb / nbx) % nby + (lo[1] >> kBrickShift),
                                 sb / (nbx * nby) + (lo[2] >> kBrickShift));
  }
};

ScanIntegrator::ScanIntegrator() = default;
ScanIntegrator::~ScanIntegrator() = default;

kernels::Variant ScanIntegrator::walk_variant() const noexcept {
  return scratch_ ? scratch_->walk.variant : kernels::Variant::kScalar;
}

Status ScanIntegrator::LayoutFor(const MapConfig& config, Layout* layout) noexcept {
  const double inv_res = 1.0 / config.resolution_m;
  Layout& l = *layout;
  l.range_vox = static_cast<std::int32_t>(std::ceil(config.max_range_m * inv_res));
  const std::int32_t spread_vox =
      static_cast<std::int32_t>(std::ceil(config.max_origin_spread_m * inv_res));
  // Origins' floors span <= spread_vox + 1; 2 voxels of margin each side; 8 for alignment.
  const std::size_t span = static_cast<std::size_t>(spread_vox + 1 + 2 * (l.range_vox + 2) + 8);
  if (span > static_cast<std::size_t>(kMaxScratchEdge)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "map plan: (2 max_range_m + max_origin_spread_m) / resolution_m = {} "
                         "voxels exceeds {}",
                         span, kMaxScratchEdge);
  }
  l.nx = static_cast<std::int32_t>(RoundUp(span, 64));
  l.ny = static_cast<std::int32_t>(RoundUp(span, 8));
  l.nz = l.ny;
  l.words = static_cast<std::size_t>(l.nx) * static_cast<std::size_t>(l.ny) *
            static_cast<std::size_t>(l.nz) / 64;
  l.scratch_bricks =
      static_cast<std::size_t>(l.nx / kBrickEdge) * (l.ny / kBrickEdge) * (l.nz / kBrickEdge);
  l.per_thread_bytes =
      2 * (l.words + 1) * 8 + kChainBatch * sizeof(kernels::WalkChain) + sizeof(ThreadStats);
  l.shared_bytes = l.scratch_bricks * 20 + static_cast<std::size_t>(l.nz / kBrickEdge) * 4;
  return Status::Ok();
}

Status ScanIntegrator::Plan(const MapConfig& config, const UpdateParams& update,
                            const kernels::RayWalkKernel& walk, const Layout& layout) {
  Release();
  auto scratch = std::make_unique<Scratch>();
  Scratch& s = *scratch;
  s.config = config;
  s.update = update;
  s.inv_res = 1.0 / config.resolution_m;
  s.threads = config.num_threads;
  s.walk = walk;
  s.range_vox = layout.range_vox;
  s.nx = layout.nx;
  s.ny = layout.ny;
  s.nz = layout.nz;
  s.nbx = s.nx / kBrickEdge;
  s.nby = s.ny / kBrickEdge;
  s.nbz = s.nz / kBrickEdge;
  s.words = layout.words;
  s.scratch_bricks = layout.scratch_bricks;
  const std::size_t T = static_cast<std::size_t>(s.threads);
  try {
    for (std::size_t t = 0; t < T; ++t) {
      s.miss[t].reset(new std::uint64_t[s.words + 1]());
      s.hit[t].reset(new std::uint64_t[s.words + 1]());
      s.chains[t].reset(new kernels::WalkChain[kChainBatch]());
    }
    s.stats.reset(new ThreadStats[T]());
    s.slab_touched.reset(new std::int32_t[s.scratch_bricks]());
    s.slab_mask.reset(new std::uint16_t[s.scratch_bricks]());
    s.slab_count.reset(new std::uint32_t[static_cast<std::size_t>(s.nbz)]());
    s.touched.reset(new std::int32_t[s.scratch_bricks]());
    s.mask.reset(new std::uint16_t[s.scratch_bricks]());
    s.order.reset(new std::uint32_t[s.scratch_bricks]());
    s.target.reset(new std::int32_t[s.scratch_bricks]());
  } catch (const std::bad_alloc&) {
    return Status::Error(StatusCode::kUnavailable,
                         "map plan: out of memory for the integration scratch");
  }
  VOXTRAV_RETURN_IF_ERROR(s.pool.Start(s.threads).WithContext("map plan"));
  scratch_ = std::move(scratch);
  scan_id_ = 0;
  return Status::Ok();
}

void ScanIntegrator::Release() noexcept { scratch_.reset(); }

// ---------------------------------------------------------------------------------------------
// Phases.

namespace {

inline void SetBit(std::uint8_t* bits, std::int64_t lin) noexcept {
  bits[lin >> 3] = static_cast<std::uint8_t>(bits[lin >> 3] | (1u << (lin & 7)));
}
inline bool TestBit(const std::uint8_t* bits, std::int64_t lin) noexcept {
  return (bits[lin >> 3] >> (lin & 7)) & 1u;
}

// kLaneMasks.lane[b][i] = -1 if bit i of b is set, else 0: a row's bit mask as 8 int16 lanes.
struct LaneMasks {
  std::int16_t lane[256][kBrickEdge];
};
constexpr LaneMasks MakeLaneMasks() {
  LaneMasks m{};
  for (int b = 0; b < 256; ++b) {
    for (int i = 0; i < kBrickEdge; ++i) m.lane[b][i] = ((b >> i) & 1) != 0 ? -1 : 0;
  }
  return m;
}
constexpr LaneMasks kLaneMasks = MakeLaneMasks();

// Applies one scan's marks to one 8-voxel brick row: bit lx of `miss_mask` marks voxel lx as
// updated, bit lx of `hit_mask` (a subset) as a hit. Updates the log-odds (v[lx]) and bit `zbit`
// of the occupied-column bytes (cols[lx]) of every marked voxel; the others are rewritten
// unchanged. Written as element-wise loops over the 8 voxels without branches (a row's marks are
// as good as random, so a per-voxel branch mispredicts), which compilers vectorize (SSE2, NEON)
// when the function is compiled on its own; inlined into the apply loop, GCC 12 unrolls it to
// scalar code first, so it is kept out of line.
[[gnu::noinline]] void ApplyRow(unsigned miss_mask, unsigned hit_mask, std::uint8_t zbit,
                                const UpdateParams& q, std::int16_t* v,
                                std::uint8_t* cols) noexcept {
  const std::int16_t* marked = kLaneMasks.lane[miss_mask & 0xFFu];
  const std::int16_t* hit = kLaneMasks.lane[hit_mask & 0xFFu];
  // Local copies: the compiler cannot prove v and cols apart, and would not vectorize in place.
  std::int16_t old[kBrickEdge], now[kBrickEdge], occupied[kBrickEdge];
  std::uint8_t col[kBrickEdge], col_now[kBrickEdge];
  std::memcpy(old, v, sizeof old);
  std::memcpy(col, cols, sizeof col);
  for (int lx = 0; lx < kBrickEdge; ++lx) {
    const std::int16_t base = old[lx] == kUnknownLogOdds ? 0 : old[lx];
    const auto add = static_cast<std::int16_t>((hit[lx] & q.hit) | (~hit[lx] & q.miss));
    const std::int32_t n = std::min<std::int32_t>(
        std::max<std::int32_t>(static_cast<std::int32_t>(base) + add, q.clamp_min), q.clamp_max);
    const auto n16 = static_cast<std::int16_t>(n);
    now[lx] = static_cast<std::int16_t>((n16 & marked[lx]) | (old[lx] & ~marked[lx]));
    occupied[lx] = n16 >= q.threshold ? -1 : 0;
  }
  for (int lx = 0; lx < kBrickEdge; ++lx) {
    const auto updated = static_cast<std::uint8_t>((col[lx] & ~zbit) | (zbit & occupied[lx]));
    col_now[lx] = static_cast<std::uint8_t>((updated & marked[lx]) | (col[lx] & ~marked[lx]));
  }
  std::memcpy(v, now, sizeof now);
  std::memcpy(cols, col_now, sizeof col_now);
}

// Requests every cache line of a brick for writing.
inline void PrefetchBrick(const BrickData* brick) noexcept {
  const char* bytes = reinterpret_cast<const char*>(brick);
  for (std::size_t off = 0; off < sizeof(BrickData); off += 64) __builtin_prefetch(bytes + off, 1);
  __builtin_prefetch(bytes + sizeof(BrickData) - 1, 1);
}

}  // namespace

void ScanIntegrator::Scratch::WalkRange(std::size_t begin, std::size_t end, int t) noexcept {
  const MapConfig& c = config;
  std::uint8_t* miss_bits = reinterpret_cast<std::uint8_t*>(miss[t].get());
  std::uint8_t* hit_bits = reinterpret_cast<std::uint8_t*>(hit[t].get());
  ThreadStats& st = stats[t];
  kernels::RayPrepParams prep;
  prep.inv_res = inv_res;
  prep.range_m = c.max_range_m;
  prep.clear_range_m = c.no_return_clear_range_m;
  prep.grid_limit = static_cast<double>(kMaxVoxelCoord);
  for (int i = 0; i < 3; ++i) prep.lo[i] = lo[i];
  prep.nx = nx;
  prep.ny = ny;
  // Counts and the box of every chain's first and last voxel (odom voxels here; turned into
  // scratch voxels, minus lo, once at the end).
  kernels::RayPrepStats ps;
  if (!c.load_shedding) {
    // Rays are prepared straight into the chain buffer, as many at a time as it has room for,
    // and the buffer is walked when nearly full (a nearly empty call would leave SIMD lanes idle).
    kernels::WalkChain* const batch = chains[t].get();
    const kernels::WalkBitmaps bitmaps{miss_bits, hit_bits, static_cast<std::int64_t>(words) * 64};
    std::size_t pending = 0;
    for (std::size_t r = begin; r < end;) {
      const std::size_t n = std::min(end - r, kChainBatch - pending);
      pending += walk.prep(rays + r, n, prep, batch + pending, &ps);
      r += n;
      if (pending > kChainBatch - kChainBatch / 4 || (r == end && pending > 0)) {
        walk.mark(batch, pending, bitmaps);
        pending = 0;
      }
    }
  } else {
    // Walk from the end back to the origin (Voxblox order): the voxels near the end point are
    // always updated; the converging part near the sensor is where rays stop.
    const int shed_after = c.shed_after_voxels;
    const std::int64_t stride_axis[3] = {1, nx, static_cast<std::int64_t>(nx) * ny};
    SegmentWalker w;
    for (std::size_t r = begin; r < end; ++r) {
      double a[3], b[3];
      bool is_hit = false;
      if (!kernels::PrepareSegment(rays[r], prep, a, b, &is_hit, &ps)) continue;
      w.Init(b[0], b[1], b[2], a[0], a[1], a[2]);
      kernels::GrowBox(w, &ps);
      const kernels::WalkChain chain =
          ToWalkChain(w, kernels::BitIndex(prep, w.start()), stride_axis, is_hit);
      std::int64_t lin = chain.lin;
      const std::int64_t* const stride = chain.stride;
      if (is_hit) {
        SetBit(miss_bits, lin);
        SetBit(hit_bits, lin);
      }
      const std::uint32_t n = w.steps();
      int consecutive = 0;
      for (std::uint32_t i = 1; i <= n; ++i) {
        lin += stride[w.Advance()];
        if (TestBit(miss_bits, lin)) {
          if (++consecutive > shed_after) {
            ++st.shed_rays;
            st.shed_voxels += n - i;
            break;
          }
        } else {
          consecutive = 0;
          SetBit(miss_bits, lin);
        }
      }
    }
  }
  st.skipped += ps.skipped;
  st.cut += ps.cut;
  st.no_return_cleared += ps.no_return_cleared;
  if (ps.box_lo[0] <= ps.box_hi[0]) {
    for (int i = 0; i < 3; ++i) {
      st.box_lo[i] = std::min(st.box_lo[i], ps.box_lo[i] - lo[i]);
      st.box_hi[i] = std::max(st.box_hi[i], ps.box_hi[i] - lo[i]);
    }
  }
}

void ScanIntegrator::Scratch::WalkJob(void* ctx, int t) noexcept {
  Scratch& s = *static_cast<Scratch*>(ctx);
  std::uint32_t begin = 0, end = 0;
  while (s.parts.Claim(t, kRayClaimMax, kRayClaimMin, &begin, &end)) s.WalkRange(begin, end, t);
}

void ScanIntegrator::Scratch::FindTouchedJob(void* ctx, int) noexcept {
  Scratch& s = *static_cast<Scratch*>(ctx);
  const int T = s.threads;
  const std::int32_t row_words = s.nx / 64;
  // Per thread, the OR of its miss rows over the brick row's 64 rows.
  std::uint64_t acc[MapConfig::kMaxThreads][kMaxScratchEdge / 64];
  for (;;) {
    const std::size_t c = s.next_chunk.fetch_add(1, std::memory_order_relaxed);
    const std::int32_t bz = s.brick_lo[2] + static_cast<std::int32_t>(c);
    if (bz > s.brick_hi[2]) break;
    const std::size_t slot = static_cast<std::size_t>(bz) * s.nbx * s.nby;
    std::int32_t* out = s.slab_touched.get() + slot;
    std::uint16_t* out_mask = s.slab_mask.get() + slot;
    std::uint32_t count = 0;
    const std::int32_t w_lo = s.brick_lo[0] / 8, w_hi = s.brick_hi[0] / 8;
    for (std::int32_t by = s.brick_lo[1]; by <= s.brick_hi[1]; ++by) {
      for (int u = 0; u < T; ++u) {
        for (std::int32_t w = w_lo; w <= w_hi; ++w) acc[u][w] = 0;
      }
      for (std::int32_t lz = 0; lz < kBrickEdge; ++lz) {
        for (std::int32_t ly = 0; ly < kBrickEdge; ++ly) {
          const std::size_t row =
              (static_cast<std::size_t>(bz * kBrickEdge + lz) * s.ny + (by * kBrickEdge + ly)) *
              static_cast<std::size_t>(row_words);
          for (int u = 0; u < T; ++u) {
            const std::uint64_t* m = s.miss[u].get() + row;
            for (std::int32_t w = w_lo; w <= w_hi; ++w) acc[u][w] |= m[w];
          }
        }
      }
      for (std::int32_t w = w_lo; w <= w_hi; ++w) {
        std::uint64_t a = 0;
        for (int u = 0; u < T; ++u) a |= acc[u][w];
        while (a != 0) {
          const int bit = __builtin_ctzll(a);
          const int byte = bit >> 3;
          const std::uint64_t byte_mask = std::uint64_t{0xFF} << (byte * 8);
          a &= ~byte_mask;
          unsigned threads_mask = 0;
          for (int u = 0; u < T; ++u) {
            if ((acc[u][w] & byte_mask) != 0) threads_mask |= 1u << u;
          }
          const std::int32_t bx = w * 8 + byte;
          out_mask[count] = static_cast<std::uint16_t>(threads_mask);
          out[count++] = (bz * s.nby + by) * s.nbx + bx;
        }
      }
    }
    s.slab_count[bz] = count;
  }
}

void ScanIntegrator::Scratch::ApplyJob(void* ctx, int t) noexcept {
  Scratch& s = *static_cast<Scratch*>(ctx);
  BrickStore& store = *s.store;
  const int T = s.threads;
  const std::size_t row_bytes = static_cast<std::size_t>(s.nx / 8);
  std::uint8_t* miss_bits[MapConfig::kMaxThreads];
  std::uint8_t* hit_bits[MapConfig::kMaxThreads];
  for (int u = 0; u < T; ++u) {
    miss_bits[u] = reinterpret_cast<std::uint8_t*>(s.miss[u].get());
    hit_bits[u] = reinterpret_cast<std::uint8_t*>(s.hit[u].get());
  }
  const UpdateParams q = s.update;
  std::uint64_t hits = 0, misses = 0;
  std::uint32_t begin = 0, end = 0;
  while (s.parts.Claim(t, kBrickClaimMax, kBrickClaimMin, &begin, &end)) {
    for (std::size_t j = begin; j < end; ++j) {
      const std::uint32_t i = s.order[j];
      const std::int32_t sb = s.touched[i];
      const std::int32_t bx = sb % s.nbx;
      const std::int32_t by = (sb / s.nbx) % s.nby;
      const std::int32_t bz = sb / (s.nbx * s.nby);
      const std::int32_t target = s.target[i];
      BrickData* brick = target >= 0 ? &store.brick(target) : nullptr;
      const unsigned markers = s.mask[i];
      // The brick two ahead is requested now: its data is rarely in this core's cache (any
      // thread may have applied it last, and other work runs between scans).
      if (j + 2 < s.touched_count) {
        const std::int32_t ahead = s.target[s.order[j + 2]];
        if (ahead >= 0) PrefetchBrick(&store.brick(ahead));
      }
      for (int lz = 0; lz < kBrickEdge; ++lz) {
        for (int ly = 0; ly < kBrickEdge; ++ly) {
          const std::size_t off =
              (static_cast<std::size_t>(bz * kBrickEdge + lz) * s.ny + (by * kBrickEdge + ly)) *
                  row_bytes +
              static_cast<std::size_t>(bx);
          // hit bits are a subset of miss bits, so an empty miss row means an empty hit row;
          // threads not in `markers` have no bits in this brick.
          unsigned mb = 0, hb = 0;
          for (unsigned left = markers; left != 0; left &= left - 1) {
            const int u = __builtin_ctz(left);
            const unsigned m1 = miss_bits[u][off];
            if (m1 == 0) continue;
            mb |= m1;
            hb |= hit_bits[u][off];
            miss_bits[u][off] = 0;
            hit_bits[u][off] = 0;
          }
          if (mb == 0 || brick == nullptr) continue;
          hits += static_cast<std::uint64_t>(__builtin_popcount(hb));
          misses += static_cast<std::uint64_t>(__builtin_popcount(mb & ~hb));
          ApplyRow(mb, hb, static_cast<std::uint8_t>(1u << lz), q, &brick->v[8 * ly + 64 * lz],
                   &brick->occupied_columns[8 * ly]);
        }
      }
    }
  }
  s.stats[t].hits += hits;
  s.stats[t].misses += misses;
}

Status ScanIntegrator::Integrate(const ScanRay* rays, std::size_t count,
                                 const Eigen::Vector3d& center_odom, BrickStore* store,
                                 ScanStats* stats, MapCounters* counters) noexcept {
  if (!scratch_) return Status::Error(StatusCode::kInvalidArgument, "map: Integrate before Plan");
  Scratch& s = *scratch_;
  const MapConfig& config = s.config;
  if (!center_odom.allFinite()) {
    ++counters->scans_rejected;
    return Status::Error(StatusCode::kInvalidArgument, "map: non-finite centre");
  }
  if (count > config.max_rays_per_scan) {
    ++counters->scans_rejected;
    return Status::Error(StatusCode::kBudgetExceeded, "map: {} rays > max_rays_per_scan {}", count,
                         config.max_rays_per_scan);
  }
  if (count > 0 && rays == nullptr) {
    ++counters->scans_rejected;
    return Status::Error(StatusCode::kInvalidArgument, "map: null rays");
  }
  // The workers wake up while this thread finds the origin box (they join the walk sooner; if the
  // scan is then refused, they only spin their 300 us and park again).
  s.pool.Wake();
  // Origin box of the finite rays, in voxel units; decides where the scratch cube sits. The box
  // is taken over the float origins and scaled once: scaling by inv_res > 0 is monotonic, so
  // this equals the box of the scaled origins exactly. Consecutive rays usually share an origin
  // (one per firing time), so only a changed origin is looked at.
  float fmn[3] = {HUGE_VALF, HUGE_VALF, HUGE_VALF};
  float fmx[3] = {-HUGE_VALF, -HUGE_VALF, -HUGE_VALF};
  float last[3] = {NAN, NAN, NAN};
  for (std::size_t i = 0; i < count; ++i) {
    const ScanRay& r = rays[i];
    if (r.ox == last[0] && r.oy == last[1] && r.oz == last[2]) continue;
    last[0] = r.ox;
    last[1] = r.oy;
    last[2] = r.oz;
    if (!Finite3(r.ox, r.oy, r.oz)) continue;
    for (int k = 0; k < 3; ++k) {
      fmn[k] = std::min(fmn[k], last[k]);
      fmx[k] = std::max(fmx[k], last[k]);
    }
  }
  double mn[3], mx[3];
  for (int k = 0; k < 3; ++k) {
    mn[k] = fmn[k] <= fmx[k] ? static_cast<double>(fmn[k]) * s.inv_res : HUGE_VAL;
    mx[k] = fmn[k] <= fmx[k] ? static_cast<double>(fmx[k]) * s.inv_res : -HUGE_VAL;
  }
  ScanStats local;
  local.rays = count;
  store->set_center(center_odom);
  if (!(mn[0] <= mx[0])) {  // no finite origin
    local.rays_skipped = count;
    counters->scans += 1;
    counters->rays += count;
    counters->rays_skipped += count;
    if (stats) *stats = local;
    return Status::Ok();
  }
  const double lim = static_cast<double>(kMaxVoxelCoord);
  for (int k = 0; k < 3; ++k) {
    if (!(std::fabs(mn[k]) < lim && std::fabs(mx[k]) < lim)) {
      ++counters->scans_rejected;
      return Status::Error(StatusCode::kOutOfRange, "map: sensor origins outside the grid");
    }
    const std::int32_t lo = static_cast<std::int32_t>(std::floor(mn[k])) - s.range_vox - 2;
    const std::int32_t hi = static_cast<std::int32_t>(std::floor(mx[k])) + s.range_vox + 2;
    const std::int32_t lo8 = lo & ~(kBrickEdge - 1);
    const std::int32_t n = k == 0 ? s.nx : (k == 1 ? s.ny : s.nz);
    if (hi - lo8 >= n) {
      ++counters->scans_rejected;
      return Status::Error(StatusCode::kBudgetExceeded,
                           "map: sensor origins of one scan spread {:.2f} m along axis {} > "
                           "max_origin_spread_m {}",
                           (mx[k] - mn[k]) * config.resolution_m, k, config.max_origin_spread_m);
    }
    s.lo[k] = lo8;
  }

  if (++scan_id_ == 0) scan_id_ = 1;
  s.store = store;
  s.rays = rays;
  s.ray_count = count;
  for (int t = 0; t < s.threads; ++t) s.stats[t] = ThreadStats{};

  // Phase 1: walk. Thread t's part is the t-th contiguous block of rays.
  s.parts.ResetEven(static_cast<std::uint32_t>(count), s.threads);
  s.pool.Run(&Scratch::WalkJob, &s);
  // Phase 2: touched bricks, inside the union of the threads' boxes.
  for (int i = 0; i < 3; ++i) {
    std::int32_t blo = INT32_MAX, bhi = INT32_MIN;
    for (int t = 0; t < s.threads; ++t) {
      blo = std::min(blo, s.stats[t].box_lo[i]);
      bhi = std::max(bhi, s.stats[t].box_hi[i]);
    }
    s.brick_lo[i] = blo > bhi ? 0 : blo >> kBrickShift;
    s.brick_hi[i] = blo > bhi ? -1 : bhi >> kBrickShift;
  }
  s.next_chunk.store(0, std::memory_order_relaxed);
  s.pool.Run(&Scratch::FindTouchedJob, &s);
  // Phase 3: resolve bricks (serial, scratch order). The touched list is gathered first and each
  // brick's home hash slot requested from memory, so the lookups that follow do not wait on one
  // cache miss after another.
  const int T = s.threads;
  std::uint32_t own[MapConfig::kMaxThreads + 1] = {};  // bricks per marker thread; [T]: several
  std::size_t k = 0;
  for (std::int32_t slab = s.brick_lo[2]; slab <= s.brick_hi[2]; ++slab) {
    const std::size_t slot = static_cast<std::size_t>(slab) * s.nbx * s.nby;
    const std::int32_t* list = s.slab_touched.get() + slot;
    const std::uint16_t* masks = s.slab_mask.get() + slot;
    for (std::size_t i = 0; i < s.slab_count[slab]; ++i) {
      const std::int32_t sb = list[i];
      const unsigned m = masks[i];  // never 0: a brick is listed because some thread marked it
      ++own[(m & (m - 1)) == 0 ? __builtin_ctz(m) : T];
      s.touched[k] = sb;
      s.mask[k++] = static_cast<std::uint16_t>(m);
      store->PrefetchHome(s.BrickKey(sb));
    }
  }
  // Apply order (phase 4's parts): part t holds the bricks only thread t marked, then its share of
  // the bricks several threads marked; each part in scratch order.
  std::uint32_t bounds[MapConfig::kMaxThreads + 1];
  std::uint32_t next_own[MapConfig::kMaxThreads];     // next slot for part t's own bricks
  std::uint32_t next_shared[MapConfig::kMaxThreads];  // next slot for part t's shared bricks
  const std::uint32_t shared = own[T];
  const auto parts = static_cast<std::uint32_t>(T);
  bounds[0] = 0;
  for (int t = 0; t < T; ++t) {
    const std::uint32_t share =
        shared / parts + (static_cast<std::uint32_t>(t) < shared % parts ? 1u : 0u);
    next_own[t] = bounds[t];
    next_shared[t] = bounds[t] + own[t];
    bounds[t + 1] = next_shared[t] + share;
  }
  int shared_part = 0;  // shared bricks fill part 0's share, then part 1's, ...
  for (std::size_t i = 0; i < k; ++i) {
    const unsigned m = s.mask[i];
    std::uint32_t at;
    if ((m & (m - 1)) == 0) {
      at = next_own[__builtin_ctz(m)]++;
    } else {
      while (next_shared[shared_part] == bounds[shared_part + 1]) ++shared_part;
      at = next_shared[shared_part]++;
    }
    s.order[at] = static_cast<std::uint32_t>(i);
  }
  std::size_t missing = 0;
  for (std::size_t i = 0; i < k; ++i) {
    const std::int32_t idx = store->Find(s.BrickKey(s.touched[i]));
    if (idx >= 0) {
      store->Stamp(idx, scan_id_);
    } else {
      ++missing;
    }
    s.target[i] = idx;
  }
  s.touched_count = k;
  local.bricks_touched = k;
  if (missing > store->free_count()) {
    const std::size_t wanted = std::max(missing - store->free_count(), store->capacity() / 32);
    local.bricks_evicted = store->EvictFarthest(wanted, scan_id_);
    counters->bricks_evicted += local.bricks_evicted;
  }
  if (missing > 0) {
    for (std::size_t i = 0; i < k; ++i) {
      if (s.target[i] >= 0) continue;
      const std::int32_t idx = store->Allocate(s.BrickKey(s.touched[i]));
      if (idx >= 0) {
        store->Stamp(idx, scan_id_);
        ++local.bricks_allocated;
      } else {
        ++local.bricks_dropped;
      }
      s.target[i] = idx;
    }
  }
  // Phase 4: apply and clear the scratch.
  s.parts.Reset(bounds, T);
  s.pool.Run(&Scratch::ApplyJob, &s);

  for (int t = 0; t < s.threads; ++t) {
    const ThreadStats& st = s.stats[t];
    local.rays_skipped += st.skipped;
    local.rays_cut += st.cut;
    local.no_return_cleared += st.no_return_cleared;
    local.voxels_hit += st.hits;
    local.voxels_missed += st.misses;
    local.shed_rays += st.shed_rays;
    local.shed_voxels += st.shed_voxels;
  }
  counters->scans += 1;
  counters->rays += count;
  counters->rays_skipped += local.rays_skipped;
  counters->bricks_dropped += local.bricks_dropped;
  counters->shed_rays += local.shed_rays;
  counters->shed_voxels += local.shed_voxels;
  if (stats) *stats = local;
  return Status::Ok();
}

}  // namespace voxtrav::map

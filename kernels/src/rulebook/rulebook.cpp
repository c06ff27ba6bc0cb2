#include "voxtrav/kernels/rulebook.hpp"

#include <algorithm>
#include <atomic>
#include <type_traits>

#include "voxtrav/kernels/worker_pool.hpp"

namespace voxtrav::kernels {

namespace {

// Per-axis offsets d in D_k with d == f (mod 2), i.e. (f - d) / 2 is an integer: the coarse cells
// o = (f - d) / 2 whose kernel window 2o + D_k contains fine cell f. Returns how many (1 or 2).
int ParityOffsets(int kernel, std::int32_t f, int* d) noexcept {
  int n = 0;
  const int lo = KernelOffsetMin(kernel);
  for (int v = lo; v < lo + kernel; ++v) {
    if (((f - v) & 1) == 0) d[n++] = v;
  }
  return n;
}

// Inlined dense lookup (one unsigned compare per axis for the bounds).
struct DenseLookup {
  const std::int32_t* vol;
  std::int32_t nx, ny, nz;
  std::int32_t operator()(const Coord& c) const noexcept {
    if (static_cast<std::uint32_t>(c.x) >= static_cast<std::uint32_t>(nx) ||
        static_cast<std::uint32_t>(c.y) >= static_cast<std::uint32_t>(ny) ||
        static_cast<std::uint32_t>(c.z) >= static_cast<std::uint32_t>(nz)) {
      return -1;
    }
    return vol[(c.x * ny + c.y) * nz + c.z];
  }
};

struct HashLookup {
  const CoordIndex* ix;
  std::int32_t operator()(const Coord& c) const noexcept { return ix->Find(c); }
};

// Calls body(lookup) with the fastest lookup functor for `ix`.
template <typename Body>
void WithLookup(const CoordIndex& ix, Body&& body) {
  if (ix.dense()) {
    const GridBounds& e = ix.extent();
    body(DenseLookup{ix.dense_volume(), e.nx, e.ny, e.nz});
  } else {
    body(HashLookup{&ix});
  }
}

// Pass 2: the candidates (offset, in, out), counted per offset in `cnt`, scattered into the
// rulebook's offset groups, keeping emission order within each group. The caller checked that
// *rb holds n pairs.
void ScatterCandidates(int kvol, std::int32_t* cnt, const std::uint8_t* ck, const std::int32_t* ci,
                       const std::int32_t* co, std::size_t n, Rulebook* rb) noexcept {
  std::int32_t total = 0;
  for (int k = 0; k < kvol; ++k) {
    rb->offset_begin[static_cast<std::size_t>(k)] = total;
    const std::int32_t c = cnt[k];
    cnt[k] = total;  // becomes the fill cursor
    total += c;
  }
  rb->offset_begin[static_cast<std::size_t>(kvol)] = total;
  const bool fits = rb->in.Resize(n) && rb->out.Resize(n);
  (void)fits;  // checked by CheckRoom
  std::int32_t* in = rb->in.data();
  std::int32_t* out = rb->out.data();
  for (std::size_t j = 0; j < n; ++j) {
    const std::int32_t p = cnt[ck[j]]++;
    in[p] = ci[j];
    out[p] = co[j];
  }
}

std::size_t Cube(std::size_t v) noexcept { return v * v * v; }

void Describe(Rulebook* rb, RulebookKind kind, int kernel, int in_level, int out_level, std::int32_t n_in,
              std::int32_t n_out) noexcept {
  rb->kind = kind;
  rb->kernel = kernel;
  rb->kvol = kernel * kernel * kernel;
  rb->in_level = in_level;
  rb->out_level = out_level;
  rb->n_in = n_in;
  rb->n_out = n_out;
  rb->in.Clear();
  rb->out.Clear();
}

}  // namespace

Rulebook Rulebook::Owning(std::size_t max_pairs) {
  Rulebook rb;
  rb.in = FixedBuffer<std::int32_t>::Owning(max_pairs);
  rb.out = FixedBuffer<std::int32_t>::Owning(max_pairs);
  return rb;
}

MapCapacity StridedCapacity(std::size_t in_voxels, int kernel, std::size_t out_level_cells) noexcept {
  const auto k = static_cast<std::size_t>(kernel);
  MapCapacity c;
  c.out_voxels = std::min(in_voxels, out_level_cells);
  c.pairs = std::min(in_voxels * Cube((k + 1) / 2), c.out_voxels * Cube(k));
  return c;
}

MapCapacity TransposedCapacity(std::size_t in_voxels, int kernel, std::size_t out_level_cells) noexcept {
  const auto k = static_cast<std::size_t>(kernel);
  MapCapacity c;
  c.out_voxels = std::min(in_voxels * Cube(k), out_level_cells);
  c.pairs = std::min(in_voxels * Cube(k), c.out_voxels * Cube(k / 2));
  return c;
}

MapCapacity SubmanifoldCapacity(std::size_t voxels, int kernel) noexcept {
  return MapCapacity{voxels, voxels * Cube(static_cast<std::size_t>(kernel))};
}

RulebookBuilder::RulebookBuilder(const GridBounds& bounds, std::int32_t expected_voxels, std::size_t max_pairs)
    : bounds_(bounds) {
  for (int l = 0; l <= kMaxLevel; ++l) index_[l].Reset(bounds_, l, expected_voxels);
  const std::size_t n =
      max_pairs != 0 ? max_pairs : static_cast<std::size_t>(std::max(expected_voxels, 1)) * kMaxKernelVolume;
  cand_k_ = FixedBuffer<std::uint8_t>::Owning(n);
  cand_in_ = FixedBuffer<std::int32_t>::Owning(n);
  cand_out_ = FixedBuffer<std::int32_t>::Owning(n);
  const GridBounds& e = bounds_;
  if (e.bounded() && static_cast<std::int64_t>(e.nx) * e.ny * e.nz <= kMaxDenseCells) {
    const std::size_t cells = static_cast<std::size_t>(e.nx) * static_cast<std::size_t>(e.ny) *
                              static_cast<std::size_t>(e.nz);
    const std::size_t words = (cells + 63) / 64;
    occupancy_ = FixedBuffer<std::uint64_t>::Owning(words + 2);
    const bool fits = occupancy_.Resize(words + 2);
    (void)fits;  // sized above
    std::fill(occupancy_.begin(), occupancy_.end(), std::uint64_t{0});
  }
}

Status RulebookBuilder::CheckRoom(std::size_t pairs, const Rulebook& rb) const noexcept {
  if (pairs > cand_in_.capacity() || pairs > rb.in.capacity() || pairs > rb.out.capacity()) {
    return Status::Error(StatusCode::kBudgetExceeded,
                         "a map of up to {} pairs exceeds the room planned (builder {}, rulebook {})", pairs,
                         cand_in_.capacity(), std::min(rb.in.capacity(), rb.out.capacity()));
  }
  return Status::Ok();
}

// Theory of operation (a builder with a pool, SetPool): the passes whose rows are independent
// run as chunks on the pool, and everything order-dependent stays a serial prefix over chunk
// counts, so every output is the same as without a pool:
//  - validation: each chunk checks its rows and the order against the row before it; on any
//    failure the serial check reruns for the exact (first) error;
//  - strided maps: chunks of inputs count their pairs per offset, a serial prefix gives each chunk
//    its cursor in every offset group, and a second lookup pass writes the pairs in place;
//  - strided offset masks: the bitmap is marked serially, each output's mask is read alone;
//  - transposed k2: chunks are runs of whole x columns; pass 1 counts each chunk's children per
//    offset, a serial prefix over (offset, chunk) gives every chunk its first output row and its
//    cursor in each offset group, and pass 2 walks every chunk from there.
// (Chunking changes only who computes which rows, never a result.)
namespace {
// Chunks for `rows` rows of `cost` lookups each: about 4096 lookups a chunk (a few microseconds),
// none below two chunks' worth (one thread is faster), at most kMaxChunks.
constexpr std::int64_t kChunkWork = 4096;
std::int32_t ChunksFor(std::int32_t rows, std::int64_t cost) noexcept {
  const std::int64_t work = static_cast<std::int64_t>(rows) * cost;
  if (work < 2 * kChunkWork) return 1;
  return static_cast<std::int32_t>(std::min<std::int64_t>(RulebookBuilder::kMaxChunks, work / kChunkWork));
}
// First row of chunk j of `chunks` equal parts of [0, n).
std::int32_t ChunkStart(std::int32_t n, std::int32_t j, std::int32_t chunks) noexcept {
  return static_cast<std::int32_t>(static_cast<std::int64_t>(n) * j / chunks);
}
}  // namespace

Status RulebookBuilder::CheckLevel(const CoordSet& set) const noexcept {
  const std::int32_t n = set.size();
  const std::int32_t chunks = ChunksFor(n, 1);
  if (pool_ == nullptr || pool_->size() == 1 || chunks == 1 || set.level < 0 || set.level > kMaxLevel) {
    return ValidateCoordSet(set, bounds_);
  }
  const GridBounds ext = bounds_.AtLevel(set.level);
  std::atomic<int> bad{0};
  auto check = [&](std::int32_t c, int) noexcept {
    const std::int32_t i0 = ChunkStart(n, c, chunks), i1 = ChunkStart(n, c + 1, chunks);
    const Coord* p = set.coords.data();
    int ok = 1;
    for (std::int32_t i = i0; i < i1; ++i) {
      ok &= static_cast<int>(ext.Contains(p[i])) & static_cast<int>(i == 0 || p[i - 1] < p[i]);
    }
    if (ok == 0) bad.store(1, std::memory_order_relaxed);
  };
  pool_->ForEachChunk(chunks, check);
  return bad.load(std::memory_order_relaxed) != 0 ? ValidateCoordSet(set, bounds_) : Status::Ok();
}

namespace {

// Calls emit(k, i, o) for every pair of the strided map from `in` (level s) to the level s+1 set
// indexed by `find`, input by input (inputs [i0, i1)), offsets of one input in ascending order. Dense: the coarse
// candidates are bounds-checked per axis and looked up by summed per-axis cell offsets.
template <typename Find, typename Emit>
void ForEachStridedPair(const CoordSet& in, std::int32_t i0, std::int32_t i1, int kernel, Find find,
                        Emit&& emit) noexcept {
  int par_d[2][2] = {}, par_n[2] = {};  // offsets per parity of the fine coordinate
  for (int parity = 0; parity < 2; ++parity) par_n[parity] = ParityOffsets(kernel, parity, par_d[parity]);
  const int lo = KernelOffsetMin(kernel);
  const Coord* coords = in.coords.data();
  for (std::int32_t i = i0; i < i1; ++i) {
    const Coord f = coords[i];
    const int* dx = par_d[f.x & 1];
    const int* dy = par_d[f.y & 1];
    const int* dz = par_d[f.z & 1];
    const int nx = par_n[f.x & 1], ny = par_n[f.y & 1], nz = par_n[f.z & 1];
    if constexpr (std::is_same_v<Find, DenseLookup>) {
      // Per axis, the in-range coarse candidates: cell offset and kernel index part.
      std::int32_t ox[2], oy[2], oz[2];
      int kx[2], ky[2], kz[2];
      int mx = 0, my = 0, mz = 0;
      for (int a = 0; a < nx; ++a) {
        // (f - d) is even, so >> 1 is the exact division for negative values too.
        const std::int32_t v = (f.x - dx[a]) >> 1;
        if (static_cast<std::uint32_t>(v) >= static_cast<std::uint32_t>(find.nx)) continue;
        ox[mx] = v * find.ny * find.nz;
        kx[mx++] = (dx[a] - lo) * kernel * kernel;
      }
      for (int b = 0; b < ny; ++b) {
        const std::int32_t v = (f.y - dy[b]) >> 1;
        if (static_cast<std::uint32_t>(v) >= static_cast<std::uint32_t>(find.ny)) continue;
        oy[my] = v * find.nz;
        ky[my++] = (dy[b] - lo) * kernel;
      }
      for (int c = 0; c < nz; ++c) {
        const std::int32_t v = (f.z - dz[c]) >> 1;
        if (static_cast<std::uint32_t>(v) >= static_cast<std::uint32_t>(find.nz)) continue;
        oz[mz] = v;
        kz[mz++] = dz[c] - lo;
      }
      for (int a = 0; a < mx; ++a) {
        for (int b = 0; b < my; ++b) {
          for (int c = 0; c < mz; ++c) {
            const std::int32_t o = find.vol[ox[a] + oy[b] + oz[c]];
            if (o >= 0) emit(kx[a] + ky[b] + kz[c], i, o);
          }
        }
      }
    } else {
      for (int a = 0; a < nx; ++a) {
        for (int b = 0; b < ny; ++b) {
          for (int c = 0; c < nz; ++c) {
            const std::int32_t o = find(Coord{(f.x - dx[a]) >> 1, (f.y - dy[b]) >> 1, (f.z - dz[c]) >> 1});
            if (o >= 0) emit(KernelOffsetIndex(kernel, dx[a], dy[b], dz[c]), i, o);
          }
        }
      }
    }
  }
}

}  // namespace

Status RulebookBuilder::StridedOutputs(const CoordSet& in, int kernel, CoordSet* out) noexcept {
  if (kernel < 2 || kernel > 4) {
    return Status::Error(StatusCode::kInvalidArgument, "strided kernel {} not in 2..4", kernel);
  }
  if (in.level >= kMaxLevel) {
    return Status::Error(StatusCode::kInvalidArgument, "strided map from level {} exceeds level {}",
                         in.level, kMaxLevel);
  }
  VOXTRAV_RETURN_IF_ERROR(CheckLevel(in));
  CoordIndex& oix = index_[in.level + 1];
  oix.BeginUnique();
  for (const Coord& c : in.coords) oix.Add(Coord{c.x >> 1, c.y >> 1, c.z >> 1});
  VOXTRAV_RETURN_IF_ERROR(oix.FinishUnique(&out->coords));
  out->level = in.level + 1;
  return Status::Ok();
}

Status RulebookBuilder::Strided(const CoordSet& in, int kernel, CoordSet* out, Rulebook* rb) noexcept {
  VOXTRAV_RETURN_IF_ERROR(StridedOutputs(in, kernel, out));
  Describe(rb, RulebookKind::kStrided, kernel, in.level, out->level, in.size(), out->size());
  VOXTRAV_RETURN_IF_ERROR(CheckRoom(
      StridedCapacity(in.coords.size(), kernel, out->coords.size()).pairs, *rb));
  const std::int32_t n = in.size();
  // Lookups per input: ceil(k / 2)^3 coarse candidates.
  const std::int64_t per_input = static_cast<std::int64_t>(Cube(static_cast<std::size_t>((kernel + 1) / 2)));
  const std::int32_t chunks = pool_ != nullptr && pool_->size() > 1 ? ChunksFor(n, per_input) : 1;
  if (chunks == 1) {
    // One lookup pass into the candidate scratch, then a lookup-free scatter into the groups.
    counts_.fill(0);
    std::int32_t* cnt = counts_.data();
    std::uint8_t* ck = cand_k_.data();
    std::int32_t* ci = cand_in_.data();
    std::int32_t* co = cand_out_.data();
    std::size_t nc = 0;
    WithLookup(index_[out->level], [&](auto find) {
      ForEachStridedPair(in, 0, n, kernel, find, [&](int k, std::int32_t i, std::int32_t o) {
        ++cnt[k];
        ck[nc] = static_cast<std::uint8_t>(k);
        ci[nc] = i;
        co[nc++] = o;
      });
    });
    ScatterCandidates(rb->kvol, cnt, ck, ci, co, nc, rb);
    return Status::Ok();
  }
  // On the pool: chunks of inputs count their pairs per offset, a serial prefix over (offset,
  // chunk) gives each chunk its cursor in every group, and a second lookup pass writes the pairs
  // there: within a group, chunk after chunk, input after input, as the one-pass order.
  const int kvol = rb->kvol;
  auto first = [&](std::int32_t j) { return ChunkStart(n, j, chunks); };
  auto count = [&](std::int32_t j, int) noexcept {
    std::int32_t* cnt = strided_counts_.data() + static_cast<std::size_t>(j) * kMaxKernelVolume;
    std::fill(cnt, cnt + kvol, 0);
    WithLookup(index_[out->level], [&](auto find) {
      ForEachStridedPair(in, first(j), first(j + 1), kernel, find, [&](int k, std::int32_t, std::int32_t) { ++cnt[k]; });
    });
  };
  pool_->ForEachChunk(chunks, count);
  std::int32_t total = 0;
  for (int k = 0; k < kvol; ++k) {
    rb->offset_begin[static_cast<std::size_t>(k)] = total;
    for (std::int32_t j = 0; j < chunks; ++j) {
      std::int32_t& c = strided_counts_[static_cast<std::size_t>(j) * kMaxKernelVolume + static_cast<std::size_t>(k)];
      const std::int32_t count_jk = c;
      c = total;  // becomes the chunk's fill cursor
      total += count_jk;
    }
  }
  rb->offset_begin[static_cast<std::size_t>(kvol)] = total;
  const bool fits = rb->in.Resize(static_cast<std::size_t>(total)) && rb->out.Resize(static_cast<std::size_t>(total));
  (void)fits;  // checked by CheckRoom
  std::int32_t* rin = rb->in.data();
  std::int32_t* rout = rb->out.data();
  auto fill = [&](std::int32_t j, int) noexcept {
    std::int32_t* cur = strided_counts_.data() + static_cast<std::size_t>(j) * kMaxKernelVolume;
    WithLookup(index_[out->level], [&](auto find) {
      ForEachStridedPair(in, first(j), first(j + 1), kernel, find, [&](int k, std::int32_t i, std::int32_t o) {
        const std::int32_t p = cur[k]++;
        rin[p] = i;
        rout[p] = o;
      });
    });
  };
  pool_->ForEachChunk(chunks, fill);
  return Status::Ok();
}

Status RulebookBuilder::StridedOffsetMasks(const CoordSet& in, int kernel, CoordSet* out,
                                           FixedBuffer<std::uint64_t>* masks) noexcept {
  VOXTRAV_RETURN_IF_ERROR(StridedOutputs(in, kernel, out));
  if (!masks->Resize(out->coords.size())) {
    masks->Clear();
    return Status::Error(StatusCode::kBudgetExceeded, "{} offset masks exceed their capacity of {}",
                         out->coords.size(), masks->capacity());
  }
  std::uint64_t* m = masks->data();
  if (occupancy_.size() == 0) {  // unbounded: from the input side, through the hash index
    std::fill(m, m + out->coords.size(), std::uint64_t{0});
    WithLookup(index_[out->level], [&](auto find) {
      ForEachStridedPair(in, 0, in.size(), kernel, find,
                         [&](int k, std::int32_t, std::int32_t o) { m[o] |= std::uint64_t{1} << k; });
    });
    return Status::Ok();
  }
  // Bounded: from the output side. The input set is marked in the occupancy bitmap (cells in linear
  // order, z fastest), so output o's kernel window 2o + D_k^3 is, for each (dx, dy), `kernel`
  // consecutive bits in z, which land at bits ((dx - m) * k + (dy - m)) * k of its mask.
  const GridBounds fe = bounds_.AtLevel(in.level);
  std::uint64_t* bits = occupancy_.data() + 1;  // words -1 and `words` are zero padding
  auto cell_of = [&](const Coord& c) {
    return (static_cast<std::int64_t>(c.x) * fe.ny + c.y) * fe.nz + c.z;
  };
  for (const Coord& f : in.coords) {
    const std::int64_t cell = cell_of(f);
    bits[cell >> 6] |= std::uint64_t{1} << (cell & 63);
  }
  const int lo = KernelOffsetMin(kernel);
  const Coord* oc = out->coords.data();
  auto rows = [&](std::int32_t o0, std::int32_t o1) noexcept {
    for (std::int32_t o = o0; o < o1; ++o) {
      const Coord c = oc[o];
      const std::int32_t z0 = 2 * c.z + lo;  // the window's lowest fine z (>= -1)
      const int j_lo = std::max(0, -z0), j_hi = std::min(kernel, fe.nz - z0);
      const std::uint64_t zvalid = ((std::uint64_t{1} << j_hi) - 1) & ~((std::uint64_t{1} << j_lo) - 1);
      std::uint64_t mask = 0;
      for (int a = 0; a < kernel; ++a) {
        const std::int32_t fx = 2 * c.x + lo + a;
        if (static_cast<std::uint32_t>(fx) >= static_cast<std::uint32_t>(fe.nx)) continue;
        for (int b = 0; b < kernel; ++b) {
          const std::int32_t fy = 2 * c.y + lo + b;
          if (static_cast<std::uint32_t>(fy) >= static_cast<std::uint32_t>(fe.ny)) continue;
          const std::int64_t base = cell_of(Coord{fx, fy, z0});  // >= -1
          const std::int64_t w = base >> 6;
          const int off = static_cast<int>(base & 63);
          const std::uint64_t v = off == 0 ? bits[w] : (bits[w] >> off) | (bits[w + 1] << (64 - off));
          mask |= (v & zvalid) << ((a * kernel + b) * kernel);
        }
      }
      m[o] = mask;
    }
  };
  const std::int32_t n_out = out->size();
  const std::int32_t chunks = ChunksFor(n_out, static_cast<std::int64_t>(kernel) * kernel);  // words read
  if (pool_ == nullptr || chunks == 1) {
    rows(0, n_out);
  } else {
    auto chunk = [&](std::int32_t c, int) noexcept {
      rows(ChunkStart(n_out, c, chunks), ChunkStart(n_out, c + 1, chunks));
    };
    pool_->ForEachChunk(chunks, chunk);
  }
  for (const Coord& f : in.coords) bits[cell_of(f) >> 6] = 0;
  return Status::Ok();
}

Status RulebookBuilder::Transposed(const CoordSet& in, int kernel, CoordSet* out, Rulebook* rb) noexcept {
  if (kernel != 2 && kernel != 4) {
    return Status::Error(StatusCode::kInvalidArgument, "transposed kernel {} not 2 or 4", kernel);
  }
  if (in.level < 1) {
    return Status::Error(StatusCode::kInvalidArgument, "transposed map needs level >= 1, got {}", in.level);
  }
  VOXTRAV_RETURN_IF_ERROR(CheckLevel(in));
  if (kernel == 2) return TransposedK2(in, out, rb);
  const int lo = KernelOffsetMin(kernel);
  const int hi = lo + kernel;
  CoordIndex& oix = index_[in.level - 1];
  oix.BeginUnique();
  for (const Coord& c : in.coords) {
    for (int dx = lo; dx < hi; ++dx) {
      for (int dy = lo; dy < hi; ++dy) {
        for (int dz = lo; dz < hi; ++dz) oix.Add(Coord{2 * c.x + dx, 2 * c.y + dy, 2 * c.z + dz});
      }
    }
  }
  VOXTRAV_RETURN_IF_ERROR(oix.FinishUnique(&out->coords));
  out->level = in.level - 1;
  Describe(rb, RulebookKind::kTransposed, kernel, in.level, out->level, in.size(), out->size());
  VOXTRAV_RETURN_IF_ERROR(CheckRoom(
      TransposedCapacity(in.coords.size(), kernel, out->coords.size()).pairs, *rb));

  const Coord* coords = in.coords.data();
  const std::int32_t n = in.size();
  counts_.fill(0);
  std::int32_t* cnt = counts_.data();
  std::uint8_t* ck = cand_k_.data();
  std::int32_t* ci = cand_in_.data();
  std::int32_t* co = cand_out_.data();
  std::size_t nc = 0;
  WithLookup(oix, [&](auto find) {
    for (std::int32_t i = 0; i < n; ++i) {
      const Coord c = coords[i];
      int k = 0;
      for (int dx = lo; dx < hi; ++dx) {
        for (int dy = lo; dy < hi; ++dy) {
          for (int dz = lo; dz < hi; ++dz, ++k) {
            const std::int32_t o = find(Coord{2 * c.x + dx, 2 * c.y + dy, 2 * c.z + dz});
            if (o < 0) continue;
            ++cnt[k];
            ck[nc] = static_cast<std::uint8_t>(k);
            ci[nc] = i;
            co[nc++] = o;
          }
        }
      }
    }
  });
  ScatterCandidates(rb->kvol, cnt, ck, ci, co, nc, rb);
  return Status::Ok();
}

Status RulebookBuilder::TransposedK2(const CoordSet& in, CoordSet* out, Rulebook* rb) noexcept {
  const GridBounds ext = bounds_.AtLevel(in.level - 1);
  const Coord* c = in.coords.data();
  const std::int32_t n = in.size();
  // Chunks of whole x columns, cut at the first column boundary at or after n * j / want.
  const std::int32_t want = pool_ != nullptr && pool_->size() > 1 ? ChunksFor(n, 8) : 1;  // 8 children
  std::int32_t* start = chunk_start_.data();
  std::int32_t chunks = 0;
  start[0] = 0;
  for (std::int32_t j = 1; j < want; ++j) {
    std::int32_t cut = ChunkStart(n, j, want);
    if (cut <= start[chunks]) continue;
    while (cut < n && c[cut].x == c[cut - 1].x) ++cut;
    if (cut >= n) break;
    start[++chunks] = cut;
  }
  start[++chunks] = n;
  // Pass 1: each chunk's children inside the extent, per offset (dx, dy, dz) in {0, 1}^3.
  // Both passes count and advance in locals: two chunks' 8 counters share a cache line, and
  // updating them in place from two threads would bounce that line on every child.
  auto count = [&](std::int32_t j, int) noexcept {
    std::int32_t cnt[8] = {};
    for (std::int32_t i = start[j]; i < start[j + 1]; ++i) {
      for (int k = 0; k < 8; ++k) {
        cnt[k] += ext.Contains(Coord{2 * c[i].x + (k >> 2), 2 * c[i].y + ((k >> 1) & 1), 2 * c[i].z + (k & 1)}) ? 1 : 0;
      }
    }
    std::copy(cnt, cnt + 8, chunk_counts_.data() + 8 * j);
  };
  if (chunks == 1) {
    count(0, 0);
  } else {
    pool_->ForEachChunk(chunks, count);
  }
  std::int32_t total = 0;
  for (std::int32_t j = 0; j < chunks; ++j) {
    for (int k = 0; k < 8; ++k) total += chunk_counts_[static_cast<std::size_t>(8 * j + k)];
  }
  const auto size = static_cast<std::size_t>(total);
  if (!out->coords.Resize(size)) {
    out->coords.Clear();
    return Status::Error(StatusCode::kBudgetExceeded, "level-{} set exceeds its capacity of {} coordinates",
                         in.level - 1, out->coords.capacity());
  }
  out->level = in.level - 1;
  Describe(rb, RulebookKind::kTransposed, 2, in.level, out->level, n, total);
  VOXTRAV_RETURN_IF_ERROR(CheckRoom(size, *rb));
  // Serial prefix: each chunk's first output row follows the rows of the chunks before it; offset
  // groups in order, chunks in order within a group, each chunk's counts becoming its cursors.
  chunk_rows_[0] = 0;
  for (std::int32_t j = 0; j < chunks; ++j) {
    std::int32_t rows = 0;
    for (int k = 0; k < 8; ++k) rows += chunk_counts_[static_cast<std::size_t>(8 * j + k)];
    chunk_rows_[static_cast<std::size_t>(j) + 1] = chunk_rows_[static_cast<std::size_t>(j)] + rows;
  }
  std::int32_t begin = 0;
  for (int k = 0; k < 8; ++k) {
    rb->offset_begin[static_cast<std::size_t>(k)] = begin;
    for (std::int32_t j = 0; j < chunks; ++j) {
      std::int32_t& cnt = chunk_counts_[static_cast<std::size_t>(8 * j + k)];
      const std::int32_t count_jk = cnt;
      cnt = begin;
      begin += count_jk;
    }
  }
  rb->offset_begin[8] = total;
  const bool fits = rb->in.Resize(size) && rb->out.Resize(size);
  (void)fits;  // checked by CheckRoom
  // Pass 2, in output order: for each run of inputs sharing x, for dx, for each run sharing (x, y),
  // for dy, each input's children in z. x, then y, then z ascend, so the rows come out sorted and
  // unique, and every offset's pairs ascend in input and output row.
  Coord* oc = out->coords.data();
  std::int32_t* rin = rb->in.data();
  std::int32_t* rout = rb->out.data();
  auto walk = [&](std::int32_t j, int) noexcept {
    std::int32_t cnt[8];
    std::copy(chunk_counts_.data() + 8 * j, chunk_counts_.data() + 8 * j + 8, cnt);
    std::int32_t row = chunk_rows_[static_cast<std::size_t>(j)];
    for (std::int32_t x0 = start[j]; x0 < start[j + 1];) {
      std::int32_t x1 = x0 + 1;
      while (x1 < n && c[x1].x == c[x0].x) ++x1;
      for (int dx = 0; dx < 2; ++dx) {
        for (std::int32_t y0 = x0; y0 < x1;) {
          std::int32_t y1 = y0 + 1;
          while (y1 < x1 && c[y1].y == c[y0].y) ++y1;
          for (int dy = 0; dy < 2; ++dy) {
            for (std::int32_t i = y0; i < y1; ++i) {
              for (int dz = 0; dz < 2; ++dz) {
                const Coord child{2 * c[i].x + dx, 2 * c[i].y + dy, 2 * c[i].z + dz};
                if (!ext.Contains(child)) continue;
                const std::int32_t p = cnt[(dx * 2 + dy) * 2 + dz]++;
                oc[row] = child;
                rin[p] = i;
                rout[p] = row++;
              }
            }
          }
          y0 = y1;
        }
      }
      x0 = x1;
    }
  };
  if (chunks == 1) {
    walk(0, 0);
  } else {
    pool_->ForEachChunk(chunks, walk);
  }
  return Status::Ok();
}

Status RulebookBuilder::Submanifold(const CoordSet& in, int kernel, Rulebook* rb) noexcept {
  if (kernel != 1 && kernel != 3) {
    return Status::Error(StatusCode::kInvalidArgument, "submanifold kernel {} not 1 or 3", kernel);
  }
  VOXTRAV_RETURN_IF_ERROR(CheckLevel(in));
  Describe(rb, RulebookKind::kSubmanifold, kernel, in.level, in.level, in.size(), in.size());
  const std::int32_t n = in.size();
  if (kernel == 1) {
    if (!rb->in.Resize(in.coords.size()) || !rb->out.Resize(in.coords.size())) {
      return Status::Error(StatusCode::kBudgetExceeded, "a 1x1x1 map of {} pairs exceeds the rulebook's {}", n,
                           std::min(rb->in.capacity(), rb->out.capacity()));
    }
    rb->offset_begin[0] = 0;
    rb->offset_begin[1] = n;
    std::int32_t* pin = rb->in.data();
    std::int32_t* pout = rb->out.data();
    const std::int32_t chunks = pool_ != nullptr && pool_->size() > 1 ? ChunksFor(n, 1) : 1;
    auto fill = [&](std::int32_t c, int) noexcept {
      for (std::int32_t i = ChunkStart(n, c, chunks); i < ChunkStart(n, c + 1, chunks); ++i) pin[i] = pout[i] = i;
    };
    if (chunks == 1) {
      fill(0, 0);
    } else {
      pool_->ForEachChunk(chunks, fill);
    }
    return Status::Ok();
  }
  VOXTRAV_RETURN_IF_ERROR(CheckRoom(SubmanifoldCapacity(in.coords.size(), kernel).pairs, *rb));
  CoordIndex& ix = index_[in.level];
  VOXTRAV_RETURN_IF_ERROR(ix.Build(in.coords.data(), n));
  const Coord* coords = in.coords.data();
  counts_.fill(0);
  std::int32_t* cnt = counts_.data();
  std::uint8_t* ck = cand_k_.data();
  std::int32_t* ci = cand_in_.data();
  std::int32_t* co = cand_out_.data();
  std::size_t nc = 0;
  WithLookup(ix, [&](auto find) {
    for (std::int32_t o = 0; o < n; ++o) {
      const Coord c = coords[o];
      int k = 0;
      for (int dx = -1; dx <= 1; ++dx) {
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dz = -1; dz <= 1; ++dz, ++k) {
            const std::int32_t i = find(Coord{c.x + dx, c.y + dy, c.z + dz});
            if (i < 0) continue;
            ++cnt[k];
            ck[nc] = static_cast<std::uint8_t>(k);
            ci[nc] = i;
            co[nc++] = o;
          }
        }
      }
    }
  });
  ScatterCandidates(rb->kvol, cnt, ck, ci, co, nc, rb);
  return Status::Ok();
}

namespace {
// Merge walk of a[i0, i1) and b[j0, j1) (both sorted), writing union rows from `row` on into out
// and the maps (out == nullptr: count only). Returns the number of union rows.
std::int32_t MergeWalk(const Coord* a, std::int32_t i, std::int32_t i1, const Coord* b, std::int32_t j,
                       std::int32_t j1, std::int32_t row, Coord* out, std::int32_t* map_a,
                       std::int32_t* map_b) noexcept {
  const std::int32_t row0 = row;
  while (i < i1 || j < j1) {
    const bool take_a = j == j1 || (i < i1 && !(b[j] < a[i]));
    const bool take_b = i == i1 || (j < j1 && !(a[i] < b[j]));
    if (out != nullptr) {
      out[row] = take_a ? a[i] : b[j];
      if (take_a) map_a[i] = row;
      if (take_b) map_b[j] = row;
    }
    i += take_a ? 1 : 0;
    j += take_b ? 1 : 0;
    ++row;
  }
  return row - row0;
}
}  // namespace

Status UnionCoords(const CoordSet& a, const CoordSet& b, CoordSet* u, FixedBuffer<std::int32_t>* map_a,
                   FixedBuffer<std::int32_t>* map_b, WorkerPool* pool) noexcept {
  if (a.level != b.level) {
    return Status::Error(StatusCode::kInvalidArgument, "union of levels {} and {}", a.level, b.level);
  }
  u->level = a.level;
  u->coords.Clear();
  if (!map_a->Resize(a.coords.size()) || !map_b->Resize(b.coords.size())) {
    return Status::Error(StatusCode::kBudgetExceeded, "union maps of {} and {} rows exceed their capacity",
                         a.coords.size(), b.coords.size());
  }
  const std::int32_t na = a.size(), nb = b.size();
  const Coord* pa = a.coords.data();
  const Coord* pb = b.coords.data();
  auto too_big = [&](std::size_t rows) {
    return Status::Error(StatusCode::kBudgetExceeded, "a union of {} coordinates exceeds its capacity of {}", rows,
                         u->coords.capacity());
  };
  const std::int32_t chunks = pool != nullptr && pool->size() > 1 ? ChunksFor(na + nb, 1) : 1;
  if (chunks == 1) {
    const auto bound = static_cast<std::size_t>(na) + static_cast<std::size_t>(nb);
    if (bound > u->coords.capacity()) {  // the union may still fit: count it first
      const std::int32_t rows = MergeWalk(pa, 0, na, pb, 0, nb, 0, nullptr, nullptr, nullptr);
      if (static_cast<std::size_t>(rows) > u->coords.capacity()) return too_big(static_cast<std::size_t>(rows));
    }
    const std::int32_t rows = MergeWalk(pa, 0, na, pb, 0, nb, 0, u->coords.data(), map_a->data(), map_b->data());
    return u->coords.Resize(static_cast<std::size_t>(rows)) ? Status::Ok() : too_big(static_cast<std::size_t>(rows));
  }
  // On the pool: the larger set is cut into equal row ranges and the other one at the same
  // coordinates (its rows below the range's first coordinate go to earlier chunks, so equal
  // coordinates meet in one chunk); each chunk counts its union rows, a prefix gives its first
  // row, and each chunk writes its rows there: the same set and maps as the one-chunk walk.
  const bool split_a = na >= nb;
  const Coord* ps = split_a ? pa : pb;
  const Coord* pt = split_a ? pb : pa;
  const std::int32_t ns = split_a ? na : nb, nt = split_a ? nb : na;
  std::int32_t s_at[RulebookBuilder::kMaxChunks + 1], t_at[RulebookBuilder::kMaxChunks + 1];
  std::int32_t first[RulebookBuilder::kMaxChunks + 1];
  for (std::int32_t j = 0; j <= chunks; ++j) {
    s_at[j] = ChunkStart(ns, j, chunks);
    t_at[j] = j == 0 ? 0
                     : (j == chunks ? nt
                                    : static_cast<std::int32_t>(std::lower_bound(pt, pt + nt, ps[s_at[j]]) - pt));
  }
  auto range = [&](std::int32_t j, std::int32_t* i0, std::int32_t* i1, std::int32_t* j0, std::int32_t* j1) {
    *i0 = split_a ? s_at[j] : t_at[j];
    *i1 = split_a ? s_at[j + 1] : t_at[j + 1];
    *j0 = split_a ? t_at[j] : s_at[j];
    *j1 = split_a ? t_at[j + 1] : s_at[j + 1];
  };
  auto count = [&](std::int32_t j, int) noexcept {
    std::int32_t i0, i1, j0, j1;
    range(j, &i0, &i1, &j0, &j1);
    first[j + 1] = MergeWalk(pa, i0, i1, pb, j0, j1, 0, nullptr, nullptr, nullptr);
  };
  pool->ForEachChunk(chunks, count);
  first[0] = 0;
  for (std::int32_t j = 0; j < chunks; ++j) first[j + 1] += first[j];
  const auto total = static_cast<std::size_t>(first[chunks]);
  if (!u->coords.Resize(total)) return too_big(total);
  Coord* out = u->coords.data();
  std::int32_t* ma = map_a->data();
  std::int32_t* mb = map_b->data();
  auto write = [&](std::int32_t j, int) noexcept {
    std::int32_t i0, i1, j0, j1;
    range(j, &i0, &i1, &j0, &j1);
    MergeWalk(pa, i0, i1, pb, j0, j1, first[j], out, ma, mb);
  };
  pool->ForEachChunk(chunks, write);
  return Status::Ok();
}

Status PruneCoords(const CoordSet& in, const std::uint8_t* keep, CoordSet* out, FixedBuffer<std::int32_t>* kept,
                   WorkerPool* pool) noexcept {
  if (&in == out) {
    return Status::Error(StatusCode::kInvalidArgument, "prune in place is not supported");
  }
  out->level = in.level;
  out->coords.Clear();
  kept->Clear();
  const std::int32_t n = in.size();
  auto overflow = [&]() {
    out->coords.Clear();
    kept->Clear();
    return Status::Error(StatusCode::kBudgetExceeded, "pruned set exceeds its capacity of {} coordinates",
                         std::min(out->coords.capacity(), kept->capacity()));
  };
  const std::int32_t chunks = pool != nullptr && pool->size() > 1 ? ChunksFor(n, 1) : 1;
  if (chunks == 1) {
    for (std::int32_t i = 0; i < n; ++i) {
      if (keep[i] == 0) continue;
      if (!out->coords.PushBack(in.coords[static_cast<std::size_t>(i)]) || !kept->PushBack(i)) return overflow();
    }
    return Status::Ok();
  }
  // On the pool: each chunk counts its kept rows, a prefix gives its first output row, and each
  // chunk writes its rows there (the same rows in the same order as the loop above).
  std::int32_t first[RulebookBuilder::kMaxChunks + 1];
  auto row0 = [&](std::int32_t j) { return ChunkStart(n, j, chunks); };
  auto count = [&](std::int32_t j, int) noexcept {
    std::int32_t c = 0;
    for (std::int32_t i = row0(j); i < row0(j + 1); ++i) c += keep[i] != 0 ? 1 : 0;
    first[j + 1] = c;
  };
  pool->ForEachChunk(chunks, count);
  first[0] = 0;
  for (std::int32_t j = 0; j < chunks; ++j) first[j + 1] += first[j];
  const auto total = static_cast<std::size_t>(first[chunks]);
  if (!out->coords.Resize(total) || !kept->Resize(total)) return overflow();
  Coord* oc = out->coords.data();
  std::int32_t* rows = kept->data();
  auto write = [&](std::int32_t j, int) noexcept {
    std::int32_t at = first[j];
    for (std::int32_t i = row0(j); i < row0(j + 1); ++i) {
      if (keep[i] == 0) continue;
      oc[at] = in.coords[static_cast<std::size_t>(i)];
      rows[at++] = i;
    }
  };
  pool->ForEachChunk(chunks, write);
  return Status::Ok();
}

}  // namespace voxtrav::kernels

#include "voxtrav/kernels/coords.hpp"

#include <algorithm>

namespace voxtrav::kernels {

namespace {
std::int64_t CellCount(const GridBounds& e) noexcept {
  return static_cast<std::int64_t>(e.nx) * e.ny * e.nz;
}
}  // namespace

GridBounds GridBounds::AtLevel(int level) const noexcept {
  if (!bounded()) return *this;
  const std::int32_t m = (1 << level) - 1;
  return GridBounds{(nx + m) >> level, (ny + m) >> level, (nz + m) >> level};
}

Status ValidateCoordSet(const CoordSet& set, const GridBounds& bounds) noexcept {
  if (set.level < 0 || set.level > kMaxLevel) {
    return Status::Error(StatusCode::kInvalidArgument, "coordinate set level {} outside [0, {}]",
                         set.level, kMaxLevel);
  }
  const GridBounds ext = bounds.AtLevel(set.level);
  for (std::size_t i = 0; i < set.coords.size(); ++i) {
    const Coord& c = set.coords[i];
    if (!ext.Contains(c)) {
      return Status::Error(StatusCode::kOutOfRange, "coordinate {} ({}, {}, {}) outside the level-{} grid",
                           i, c.x, c.y, c.z, set.level);
    }
    if (i > 0 && !(set.coords[i - 1] < c)) {
      return Status::Error(StatusCode::kInvalidArgument, "coordinates not sorted and unique at row {}", i);
    }
  }
  return Status::Ok();
}

CoordSet CoordSet::Owning(int level, std::size_t capacity) {
  CoordSet s;
  s.level = level;
  s.coords = FixedBuffer<Coord>::Owning(capacity);
  return s;
}

CoordSet CoordSet::Copy(int level, const Coord* first, std::size_t n, std::size_t capacity) {
  CoordSet s = Owning(level, std::max(n, capacity));
  const bool fits = s.coords.Assign(first, n);
  (void)fits;  // sized for n above
  return s;
}

namespace {
// A buffer owning `n` elements, all in use and set to `v` (allocates: Reset only).
template <typename T>
FixedBuffer<T> Filled(std::size_t n, T v) {
  FixedBuffer<T> b = FixedBuffer<T>::Owning(n);
  const bool fits = b.Resize(n);
  (void)fits;
  std::fill(b.begin(), b.end(), v);
  return b;
}
}  // namespace

void CoordIndex::Reset(const GridBounds& bounds, int level, std::int32_t expected_voxels) {
  level_ = level;
  ext_ = bounds.AtLevel(level);
  dense_ = ext_.bounded() && CellCount(ext_) <= kMaxDenseCells;
  size_ = 0;
  pending_overflow_ = false;
  volume_ = {};
  marks_ = {};
  cells_ = {};
  keys_ = {};
  values_ = {};
  pending_ = {};
  if (dense_) {
    const auto cells = static_cast<std::size_t>(CellCount(ext_));
    volume_ = Filled<std::int32_t>(cells, -1);
    marks_ = Filled<std::uint64_t>((cells + 63) / 64, 0);
    cells_ = FixedBuffer<std::int32_t>::Owning(cells);
  } else {
    std::uint64_t cap = 64;
    int bits = 6;
    while (cap < 2 * static_cast<std::uint64_t>(std::max(expected_voxels, 1))) {
      cap <<= 1;
      ++bits;
    }
    keys_ = Filled<std::uint64_t>(cap, kEmptyKey);
    values_ = Filled<std::int32_t>(cap, -1);
    hash_mask_ = cap - 1;
    hash_shift_ = 64 - bits;
    pending_ = FixedBuffer<Coord>::Owning(static_cast<std::size_t>(std::max(expected_voxels, 1)) * 8);
  }
}

void CoordIndex::Clear() noexcept {
  if (dense_) {
    for (std::int32_t cell : cells_) volume_[static_cast<std::size_t>(cell)] = -1;
    cells_.Clear();
  } else {
    std::fill(keys_.begin(), keys_.end(), kEmptyKey);
  }
  size_ = 0;
}

void CoordIndex::HashInsert(std::uint64_t key, std::int32_t value) noexcept {
  std::uint64_t h = (key * 0x9E3779B97F4A7C15ull) >> hash_shift_;
  while (keys_[h] != kEmptyKey && keys_[h] != key) h = (h + 1) & hash_mask_;
  keys_[h] = key;
  values_[h] = value;
}

Status CoordIndex::Build(const Coord* coords, std::int32_t n) noexcept {
  Clear();
  // Dense: the cell list holds every cell of the level; hash: at most half the slots are used.
  const std::size_t room = dense_ ? cells_.capacity() : keys_.size() / 2;
  if (n < 0 || static_cast<std::size_t>(n) > room) {
    return Status::Error(StatusCode::kBudgetExceeded, "{} coordinates exceed the index's room for {} at level {}",
                         n, room, level_);
  }
  for (std::int32_t i = 0; i < n; ++i) {
    const Coord& c = coords[i];
    if (!ext_.Contains(c)) {
      Clear();
      return Status::Error(StatusCode::kOutOfRange, "coordinate {} ({}, {}, {}) outside the level-{} grid",
                           i, c.x, c.y, c.z, level_);
    }
    if (dense_) {
      const std::int32_t cell = (c.x * ext_.ny + c.y) * ext_.nz + c.z;
      volume_[static_cast<std::size_t>(cell)] = i;
      const bool listed = cells_.PushBack(cell);
      (void)listed;  // the list has room for every cell
    } else {
      HashInsert(PackKey(c), i);
    }
  }
  size_ = n;
  return Status::Ok();
}

void CoordIndex::BeginUnique() noexcept {
  Clear();
  pending_.Clear();
  pending_overflow_ = false;
}

Status CoordIndex::FinishUnique(FixedBuffer<Coord>* out) noexcept {
  out->Clear();
  if (dense_) {
    const std::int32_t plane = ext_.ny * ext_.nz;
    bool full = false;
    for (std::size_t w = 0; w < marks_.size(); ++w) {
      std::uint64_t bits = marks_[w];
      if (bits == 0) continue;
      marks_[w] = 0;  // cleared even past an overflow, so the next BeginUnique starts clean
      while (bits != 0 && !full) {
        const int b = __builtin_ctzll(bits);
        bits &= bits - 1;
        const auto cell = static_cast<std::int32_t>(w * 64 + static_cast<std::size_t>(b));
        const std::int32_t rem = cell % plane;
        const auto row = static_cast<std::int32_t>(out->size());
        if (!out->PushBack(Coord{cell / plane, rem / ext_.nz, rem % ext_.nz})) {
          full = true;
          break;
        }
        volume_[static_cast<std::size_t>(cell)] = row;
        const bool listed = cells_.PushBack(cell);
        (void)listed;  // the list has room for every cell
      }
    }
    if (full) {
      Clear();
      out->Clear();
      return Status::Error(StatusCode::kBudgetExceeded, "level-{} set exceeds its capacity of {} coordinates",
                           level_, out->capacity());
    }
    size_ = static_cast<std::int32_t>(out->size());
    return Status::Ok();
  }
  if (pending_overflow_) {
    pending_.Clear();
    return Status::Error(StatusCode::kBudgetExceeded, "more than {} candidates at level {}", pending_.capacity(),
                         level_);
  }
  std::sort(pending_.begin(), pending_.end());
  const std::size_t n = static_cast<std::size_t>(std::unique(pending_.begin(), pending_.end()) - pending_.begin());
  const bool fits = out->Assign(pending_.data(), n);
  pending_.Clear();
  if (!fits) {
    return Status::Error(StatusCode::kBudgetExceeded, "level-{} set of {} exceeds its capacity of {} coordinates",
                         level_, n, out->capacity());
  }
  // Every pending coordinate passed Contains() in Add; Build fails only past the hash's room.
  const Status s = Build(out->data(), static_cast<std::int32_t>(n));
  if (!s.ok()) out->Clear();
  return s;
}

}  // namespace voxtrav::kernels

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

void CoordIndex::Reset(const GridBounds& bounds, int level, std::int32_t expected_voxels) {
  level_ = level;
  ext_ = bounds.AtLevel(level);
  dense_ = ext_.bounded() && CellCount(ext_) <= kMaxDenseCells;
  size_ = 0;
  cells_.clear();
  cells_.reserve(static_cast<std::size_t>(expected_voxels));
  if (dense_) {
    const std::int64_t cells = CellCount(ext_);
    volume_.assign(static_cast<std::size_t>(cells), -1);
    marks_.assign(static_cast<std::size_t>((cells + 63) / 64), 0);
    keys_.clear();
    values_.clear();
  } else {
    volume_.clear();
    marks_.clear();
    keys_.clear();
    GrowHash(expected_voxels);
    pending_.reserve(static_cast<std::size_t>(expected_voxels) * 8);
  }
}

void CoordIndex::Clear() noexcept {
  if (dense_) {
    for (std::int32_t cell : cells_) volume_[static_cast<std::size_t>(cell)] = -1;
    cells_.clear();
  } else {
    std::fill(keys_.begin(), keys_.end(), kEmptyKey);
  }
  size_ = 0;
}

void CoordIndex::GrowHash(std::int32_t n) {
  std::uint64_t cap = 64;
  int bits = 6;
  while (cap < 2 * static_cast<std::uint64_t>(n)) {
    cap <<= 1;
    ++bits;
  }
  if (keys_.size() >= cap) return;
  keys_.assign(cap, kEmptyKey);
  values_.assign(cap, -1);
  hash_mask_ = cap - 1;
  hash_shift_ = 64 - bits;
}

void CoordIndex::HashInsert(std::uint64_t key, std::int32_t value) noexcept {
  std::uint64_t h = (key * 0x9E3779B97F4A7C15ull) >> hash_shift_;
  while (keys_[h] != kEmptyKey && keys_[h] != key) h = (h + 1) & hash_mask_;
  keys_[h] = key;
  values_[h] = value;
}

Status CoordIndex::Build(const Coord* coords, std::int32_t n) {
  Clear();
  if (!dense_) GrowHash(n);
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
      cells_.push_back(cell);
    } else {
      HashInsert(PackKey(c), i);
    }
  }
  size_ = n;
  return Status::Ok();
}

void CoordIndex::BeginUnique() {
  Clear();
  pending_.clear();
}

void CoordIndex::FinishUnique(std::vector<Coord>* out) {
  out->clear();
  if (dense_) {
    const std::int32_t plane = ext_.ny * ext_.nz;
    for (std::size_t w = 0; w < marks_.size(); ++w) {
      std::uint64_t bits = marks_[w];
      if (bits == 0) continue;
      marks_[w] = 0;
      while (bits != 0) {
        const int b = __builtin_ctzll(bits);
        bits &= bits - 1;
        const auto cell = static_cast<std::int32_t>(w * 64 + static_cast<std::size_t>(b));
        const std::int32_t rem = cell % plane;
        volume_[static_cast<std::size_t>(cell)] = static_cast<std::int32_t>(out->size());
        cells_.push_back(cell);
        out->push_back(Coord{cell / plane, rem / ext_.nz, rem % ext_.nz});
      }
    }
    size_ = static_cast<std::int32_t>(out->size());
    return;
  }
  std::sort(pending_.begin(), pending_.end());
  pending_.erase(std::unique(pending_.begin(), pending_.end()), pending_.end());
  out->assign(pending_.begin(), pending_.end());
  pending_.clear();
  const Status s = Build(out->data(), static_cast<std::int32_t>(out->size()));
  (void)s;  // every pending coordinate passed Contains() in Add
}

}  // namespace voxtrav::kernels

#include "voxtrav/runtime/map/brick_store.hpp"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <new>

namespace voxtrav::map {

namespace {

constexpr std::uint64_t kHashMultiplier = 0x9E3779B97F4A7C15ull;

inline std::int32_t FloorDiv8(std::int32_t v) noexcept { return v >> kBrickShift; }

void ResetBrick(BrickData* b) noexcept {
  std::fill(std::begin(b->v), std::end(b->v), kUnknownLogOdds);
  std::memset(b->occupied_columns, 0, sizeof(b->occupied_columns));
}

}  // namespace

BrickStore::BrickStore() = default;
BrickStore::~BrickStore() = default;

BrickStore::Sizing BrickStore::SizeFor(std::size_t bytes) noexcept {
  // Each brick needs (at most) 4 hash slots: the capacity is the power of two >= 2x the pool.
  std::size_t pool = bytes / (kBytesPerBrick + 2 * kBytesPerHashSlot);
  std::size_t cap = 1;
  while (cap < 2 * pool) cap <<= 1;
  // Use what the power-of-two rounding left over, keeping cap >= 2 * pool.
  const std::size_t room = bytes - cap * kBytesPerHashSlot;
  pool = std::min(room / kBytesPerBrick, cap / 2);
  return Sizing{pool, cap};
}

Status BrickStore::Plan(const Sizing& sizing, double resolution_m, std::int16_t threshold_q) {
  Release();
  const std::size_t pool = sizing.bricks;
  const std::size_t cap = sizing.hash_capacity;
  try {
    candidates_.reset(new EvictCandidate[pool]());
    bricks_.reset(new BrickData[pool]());
    keys_.reset(new std::uint64_t[pool]());
    stamps_.reset(new std::uint32_t[pool]());
    free_list_.reset(new std::int32_t[pool]());
    hash_keys_.reset(new std::uint64_t[cap]());
    hash_values_.reset(new std::int32_t[cap]());
  } catch (const std::bad_alloc&) {
    Release();
    return Status::Error(StatusCode::kUnavailable, "map plan: out of memory for {} bricks", pool);
  }
  brick_m_ = kBrickEdge * resolution_m;
  threshold_q_ = threshold_q;
  pool_size_ = pool;
  hash_capacity_ = cap;
  hash_shift_ = 64;
  for (std::size_t c = cap; c > 1; c >>= 1) --hash_shift_;
  center_ = Eigen::Vector3d::Zero();
  Clear();
  return Status::Ok();
}

void BrickStore::Release() noexcept {
  pool_size_ = 0;
  free_count_ = 0;
  hash_capacity_ = 0;
  hash_shift_ = 64;
  bricks_.reset();
  keys_.reset();
  stamps_.reset();
  free_list_.reset();
  candidates_.reset();
  hash_keys_.reset();
  hash_values_.reset();
}

void BrickStore::Clear() noexcept {
  for (std::size_t i = 0; i < hash_capacity_; ++i) {
    hash_keys_[i] = kEmptyKey;
    hash_values_[i] = -1;
  }
  for (std::size_t i = 0; i < pool_size_; ++i) {
    keys_[i] = kEmptyKey;
    stamps_[i] = 0;
    // Pop order 0, 1, 2, ...: the stack holds the highest index at the bottom.
    free_list_[i] = static_cast<std::int32_t>(pool_size_ - 1 - i);
    ResetBrick(&bricks_[i]);
  }
  free_count_ = pool_size_;
}

// ---------------------------------------------------------------------------------------------
// Hash and pool.

std::size_t BrickStore::Home(std::uint64_t key) const noexcept {
  return static_cast<std::size_t>((key * kHashMultiplier) >> hash_shift_);
}

std::int32_t BrickStore::Find(std::uint64_t key) const noexcept {
  const std::size_t mask = hash_capacity_ - 1;
  std::size_t i = Home(key);
  for (std::size_t probe = 0; probe < hash_capacity_; ++probe) {
    const std::uint64_t k = hash_keys_[i];
    if (k == key) return hash_values_[i];
    if (k == kEmptyKey) return -1;
    i = (i + 1) & mask;
  }
  return -1;
}

void BrickStore::PrefetchHome(std::uint64_t key) const noexcept {
  const std::size_t home = Home(key);
  __builtin_prefetch(&hash_keys_[home]);
  __builtin_prefetch(&hash_values_[home]);
}

std::int32_t BrickStore::Allocate(std::uint64_t key) noexcept {
  if (free_count_ == 0) return -1;
  const std::int32_t index = free_list_[--free_count_];
  ResetBrick(&bricks_[static_cast<std::size_t>(index)]);
  keys_[static_cast<std::size_t>(index)] = key;
  stamps_[static_cast<std::size_t>(index)] = 0;
  const std::size_t mask = hash_capacity_ - 1;
  std::size_t i = Home(key);
  // The table is at most half full, so an empty slot exists.
  while (hash_keys_[i] != kEmptyKey) i = (i + 1) & mask;
  hash_keys_[i] = key;
  hash_values_[i] = index;
  return index;
}

void BrickStore::Erase(std::int32_t index) noexcept {
  const std::uint64_t key = keys_[static_cast<std::size_t>(index)];
  const std::size_t mask = hash_capacity_ - 1;
  std::size_t i = Home(key);
  for (std::size_t probe = 0; probe < hash_capacity_ && hash_keys_[i] != key; ++probe) {
    i = (i + 1) & mask;
  }
  // Backward-shift deletion: move later entries of the probe run into the hole unless their home
  // slot lies cyclically in (hole, j].
  std::size_t j = i;
  for (std::size_t probe = 0; probe < hash_capacity_; ++probe) {
    j = (j + 1) & mask;
    const std::uint64_t k = hash_keys_[j];
    if (k == kEmptyKey) break;
    const std::size_t home = Home(k);
    const bool stays = i <= j ? (i < home && home <= j) : (i < home || home <= j);
    if (stays) continue;
    hash_keys_[i] = k;
    hash_values_[i] = hash_values_[j];
    i = j;
  }
  hash_keys_[i] = kEmptyKey;
  hash_values_[i] = -1;
  keys_[static_cast<std::size_t>(index)] = kEmptyKey;
  free_list_[free_count_++] = index;
}

std::size_t BrickStore::EvictFarthest(std::size_t wanted, std::uint32_t protect_stamp) noexcept {
  EvictCandidate* cand = candidates_.get();
  std::size_t n = 0;
  for (std::size_t i = 0; i < pool_size_; ++i) {
    if (keys_[i] == kEmptyKey) continue;
    if (protect_stamp != 0 && stamps_[i] == protect_stamp) continue;
    std::int32_t b[3];
    UnpackBrick(keys_[i], b);
    const double dx = (b[0] + 0.5) * brick_m_ - center_.x();
    const double dy = (b[1] + 0.5) * brick_m_ - center_.y();
    const double dz = (b[2] + 0.5) * brick_m_ - center_.z();
    cand[n++] = EvictCandidate{dx * dx + dy * dy + dz * dz, keys_[i], static_cast<std::int32_t>(i)};
  }
  const std::size_t k = std::min(n, wanted);
  if (k == 0) return 0;
  auto farther = [](const EvictCandidate& a, const EvictCandidate& b) {
    return a.d2 != b.d2 ? a.d2 > b.d2 : a.key > b.key;
  };
  if (k < n) std::nth_element(cand, cand + (k - 1), cand + n, farther);
  for (std::size_t i = 0; i < k; ++i) Erase(cand[i].index);
  return k;
}

// ---------------------------------------------------------------------------------------------
// Reader.

const BrickData* BrickStore::Reader::Brick(std::int32_t bx, std::int32_t by,
                                           std::int32_t bz) noexcept {
  const std::uint64_t key = PackBrick(bx, by, bz);
  if (key == last_key_) return last_;
  last_key_ = key;
  last_ = nullptr;
  if (!store_->planned()) return nullptr;
  const std::int32_t i = store_->Find(key);
  if (i >= 0) last_ = &store_->brick(i);
  return last_;
}

std::int16_t BrickStore::Reader::RawLogOdds(const VoxelKey& k) noexcept {
  if (std::abs(k.x) >= kMaxVoxelCoord || std::abs(k.y) >= kMaxVoxelCoord ||
      std::abs(k.z) >= kMaxVoxelCoord) {
    return kUnknownLogOdds;
  }
  const BrickData* b = Brick(FloorDiv8(k.x), FloorDiv8(k.y), FloorDiv8(k.z));
  if (b == nullptr) return kUnknownLogOdds;
  return b->v[(k.x & 7) + 8 * (k.y & 7) + 64 * (k.z & 7)];
}

VoxelState BrickStore::Reader::State(const VoxelKey& k) noexcept {
  const std::int16_t v = RawLogOdds(k);
  if (v == kUnknownLogOdds) return VoxelState::kUnknown;
  return v >= store_->threshold_q_ ? VoxelState::kOccupied : VoxelState::kFree;
}

}  // namespace voxtrav::map

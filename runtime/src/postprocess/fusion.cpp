#include "voxtrav/runtime/postprocess/fusion.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <new>

namespace voxtrav::postprocess {

namespace {

constexpr std::int32_t kKeyLimit = 1 << 20;  // |axis| < 2^20 fits 21 bits

bool PackKey(const VoxelKey& k, std::uint64_t* out) noexcept {
  if (k.x <= -kKeyLimit || k.x >= kKeyLimit || k.y <= -kKeyLimit || k.y >= kKeyLimit ||
      k.z <= -kKeyLimit || k.z >= kKeyLimit) {
    return false;
  }
  const std::uint64_t m = (std::uint64_t{1} << 21) - 1;
  *out = ((static_cast<std::uint64_t>(k.x) & m) << 42) |
         ((static_cast<std::uint64_t>(k.y) & m) << 21) | (static_cast<std::uint64_t>(k.z) & m);
  return true;
}

// splitmix64 finaliser: neighbouring voxels land far apart.
std::uint64_t Mix(std::uint64_t x) noexcept {
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ULL;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

}  // namespace

Status TemporalFusion::Plan(const FusionConfig& config, int channels) {
  const std::size_t cap = config.capacity;
  if (cap < 2 || (cap & (cap - 1)) != 0 || channels < 1) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "fusion: capacity must be a power of two and channels >= 1 ({}, {})", cap,
                         channels);
  }
  try {
    keys_.reset(new std::uint64_t[cap]);
    last_ns_.reset(new std::int64_t[cap]());
    frame_of_.reset(new std::uint32_t[cap]());
    weight_.reset(new float[cap]());
    risk_.reset(new float[cap * static_cast<std::size_t>(channels)]());
  } catch (const std::bad_alloc&) {
    return Status::Error(StatusCode::kUnavailable, "fusion: out of memory for {} voxels", cap);
  }
  config_ = config;
  channels_ = channels;
  mask_ = cap - 1;
  max_age_ns_ = static_cast<std::int64_t>(config.max_age_s * 1e9);
  Reset();
  return Status::Ok();
}

void TemporalFusion::Retune(const FusionConfig& config) noexcept {
  config_.time_constant_s = config.time_constant_s;
  config_.max_weight = config.max_weight;
  config_.max_age_s = config.max_age_s;
  max_age_ns_ = static_cast<std::int64_t>(config.max_age_s * 1e9);
}

void TemporalFusion::Reset() noexcept {
  std::fill(keys_.get(), keys_.get() + mask_ + 1, kEmpty);
  frame_ = 0;
}

void TemporalFusion::Apply(RiskFrame* frame) noexcept {
  last_ = FusionStats{};
  if (frame->channels != channels_) {
    last_.overflow = static_cast<std::uint64_t>(frame->count);
    return;
  }
  const std::int64_t now = frame->pose_ns;
  ++frame_;
  if (frame_ == 0) {  // wrapped after 2^32 frames: no slot may look "seen in this frame"
    std::fill(frame_of_.get(), frame_of_.get() + mask_ + 1, 0u);
    frame_ = 1;
  }
  const double inv_tau_ns = 1.0 / (config_.time_constant_s * 1e9);
  const float max_w = static_cast<float>(config_.max_weight);
  const float max_prior = max_w - 1.0f;
  const std::size_t nc = static_cast<std::size_t>(channels_);
  for (std::int32_t i = 0; i < frame->count; ++i) {
    std::uint64_t key = 0;
    if (!PackKey(frame->keys[i], &key)) {
      ++last_.overflow;
      continue;
    }
    // One bounded pass: the entry if present (live or stale), else the first reusable slot.
    std::size_t slot = mask_ + 1, reuse = mask_ + 1;
    std::size_t h = static_cast<std::size_t>(Mix(key)) & mask_;
    for (int probe = 0; probe < kMaxProbe; ++probe, h = (h + 1) & mask_) {
      if (keys_[h] == key) {
        slot = h;
        break;
      }
      if (keys_[h] == kEmpty) {
        if (reuse > mask_) reuse = h;
        break;  // the key was never inserted further along this chain
      }
      const std::int64_t age = now - last_ns_[h];
      if (reuse > mask_ && (age > max_age_ns_ || age < 0)) reuse = h;
    }
    float w = 0.0f;
    if (slot <= mask_ && frame_of_[slot] == frame_) {
      // The same map voxel sampled by a second window cell of this frame: report the value the
      // first one produced; the filter advances once per frame.
      std::memcpy(&frame->risk[static_cast<std::size_t>(i) * nc], &risk_[slot * nc],
                  nc * sizeof(float));
      ++last_.duplicates;
      continue;
    }
    if (slot <= mask_) {
      const std::int64_t dt = now - last_ns_[slot];
      w = (dt < 0 || dt > max_age_ns_)
              ? 0.0f
              : std::min(max_prior, weight_[slot] * static_cast<float>(std::exp(
                                            -static_cast<double>(dt) * inv_tau_ns)));
    } else if (reuse <= mask_) {
      slot = reuse;
      keys_[slot] = key;
    } else {
      ++last_.overflow;
      continue;
    }
    float* r = &risk_[slot * nc];
    float* out = &frame->risk[static_cast<std::size_t>(i) * nc];
    const float inv = 1.0f / (w + 1.0f);
    for (std::size_t c = 0; c < nc; ++c) {
      r[c] = w > 0.0f ? (w * r[c] + out[c]) * inv : out[c];
      out[c] = r[c];
    }
    weight_[slot] = std::min(w + 1.0f, max_w);
    last_ns_[slot] = now;
    frame_of_[slot] = frame_;
    if (w > 0.0f) {
      ++last_.fused;
    } else {
      ++last_.fresh;
    }
  }
}

}  // namespace voxtrav::postprocess

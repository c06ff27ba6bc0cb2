#include "voxtrav/runtime/input/transform_buffer.hpp"

#include <cmath>
#include <cstring>
#include <new>

namespace voxtrav::input {
namespace {

void Bump(std::atomic<std::uint64_t>* counter) noexcept {
  counter->fetch_add(1, std::memory_order_relaxed);
}

bool ValidName(std::string_view s) noexcept {
  return !s.empty() && s.size() <= TransformBuffer::kMaxFrameName;
}

}  // namespace

const char* TfRejectName(TfReject reason) noexcept {
  switch (reason) {
    case TfReject::kBadName: return "bad_name";
    case TfReject::kNotFinite: return "not_finite";
    case TfReject::kTooFar: return "too_far";
    case TfReject::kZeroQuaternion: return "zero_quaternion";
    case TfReject::kSelfLink: return "self_link";
    case TfReject::kCycle: return "cycle";
    case TfReject::kReparent: return "reparent";
    case TfReject::kKindConflict: return "kind_conflict";
    case TfReject::kFramesFull: return "frames_full";
    case TfReject::kLinksFull: return "links_full";
    case TfReject::kHistory: return "history";
    case TfReject::kInvalidStamp: return "invalid_stamp";
    case TfReject::kCount: break;
  }
  return "unknown";
}

std::uint64_t TransformBufferCounters::TotalRejected() const noexcept {
  std::uint64_t n = 0;
  for (const auto& r : rejected) n += r.load(std::memory_order_relaxed);
  return n;
}

Status TransformBufferConfig::Validate() const noexcept {
  if (max_frames < 2 || max_frames > TransformBuffer::kMaxFrames) {
    return Status::Error(StatusCode::kInvalidArgument, "max_frames must be in 2..{}, got {}",
                         TransformBuffer::kMaxFrames, max_frames);
  }
  if (max_dynamic_links < 1 || max_dynamic_links > max_frames) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "max_dynamic_links must be in 1..max_frames ({}), got {}", max_frames,
                         max_dynamic_links);
  }
  if (history_samples < 2 || history_samples > PoseBuffer::kMaxCapacity) {
    return Status::Error(StatusCode::kInvalidArgument, "buffer_samples must be in 2..{}, got {}",
                         PoseBuffer::kMaxCapacity, history_samples);
  }
  if (max_dynamic_links * history_samples > TransformBuffer::kMaxHistorySamples) {
    return Status::Error(StatusCode::kBudgetExceeded,
                         "max_dynamic_links {} x buffer_samples {} = {} history samples, more "
                         "than the budget of {} ({} MiB)",
                         max_dynamic_links, history_samples, max_dynamic_links * history_samples,
                         TransformBuffer::kMaxHistorySamples,
                         TransformBuffer::kMaxHistorySamples * sizeof(PoseSample) >> 20);
  }
  // Distinct frames needed at Plan: the listed frames and the aliases' frames.
  std::size_t distinct = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (!ValidName(frames[i])) {
      return Status::Error(StatusCode::kInvalidArgument, "frame name '{}' must be 1..{} bytes",
                           std::string_view(frames[i]), TransformBuffer::kMaxFrameName);
    }
    bool seen = false;
    for (std::size_t j = 0; j < i && !seen; ++j) seen = frames[j] == frames[i];
    if (!seen) ++distinct;
  }
  for (std::size_t i = 0; i < aliases.size(); ++i) {
    const std::string& alias = aliases[i].first;
    const std::string& frame = aliases[i].second;
    if (!ValidName(alias) || !ValidName(frame) || alias == frame) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "alias '{}' of '{}': both must be 1..{} bytes and differ",
                           std::string_view(alias), std::string_view(frame),
                           TransformBuffer::kMaxFrameName);
    }
    for (const std::string& f : frames) {
      if (f == alias) {
        return Status::Error(StatusCode::kInvalidArgument,
                             "alias '{}' is also a frame of its own", std::string_view(alias));
      }
    }
    bool seen = false;
    for (std::size_t j = 0; j < aliases.size(); ++j) {
      if (aliases[j].second == alias || (j < i && aliases[j].first == alias)) {
        return Status::Error(StatusCode::kInvalidArgument,
                             "alias '{}' is given twice or is itself aliased",
                             std::string_view(alias));
      }
      if (j < i && aliases[j].second == frame) seen = true;
    }
    for (const std::string& f : frames) seen = seen || f == frame;
    if (!seen) ++distinct;
  }
  if (distinct > max_frames) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "max_frames {} is less than the {} frames named at start", max_frames,
                         distinct);
  }
  return Status::Ok();
}

std::uint64_t TransformBuffer::Hash(std::string_view s) noexcept {
  std::uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a
  for (const char c : s) h = (h ^ static_cast<std::uint8_t>(c)) * 0x100000001b3ULL;
  return h;
}

Status TransformBuffer::Plan(const TransformBufferConfig& config) {
  VOXTRAV_RETURN_IF_ERROR(config.Validate());
  try {
    name_capacity_ = config.max_frames + config.aliases.size();
    names_.reset(new NameEntry[name_capacity_]());
    std::size_t slots = 16;
    while (slots < 2 * name_capacity_) slots *= 2;
    index_.reset(new std::int32_t[slots]);
    index_mask_ = slots - 1;
    frame_capacity_ = config.max_frames;
    frames_.reset(new Frame[frame_capacity_]());
    history_capacity_ = config.max_dynamic_links;
    histories_.reset(new PoseBuffer[history_capacity_]);
    free_histories_.reset(new std::int32_t[history_capacity_]);
  } catch (const std::bad_alloc&) {
    return Status::Error(StatusCode::kUnavailable, "tf buffer: out of memory");
  }
  for (std::size_t i = 0; i <= index_mask_; ++i) index_[i] = -1;
  for (std::size_t h = 0; h < history_capacity_; ++h) {
    VOXTRAV_RETURN_IF_ERROR(histories_[h].Plan(config.history_samples).WithContext("tf buffer"));
    histories_[h].SetLimits(config.max_gap_ns, config.clock_jump_ns);
    // Popped from the top: slot 0 first.
    free_histories_[h] = static_cast<std::int32_t>(history_capacity_ - 1 - h);
  }
  free_count_ = history_capacity_;
  link_horizon_ns_ = config.link_horizon_ns;
  have_newest_ = false;
  newest_dynamic_ns_ = 0;
  name_count_ = 0;
  frame_count_ = 0;
  history_count_ = 0;
  topology_generation_ = 0;
  static_generation_ = 0;
  for (const std::string& f : config.frames) {
    if (Find(f) == kNoFrame) AddFrame(f);
  }
  for (const auto& [alias, frame] : config.aliases) {
    FrameId id = Find(frame);
    if (id == kNoFrame) id = AddFrame(frame);
    AddAlias(alias, id);
  }
  return Status::Ok();
}

void TransformBuffer::IndexName(std::uint32_t name) noexcept {
  const NameEntry& n = names_[name];
  std::size_t slot = Hash(std::string_view(n.text, n.size)) & index_mask_;
  while (index_[slot] != -1) slot = (slot + 1) & index_mask_;  // never full: 2x the names
  index_[slot] = static_cast<std::int32_t>(name);
}

std::int32_t TransformBuffer::FindName(std::string_view s) const noexcept {
  if (!index_ || !ValidName(s)) return -1;
  for (std::size_t slot = Hash(s) & index_mask_;; slot = (slot + 1) & index_mask_) {
    const std::int32_t i = index_[slot];
    if (i == -1) return -1;
    const NameEntry& n = names_[static_cast<std::size_t>(i)];
    if (std::string_view(n.text, n.size) == s) return i;
  }
}

TransformBuffer::FrameId TransformBuffer::AddFrame(std::string_view s) noexcept {
  const auto name = static_cast<std::uint32_t>(name_count_++);
  NameEntry& n = names_[name];
  std::memcpy(n.text, s.data(), s.size());
  n.text[s.size()] = '\0';
  n.size = static_cast<std::uint8_t>(s.size());
  const auto id = static_cast<FrameId>(frame_count_++);
  n.frame = id;
  frames_[static_cast<std::size_t>(id)] = Frame{};
  frames_[static_cast<std::size_t>(id)].name = name;
  IndexName(name);
  counters_.frames.store(frame_count_, std::memory_order_relaxed);
  return id;
}

void TransformBuffer::AddAlias(std::string_view alias, FrameId frame) noexcept {
  const auto name = static_cast<std::uint32_t>(name_count_++);
  NameEntry& n = names_[name];
  std::memcpy(n.text, alias.data(), alias.size());
  n.text[alias.size()] = '\0';
  n.size = static_cast<std::uint8_t>(alias.size());
  n.frame = frame;
  IndexName(name);
}

TransformBuffer::FrameId TransformBuffer::Find(std::string_view name) const noexcept {
  const std::int32_t i = FindName(name);
  return i == -1 ? kNoFrame : names_[static_cast<std::size_t>(i)].frame;
}

std::string_view TransformBuffer::Name(FrameId id) const noexcept {
  const struct NameEntry& n = names_[frames_[static_cast<std::size_t>(id)].name];
  return std::string_view(n.text, n.size);
}

Status TransformBuffer::Reject(TfReject r, Status s, TfReject* reason) noexcept {
  Bump(&counters_.rejected[static_cast<std::size_t>(r)]);
  if (reason != nullptr) *reason = r;
  return s;
}

Status TransformBuffer::Insert(std::string_view parent, std::string_view child, std::int64_t t_ns,
                               const Eigen::Vector3d& translation,
                               const Eigen::Quaterniond& rotation, LinkKind kind,
                               TfReject* reason) noexcept {
  if (kind == LinkKind::kNone || !frames_) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "tf insert: no link kind, or the buffer is not planned");
  }
  if (!ValidName(parent) || !ValidName(child)) {
    return Reject(TfReject::kBadName,
                  Status::Error(StatusCode::kInvalidArgument,
                                "tf '{}' -> '{}': frame names must be 1..{} bytes",
                                parent.substr(0, 32), child.substr(0, 32), kMaxFrameName),
                  reason);
  }
  if (!translation.allFinite() || !rotation.coeffs().allFinite()) {
    return Reject(TfReject::kNotFinite,
                  Status::Error(StatusCode::kInvalidArgument, "tf '{}' -> '{}' is not finite",
                                parent, child),
                  reason);
  }
  if (translation.cwiseAbs().maxCoeff() > kMaxTranslationM) {
    return Reject(TfReject::kTooFar,
                  Status::Error(StatusCode::kInvalidArgument,
                                "tf '{}' -> '{}': translation beyond {} m", parent, child,
                                kMaxTranslationM),
                  reason);
  }
  const double norm = rotation.norm();
  if (!std::isfinite(norm)) {
    return Reject(TfReject::kNotFinite,
                  Status::Error(StatusCode::kInvalidArgument,
                                "tf '{}' -> '{}': the rotation's norm overflows", parent, child),
                  reason);
  }
  if (!(norm >= PoseBuffer::kMinQuaternionNorm)) {
    return Reject(TfReject::kZeroQuaternion,
                  Status::Error(StatusCode::kInvalidArgument,
                                "tf '{}' -> '{}' has a zero rotation quaternion (norm {})", parent,
                                child, norm),
                  reason);
  }
  FrameId p = Find(parent);
  FrameId c = Find(child);
  if ((p != kNoFrame && p == c) || (p == kNoFrame && c == kNoFrame && parent == child)) {
    return Reject(TfReject::kSelfLink,
                  Status::Error(StatusCode::kInvalidArgument,
                                "tf '{}' -> '{}': parent and child are the same frame", parent,
                                child),
                  reason);
  }
  const std::size_t needed = (p == kNoFrame ? 1u : 0u) + (c == kNoFrame ? 1u : 0u);
  if (frame_count_ + needed > frame_capacity_ || name_count_ + needed > name_capacity_) {
    return Reject(TfReject::kFramesFull,
                  Status::Error(StatusCode::kBudgetExceeded,
                                "tf '{}' -> '{}': the frame table is full ({} frames)", parent,
                                child, frame_capacity_),
                  reason);
  }
  const bool new_link = c == kNoFrame || frames_[static_cast<std::size_t>(c)].parent == kNoFrame;
  if (new_link && kind == LinkKind::kDynamic && free_count_ == 0) (void)ReclaimStaleLinks();
  if (new_link && kind == LinkKind::kDynamic && free_count_ == 0) {
    return Reject(TfReject::kLinksFull,
                  Status::Error(StatusCode::kBudgetExceeded,
                                "tf '{}' -> '{}': no room for another /tf link ({} links)", parent,
                                child, history_capacity_),
                  reason);
  }
  if (new_link && c != kNoFrame && p != kNoFrame) {
    for (FrameId f = p; f != kNoFrame; f = frames_[static_cast<std::size_t>(f)].parent) {
      if (f == c) {
        return Reject(TfReject::kCycle,
                      Status::Error(StatusCode::kInvalidArgument,
                                    "tf '{}' -> '{}' would close a cycle ('{}' is an ancestor of "
                                    "'{}')",
                                    parent, child, child, parent),
                      reason);
      }
    }
  }
  if (!new_link) {
    const Frame& cf = frames_[static_cast<std::size_t>(c)];
    if (cf.parent != p) {
      return Reject(TfReject::kReparent,
                    Status::Error(StatusCode::kInvalidArgument,
                                  "tf '{}' -> '{}': '{}' already has the parent '{}'", parent,
                                  child, child, Name(cf.parent)),
                    reason);
    }
    if (cf.kind != kind) {
      return Reject(TfReject::kKindConflict,
                    Status::Error(StatusCode::kInvalidArgument,
                                  "tf '{}' -> '{}' arrived on {} but the link is {}", parent, child,
                                  kind == LinkKind::kStatic ? "/tf_static" : "/tf",
                                  cf.kind == LinkKind::kStatic ? "static" : "dynamic"),
                    reason);
    }
  }
  if (p == kNoFrame) p = AddFrame(parent);
  if (c == kNoFrame) c = AddFrame(child);
  Frame& cf = frames_[static_cast<std::size_t>(c)];
  if (new_link) {
    cf.parent = p;
    cf.kind = kind;
    if (kind == LinkKind::kDynamic) {
      cf.history = free_histories_[--free_count_];
      histories_[static_cast<std::size_t>(cf.history)].Clear();  // a reclaimed slot's old samples
      history_count_ = history_capacity_ - free_count_;
      counters_.dynamic_links.store(history_count_, std::memory_order_relaxed);
    } else {
      Bump(&counters_.static_links);
    }
    ++topology_generation_;
  }
  if (kind == LinkKind::kStatic) {
    RigidTransform T;
    T.rotation.coeffs() = rotation.coeffs() / norm;
    T.translation = translation;
    if (new_link || T.rotation.coeffs() != cf.T_parent.rotation.coeffs() ||
        T.translation != cf.T_parent.translation) {
      cf.T_parent = T;
      ++static_generation_;
    }
    Bump(&counters_.accepted_static);
    return Status::Ok();
  }
  const Status s =
      histories_[static_cast<std::size_t>(cf.history)].Insert(t_ns, translation, rotation);
  if (!s.ok()) return Reject(TfReject::kHistory, s.WithContext("tf"), reason);
  // The latest accepted time, not the largest: after a clock jump back the horizon follows the
  // new clock (links not yet seen on it are newer than it, never stale).
  newest_dynamic_ns_ = t_ns;
  have_newest_ = true;
  Bump(&counters_.accepted_dynamic);
  return Status::Ok();
}

std::size_t TransformBuffer::ReclaimStaleLinks() noexcept {
  if (link_horizon_ns_ <= 0 || !have_newest_) return 0;
  std::size_t reclaimed = 0;
  for (std::size_t i = 0; i < frame_count_; ++i) {
    Frame& f = frames_[i];
    if (f.kind != LinkKind::kDynamic) continue;
    const PoseBuffer& h = histories_[static_cast<std::size_t>(f.history)];
    const bool stale =
        h.empty() || (h.newest_ns() < newest_dynamic_ns_ &&
                      static_cast<std::uint64_t>(newest_dynamic_ns_) -
                              static_cast<std::uint64_t>(h.newest_ns()) >
                          static_cast<std::uint64_t>(link_horizon_ns_));
    if (!stale) continue;
    free_histories_[free_count_++] = f.history;
    f.parent = kNoFrame;
    f.kind = LinkKind::kNone;
    f.history = -1;
    ++reclaimed;
  }
  if (reclaimed != 0) {
    history_count_ = history_capacity_ - free_count_;
    counters_.dynamic_links.store(history_count_, std::memory_order_relaxed);
    counters_.reclaimed_links.fetch_add(reclaimed, std::memory_order_relaxed);
    ++topology_generation_;
  }
  return reclaimed;
}

std::size_t TransformBuffer::Depth(FrameId f) const noexcept {
  std::size_t d = 0;
  for (FrameId x = frames_[static_cast<std::size_t>(f)].parent; x != kNoFrame;
       x = frames_[static_cast<std::size_t>(x)].parent) {
    ++d;
  }
  return d;
}

TransformBuffer::FrameId TransformBuffer::Top(FrameId a, FrameId b) const noexcept {
  std::size_t da = Depth(a), db = Depth(b);
  for (; da > db; --da) a = frames_[static_cast<std::size_t>(a)].parent;
  for (; db > da; --db) b = frames_[static_cast<std::size_t>(b)].parent;
  while (a != b) {
    a = frames_[static_cast<std::size_t>(a)].parent;
    b = frames_[static_cast<std::size_t>(b)].parent;
    if (a == kNoFrame || b == kNoFrame) return kNoFrame;
  }
  return a;
}

TfLookup TransformBuffer::ChainUp(FrameId f, FrameId ancestor, std::int64_t t_ns,
                                  bool static_only, RigidTransform* out, bool* all_static,
                                  FrameId* failed) const noexcept {
  RigidTransform T;  // T_x_f for the current x, starting at x = f (identity)
  bool first = true;
  for (FrameId x = f; x != ancestor; x = frames_[static_cast<std::size_t>(x)].parent) {
    const Frame& fr = frames_[static_cast<std::size_t>(x)];
    RigidTransform link;  // T_parent_x
    if (fr.kind == LinkKind::kStatic) {
      link = fr.T_parent;
    } else {
      *failed = x;
      if (static_only) return TfLookup::kNotRigid;
      PoseSample s;
      if (histories_[static_cast<std::size_t>(fr.history)].TryQuerySample(t_ns, &s) !=
          PoseQuery::kOk) {
        return TfLookup::kNoSample;
      }
      link.rotation = s.orientation;
      link.translation = s.position;
      *all_static = false;
    }
    T = first ? link : link * T;
    first = false;
  }
  *out = T;
  return TfLookup::kOk;
}

TfLookup TransformBuffer::Compose(FrameId target, FrameId source, std::int64_t t_ns,
                                  bool static_only, RigidTransform* out, bool* all_static,
                                  FrameId* failed) const noexcept {
  const auto n = static_cast<FrameId>(frame_count_);
  if (target < 0 || source < 0 || target >= n || source >= n) return TfLookup::kNotFound;
  bool st = true;
  RigidTransform result;
  if (target != source) {
    const FrameId top = Top(target, source);
    if (top == kNoFrame) return TfLookup::kNotFound;
    RigidTransform T_top_source, T_top_target;
    TfLookup r = ChainUp(source, top, t_ns, static_only, &T_top_source, &st, failed);
    if (r == TfLookup::kOk) r = ChainUp(target, top, t_ns, static_only, &T_top_target, &st, failed);
    if (r != TfLookup::kOk) return r;
    result = target == top ? T_top_source : T_top_target.Inverse() * T_top_source;
  }
  *out = result;
  if (all_static != nullptr) *all_static = st;
  return TfLookup::kOk;
}

Status TransformBuffer::ComposeStatus(FrameId target, FrameId source, std::int64_t t_ns,
                                      bool static_only, RigidTransform* out,
                                      bool* all_static) const noexcept {
  const char* what = static_only ? "tf static lookup" : "tf lookup";
  FrameId failed = kNoFrame;
  switch (Compose(target, source, t_ns, static_only, out, all_static, &failed)) {
    case TfLookup::kOk: return Status::Ok();
    case TfLookup::kNotFound: {
      const auto n = static_cast<FrameId>(frame_count_);
      if (target < 0 || source < 0 || target >= n || source >= n) {
        return Status::Error(StatusCode::kNotFound, "{}: frame id {} or {} is not a frame", what,
                             target, source);
      }
      return Status::Error(StatusCode::kNotFound, "{}: '{}' and '{}' are not connected", what,
                           Name(target), Name(source));
    }
    case TfLookup::kNotRigid: {
      const Frame& fr = frames_[static_cast<std::size_t>(failed)];
      return Status::Error(StatusCode::kUnsupported, "{}: '{}' -> '{}' is a /tf link (not rigid)",
                           what, Name(fr.parent), Name(failed));
    }
    case TfLookup::kNoSample: break;
  }
  // The history's own reason (its span or gap), queried again only to format it.
  const Frame& fr = frames_[static_cast<std::size_t>(failed)];
  PoseSample s;
  const Status q = histories_[static_cast<std::size_t>(fr.history)].QuerySample(t_ns, &s);
  return Status::Error(StatusCode::kOutOfRange, "{}: '{}' -> '{}': {}", what, Name(fr.parent),
                       Name(failed), q.message());
}

Status TransformBuffer::Lookup(FrameId target, FrameId source, std::int64_t t_ns,
                               RigidTransform* out, bool* all_static) const noexcept {
  return ComposeStatus(target, source, t_ns, false, out, all_static);
}

Status TransformBuffer::LookupStatic(FrameId target, FrameId source,
                                     RigidTransform* out) const noexcept {
  return ComposeStatus(target, source, 0, true, out, nullptr);
}

TfLookup TransformBuffer::TryLookup(FrameId target, FrameId source, std::int64_t t_ns,
                                    RigidTransform* out, bool* all_static) const noexcept {
  FrameId failed = kNoFrame;
  return Compose(target, source, t_ns, false, out, all_static, &failed);
}

TfLookup TransformBuffer::TryLookupStatic(FrameId target, FrameId source,
                                          RigidTransform* out) const noexcept {
  FrameId failed = kNoFrame;
  return Compose(target, source, 0, true, out, nullptr, &failed);
}

bool TransformBuffer::OnPath(FrameId a, FrameId b, FrameId x, bool* x_is_top) const noexcept {
  const auto n = static_cast<FrameId>(frame_count_);
  if (a < 0 || b < 0 || x < 0 || a >= n || b >= n || x >= n) return false;
  const FrameId top = Top(a, b);
  if (top == kNoFrame) return false;
  if (x_is_top != nullptr) *x_is_top = x == top;
  if (x == top) return true;
  for (FrameId start : {a, b}) {
    for (FrameId f = start; f != top; f = frames_[static_cast<std::size_t>(f)].parent) {
      if (f == x) return true;
    }
  }
  return false;
}

bool TransformBuffer::Connected(FrameId a, FrameId b) const noexcept {
  const auto n = static_cast<FrameId>(frame_count_);
  if (a < 0 || b < 0 || a >= n || b >= n) return false;
  return Top(a, b) != kNoFrame;
}

}  // namespace voxtrav::input

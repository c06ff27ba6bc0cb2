// TransformBuffer: a bounded TF tree (ROS 2 /tf and /tf_static) that composes chains of transforms
// with time interpolation, planned once and never allocating afterwards.
//
// Frames: T_a_b maps points in frame b into frame a (p_a = T_a_b * p_b); its translation is b's
// origin in a (metres), its rotation turns b's axes into a's. A TF transform with
// header.frame_id = parent and child_frame_id = child is T_parent_child. Times are int64 ns on the
// clock of the message stamps.
//
// Theory of operation
//   - Frames are interned by name into a fixed table (config.max_frames, names up to
//     kMaxFrameName bytes, an open-addressing hash index over fixed storage). Aliases (config)
//     are extra names of an existing frame, e.g. "base_link" for "base": a transform or lookup
//     naming an alias means the frame itself. Names given at Plan (config.frames, the daemon's
//     odom, base and sensor frames) are interned first, so their ids are stable from the start.
//   - The tree is stored child -> parent: each frame has at most one link, to its parent, fixed by
//     the first transform that names it as child. A link is static (from /tf_static: one
//     transform, the latest replaces it, time is ignored) or dynamic (from /tf: a time-ordered
//     history, a PoseBuffer of config.history_samples samples per link from a pool of
//     config.max_dynamic_links; the oldest sample is evicted when full, gaps and clock jumps as
//     PoseBuffer::SetLimits). A link's kind is fixed by its first transform too.
//   - Horizon: the buffer's newest /tf time is the latest sample time any dynamic link accepted.
//     A dynamic link whose newest sample is older than that by more than config.link_horizon_ns
//     (a publisher that stopped) can no longer serve a lookup at a current time: when a new
//     dynamic link finds the pool empty, such links are reclaimed first (the child frame loses its
//     parent, its history slot goes back to the pool; counted in reclaimed_links) and the new link
//     takes a slot. Frames are never reclaimed. A reclaimed link that is published again is
//     created anew by its next transform.
//   - Bounded capacity, drop and count: a transform needing a new frame when the table is full,
//     or a new dynamic link when the pool is empty, is dropped and counted; so is every other bad
//     transform (names empty or too long, non-finite values, a translation beyond 1e9 m, a zero
//     quaternion, parent == child
//     (aliases included), a link that would close a cycle, a second parent for a frame, /tf for a
//     static link or /tf_static for a dynamic one, a sample the link's history refuses).
//   - Lookup(target, source, t) walks both frames up to their lowest common ancestor (at most
//     max_frames steps each: the tree has no cycle by construction) and composes
//     T_target_source = T_lca_target^-1 * T_lca_source, each link at t: static links as stored,
//     dynamic ones interpolated by their PoseBuffer (position linear, rotation slerp; exact at a
//     sample's time). Composition is done on (unit quaternion, translation) pairs, so links that
//     are identities or pure translations / pure rotations compose without rounding.
//   - LookupStatic() uses static links only (a rigid mount, e.g. T_base_sensor from /tf_static)
//     and refuses a chain with a dynamic link.
//   - TryLookup() / TryLookupStatic() are the same lookups without a reason text (a TfLookup
//     instead of a formatted Status), for per-point lookups on the Run path.
//   - Generations: topology_generation() changes when a link is created or reclaimed,
//     static_generation()
//     when a static link is created or changes value, so callers re-resolve cached results only
//     then.
//
// Load -> Plan -> Run: Plan() validates the configuration (the histories' total size against
// kMaxHistorySamples) and allocates everything (frame table, hash index, the dynamic links'
// histories); Insert, Find, Lookup, TryLookup, LookupStatic, OnPath and Connected never allocate,
// lock or throw, and run in O(max_frames) (a lookup adds O(log history_samples) per dynamic link
// on the chain; an Insert that reclaims stale links O(max_frames) once).
// Thread-safety: NOT thread-safe. One owner thread calls every method (in the daemon: the
// assemble thread, which drains the /tf and /tf_static rings into it); counters() may be read
// from any thread (relaxed atomics).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/input/pose_buffer.hpp"

namespace voxtrav::input {

enum class LinkKind : std::uint8_t {
  kNone = 0,  // a frame without a parent (a root, or not linked yet)
  kStatic,    // /tf_static: one transform, latest wins, valid at every time
  kDynamic,   // /tf: a time-ordered, interpolated history
};

// A rigid transform T_a_b as (unit rotation, translation in metres).
struct RigidTransform {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  // a <- b
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();          // b's origin in a

  // (a * b) = T_x_a * T_a_b = T_x_b. Never allocates.
  RigidTransform operator*(const RigidTransform& b) const noexcept {
    RigidTransform r;
    r.rotation = rotation * b.rotation;
    r.translation = translation + rotation * b.translation;
    return r;
  }
  RigidTransform Inverse() const noexcept {
    RigidTransform r;
    r.rotation = rotation.conjugate();
    r.translation = -(r.rotation * translation);
    return r;
  }
  Eigen::Isometry3d ToIsometry() const noexcept {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = rotation.toRotationMatrix();
    T.translation() = translation;
    return T;
  }
};

// Why a transform was dropped. Values index TransformBufferCounters::rejected; names are stable.
enum class TfReject : std::uint8_t {
  kBadName = 0,       // empty, or longer than TransformBuffer::kMaxFrameName
  kNotFinite,         // NaN/Inf in translation or rotation (or a rotation norm that overflows)
  kTooFar,            // a translation component beyond TransformBuffer::kMaxTranslationM
  kZeroQuaternion,    // rotation norm below PoseBuffer::kMinQuaternionNorm
  kSelfLink,          // parent and child are the same frame (after aliases)
  kCycle,             // the link would make the child its own ancestor
  kReparent,          // the child already has another parent
  kKindConflict,      // /tf for a static link, or /tf_static for a dynamic one
  kFramesFull,        // no room for a new frame (config.max_frames)
  kLinksFull,         // no room for a new dynamic link (config.max_dynamic_links)
  kHistory,           // the dynamic link's history refused the sample (out of order, stale)
  kInvalidStamp,      // stamp nanosec >= 1e9 (counted by the decoder, tf_decoder.hpp)
  kCount              // number of reasons; not a reason
};
constexpr std::size_t kTfRejectCount = static_cast<std::size_t>(TfReject::kCount);
// Stable lowercase name, e.g. "frames_full". Never null.
const char* TfRejectName(TfReject reason) noexcept;

// Result of TryLookup / TryLookupStatic (Lookup's errors without their reason text).
enum class TfLookup : std::uint8_t {
  kOk = 0,
  kNotFound,  // an id is not a frame, or the frames are not connected
  kNotRigid,  // static lookup: a dynamic link is on the chain
  kNoSample,  // a dynamic link on the chain has no sample bracketing the time (or it is in a gap)
};

// Counters since Plan; relaxed atomics, readable from any thread.
struct TransformBufferCounters {
  std::array<std::atomic<std::uint64_t>, kTfRejectCount> rejected{};
  std::atomic<std::uint64_t> accepted_static{0};   // /tf_static transforms stored
  std::atomic<std::uint64_t> accepted_dynamic{0};  // /tf samples stored
  std::atomic<std::uint64_t> frames{0};            // frames known (Plan's names included)
  std::atomic<std::uint64_t> static_links{0};
  std::atomic<std::uint64_t> dynamic_links{0};   // dynamic links in use
  std::atomic<std::uint64_t> reclaimed_links{0};  // stale dynamic links reclaimed (see Horizon)

  std::uint64_t Rejected(TfReject r) const noexcept {
    return rejected[static_cast<std::size_t>(r)].load(std::memory_order_relaxed);
  }
  std::uint64_t TotalRejected() const noexcept;
};

struct TransformBufferConfig {
  std::size_t max_frames = 64;         // frames in the table, 2 .. kMaxFrames
  std::size_t max_dynamic_links = 16;  // links with a /tf history, 1 .. max_frames
  std::size_t history_samples = 1024;  // samples per dynamic link, 2 .. PoseBuffer::kMaxCapacity
  std::int64_t max_gap_ns = 0;         // per dynamic link (PoseBuffer::SetLimits); <= 0: off
  std::int64_t clock_jump_ns = 0;      // per dynamic link (PoseBuffer::SetLimits); <= 0: off
  // A dynamic link this much older than the newest /tf time is reclaimable (header comment); ns,
  // <= 0: links are never reclaimed.
  std::int64_t link_horizon_ns = 0;
  // Frames interned at Plan (ids stable from the start), e.g. odom, base, the sensor frames.
  std::vector<std::string> frames;
  // {alias, frame}: `alias` names `frame` (which is interned at Plan if not listed in frames).
  std::vector<std::pair<std::string, std::string>> aliases;

  // kInvalidArgument naming the bad setting (sizes, names, an alias of itself, an alias that is
  // also a frame, a name given twice as alias); kBudgetExceeded when max_dynamic_links x
  // history_samples exceeds TransformBuffer::kMaxHistorySamples. Does not allocate.
  Status Validate() const noexcept;
};

class TransformBuffer {
 public:
  using FrameId = std::int32_t;
  static constexpr FrameId kNoFrame = -1;
  static constexpr std::size_t kMaxFrameName = 127;  // bytes, as PointBuffer::kMaxFrameId
  static constexpr std::size_t kMaxFrames = 4096;
  // Largest translation component accepted (metres): a chain of kMaxFrames links stays finite.
  static constexpr double kMaxTranslationM = 1e9;
  // Budget of all dynamic links' histories together (max_dynamic_links x history_samples):
  // 2^21 samples of sizeof(PoseSample) = 64 bytes, 128 MiB.
  static constexpr std::size_t kMaxHistorySamples = std::size_t{1} << 21;

  TransformBuffer() = default;
  TransformBuffer(const TransformBuffer&) = delete;
  TransformBuffer& operator=(const TransformBuffer&) = delete;

  // Plan: validates `config` and allocates everything; the buffer starts with config.frames and
  // the aliases' frames interned and no links. kUnavailable (never an exception) when the memory
  // is not there. Allocates.
  Status Plan(const TransformBufferConfig& config);

  // Stores T_parent_child (rotation need not be normalised; it is normalised here) as a `kind`
  // link at t_ns (ignored for kStatic). Drops and counts (see TfReject) with kInvalidArgument or
  // kBudgetExceeded (frames or links full, after reclaiming stale links) otherwise; *reason (if
  // not null) is set then. Never allocates.
  Status Insert(std::string_view parent, std::string_view child, std::int64_t t_ns,
                const Eigen::Vector3d& translation, const Eigen::Quaterniond& rotation,
                LinkKind kind, TfReject* reason = nullptr) noexcept;

  // The frame a name (or alias) denotes; kNoFrame if unknown. Never allocates.
  FrameId Find(std::string_view name) const noexcept;
  // The frame's own (canonical) name. Precondition: 0 <= id < frame_count().
  std::string_view Name(FrameId id) const noexcept;
  std::size_t frame_count() const noexcept { return frame_count_; }
  // The frame's parent (kNoFrame for a root) and the kind of its link to it.
  FrameId Parent(FrameId id) const noexcept { return frames_[static_cast<std::size_t>(id)].parent; }
  LinkKind Kind(FrameId id) const noexcept { return frames_[static_cast<std::size_t>(id)].kind; }

  // T_target_source at t_ns composed along the tree. kNotFound when either id is not a frame or
  // the frames are not connected; kOutOfRange naming the link when a dynamic link on the chain
  // has no sample bracketing t_ns (or t_ns falls in a gap); *out untouched on error.
  // *all_static (if not null): whether every link on the chain is static (the result is then the
  // same at every time). Never allocates.
  Status Lookup(FrameId target, FrameId source, std::int64_t t_ns, RigidTransform* out,
                bool* all_static = nullptr) const noexcept;
  // The same through static links only: kUnsupported naming the first dynamic link on the chain.
  Status LookupStatic(FrameId target, FrameId source, RigidTransform* out) const noexcept;
  // Lookup / LookupStatic without the reason text: the same transform (bit for bit) and the same
  // failures as a TfLookup (kNotFound, kNoSample; kNotRigid for TryLookupStatic); nothing is
  // formatted. *out untouched unless kOk. Never allocates.
  TfLookup TryLookup(FrameId target, FrameId source, std::int64_t t_ns, RigidTransform* out,
                     bool* all_static = nullptr) const noexcept;
  TfLookup TryLookupStatic(FrameId target, FrameId source, RigidTransform* out) const noexcept;

  // Whether frame x lies on the tree path between a and b (a and b included); *x_is_top (if not
  // null) is set to whether x is their lowest common ancestor (x's own link is then not on the
  // path). False when a and b are not connected. Never allocates.
  bool OnPath(FrameId a, FrameId b, FrameId x, bool* x_is_top = nullptr) const noexcept;
  bool Connected(FrameId a, FrameId b) const noexcept;

  std::uint64_t topology_generation() const noexcept { return topology_generation_; }
  std::uint64_t static_generation() const noexcept { return static_generation_; }
  const TransformBufferCounters& counters() const noexcept { return counters_; }
  // For the message decoder, which rejects bad stamps before Insert.
  void CountInvalidStamp() noexcept {
    counters_.rejected[static_cast<std::size_t>(TfReject::kInvalidStamp)].fetch_add(
        1, std::memory_order_relaxed);
  }

 private:
  struct NameEntry {
    char text[kMaxFrameName + 1] = {};
    std::uint8_t size = 0;
    FrameId frame = kNoFrame;
  };
  struct Frame {
    FrameId parent = kNoFrame;
    LinkKind kind = LinkKind::kNone;
    std::int32_t history = -1;   // index into histories_ (kDynamic)
    RigidTransform T_parent;     // kStatic: T_parent_this
    std::uint32_t name = 0;      // index into names_ of its canonical name
  };

  static std::uint64_t Hash(std::string_view s) noexcept;
  std::int32_t FindName(std::string_view s) const noexcept;       // index into names_ or -1
  FrameId AddFrame(std::string_view s) noexcept;                  // precondition: room, not known
  void AddAlias(std::string_view alias, FrameId frame) noexcept;  // precondition: room, new
  void IndexName(std::uint32_t name) noexcept;
  std::size_t Depth(FrameId f) const noexcept;
  FrameId Top(FrameId a, FrameId b) const noexcept;  // lowest common ancestor or kNoFrame
  // T_ancestor_f at t along f's parent links; not kOk (and *failed = the child frame of the link)
  // when a dynamic link has no sample there (kNoSample), or (static_only) is dynamic (kNotRigid).
  TfLookup ChainUp(FrameId f, FrameId ancestor, std::int64_t t_ns, bool static_only,
                   RigidTransform* out, bool* all_static, FrameId* failed) const noexcept;
  // T_target_source (TryLookup's work); *failed as ChainUp's.
  TfLookup Compose(FrameId target, FrameId source, std::int64_t t_ns, bool static_only,
                   RigidTransform* out, bool* all_static, FrameId* failed) const noexcept;
  // Lookup / LookupStatic: Compose, and the failure's reason formatted.
  Status ComposeStatus(FrameId target, FrameId source, std::int64_t t_ns, bool static_only,
                       RigidTransform* out, bool* all_static) const noexcept;
  // Frees the history slots of the dynamic links older than the horizon; how many. O(frames).
  std::size_t ReclaimStaleLinks() noexcept;
  Status Reject(TfReject r, Status s, TfReject* reason) noexcept;

  std::unique_ptr<NameEntry[]> names_;       // frames' names then aliases
  std::size_t name_capacity_ = 0;
  std::size_t name_count_ = 0;
  std::unique_ptr<std::int32_t[]> index_;  // hash slots -> names_ index, -1 empty
  std::size_t index_mask_ = 0;
  std::unique_ptr<Frame[]> frames_;
  std::size_t frame_capacity_ = 0;
  std::size_t frame_count_ = 0;
  std::unique_ptr<PoseBuffer[]> histories_;  // dynamic links' histories, planned at Plan
  std::size_t history_capacity_ = 0;
  std::size_t history_count_ = 0;  // slots in use
  // Free history slots (a stack of history_capacity_ indices; the top free_count_ are free).
  std::unique_ptr<std::int32_t[]> free_histories_;
  std::size_t free_count_ = 0;
  std::int64_t link_horizon_ns_ = 0;
  bool have_newest_ = false;  // a dynamic sample was accepted: newest_dynamic_ns_ is valid
  std::int64_t newest_dynamic_ns_ = 0;
  std::uint64_t topology_generation_ = 0;
  std::uint64_t static_generation_ = 0;
  TransformBufferCounters counters_;
};

}  // namespace voxtrav::input

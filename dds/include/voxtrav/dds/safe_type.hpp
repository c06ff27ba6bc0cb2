// SafePubSubType<Generated>: the fastddsgen-generated TopicDataType of a message, made safe to
// hand bytes from the network. It is the type every voxtrav Publisher and Subscriber registers
// (under the generated type's own ROS 2 name, so nothing changes on the wire or in matching).
//
// Why
//   The generated `*PubSubType::deserialize` catches only fastcdr's NotEnoughMemoryException. Any
//   other fastcdr exception (BadParamException for a bad encapsulation header or a bool byte that
//   is not 0/1), or a std::exception from a container, escapes it; Fast DDS's take path does not
//   catch either, so one malformed sample from any participant in the domain would terminate the
//   process (std::terminate, SIGABRT).
//
// Theory of operation
//   SafePubSubType derives from the generated class and only overrides deserialize(): everything
//   else (name, maximum size, is_bounded/is_plain for data sharing, key handling, serialize) is the
//   generated code's. deserialize() first checks the 4-byte CDR encapsulation header exactly as
//   fastcdr 1.0 would (at least 4 bytes, first byte 0, kind byte in 0..3), so the commonest
//   garbage is refused without an exception; then a per-type pre-check (DecodePrecheck, below)
//   refuses what would make the generated code allocate without bound before failing; then it
//   calls the generated deserialize inside a try/catch of everything. Any failure returns false
//   and is counted twice: in the type's own total and in the calling thread's sink (see
//   ScopedUndecodableSink), which is how a Subscriber counts the failures of its own topic
//   although Fast DDS shares one registered type between every topic of that type in a
//   participant. Fast DDS deserializes a sample inside take_next_sample(), on the taking thread;
//   only a keyed type (none of voxtrav's: ROS 2 messages have no keys) would also be deserialized
//   on a receive thread, where no sink is installed and only the type's total counts.
//
//   What Fast DDS 2.9 does with `false` (DataReaderImpl::read_or_take_next_sample ->
//   ReadTakeCommand::add_instance/add_sample): the sample is not returned, the change is removed
//   from the reader's history (consumed, never retried) and the take goes on with the next change:
//   take_next_sample() returns the next good sample (RETCODE_OK) or RETCODE_NO_DATA. The tests in
//   tests/dds/undecodable_test.cpp check exactly that (each bad sample counted once, the
//   good one after it delivered, the take thread idle afterwards).
//
// Contract
//   - deserialize() never throws (noexcept), takes no lock and is safe to call concurrently from
//     any number of threads (counters are relaxed atomics; fastcdr keeps no shared state).
//   - Allocation: a sample that decodes allocates only what the generated code allocates (nothing,
//     into a slot reserved for the worst case); a type with a DirectDecoder (PointCloud2,
//     JointState, Odometry, PoseStamped, TFMessage) decodes its strings in place (nothing once the
//     slot has held the same strings), and PointCloud2 its byte payload with one copy and no
//     zero-fill. A sample refused by the header check allocates
//     nothing. A sample whose body makes fastcdr throw costs that exception object (allocated by
//     the C++ runtime inside fastcdr): off the nominal path, bounded to one per bad sample.
//   - On failure the target object may be partly overwritten; the caller must not use it (the
//     Subscriber does not publish the slot; the next take overwrites it whole).
#pragma once

#include <fastcdr/exceptions/Exception.h>
#include <fastdds/rtps/common/SerializedPayload.h>

#include <atomic>
#include <cstdint>
#include <exception>

namespace voxtrav::dds {

namespace detail {
// The calling thread's undecodable-sample sink (nullptr: none). Defined in safe_type.cpp (one
// instance per thread for the whole process, whichever library instantiates the templates).
// Constant-initialised thread_local: reading or writing it never allocates or locks.
std::atomic<std::uint64_t>*& ThreadUndecodableSink() noexcept;
}  // namespace detail

// While alive, samples that fail to deserialize on this thread are also counted into `*sink`.
// Used by the Subscriber's take thread for its whole life. Nests (restores the previous sink).
// Does not allocate; not movable; construct and destroy on the same thread.
class ScopedUndecodableSink {
 public:
  explicit ScopedUndecodableSink(std::atomic<std::uint64_t>* sink) noexcept
      : previous_(detail::ThreadUndecodableSink()) {
    detail::ThreadUndecodableSink() = sink;
  }
  ~ScopedUndecodableSink() { detail::ThreadUndecodableSink() = previous_; }
  ScopedUndecodableSink(const ScopedUndecodableSink&) = delete;
  ScopedUndecodableSink& operator=(const ScopedUndecodableSink&) = delete;

 private:
  std::atomic<std::uint64_t>* previous_;
};

// Whether `payload` starts with a CDR encapsulation header fastcdr 1.0's
// Cdr::read_encapsulation() (DDS_CDR mode) accepts: >= 4 bytes, byte 0 == 0, byte 1 in 0..3
// (bit 0 endianness, bit 1 parameter list). Refuses exactly what it would throw or fail on.
// Pure, does not allocate.
bool EncapsulationPlausible(const eprosima::fastrtps::rtps::SerializedPayload_t& payload) noexcept;

// DecodePrecheck<Generated>::Ok(payload): false for payloads the generated deserialize would fail
// on only after an allocation the payload does not bound; true otherwise (the generated code
// decides). fastcdr bounds every `dcdr >> std::vector` by the bytes left (at least one byte per
// element), so the default is true. That bound is on the element count, not on memory: a vector
// of structs can still be resize()d to (bytes left) x sizeof(element) (up to ~160 bytes per wire
// byte for DiagnosticStatus) before its elements fail to read; bounded by the payload's size.
// Pure, does not allocate, never throws.
template <typename Generated>
struct DecodePrecheck {
  static bool Ok(const eprosima::fastrtps::rtps::SerializedPayload_t&) noexcept { return true; }
};

}  // namespace voxtrav::dds

namespace voxtrav_msgs::msg {
class RiskMapPubSubType;
}  // namespace voxtrav_msgs::msg
namespace sensor_msgs::msg {
class JointStatePubSubType;
class PointCloud2PubSubType;
}  // namespace sensor_msgs::msg
namespace nav_msgs::msg {
class OdometryPubSubType;
}  // namespace nav_msgs::msg
namespace geometry_msgs::msg {
class PoseStampedPubSubType;
}  // namespace geometry_msgs::msg
namespace tf2_msgs::msg {
class TFMessagePubSubType;
}  // namespace tf2_msgs::msg

namespace voxtrav::dds {

// voxtrav_msgs/RiskMap: the generated code reads channel_names' element count and resize()s the
// vector to it before reading any element (not through fastcdr's checked vector read), so a
// 4-byte count of 0x10000000 would value-initialise gigabytes. Each element needs at least 4
// bytes (a string length), so a count above (bytes left) / 4 cannot decode: refused here, before
// any allocation. Defined in safe_type.cpp.
template <>
struct DecodePrecheck<voxtrav_msgs::msg::RiskMapPubSubType> {
  static bool Ok(const eprosima::fastrtps::rtps::SerializedPayload_t& payload) noexcept;
};

// DirectDecoder<Generated>: a replacement for the generated deserialize of one type, used inside
// the same guard (try/catch of everything, after the header check and DecodePrecheck). Default:
// none (kDefined false: the generated code runs). A specialization's Decode(payload, data) must
// accept and produce exactly what the generated code does (same fields, same failures: it may
// throw what the generated code throws, or return false), only faster.
template <typename Generated>
struct DirectDecoder {
  static constexpr bool kDefined = false;
};

// Strings in place (every DirectDecoder below): fastcdr 1.0's Cdr::deserialize(std::string&)
// move-assigns a freshly built std::string, so a string longer than libstdc++'s small-string
// buffer (15 bytes: e.g. "front_lidar_link", most URDF joint names) allocates on every sample
// and discards the slot's reserved capacity. The decoders read the same bytes and fail in the
// same cases, but assign() each string (frame ids, child frame ids, joint and field names) into
// the slot's existing one: once a slot has held a message with the same strings (the first
// samples into each ring slot), decoding the next allocates nothing. A sequence of strings or
// structs that grows past what the slot held constructs the new elements (as the generated code
// does); shrinking destroys the surplus.
//
// sensor_msgs/PointCloud2: also, the generated code (fastcdr's vector read) resize()s `data` to
// the sequence length, which zero-fills every byte the slot grows by, then memcpy()s the payload
// over it. This decoder fills `data` with one vector::assign from the payload: a single copy, no
// zero-fill, and no allocation while the length fits the slot's capacity (see Subscriber: slots'
// reserved bytes are faulted in at set-up). The length check is fastcdr's (NotEnoughMemory ->
// false).
// Defined in safe_type.cpp; tests/dds/decode_test.cpp compares every decoder with the
// generated code byte for byte (both byte orders, every truncation and single-byte corruption)
// and counts the allocations of a repeated decode.
template <>
struct DirectDecoder<sensor_msgs::msg::PointCloud2PubSubType> {
  static constexpr bool kDefined = true;
  static bool Decode(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data);
};
// sensor_msgs/JointState: header and names in place; the position, velocity and effort
// sequences by fastcdr (resize + copy: no allocation within the slot's capacity).
template <>
struct DirectDecoder<sensor_msgs::msg::JointStatePubSubType> {
  static constexpr bool kDefined = true;
  static bool Decode(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data);
};
// nav_msgs/Odometry: header and child_frame_id in place; pose and twist by the generated code.
template <>
struct DirectDecoder<nav_msgs::msg::OdometryPubSubType> {
  static constexpr bool kDefined = true;
  static bool Decode(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data);
};
// geometry_msgs/PoseStamped: header in place; pose by the generated code.
template <>
struct DirectDecoder<geometry_msgs::msg::PoseStampedPubSubType> {
  static constexpr bool kDefined = true;
  static bool Decode(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data);
};
// tf2_msgs/TFMessage: every transform's header and child_frame_id in place; transform by the
// generated code.
template <>
struct DirectDecoder<tf2_msgs::msg::TFMessagePubSubType> {
  static constexpr bool kDefined = true;
  static bool Decode(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data);
};

template <typename Generated>
class SafePubSubType final : public Generated {
 public:
  using type = typename Generated::type;
  using generated_type = Generated;

  // Thread-safety: any thread, concurrently. Never throws; see the contract above.
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) noexcept override {
    if (payload != nullptr && data != nullptr && EncapsulationPlausible(*payload) &&
        DecodePrecheck<Generated>::Ok(*payload) && GuardedDeserialize(payload, data)) {
      return true;
    }
    failures_.fetch_add(1, std::memory_order_relaxed);
    if (std::atomic<std::uint64_t>* sink = detail::ThreadUndecodableSink(); sink != nullptr) {
      sink->fetch_add(1, std::memory_order_relaxed);
    }
    return false;
  }

  // Samples this type object refused, from every topic and thread that used it (any thread).
  std::uint64_t undecodable() const noexcept { return failures_.load(std::memory_order_relaxed); }

 private:
  bool GuardedDeserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) noexcept {
    try {
      if constexpr (DirectDecoder<Generated>::kDefined) {
        return DirectDecoder<Generated>::Decode(payload, data);
      } else {
        return Generated::deserialize(payload, data);
      }
    } catch (const eprosima::fastcdr::exception::Exception&) {
      return false;  // BadParamException, NotEnoughMemoryException, ...
    } catch (const std::exception&) {
      return false;  // std::bad_alloc, std::length_error from a container
    } catch (...) {
      return false;  // nothing else is known to be thrown; never let it reach Fast DDS
    }
  }

  std::atomic<std::uint64_t> failures_{0};
};

}  // namespace voxtrav::dds

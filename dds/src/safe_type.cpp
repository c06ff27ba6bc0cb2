#include "voxtrav/dds/safe_type.hpp"

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>

#include <cstddef>
#include <vector>

#include <string>

#include "geometry_msgs/msg/PoseStampedPubSubTypes.h"
#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "sensor_msgs/msg/JointStatePubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "tf2_msgs/msg/TFMessagePubSubTypes.h"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"

namespace voxtrav::dds {

namespace detail {
std::atomic<std::uint64_t>*& ThreadUndecodableSink() noexcept {
  // Constant-initialised: no guard, no allocation on first use by a thread.
  static thread_local std::atomic<std::uint64_t>* sink = nullptr;
  return sink;
}
}  // namespace detail

bool EncapsulationPlausible(const eprosima::fastrtps::rtps::SerializedPayload_t& payload) noexcept {
  // fastcdr 1.0.26 Cdr::read_encapsulation() in DDS_CDR mode: a zero dummy byte ("Unexpected
  // non-zero initial byte"), a kind byte with no bit but 0x1 (endianness) and 0x2 (parameter
  // list) set ("Unexpected CDR type"), then two option bytes (NotEnoughMemory if missing).
  if (payload.data == nullptr || payload.length < 4) return false;
  return payload.data[0] == 0 && (payload.data[1] & 0xfcu) == 0;
}

namespace {

// A bounds-checked reader of plain CDR (XCDR1) primitives, as fastcdr reads them after
// read_encapsulation(): every primitive aligned to its size, measured from the first byte after
// the 4-byte header; byte order from the header's kind byte (bit 0 set: little endian).
class CdrPrefix {
 public:
  explicit CdrPrefix(const eprosima::fastrtps::rtps::SerializedPayload_t& p) noexcept
      : data_(p.data), size_(p.length), little_((p.data[1] & 0x1u) != 0) {}

  bool U32(std::uint32_t* out) noexcept {
    if (!Align(4) || size_ - pos_ < 4) return false;
    const std::uint8_t* b = data_ + pos_;
    *out = little_ ? (std::uint32_t{b[0]} | std::uint32_t{b[1]} << 8 | std::uint32_t{b[2]} << 16 |
                      std::uint32_t{b[3]} << 24)
                   : (std::uint32_t{b[3]} | std::uint32_t{b[2]} << 8 | std::uint32_t{b[1]} << 16 |
                      std::uint32_t{b[0]} << 24);
    pos_ += 4;
    return true;
  }
  bool Skip(std::size_t n) noexcept {
    if (size_ - pos_ < n) return false;
    pos_ += n;
    return true;
  }
  // A string: uint32 length (NUL included), then that many bytes.
  bool SkipString() noexcept {
    std::uint32_t n = 0;
    return U32(&n) && Skip(n);
  }
  std::size_t left() const noexcept { return size_ - pos_; }

 private:
  bool Align(std::size_t n) noexcept {
    const std::size_t pad = (n - (pos_ - kHeader) % n) % n;
    return Skip(pad);
  }

  static constexpr std::size_t kHeader = 4;
  const std::uint8_t* data_;
  std::size_t size_;
  bool little_;
  std::size_t pos_ = kHeader;
};

}  // namespace

bool DecodePrecheck<voxtrav_msgs::msg::RiskMapPubSubType>::Ok(
    const eprosima::fastrtps::rtps::SerializedPayload_t& payload) noexcept {
  // Called after EncapsulationPlausible(): at least the 4-byte header is there.
  // RiskMap (ddsidl/idl/voxtrav_msgs/msg/RiskMap.idl), up to channel_names' count:
  //   stamp {int32 sec, uint32 nanosec}, string<63> frame_id, uint32 index, float resolution_m,
  //   int32 origin_x/y/z, float base_x/y/z/yaw, uint8 channel_count, uint32 count.
  CdrPrefix r(payload);
  std::uint32_t v = 0;
  if (!r.U32(&v) || !r.U32(&v) || !r.SkipString()) return false;
  for (int i = 0; i < 9; ++i) {
    if (!r.U32(&v)) return false;
  }
  std::uint32_t count = 0;
  if (!r.Skip(1) || !r.U32(&count)) return false;
  // Every case above that returns false would be a NotEnoughMemoryException in the generated
  // code too: refusing it here changes no outcome.
  return count <= r.left() / 4;
}

namespace {

namespace fcdr = eprosima::fastcdr;
using eprosima::fastrtps::rtps::SerializedPayload_t;

// Reads strings and sequence counts of one payload as fastcdr does, into the target's existing
// objects (see safe_type.hpp, "Strings in place"). One per decode; allocates nothing itself.
class InPlaceReader {
 public:
  InPlaceReader(fcdr::Cdr* d, const SerializedPayload_t& p) noexcept
      : d_(d), end_(reinterpret_cast<const char*>(p.data) + p.length) {}

  // fastcdr 1.0.26 Cdr::deserialize(std::string&): readString() (uint32 length, the bytes, a
  // trailing NUL dropped; NotEnoughMemory when fewer bytes are left), but the bytes are copied
  // into `out` itself (resize within its capacity, deserializeArray). deserializeArray, unlike
  // jump(), also records the octet read as readString does (fastcdr aligns the next primitive by
  // the size of the last one read: after a jump() the next uint32 would be read unaligned).
  bool String(std::string* out) {
    std::uint32_t length = 0;
    *d_ >> length;
    if (length == 0) {
      out->clear();
      return true;
    }
    if (Left(d_->getCurrentPosition()) < length) return false;
    out->resize(length);
    d_->deserializeArray(out->data(), length);
    if (out->back() == '\0') out->pop_back();
    return true;
  }

  bool Header(std_msgs::msg::Header* h) {
    *d_ >> h->stamp();
    return String(&h->frame_id());
  }

  // fastcdr 1.0's Cdr::deserialize(std::vector<T>&) up to its resize(): the element count, at
  // least one byte left per element, then the vector resized (count 0: cleared).
  template <typename T>
  bool Sequence(std::vector<T>* v) {
    std::uint32_t count = 0;
    *d_ >> count;
    if (count != 0 && Left(d_->getCurrentPosition()) < count) return false;
    v->resize(count);
    return true;
  }

  // The bytes after `at`, which must be within the buffer.
  std::size_t Left(const char* at) const noexcept { return static_cast<std::size_t>(end_ - at); }

 private:
  fcdr::Cdr* d_;
  const char* end_;
};

// The generated PubSubType::deserialize's frame around a message body: the encapsulation, then
// `body(cdr, reader)`. fastcdr exceptions propagate to SafePubSubType's guard, like the generated
// code's.
template <typename Body>
bool DecodeFramed(SerializedPayload_t* payload, Body body) {
  fcdr::FastBuffer buffer(reinterpret_cast<char*>(payload->data), payload->length);
  fcdr::Cdr d(buffer, fcdr::Cdr::DEFAULT_ENDIAN, fcdr::Cdr::DDS_CDR);
  d.read_encapsulation();
  payload->encapsulation = d.endianness() == fcdr::Cdr::BIG_ENDIANNESS ? CDR_BE : CDR_LE;
  InPlaceReader r(&d, *payload);
  return body(d, r);
}

}  // namespace

bool DirectDecoder<sensor_msgs::msg::PointCloud2PubSubType>::Decode(SerializedPayload_t* payload,
                                                                    void* data) {
  auto* m = static_cast<sensor_msgs::msg::PointCloud2*>(data);
  return DecodeFramed(payload, [m](fcdr::Cdr& d, InPlaceReader& r) {
    if (!r.Header(&m->header())) return false;
    d >> m->height();
    d >> m->width();
    if (!r.Sequence(&m->fields())) return false;
    for (sensor_msgs::msg::PointField& f : m->fields()) {  // PointField::deserialize, name in place
      if (!r.String(&f.name())) return false;
      d >> f.offset();
      d >> f.datatype();
      d >> f.count();
    }
    d >> m->is_bigendian();
    d >> m->point_step();
    d >> m->row_step();
    // sequence<uint8> data: fastcdr 1.0's Cdr::deserialize(std::vector<T>&), with assign() for
    // resize() + deserializeArray() (octets: no alignment, no byte swapping).
    std::uint32_t length = 0;
    d >> length;
    std::vector<std::uint8_t>& out = m->data();
    if (length == 0) {
      out.clear();
    } else {
      const char* at = d.getCurrentPosition();
      if (r.Left(at) < length) return false;  // the generated code: NotEnoughMemory -> false
      const auto* src = reinterpret_cast<const std::uint8_t*>(at);
      out.assign(src, src + length);
      d.jump(length);
    }
    d >> m->is_dense();
    return true;
  });
}

bool DirectDecoder<sensor_msgs::msg::JointStatePubSubType>::Decode(SerializedPayload_t* payload,
                                                                   void* data) {
  auto* m = static_cast<sensor_msgs::msg::JointState*>(data);
  return DecodeFramed(payload, [m](fcdr::Cdr& d, InPlaceReader& r) {
    if (!r.Header(&m->header()) || !r.Sequence(&m->name())) return false;
    for (std::string& n : m->name()) {
      if (!r.String(&n)) return false;
    }
    d >> m->position();
    d >> m->velocity();
    d >> m->effort();
    return true;
  });
}

bool DirectDecoder<nav_msgs::msg::OdometryPubSubType>::Decode(SerializedPayload_t* payload,
                                                              void* data) {
  auto* m = static_cast<nav_msgs::msg::Odometry*>(data);
  return DecodeFramed(payload, [m](fcdr::Cdr& d, InPlaceReader& r) {
    if (!r.Header(&m->header()) || !r.String(&m->child_frame_id())) return false;
    d >> m->pose();
    d >> m->twist();
    return true;
  });
}

bool DirectDecoder<geometry_msgs::msg::PoseStampedPubSubType>::Decode(SerializedPayload_t* payload,
                                                                      void* data) {
  auto* m = static_cast<geometry_msgs::msg::PoseStamped*>(data);
  return DecodeFramed(payload, [m](fcdr::Cdr& d, InPlaceReader& r) {
    if (!r.Header(&m->header())) return false;
    d >> m->pose();
    return true;
  });
}

bool DirectDecoder<tf2_msgs::msg::TFMessagePubSubType>::Decode(SerializedPayload_t* payload,
                                                               void* data) {
  auto* m = static_cast<tf2_msgs::msg::TFMessage*>(data);
  return DecodeFramed(payload, [m](fcdr::Cdr& d, InPlaceReader& r) {
    if (!r.Sequence(&m->transforms())) return false;
    for (geometry_msgs::msg::TransformStamped& t : m->transforms()) {
      if (!r.Header(&t.header()) || !r.String(&t.child_frame_id())) return false;
      d >> t.transform();
    }
    return true;
  });
}

}  // namespace voxtrav::dds

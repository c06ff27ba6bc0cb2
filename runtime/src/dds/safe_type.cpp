#include "voxtrav/runtime/dds/safe_type.hpp"

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>

#include <cstddef>
#include <vector>

#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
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

bool DirectDecoder<sensor_msgs::msg::PointCloud2PubSubType>::Decode(
    eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) {
  namespace fcdr = eprosima::fastcdr;
  auto* m = static_cast<sensor_msgs::msg::PointCloud2*>(data);
  // As the generated PointCloud2PubSubType::deserialize and PointCloud2::deserialize, except for
  // `data`. Exceptions propagate to SafePubSubType's guard, like the generated code's.
  fcdr::FastBuffer buffer(reinterpret_cast<char*>(payload->data), payload->length);
  fcdr::Cdr d(buffer, fcdr::Cdr::DEFAULT_ENDIAN, fcdr::Cdr::DDS_CDR);
  d.read_encapsulation();
  payload->encapsulation = d.endianness() == fcdr::Cdr::BIG_ENDIANNESS ? CDR_BE : CDR_LE;
  d >> m->header();
  d >> m->height();
  d >> m->width();
  d >> m->fields();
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
    const std::size_t left = payload->length - static_cast<std::size_t>(at - d.getBufferPointer());
    if (left < length) return false;  // the generated code: NotEnoughMemoryException -> false
    const auto* src = reinterpret_cast<const std::uint8_t*>(at);
    out.assign(src, src + length);
    d.jump(length);
  }
  d >> m->is_dense();
  return true;
}

}  // namespace voxtrav::dds

// Hand-written CDR encoder for the wire tests, written from the rules and NOT from fastcdr, so the
// tests compare fastddsgen's output with an independent statement of what ROS 2 (rmw_fastrtps,
// plain CDR / XCDR1) puts on the wire:
//   - 4-byte encapsulation header: 00 01 (CDR_LE) then two option bytes 00 00;
//   - every primitive is aligned to its own size, measured from the first byte AFTER the header;
//     padding bytes are zero (the tests serialize into zero-initialised payloads);
//   - boolean and uint8/octet are one byte, no alignment;
//   - string = uint32 length counting the terminating NUL, the chars, the NUL;
//   - sequence<T> = uint32 element count, then the elements; T[N] = N elements, no count.
// Multi-byte values are written least significant byte first with shifts, so the expected bytes do
// not depend on the host's byte order.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace voxtrav::test {

class HandCdr {
 public:
  HandCdr() : bytes_{0x00, 0x01, 0x00, 0x00} {}

  // Zero padding until the data offset (after the header) is a multiple of `n`.
  void Align(std::size_t n) {
    while ((bytes_.size() - kHeader) % n != 0) {
      bytes_.push_back(0x00);
    }
  }
  void U8(std::uint8_t v) { bytes_.push_back(v); }
  void Bool(bool v) { bytes_.push_back(v ? 0x01 : 0x00); }
  void U32(std::uint32_t v) {
    Align(4);
    for (int i = 0; i < 4; ++i) {
      bytes_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
    }
  }
  void I32(std::int32_t v) { U32(static_cast<std::uint32_t>(v)); }
  void F64(double v) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    Align(8);
    for (int i = 0; i < 8; ++i) {
      bytes_.push_back(static_cast<std::uint8_t>(bits >> (8 * i)));
    }
  }
  void Str(const std::string& s) {
    U32(static_cast<std::uint32_t>(s.size() + 1));
    bytes_.insert(bytes_.end(), s.begin(), s.end());
    bytes_.push_back(0x00);
  }
  void Octets(const std::vector<std::uint8_t>& v) {
    bytes_.insert(bytes_.end(), v.begin(), v.end());
  }

  // Offset of the next byte, counted from the start of the payload (header included).
  std::size_t size() const { return bytes_.size(); }
  const std::vector<std::uint8_t>& bytes() const { return bytes_; }

  static constexpr std::size_t kHeader = 4;

 private:
  std::vector<std::uint8_t> bytes_;
};

// IEEE-754 single, least significant byte first (what a little-endian PointCloud2 data blob holds).
inline void AppendF32Le(std::vector<std::uint8_t>& out, float v) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, &v, sizeof bits);
  for (int i = 0; i < 4; ++i) {
    out.push_back(static_cast<std::uint8_t>(bits >> (8 * i)));
  }
}

}  // namespace voxtrav::test

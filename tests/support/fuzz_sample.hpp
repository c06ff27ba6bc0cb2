// FuzzSample: a libFuzzer input as the serialized payload of one DDS sample, for the fuzz targets
// that feed arbitrary bytes through SafePubSubType<...>::deserialize (what a take thread runs).
// The payload's buffer is exactly the input's size (one byte for an empty input, length 0), so
// AddressSanitizer catches any read past it. Allocates the buffer; owns it; not copyable
// (SerializedPayload_t frees its buffer and has no copy semantics of its own).
#pragma once

#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace voxtrav::test {

struct FuzzSample {
  // Inputs above this size are skipped by the targets (kMaxBytes: a 1 MiB sample is already far
  // beyond any message they decode but a cloud).
  static constexpr std::size_t kMaxBytes = std::size_t{1} << 20;

  FuzzSample(const std::uint8_t* data, std::size_t size)
      : payload(static_cast<std::uint32_t>(size == 0 ? 1 : size)) {
    if (size != 0) std::memcpy(payload.data, data, size);
    payload.length = static_cast<std::uint32_t>(size);
  }
  FuzzSample(const FuzzSample&) = delete;
  FuzzSample& operator=(const FuzzSample&) = delete;

  eprosima::fastrtps::rtps::SerializedPayload_t payload;
};

}  // namespace voxtrav::test

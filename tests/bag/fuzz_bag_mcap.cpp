// libFuzzer target for McapReader: the input is a whole MCAP file. It must be read to its end or
// refused with a Status, never crash, read out of bounds (AddressSanitizer), overflow (UBSan),
// hang, leak, or allocate beyond the limits set here (libFuzzer's -rss_limit_mb catches that).
// CRCs are checked for inputs of odd length only, so that mutated chunk contents reach the record
// walk of the rest.
// Properties checked:
//   - every message names a topic of topics(), and its bytes lie inside the input's size (a
//     message is never larger than the file);
//   - at most one message per 31 input bytes (the smallest message record) comes out;
//   - log times are non-decreasing;
//   - after the end, Next() reports the end again; after an error, it errs again.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>

#include "voxtrav/bag/mcap_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  voxtrav::bag::ReaderOptions options;
  options.max_chunk_bytes = std::uint64_t{4} << 20;
  options.max_loaded_bytes = std::uint64_t{16} << 20;
  options.verify_crcs = (size % 2) == 1;
  options.verify_data_crc = options.verify_crcs;
  std::unique_ptr<voxtrav::bag::McapReader> reader;
  if (!voxtrav::bag::McapReader::OpenMemory(data, size, options, &reader).ok()) return 0;
  voxtrav::bag::MessageView m;
  std::size_t count = 0;
  std::int64_t last = INT64_MIN;
  while (true) {
    bool more = false;
    const voxtrav::Status s = reader->Next(&m, &more);
    if (!s.ok()) {
      if (reader->Next(&m, &more).ok()) std::abort();
      break;
    }
    if (!more) {
      if (!reader->Next(&m, &more).ok() || more) std::abort();
      break;
    }
    if (m.topic >= reader->topics().size() || m.size > size || m.log_time_ns < last) std::abort();
    if (m.size > 0) {
      volatile std::uint8_t sink = m.data[0] ^ m.data[m.size - 1];  // ASan: the bytes are readable
      (void)sink;
    }
    last = m.log_time_ns;
    if (++count > size / 31) std::abort();
  }
  return 0;
}

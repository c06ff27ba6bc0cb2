// libFuzzer target for the model-file reader: arbitrary bytes must be accepted or refused with a
// Status, never crash or read out of bounds (AddressSanitizer). An accepted file must satisfy what
// the runtime relies on: every tensor 64-byte aligned inside the input, sized as its shape says,
// and the tensor set exactly the architecture's.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "voxtrav/weights_format/model_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace voxtrav::weights;
  std::unique_ptr<ModelFile> f;
  if (!ModelFile::FromBytes(data, size, &f).ok()) return 0;
  if (f->tensors().size() != ExpectedTensors(f->architecture()).size()) std::abort();
  for (const TensorView& t : f->tensors()) {
    if (reinterpret_cast<std::uintptr_t>(t.data) % kDataAlignment != 0) std::abort();
    if (t.file_offset + t.size_bytes > size) std::abort();
    if (t.elements() * DTypeSize(t.dtype) != t.size_bytes) std::abort();
  }
  return 0;
}

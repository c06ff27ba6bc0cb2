// libFuzzer target for Db3Reader (and BagReader's format detection): the input is written to a
// private temporary file, which is then opened as a rosbag2 .db3 and read to its end. It must be
// read or refused with a Status, never crash, leak or hang; SQLite (not instrumented: Debian's
// library) parses the file, so the target exercises voxtrav's checks of what SQLite returns
// (tables, columns, types, topic ids) and its handling of SQLite's errors.
// Properties checked: every message names a topic of topics() and is no larger than the input;
// log times are non-decreasing; BagReader yields the same count as Db3Reader on the same file.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "voxtrav/bag/bag_reader.hpp"
#include "voxtrav/bag/db3.hpp"

namespace {

// The input file in a directory private to this process, removed at exit.
struct Scratch {
  std::string dir;
  std::string file;
  Scratch() {
    char tmpl[] = "/tmp/fuzz_bag_db3.XXXXXX";
    if (mkdtemp(tmpl) == nullptr) std::abort();
    dir = tmpl;
    file = dir + "/input.db3";
  }
  ~Scratch() {
    std::remove(file.c_str());
    rmdir(dir.c_str());
  }
};

const std::string& Path() {
  static const Scratch scratch;
  return scratch.file;
}

// Messages read to the end, or -1 on a refusal.
long ReadAll(voxtrav::bag::MessageSource& src, std::size_t size) {
  voxtrav::bag::MessageView m;
  long count = 0;
  std::int64_t last = INT64_MIN;
  while (true) {
    bool more = false;
    if (!src.Next(&m, &more).ok()) return -1;
    if (!more) return count;
    if (m.topic >= src.topics().size() || m.size > size || m.log_time_ns < last) std::abort();
    last = m.log_time_ns;
    ++count;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path = Path();
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  long direct = -2;
  {
    std::unique_ptr<voxtrav::bag::Db3Reader> reader;
    if (voxtrav::bag::Db3Reader::Open(path, &reader).ok()) direct = ReadAll(*reader, size);
  }
  std::unique_ptr<voxtrav::bag::BagReader> bag;
  if (voxtrav::bag::BagReader::Open(path, {}, &bag).ok()) {
    const long via_bag = ReadAll(*bag, size);
    if (direct >= 0 && via_bag != direct) std::abort();
  }
  return 0;
}

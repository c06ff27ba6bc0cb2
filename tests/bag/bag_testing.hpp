// Helpers for the bag tests: whole-file bytes, and everything a reader yields collected for
// comparison.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "voxtrav/bag/message.hpp"

namespace voxtrav::test {

struct ReadMessage {
  std::string topic;
  std::int64_t log_time_ns = 0;
  std::int64_t publish_time_ns = 0;
  std::uint32_t sequence = 0;
  std::vector<std::uint8_t> data;
};

inline std::vector<std::uint8_t> ReadBytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

inline void WriteBytes(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

// Every message of `src` until its end; the first error is returned (and what came before kept).
inline Status ReadAll(bag::MessageSource& src, std::vector<ReadMessage>* out) {
  bag::MessageView m;
  while (true) {
    bool more = false;
    VOXTRAV_RETURN_IF_ERROR(src.Next(&m, &more));
    if (!more) return Status::Ok();
    ReadMessage r;
    r.topic = src.topics().at(m.topic).name;
    r.log_time_ns = m.log_time_ns;
    r.publish_time_ns = m.publish_time_ns;
    r.sequence = m.sequence;
    r.data.assign(m.data, m.data + m.size);
    out->push_back(std::move(r));
  }
}

inline const bag::TopicInfo* FindTopic(const bag::MessageSource& src, const std::string& name) {
  for (const bag::TopicInfo& t : src.topics()) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

}  // namespace voxtrav::test

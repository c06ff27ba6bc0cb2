// McapWriter -> McapReader: round trips for every compression with and without a summary, the
// log-time merge across overlapping chunks, determinism, and refusals of malformed files with the
// offset and record named (every truncation; crafted corruptions of each length, CRC, offset and
// time field; one flipped byte anywhere never crashes).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "bag_testing.hpp"
#include "temp_path.hpp"
#include "voxtrav/bag/bag_reader.hpp"
#include "voxtrav/bag/mcap_reader.hpp"
#include "voxtrav/bag/mcap_writer.hpp"
#include "voxtrav/bag/ros2_definitions.hpp"

namespace {

using voxtrav::Status;
using voxtrav::StatusCode;
using voxtrav::bag::McapCompression;
using voxtrav::bag::McapReader;
using voxtrav::bag::McapWriter;
using voxtrav::bag::McapWriterOptions;
using voxtrav::bag::ReaderOptions;
using voxtrav::test::ReadAll;
using voxtrav::test::ReadBytes;
using voxtrav::test::ReadMessage;
using voxtrav::test::TempPath;

const char* const kTopics[] = {"/lidar/points", "/odom", "/tf"};
const char* const kTypes[] = {"sensor_msgs/msg/PointCloud2", "nav_msgs/msg/Odometry",
                              "tf2_msgs/msg/TFMessage"};
constexpr std::int64_t kT0 = 1700000000000000000LL;

// `n` messages round-robin on the three topics, log times shuffled over 1 s (with ties: the
// multiplier maps k and k + 1000 to the same time), publish time 1 us later, payloads of 0..599
// bytes; returns what a reader must yield: sorted by log time, ties in write order.
std::vector<ReadMessage> WriteSample(const std::string& path, const McapWriterOptions& options,
                                     int n) {
  std::unique_ptr<McapWriter> w;
  EXPECT_TRUE(McapWriter::Create(path, options, &w).ok());
  std::uint16_t channels[3];
  for (int c = 0; c < 3; ++c) {
    const Status s = w->AddRos2Channel(kTopics[c], kTypes[c], "- depth: 5\n", &channels[c]);
    EXPECT_TRUE(s.ok()) << s.message();
  }
  std::vector<ReadMessage> expected;
  std::uint32_t seq[3] = {0, 0, 0};
  for (int k = 0; k < n; ++k) {
    const int c = k % 3;
    ReadMessage m;
    m.topic = kTopics[c];
    m.log_time_ns = kT0 + static_cast<std::int64_t>((k * 7919) % 1000) * 1000000;
    m.publish_time_ns = m.log_time_ns + 1000;
    m.sequence = seq[c]++;
    m.data.resize(static_cast<std::size_t>((k * 37) % 600));
    for (std::size_t b = 0; b < m.data.size(); ++b)
      m.data[b] = static_cast<std::uint8_t>(k + 3 * b);
    const Status s =
        w->Write(channels[c], m.log_time_ns, m.publish_time_ns, m.data.data(), m.data.size());
    EXPECT_TRUE(s.ok()) << s.message();
    expected.push_back(std::move(m));
  }
  const Status s = w->Close();
  EXPECT_TRUE(s.ok()) << s.message();
  std::stable_sort(
      expected.begin(), expected.end(),
      [](const ReadMessage& a, const ReadMessage& b) { return a.log_time_ns < b.log_time_ns; });
  return expected;
}

void ExpectSame(const std::vector<ReadMessage>& got, const std::vector<ReadMessage>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(got[i].topic, want[i].topic);
    EXPECT_EQ(got[i].log_time_ns, want[i].log_time_ns);
    EXPECT_EQ(got[i].publish_time_ns, want[i].publish_time_ns);
    EXPECT_EQ(got[i].sequence, want[i].sequence);
    EXPECT_EQ(got[i].data, want[i].data);
  }
}

Status OpenAndReadAll(const std::vector<std::uint8_t>& bytes, const ReaderOptions& options,
                      std::vector<ReadMessage>* out) {
  std::unique_ptr<McapReader> r;
  VOXTRAV_RETURN_IF_ERROR(McapReader::OpenMemory(bytes.data(), bytes.size(), options, &r));
  return ReadAll(*r, out);
}

// Top-level records of a file, walked independently of the reader: (opcode, offset, length).
struct Rec {
  std::uint8_t op;
  std::size_t offset;
  std::uint64_t length;
};
std::uint64_t Le(const std::vector<std::uint8_t>& b, std::size_t at, int n) {
  std::uint64_t v = 0;
  for (int i = 0; i < n; ++i) v |= std::uint64_t{b[at + i]} << (8 * i);
  return v;
}
void PutLe(std::vector<std::uint8_t>* b, std::size_t at, int n, std::uint64_t v) {
  for (int i = 0; i < n; ++i) (*b)[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::vector<Rec> Records(const std::vector<std::uint8_t>& b) {
  std::vector<Rec> out;
  for (std::size_t at = 8; at + 9 <= b.size() - 8;) {
    const Rec r{b[at], at, Le(b, at + 1, 8)};
    out.push_back(r);
    at += 9 + r.length;
  }
  return out;
}
Rec First(const std::vector<std::uint8_t>& b, std::uint8_t op, int skip = 0) {
  for (const Rec& r : Records(b)) {
    if (r.op == op && skip-- == 0) return r;
  }
  ADD_FAILURE() << "no record of opcode " << int{op};
  return {0, 0, 0};
}
// Offset of the records inside a Chunk record (after its header and the records length).
std::size_t ChunkRecords(const std::vector<std::uint8_t>& b, const Rec& chunk) {
  const std::size_t name = Le(b, chunk.offset + 9 + 28, 4);
  return chunk.offset + 9 + 32 + name + 8;
}
// The first Message record inside an uncompressed chunk with at least `min_payload` data bytes.
std::size_t FirstMessageInChunk(const std::vector<std::uint8_t>& b, const Rec& chunk,
                                std::uint64_t min_payload = 0) {
  const std::size_t end = chunk.offset + 9 + chunk.length;
  for (std::size_t at = ChunkRecords(b, chunk); at + 9 <= end; at += 9 + Le(b, at + 1, 8)) {
    if (b[at] == 0x05 && Le(b, at + 1, 8) >= 22 + min_payload) return at;
  }
  ADD_FAILURE() << "no message of " << min_payload << "+ bytes in the chunk at " << chunk.offset;
  return ChunkRecords(b, chunk);
}

class McapRoundTrip : public ::testing::TestWithParam<std::tuple<McapCompression, bool>> {};

TEST_P(McapRoundTrip, YieldsEveryMessageInLogTimeOrder) {
  McapWriterOptions options;
  options.compression = std::get<0>(GetParam());
  options.summary = std::get<1>(GetParam());
  options.chunk_bytes = 2048;
  const std::string path = TempPath("round_trip.mcap");
  const std::vector<ReadMessage> expected = WriteSample(path, options, 600);

  std::unique_ptr<McapReader> r;
  const Status s = McapReader::Open(path, {}, &r);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(r->profile(), "ros2");
  EXPECT_EQ(r->library(), "voxtrav");
  EXPECT_EQ(r->has_summary(), options.summary);
  EXPECT_GT(r->chunk_count(), 20u);
  ASSERT_EQ(r->topics().size(), 3u);
  for (int c = 0; c < 3; ++c) {
    const voxtrav::bag::TopicInfo& t = r->topics()[c];
    EXPECT_EQ(t.name, kTopics[c]);
    EXPECT_EQ(t.type, kTypes[c]);
    EXPECT_EQ(t.serialization_format, "cdr");
    EXPECT_EQ(t.offered_qos_profiles, "- depth: 5\n");
    EXPECT_EQ(t.definition_encoding, "ros2msg");
    std::string definition;
    ASSERT_TRUE(voxtrav::bag::Ros2MessageDefinition(kTypes[c], &definition).ok());
    EXPECT_EQ(t.definition, definition);
    ASSERT_TRUE(t.message_count.has_value());  // statistics, or counted without a summary
    EXPECT_EQ(*t.message_count, 200u);
  }
  std::vector<ReadMessage> got;
  const Status rs = ReadAll(*r, &got);
  ASSERT_TRUE(rs.ok()) << rs.message();
  ExpectSame(got, expected);
  // The end is reported again.
  voxtrav::bag::MessageView m;
  bool more = true;
  ASSERT_TRUE(r->Next(&m, &more).ok());
  EXPECT_FALSE(more);

  // BagReader on the same file: the same stream.
  std::unique_ptr<voxtrav::bag::BagReader> bag;
  ASSERT_TRUE(voxtrav::bag::BagReader::Open(path, {}, &bag).ok());
  std::vector<ReadMessage> via_bag;
  ASSERT_TRUE(ReadAll(*bag, &via_bag).ok());
  ExpectSame(via_bag, expected);
}

INSTANTIATE_TEST_SUITE_P(AllCompressions, McapRoundTrip,
                         ::testing::Combine(::testing::Values(McapCompression::kNone,
                                                              McapCompression::kLz4,
                                                              McapCompression::kZstd),
                                            ::testing::Bool()));

TEST(McapWriter, SameCallsWriteTheSameBytes) {
  McapWriterOptions options;
  options.chunk_bytes = 4096;
  WriteSample(TempPath("a.mcap"), options, 200);
  WriteSample(TempPath("b.mcap"), options, 200);
  const auto a = ReadBytes(TempPath("a.mcap"));
  EXPECT_GT(a.size(), 1000u);
  EXPECT_EQ(a, ReadBytes(TempPath("b.mcap")));
}

TEST(McapWriter, MessageLargerThanAChunkAndEmptyFiles) {
  McapWriterOptions options;
  options.chunk_bytes = 1024;
  const std::string path = TempPath("large.mcap");
  {
    std::unique_ptr<McapWriter> w;
    ASSERT_TRUE(McapWriter::Create(path, options, &w).ok());
    std::uint16_t ch = 0;
    ASSERT_TRUE(w->AddRos2Channel("/odom", "nav_msgs/msg/Odometry", "", &ch).ok());
    std::vector<std::uint8_t> big(100000, 7);
    ASSERT_TRUE(w->Write(ch, 5, 5, big.data(), big.size()).ok());
    EXPECT_EQ(w->AddRos2Channel("/x", "no_msgs/msg/Nothing", "", &ch).code(),
              StatusCode::kNotFound);
    EXPECT_EQ(w->Write(9, 5, 5, big.data(), 1).code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(w->Write(0, -1, 5, big.data(), 1).code(), StatusCode::kInvalidArgument);
    ASSERT_TRUE(w->Close().ok());
  }
  std::vector<ReadMessage> got;
  ASSERT_TRUE(OpenAndReadAll(ReadBytes(path), {}, &got).ok());
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].data.size(), 100000u);

  // Topics but no messages; and nothing at all.
  for (const bool with_channel : {true, false}) {
    {
      std::unique_ptr<McapWriter> w;
      ASSERT_TRUE(McapWriter::Create(path, {}, &w).ok());
      std::uint16_t ch = 0;
      if (with_channel) {
        ASSERT_TRUE(w->AddRos2Channel("/tf", "tf2_msgs/msg/TFMessage", "", &ch).ok());
      }
      ASSERT_TRUE(w->Close().ok());
    }
    std::unique_ptr<McapReader> r;
    const auto bytes = ReadBytes(path);
    ASSERT_TRUE(McapReader::OpenMemory(bytes.data(), bytes.size(), {}, &r).ok());
    ASSERT_EQ(r->topics().size(), with_channel ? 1u : 0u);
    if (with_channel) {
      EXPECT_EQ(r->topics()[0].message_count.value_or(99), 0u);
    }
    std::vector<ReadMessage> none;
    ASSERT_TRUE(ReadAll(*r, &none).ok());
    EXPECT_TRUE(none.empty());
  }
}

TEST(McapReader, OverlappingChunksBeyondTheBudgetAreRefused) {
  McapWriterOptions options;
  options.compression = McapCompression::kNone;
  options.chunk_bytes = 2048;
  const std::string path = TempPath("overlap.mcap");
  WriteSample(path, options, 600);  // shuffled times: every chunk spans most of the second
  ReaderOptions small;
  small.max_loaded_bytes = 16 * 1024;
  std::vector<ReadMessage> got;
  const Status s = OpenAndReadAll(ReadBytes(path), small, &got);
  EXPECT_EQ(s.code(), StatusCode::kBudgetExceeded) << s.message();
  EXPECT_NE(std::string(s.message()).find("overlapping"), std::string::npos) << s.message();
}

// A small uncompressed file with a summary, for the refusal tests.
std::vector<std::uint8_t> SmallFile(McapCompression compression = McapCompression::kNone,
                                    bool summary = true) {
  McapWriterOptions options;
  options.compression = compression;
  options.summary = summary;
  options.chunk_bytes = 512;
  const std::string path = TempPath("small.mcap");
  WriteSample(path, options, 12);
  return ReadBytes(path);
}

TEST(McapReader, EveryTruncationIsRefused) {
  const auto bytes = SmallFile();
  std::vector<ReadMessage> all;
  ASSERT_TRUE(OpenAndReadAll(bytes, {}, &all).ok());
  EXPECT_EQ(all.size(), 12u);
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    std::unique_ptr<McapReader> r;
    const Status s = McapReader::OpenMemory(bytes.data(), n, {}, &r);
    ASSERT_FALSE(s.ok()) << "prefix of " << n << " bytes accepted";
    EXPECT_EQ(s.code(), StatusCode::kCorrupt) << s.message();
  }
  std::unique_ptr<McapReader> r;
  const Status s = McapReader::OpenMemory(bytes.data(), bytes.size() - 1, {}, &r);
  EXPECT_NE(std::string(s.message()).find("truncated"), std::string::npos) << s.message();
}

TEST(McapReader, LengthFieldsBeyondTheirRecordNameTheOffset) {
  auto bytes = SmallFile();
  const Rec chunk = First(bytes, 0x06);
  const std::size_t records_len_at = ChunkRecords(bytes, chunk) - 8;
  std::vector<ReadMessage> got;
  {
    auto b = bytes;
    PutLe(&b, records_len_at, 8, 99999);
    const Status s = OpenAndReadAll(b, {}, &got);
    EXPECT_EQ(s.code(), StatusCode::kCorrupt);
    EXPECT_NE(std::string(s.message())
                  .find(fmt::format("chunk at offset {}: compressed size 99999 exceeds the record",
                                    chunk.offset)),
              std::string::npos)
        << s.message();
  }
  {
    auto b = bytes;
    PutLe(&b, chunk.offset + 1, 8, std::uint64_t{1} << 40);
    const Status s = OpenAndReadAll(b, {}, &got);
    EXPECT_EQ(s.code(), StatusCode::kCorrupt);
    EXPECT_NE(
        std::string(s.message())
            .find(fmt::format("chunk at offset {}: length 1099511627776 exceeds the data section",
                              chunk.offset)),
        std::string::npos)
        << s.message();
  }
  {
    // A record inside the chunk claiming more than the chunk holds (CRC off to reach it).
    auto b = bytes;
    const std::size_t msg = FirstMessageInChunk(b, chunk);
    PutLe(&b, msg + 1, 8, 5000);
    ReaderOptions no_crc;
    no_crc.verify_crcs = false;
    const Status s = OpenAndReadAll(b, no_crc, &got);
    EXPECT_EQ(s.code(), StatusCode::kCorrupt);
    EXPECT_NE(
        std::string(s.message())
            .find(fmt::format(
                "chunk at offset {}, message at offset {} of its records: length 5000 runs past",
                chunk.offset, msg - ChunkRecords(b, chunk))),
        std::string::npos)
        << s.message();
  }
  {
    // Uncompressed size over the limit: refused before anything is allocated for it.
    ReaderOptions limit;
    limit.max_chunk_bytes = 2000;  // above every schema record, below the first chunk
    const Status s = OpenAndReadAll(bytes, limit, &got);
    EXPECT_EQ(s.code(), StatusCode::kBudgetExceeded);
    EXPECT_NE(std::string(s.message()).find("uncompressed size"), std::string::npos) << s.message();
  }
  {
    // An uncompressed size the compressed data cannot hold.
    auto b = SmallFile(McapCompression::kZstd);
    const Rec c = First(b, 0x06);
    PutLe(&b, c.offset + 9 + 16, 8, 2 * 1024 * 1024);
    const Status s = OpenAndReadAll(b, {}, &got);
    EXPECT_EQ(s.code(), StatusCode::kCorrupt) << s.message();
    EXPECT_NE(std::string(s.message())
                  .find(fmt::format("chunk at offset {}: zstd: the frames hold", c.offset)),
              std::string::npos)
        << s.message();
  }
}

TEST(McapReader, CrcsCatchFlippedBytes) {
  const auto bytes = SmallFile();
  std::vector<ReadMessage> original;
  ASSERT_TRUE(OpenAndReadAll(bytes, {}, &original).ok());
  const Rec chunk = First(bytes, 0x06, 1);  // the first holds only message 0 (no payload)
  auto b = bytes;
  const std::size_t msg = FirstMessageInChunk(b, chunk, 3);
  b[msg + 9 + 22 + 2] ^= 0x40;  // a payload byte of the chunk's first message
  std::vector<ReadMessage> got;
  const Status s = OpenAndReadAll(b, {}, &got);
  EXPECT_EQ(s.code(), StatusCode::kCorrupt);
  EXPECT_NE(std::string(s.message()).find(fmt::format("chunk at offset {}: CRC", chunk.offset)),
            std::string::npos)
      << s.message();
  // Without CRC checks the same file reads, with the byte changed: the CRC is what caught it.
  ReaderOptions no_crc;
  no_crc.verify_crcs = false;
  got.clear();
  ASSERT_TRUE(OpenAndReadAll(b, no_crc, &got).ok());
  ASSERT_EQ(got.size(), original.size());
  int differing = 0;
  for (std::size_t i = 0; i < got.size(); ++i) differing += got[i].data != original[i].data;
  EXPECT_EQ(differing, 1);

  // The summary CRC (a byte of a summary channel's topic) and the data section CRC (on request).
  auto c = bytes;
  const Rec summary_channel = First(c, 0x04, 0);
  ASSERT_GT(summary_channel.offset, chunk.offset);
  c[summary_channel.offset + 9 + 4 + 4 + 2] ^= 1;
  const Status ss = OpenAndReadAll(c, {}, &got);
  EXPECT_EQ(ss.code(), StatusCode::kCorrupt);
  EXPECT_NE(std::string(ss.message()).find("summary CRC"), std::string::npos) << ss.message();
  ReaderOptions data_crc;
  data_crc.verify_data_crc = true;
  ASSERT_TRUE(OpenAndReadAll(bytes, data_crc, &got).ok());
  const Status ds = OpenAndReadAll(b, data_crc, &got);
  EXPECT_NE(std::string(ds.message()).find("data section CRC"), std::string::npos) << ds.message();
}

TEST(McapReader, CraftedFieldsAreRefusedWithTheirRecord) {
  const auto bytes = SmallFile();
  const Rec chunk = First(bytes, 0x06);
  ReaderOptions no_crc;
  no_crc.verify_crcs = false;
  std::vector<ReadMessage> got;
  auto refuse = [&](std::vector<std::uint8_t> b, const ReaderOptions& o, StatusCode code,
                    const std::string& needle) {
    got.clear();
    const Status s = OpenAndReadAll(b, o, &got);
    EXPECT_EQ(s.code(), code) << s.message();
    EXPECT_NE(std::string(s.message()).find(needle), std::string::npos) << s.message();
  };
  {
    auto b = bytes;
    b[0] = 'X';
    refuse(b, {}, StatusCode::kCorrupt, "not an MCAP file");
    b = bytes;
    b[5] = '1';
    refuse(b, {}, StatusCode::kUnsupported, "major version '1'");
  }
  {
    // zstd -> zsxd in the chunk's compression name (a zstd file).
    auto b = SmallFile(McapCompression::kZstd);
    const Rec c = First(b, 0x06);
    b[c.offset + 9 + 32 + 2] = 'x';
    refuse(b, {}, StatusCode::kUnsupported,
           fmt::format("chunk at offset {}: compression 'zsxd'", c.offset));
  }
  {
    auto b = bytes;
    const std::size_t msg = FirstMessageInChunk(b, chunk);
    PutLe(&b, msg + 9, 2, 77);  // channel id
    refuse(b, no_crc, StatusCode::kCorrupt,
           fmt::format(
               "chunk at offset {}, message at offset {} of its records: message on channel 77",
               chunk.offset, msg - ChunkRecords(b, chunk)));
  }
  {
    auto b = bytes;
    const std::size_t msg = FirstMessageInChunk(b, chunk);
    PutLe(&b, msg + 9 + 6, 8, Le(b, chunk.offset + 9 + 8, 8) + 1);  // after the chunk's end time
    refuse(b, no_crc, StatusCode::kCorrupt, "outside the chunk's message time range");
  }
  {
    // The first chunk index points one byte off.
    auto b = bytes;
    const Rec index = First(b, 0x08);
    PutLe(&b, index.offset + 9 + 16, 8, Le(b, index.offset + 9 + 16, 8) + 1);
    refuse(b, no_crc, StatusCode::kCorrupt, "a chunk index names a chunk");
  }
  {
    // The footer's summary start beyond the footer.
    auto b = bytes;
    const std::size_t footer = b.size() - 8 - 29;
    PutLe(&b, footer + 9, 8, b.size());
    refuse(b, {}, StatusCode::kCorrupt, fmt::format("footer at offset {}: summary start", footer));
  }
  {
    // A header record where the data section continues.
    auto b = bytes;
    b[chunk.offset] = 0x01;
    refuse(b, {}, StatusCode::kCorrupt,
           fmt::format("header at offset {}: not allowed in the data section", chunk.offset));
  }
}

TEST(McapReader, NoFlippedByteCrashesTheReader) {
  for (const bool summary : {true, false}) {
    const auto bytes = SmallFile(McapCompression::kNone, summary);
    int refused = 0;
    for (std::size_t i = 0; i < bytes.size(); ++i) {
      auto b = bytes;
      b[i] ^= 0x5a;
      for (const bool crc : {true, false}) {
        ReaderOptions o;
        o.verify_crcs = crc;
        std::vector<ReadMessage> got;
        refused += OpenAndReadAll(b, o, &got).ok() ? 0 : 1;
      }
    }
    // Every byte is covered by a CRC or is structure, except payload bytes read without CRCs.
    EXPECT_GT(refused, static_cast<int>(bytes.size() / 2));
  }
}

}  // namespace

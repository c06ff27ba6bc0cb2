// rosbag2 SQLite storage and bag directories: Db3Writer -> Db3Reader round trip, BagReader over
// metadata.yaml layouts (several files merged by log time, MCAP and .db3 mixed, no metadata.yaml),
// and refusals naming the table, row and column (crafted databases written with SQLite directly),
// the metadata.yaml line, or the file.
#include "voxtrav/bag/db3.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "bag_testing.hpp"
#include "temp_path.hpp"
#include "voxtrav/bag/bag_reader.hpp"
#include "voxtrav/bag/mcap_writer.hpp"
#include "voxtrav/bag/ros2_definitions.hpp"

namespace {

namespace fs = std::filesystem;
using voxtrav::Status;
using voxtrav::StatusCode;
using voxtrav::bag::BagReader;
using voxtrav::bag::Db3Reader;
using voxtrav::bag::Db3Writer;
using voxtrav::test::ReadAll;
using voxtrav::test::ReadMessage;
using voxtrav::test::TempPath;

std::vector<std::uint8_t> Payload(int k) {
  std::vector<std::uint8_t> d(static_cast<std::size_t>(4 + k % 50));
  for (std::size_t b = 0; b < d.size(); ++b) d[b] = static_cast<std::uint8_t>(k * 7 + b);
  return d;
}

// A .db3 with /odom and /tf; message k on topic k % 2 at `time(k)`.
template <typename TimeFn>
std::vector<ReadMessage> WriteDb3(const std::string& path, int first, int n, TimeFn time) {
  fs::remove(path);
  std::unique_ptr<Db3Writer> w;
  Status s = Db3Writer::Create(path, 4096, &w);
  EXPECT_TRUE(s.ok()) << s.message();
  std::string odom_def, tf_def;
  EXPECT_TRUE(voxtrav::bag::Ros2MessageDefinition("nav_msgs/msg/Odometry", &odom_def).ok());
  EXPECT_TRUE(voxtrav::bag::Ros2MessageDefinition("tf2_msgs/msg/TFMessage", &tf_def).ok());
  std::int64_t ids[2];
  EXPECT_TRUE(
      w->AddTopic("/odom", "nav_msgs/msg/Odometry", "- depth: 5\n", odom_def, &ids[0]).ok());
  EXPECT_TRUE(w->AddTopic("/tf", "tf2_msgs/msg/TFMessage", "", tf_def, &ids[1]).ok());
  std::vector<ReadMessage> out;
  for (int k = first; k < first + n; ++k) {
    ReadMessage m;
    m.topic = k % 2 == 0 ? "/odom" : "/tf";
    m.log_time_ns = time(k);
    m.publish_time_ns = m.log_time_ns;
    m.data = Payload(k);
    s = w->Write(ids[k % 2], m.log_time_ns, m.data.data(), m.data.size());
    EXPECT_TRUE(s.ok()) << s.message();
    out.push_back(std::move(m));
  }
  s = w->Close();
  EXPECT_TRUE(s.ok()) << s.message();
  return out;
}

void SortByTime(std::vector<ReadMessage>* v) {
  std::stable_sort(v->begin(), v->end(), [](const ReadMessage& a, const ReadMessage& b) {
    return a.log_time_ns < b.log_time_ns;
  });
}

void ExpectSame(const std::vector<ReadMessage>& got, const std::vector<ReadMessage>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(got[i].topic, want[i].topic);
    EXPECT_EQ(got[i].log_time_ns, want[i].log_time_ns);
    EXPECT_EQ(got[i].data, want[i].data);
  }
}

void WriteText(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::trunc);
  f << text;
}

std::string Metadata(const std::vector<std::string>& files, const std::string& compression = "") {
  std::string y =
      "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n"
      "  compression_format: \"" +
      compression + "\"\n  compression_mode: \"" + (compression.empty() ? "" : "FILE") +
      "\"\n  relative_file_paths:\n";
  for (const std::string& f : files) y += "    - " + f + "\n";
  return y;
}

// A crafted database: `sql` run on a fresh file.
std::string Crafted(const std::string& name, const std::string& sql) {
  const std::string path = TempPath(name);
  fs::remove(path);
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err), SQLITE_OK) << (err ? err : "");
  sqlite3_free(err);
  sqlite3_close(db);
  return path;
}

Status OpenRead(const std::string& path, std::vector<ReadMessage>* out) {
  std::unique_ptr<BagReader> r;
  VOXTRAV_RETURN_IF_ERROR(BagReader::Open(path, {}, &r));
  return ReadAll(*r, out);
}

TEST(Db3, RoundTripInTimestampOrderWithDefinitionsAndCounts) {
  const std::string path = TempPath("round.db3");
  auto expected = WriteDb3(path, 0, 101, [](int k) { return 1000 + (k * 37) % 50; });
  SortByTime(&expected);  // ties by row id = write order
  std::unique_ptr<Db3Reader> r;
  const Status s = Db3Reader::Open(path, &r);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(r->topics().size(), 2u);
  const auto& odom = r->topics()[0];
  EXPECT_EQ(odom.name, "/odom");
  EXPECT_EQ(odom.type, "nav_msgs/msg/Odometry");
  EXPECT_EQ(odom.serialization_format, "cdr");
  EXPECT_EQ(odom.offered_qos_profiles, "- depth: 5\n");
  EXPECT_EQ(odom.definition_encoding, "ros2msg");
  EXPECT_NE(odom.definition.find("MSG: geometry_msgs/PoseWithCovariance"), std::string::npos);
  EXPECT_EQ(odom.message_count.value_or(0), 51u);
  EXPECT_EQ(r->topics()[1].message_count.value_or(0), 50u);
  std::vector<ReadMessage> got;
  const Status rs = ReadAll(*r, &got);
  ASSERT_TRUE(rs.ok()) << rs.message();
  ExpectSame(got, expected);
}

TEST(Db3, BagDirectoriesMergeFilesByLogTime) {
  const fs::path dir = TempPath("bag_dir");
  fs::create_directories(dir);
  // Two files whose times interleave, and a tie across them (the first file wins).
  auto a = WriteDb3((dir / "bag_0.db3").string(), 0, 40, [](int k) { return 100 + 2 * k; });
  auto b = WriteDb3((dir / "bag_1.db3").string(), 40, 40,
                    [](int k) { return 100 + 2 * (k - 40) + (k == 40 ? 0 : 1); });
  std::vector<ReadMessage> expected = a;
  expected.insert(expected.end(), b.begin(), b.end());
  SortByTime(&expected);

  WriteText(dir / "metadata.yaml", Metadata({"bag_0.db3", "bag_1.db3"}));
  std::vector<ReadMessage> got;
  Status s = OpenRead(dir.string(), &got);
  ASSERT_TRUE(s.ok()) << s.message();
  ExpectSame(got, expected);

  // metadata.yaml itself names the bag; without it, the files are read by name.
  got.clear();
  ASSERT_TRUE(OpenRead((dir / "metadata.yaml").string(), &got).ok());
  ExpectSame(got, expected);
  fs::remove(dir / "metadata.yaml");
  got.clear();
  s = OpenRead(dir.string(), &got);
  ASSERT_TRUE(s.ok()) << s.message();
  ExpectSame(got, expected);
  std::unique_ptr<BagReader> r;
  ASSERT_TRUE(BagReader::Open(dir.string(), {}, &r).ok());
  ASSERT_EQ(r->files().size(), 2u);
  EXPECT_EQ(r->topics()[0].message_count.value_or(0), 40u);

  // An MCAP file beside them joins the merge.
  {
    std::unique_ptr<voxtrav::bag::McapWriter> w;
    ASSERT_TRUE(voxtrav::bag::McapWriter::Create((dir / "extra.mcap").string(), {}, &w).ok());
    std::uint16_t ch = 0;
    ASSERT_TRUE(w->AddRos2Channel("/odom", "nav_msgs/msg/Odometry", "", &ch).ok());
    const auto d = Payload(999);
    ASSERT_TRUE(w->Write(ch, 101, 101, d.data(), d.size()).ok());
    ASSERT_TRUE(w->Close().ok());
  }
  got.clear();
  ASSERT_TRUE(OpenRead(dir.string(), &got).ok());
  ASSERT_EQ(got.size(), expected.size() + 1);
  const auto it = std::find_if(got.begin(), got.end(), [](const ReadMessage& m) {
    return m.log_time_ns == 101 && m.data == Payload(999);
  });
  ASSERT_NE(it, got.end());
  EXPECT_TRUE(std::is_sorted(
      got.begin(), got.end(),
      [](const ReadMessage& x, const ReadMessage& y) { return x.log_time_ns < y.log_time_ns; }));
}

TEST(Db3, BagDirectoryRefusals) {
  const fs::path dir = TempPath("bad_dir");
  fs::create_directories(dir);
  WriteDb3((dir / "bag_0.db3").string(), 0, 4, [](int k) { return k; });
  std::vector<ReadMessage> got;
  auto refuse = [&](const std::string& yaml, StatusCode code, const std::string& needle) {
    WriteText(dir / "metadata.yaml", yaml);
    const Status s = OpenRead(dir.string(), &got);
    EXPECT_EQ(s.code(), code) << s.message();
    EXPECT_NE(std::string(s.message()).find(needle), std::string::npos) << s.message();
  };
  refuse(Metadata({"bag_0.db3"}, "zstd"), StatusCode::kUnsupported,
         "compressed bag (zstd, mode FILE)");
  refuse(Metadata({"bag_0.db3", "bag_1.db3"}), StatusCode::kNotFound,
         "line 8: no file 'bag_1.db3'");
  refuse("rosbag2_bagfile_information:\n  relative_file_paths: [\n", StatusCode::kCorrupt,
         "metadata.yaml line");
  refuse("something_else: 1\n", StatusCode::kCorrupt, "no rosbag2_bagfile_information");
  refuse("rosbag2_bagfile_information:\n  version: 5\n", StatusCode::kCorrupt,
         "relative_file_paths");
  fs::remove(dir / "metadata.yaml");
  fs::remove(dir / "bag_0.db3");
  const Status empty = OpenRead(dir.string(), &got);
  EXPECT_EQ(empty.code(), StatusCode::kNotFound) << empty.message();

  // Two files that disagree on a topic's type.
  const fs::path two = TempPath("conflict_dir");
  fs::create_directories(two);
  WriteDb3((two / "a.db3").string(), 0, 2, [](int k) { return k; });
  Crafted("conflict_b.db3",
          "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT, type TEXT, serialization_format "
          "TEXT);"
          "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp INTEGER, data "
          "BLOB);"
          "INSERT INTO topics VALUES (1, '/odom', 'geometry_msgs/msg/PoseStamped', 'cdr');");
  fs::copy_file(TempPath("conflict_b.db3"), two / "b.db3");
  const Status conflict = OpenRead(two.string(), &got);
  EXPECT_EQ(conflict.code(), StatusCode::kCorrupt) << conflict.message();
  EXPECT_NE(std::string(conflict.message())
                .find("b.db3: topic '/odom' is 'geometry_msgs/msg/PoseStamped'"),
            std::string::npos)
      << conflict.message();
}

TEST(Db3, CraftedDatabasesAreRefusedWithTableRowAndColumn) {
  const std::string kTables =
      "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT, type TEXT, serialization_format "
      "TEXT);"
      "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp INTEGER, data "
      "BLOB);"
      "INSERT INTO topics VALUES (1, '/odom', 'nav_msgs/msg/Odometry', 'cdr');";
  std::vector<ReadMessage> got;
  auto refuse = [&](const std::string& name, const std::string& sql, StatusCode code,
                    const std::string& needle) {
    got.clear();
    const Status s = OpenRead(Crafted(name, sql), &got);
    EXPECT_EQ(s.code(), code) << name << ": " << s.message();
    EXPECT_NE(std::string(s.message()).find(needle), std::string::npos)
        << name << ": " << s.message();
  };
  // A Foxy-era layout (no offered_qos_profiles) reads.
  got.clear();
  const Status foxy = OpenRead(
      Crafted("foxy.db3", kTables + "INSERT INTO messages VALUES (1, 1, 5, x'00010000');"), &got);
  ASSERT_TRUE(foxy.ok()) << foxy.message();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].data, (std::vector<std::uint8_t>{0, 1, 0, 0}));

  refuse("no_messages.db3",
         "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT, type TEXT, serialization_format "
         "TEXT);",
         StatusCode::kCorrupt, "no table 'messages'");
  refuse("no_type.db3",
         "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT, serialization_format TEXT);"
         "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp INTEGER, data "
         "BLOB);",
         StatusCode::kCorrupt, "table 'topics' has no column 'type'");
  refuse("view.db3",
         "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT, type TEXT, serialization_format "
         "TEXT);"
         "CREATE TABLE m(id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp INTEGER, data BLOB);"
         "CREATE VIEW messages AS SELECT * FROM m;",
         StatusCode::kCorrupt, "no table 'messages'");
  refuse("unknown_topic.db3", kTables + "INSERT INTO messages VALUES (17, 9, 5, x'00');",
         StatusCode::kCorrupt, "messages row 17: topic_id 9 is not in the topics table");
  refuse("null_data.db3",
         kTables +
             "INSERT INTO messages VALUES (1, 1, 5, x'00'); INSERT INTO messages VALUES (4, 1, 6, "
             "NULL);",
         StatusCode::kCorrupt, "messages row 4: data is not a blob");
  refuse("text_time.db3", kTables + "INSERT INTO messages VALUES (3, 1, 'soon', x'00');",
         StatusCode::kCorrupt, "messages row 3: timestamp is not an integer");
  refuse("null_type.db3",
         "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT, type TEXT, serialization_format "
         "TEXT);"
         "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp INTEGER, data "
         "BLOB);"
         "INSERT INTO topics VALUES (2, '/odom', NULL, 'cdr');",
         StatusCode::kCorrupt, "topics row 2: column 'type' is not text");

  // Not SQLite at all: Db3Reader says so; BagReader does not recognise the file.
  const std::string junk = TempPath("junk.db3");
  voxtrav::test::WriteBytes(junk, std::vector<std::uint8_t>(4096, 0x42));
  std::unique_ptr<Db3Reader> r;
  const Status not_db = Db3Reader::Open(junk, &r);
  EXPECT_EQ(not_db.code(), StatusCode::kCorrupt) << not_db.message();
  EXPECT_NE(std::string(not_db.message()).find("not a database"), std::string::npos)
      << not_db.message();
  const Status sniff = OpenRead(junk, &got);
  EXPECT_EQ(sniff.code(), StatusCode::kUnsupported) << sniff.message();
  EXPECT_NE(std::string(sniff.message()).find("junk.db3: neither MCAP nor SQLite"),
            std::string::npos)
      << sniff.message();
  const Status missing = OpenRead(TempPath("nothing_here.db3"), &got);
  EXPECT_EQ(missing.code(), StatusCode::kNotFound) << missing.message();

  // A truncated database (half of a valid file) is refused, not crashed on.
  const std::string good = TempPath("good.db3");
  WriteDb3(good, 0, 200, [](int k) { return k; });
  auto bytes = voxtrav::test::ReadBytes(good);
  bytes.resize(bytes.size() / 2);
  const std::string half = TempPath("half.db3");
  voxtrav::test::WriteBytes(half, bytes);
  got.clear();
  EXPECT_FALSE(OpenRead(half, &got).ok());
}

TEST(Db3, CorruptIndexOrderIsRefused) {
  // Found by fuzz_bag_db3: timestamp_idx lists the rows in another order than their timestamps
  // (PRAGMA integrity_check: "row 1 missing from index"); SQLite follows the index.
  std::unique_ptr<Db3Reader> r;
  const Status s = Db3Reader::Open(VOXTRAV_BAG_TEST_DIR "/corpus/db3/index_out_of_order.db3", &r);
  ASSERT_TRUE(s.ok()) << s.message();
  std::vector<ReadMessage> got;
  const Status rs = ReadAll(*r, &got);
  EXPECT_EQ(rs.code(), StatusCode::kCorrupt) << rs.message();
  EXPECT_NE(std::string(rs.message()).find("messages row 1: timestamp 1600000000010000000 before"),
            std::string::npos)
      << rs.message();
  EXPECT_EQ(got.size(), 1u);
}

}  // namespace

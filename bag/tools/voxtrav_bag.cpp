// voxtrav-bag: what is in a ROS 2 bag, as voxtrav's readers see it.
//
//   voxtrav-bag info BAG [--json]
//
// BAG: a .mcap or .db3 file, or a rosbag2 bag directory (voxtrav/bag/bag_reader.hpp). Reads every
// message (so every record is validated) and prints the files, and per topic its type,
// serialization format, definition encoding and size, message count and log-time range.
// Exit status: 0 read to the end; 1 refused, with the reason (file, offset or row, record) on
// stderr; 2 bad arguments.
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "voxtrav/bag/bag_reader.hpp"

namespace {

struct TopicStats {
  std::uint64_t messages = 0;
  std::uint64_t bytes = 0;
  std::int64_t first_ns = std::numeric_limits<std::int64_t>::max();
  std::int64_t last_ns = std::numeric_limits<std::int64_t>::min();
};

// JSON string literal of `s` (quotes, backslashes and control characters escaped).
std::string Json(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      out += fmt::format("\\u{:04x}", static_cast<unsigned>(static_cast<unsigned char>(c)));
    } else {
      out += c;
    }
  }
  return out + "\"";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"voxtrav-bag: inspect a ROS 2 bag (MCAP, rosbag2 .db3 or a bag directory)"};
  app.require_subcommand(1);
  CLI::App* info = app.add_subcommand("info", "read every message; print files and topics");
  std::string path;
  bool json = false;
  info->add_option("BAG", path, "a .mcap / .db3 file or a rosbag2 bag directory")->required();
  info->add_flag("--json", json, "one JSON object instead of text");
  CLI11_PARSE(app, argc, argv);

  std::unique_ptr<voxtrav::bag::BagReader> bag;
  if (const voxtrav::Status s = voxtrav::bag::BagReader::Open(path, {}, &bag); !s.ok()) {
    std::fprintf(stderr, "voxtrav-bag: %s: %s\n", path.c_str(), s.message());
    return 1;
  }
  std::vector<TopicStats> stats(bag->topics().size());
  voxtrav::bag::MessageView m;
  while (true) {
    bool more = false;
    if (const voxtrav::Status s = bag->Next(&m, &more); !s.ok()) {
      std::fprintf(stderr, "voxtrav-bag: %s: %s\n", path.c_str(), s.message());
      return 1;
    }
    if (!more) break;
    TopicStats& t = stats[m.topic];
    ++t.messages;
    t.bytes += m.size;
    t.first_ns = std::min(t.first_ns, m.log_time_ns);
    t.last_ns = std::max(t.last_ns, m.log_time_ns);
  }

  const auto& topics = bag->topics();
  if (json) {
    std::string out = "{\"files\":[";
    for (std::size_t i = 0; i < bag->files().size(); ++i) {
      const auto& f = bag->files()[i];
      out += fmt::format("{}{{\"path\":{},\"format\":\"{}\"}}", i ? "," : "", Json(f.path),
                         f.format == voxtrav::bag::StorageFormat::kMcap ? "mcap" : "sqlite3");
    }
    out += "],\"topics\":[";
    for (std::size_t i = 0; i < topics.size(); ++i) {
      const auto& t = topics[i];
      const TopicStats& s = stats[i];
      out += fmt::format(
          "{}{{\"name\":{},\"type\":{},\"serialization_format\":{},\"definition_encoding\":{},"
          "\"definition_bytes\":{},\"messages\":{},\"bytes\":{},\"first_ns\":{},\"last_ns\":{}}}",
          i ? "," : "", Json(t.name), Json(t.type), Json(t.serialization_format),
          Json(t.definition_encoding), t.definition.size(), s.messages, s.bytes,
          s.messages ? s.first_ns : 0, s.messages ? s.last_ns : 0);
    }
    out += "]}\n";
    std::fputs(out.c_str(), stdout);
    return 0;
  }
  for (const auto& f : bag->files()) {
    fmt::print("file {} ({})\n", f.path,
               f.format == voxtrav::bag::StorageFormat::kMcap ? "mcap" : "sqlite3");
  }
  for (std::size_t i = 0; i < topics.size(); ++i) {
    const auto& t = topics[i];
    const TopicStats& s = stats[i];
    fmt::print("{}  {}  {}  definition {} ({} B)  {} messages  {} B", t.name,
               t.type.empty() ? "(no type)" : t.type, t.serialization_format,
               t.definition_encoding.empty() ? "none" : t.definition_encoding, t.definition.size(),
               s.messages, s.bytes);
    if (s.messages > 0) {
      fmt::print("  {:.3f} .. {:.3f} s", static_cast<double>(s.first_ns) * 1e-9,
                 static_cast<double>(s.last_ns) * 1e-9);
    }
    fmt::print("\n");
  }
  return 0;
}

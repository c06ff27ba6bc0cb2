#include "voxtrav/bag/bag_reader.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <system_error>

#include "voxtrav/bag/db3.hpp"
#include "voxtrav/bag/mcap_reader.hpp"

namespace voxtrav::bag {

namespace fs = std::filesystem;

namespace {

// The format from the first bytes of the file.
Status Sniff(const std::string& path, StorageFormat* out) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    return Status::Error(errno == ENOENT ? StatusCode::kNotFound : StatusCode::kIoError,
                         "cannot open: {}", std::strerror(errno));
  }
  char head[16] = {};
  const std::size_t n = std::fread(head, 1, sizeof(head), f);
  std::fclose(f);
  if (n >= 5 && std::memcmp(head, "\x89MCAP", 5) == 0) {
    *out = StorageFormat::kMcap;
  } else if (n == 16 && std::memcmp(head, "SQLite format 3\0", 16) == 0) {
    *out = StorageFormat::kDb3;
  } else if (n == 0) {
    return Status::Error(StatusCode::kCorrupt, "empty file");
  } else {
    return Status::Error(StatusCode::kUnsupported,
                         "neither MCAP nor SQLite (rosbag2 .db3): unknown first bytes");
  }
  return Status::Ok();
}

// rosbag2's metadata.yaml: the files and whether the bag is compressed.
Status ReadMetadata(const fs::path& dir, std::vector<BagFile>* files) {
  const fs::path yaml = dir / "metadata.yaml";
  try {
    const YAML::Node root = YAML::LoadFile(yaml.string());
    const YAML::Node info = root["rosbag2_bagfile_information"];
    if (!info || !info.IsMap()) {
      return Status::Error(StatusCode::kCorrupt,
                           "metadata.yaml: no rosbag2_bagfile_information map");
    }
    const YAML::Node compression = info["compression_format"];
    if (compression && !compression.IsNull() && !compression.as<std::string>().empty()) {
      const YAML::Node mode = info["compression_mode"];
      return Status::Error(StatusCode::kUnsupported,
                           "metadata.yaml: compressed bag ({}, mode {}) is not read; decompress "
                           "it first (ros2 bag convert)",
                           compression.as<std::string>(),
                           mode && !mode.IsNull() ? mode.as<std::string>() : std::string("?"));
    }
    const YAML::Node paths = info["relative_file_paths"];
    if (!paths || !paths.IsSequence() || paths.size() == 0) {
      return Status::Error(StatusCode::kCorrupt,
                           "metadata.yaml line {}: relative_file_paths is not a non-empty list",
                           (paths ? paths.Mark() : info.Mark()).line + 1);
    }
    for (const YAML::Node& p : paths) {
      const fs::path rel = p.as<std::string>();
      fs::path file = dir / rel;
      // Early rosbag2 wrote paths starting with the bag directory's own name.
      std::error_code ec;
      if (!fs::exists(file, ec) && rel.begin() != rel.end() && *rel.begin() == dir.filename()) {
        file = dir.parent_path() / rel;
      }
      if (!fs::is_regular_file(file, ec)) {
        return Status::Error(StatusCode::kNotFound, "metadata.yaml line {}: no file '{}'",
                             p.Mark().line + 1, rel.string());
      }
      files->push_back({file.string(), StorageFormat::kMcap});
    }
  } catch (const YAML::Exception& e) {
    return Status::Error(StatusCode::kCorrupt, "metadata.yaml line {}: {}", e.mark.line + 1, e.msg);
  }
  return Status::Ok();
}

struct Source {
  std::unique_ptr<MessageSource> reader;
  std::vector<std::size_t> topic_map;  // the reader's topic index -> BagReader topic index
  std::string name;                    // file name, for error context
  MessageView head;
  bool has_head = false;
  bool ended = false;
};

}  // namespace

struct BagReader::Impl {
  std::vector<BagFile> files;
  std::vector<TopicInfo> topics;
  std::map<std::string, std::size_t> topic_of_name;
  std::vector<Source> sources;
  std::size_t consumed = SIZE_MAX;  // the source whose head was returned last
  bool started = false;

  Status Pull(Source& s) {
    bool more = false;
    VOXTRAV_RETURN_IF_ERROR(s.reader->Next(&s.head, &more).WithContext(s.name));
    s.has_head = more;
    s.ended = !more;
    return Status::Ok();
  }

  Status Add(const BagFile& file, const ReaderOptions& options) {
    Source s;
    s.name = fs::path(file.path).filename().string();
    if (file.format == StorageFormat::kMcap) {
      std::unique_ptr<McapReader> r;
      VOXTRAV_RETURN_IF_ERROR(McapReader::Open(file.path, options, &r).WithContext(s.name));
      s.reader = std::move(r);
    } else {
      std::unique_ptr<Db3Reader> r;
      VOXTRAV_RETURN_IF_ERROR(Db3Reader::Open(file.path, &r).WithContext(s.name));
      s.reader = std::move(r);
    }
    for (const TopicInfo& t : s.reader->topics()) {
      const auto [found, inserted] = topic_of_name.emplace(t.name, topics.size());
      const std::size_t i = found->second;
      if (inserted) {
        topics.push_back(t);
      } else {
        TopicInfo& have = topics[i];
        if (have.type != t.type || have.serialization_format != t.serialization_format) {
          return Status::Error(StatusCode::kCorrupt,
                               "{}: topic '{}' is '{}' ({}) here but '{}' ({}) in an earlier file",
                               s.name, t.name, t.type, t.serialization_format, have.type,
                               have.serialization_format);
        }
        if (have.definition.empty()) {
          have.definition = t.definition;
          have.definition_encoding = t.definition_encoding;
        }
        if (have.message_count && t.message_count) {
          *have.message_count += *t.message_count;
        } else {
          have.message_count.reset();
        }
      }
      s.topic_map.push_back(i);
    }
    sources.push_back(std::move(s));
    return Status::Ok();
  }

  Status Next(MessageView* msg, bool* more) {
    if (!started) {
      for (Source& s : sources) VOXTRAV_RETURN_IF_ERROR(Pull(s));
      started = true;
    } else if (consumed != SIZE_MAX) {
      VOXTRAV_RETURN_IF_ERROR(Pull(sources[consumed]));
    }
    consumed = SIZE_MAX;
    for (std::size_t i = 0; i < sources.size(); ++i) {
      if (!sources[i].has_head) continue;
      if (consumed == SIZE_MAX ||
          sources[i].head.log_time_ns < sources[consumed].head.log_time_ns) {
        consumed = i;
      }
    }
    if (consumed == SIZE_MAX) {
      *more = false;
      return Status::Ok();
    }
    Source& s = sources[consumed];
    *msg = s.head;
    msg->topic = s.topic_map[s.head.topic];
    s.has_head = false;
    *more = true;
    return Status::Ok();
  }
};

BagReader::BagReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
BagReader::~BagReader() = default;

Status BagReader::Open(const std::string& path, const ReaderOptions& options,
                       std::unique_ptr<BagReader>* out) {
  auto impl = std::make_unique<Impl>();
  fs::path p(path);
  std::error_code ec;
  if (p.filename() == "metadata.yaml") p = p.parent_path();
  if (fs::is_directory(p, ec)) {
    if (fs::exists(p / "metadata.yaml", ec)) {
      VOXTRAV_RETURN_IF_ERROR(ReadMetadata(p, &impl->files).WithContext(p.filename().string()));
    } else {
      for (const fs::directory_entry& e : fs::directory_iterator(p, ec)) {
        const std::string ext = e.path().extension().string();
        if (e.is_regular_file(ec) && (ext == ".db3" || ext == ".mcap")) {
          impl->files.push_back({e.path().string(), StorageFormat::kMcap});
        }
      }
      if (ec) return Status::Error(StatusCode::kIoError, "{}: {}", path, ec.message());
      std::sort(impl->files.begin(), impl->files.end(),
                [](const BagFile& a, const BagFile& b) { return a.path < b.path; });
      if (impl->files.empty()) {
        return Status::Error(StatusCode::kNotFound,
                             "{}: no metadata.yaml and no .db3 or .mcap files", path);
      }
    }
  } else {
    impl->files.push_back({path, StorageFormat::kMcap});
  }
  for (BagFile& f : impl->files) {
    VOXTRAV_RETURN_IF_ERROR(
        Sniff(f.path, &f.format).WithContext(fs::path(f.path).filename().string()));
    VOXTRAV_RETURN_IF_ERROR(impl->Add(f, options));
  }
  out->reset(new BagReader(std::move(impl)));
  return Status::Ok();
}

const std::vector<TopicInfo>& BagReader::topics() const { return impl_->topics; }
Status BagReader::Next(MessageView* msg, bool* more) { return impl_->Next(msg, more); }
const std::vector<BagFile>& BagReader::files() const { return impl_->files; }

}  // namespace voxtrav::bag

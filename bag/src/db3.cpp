#include "voxtrav/bag/db3.hpp"

#include <sqlite3.h>
#include <sys/stat.h>

#include <cstdint>
#include <map>
#include <set>
#include <utility>
#include <vector>

namespace voxtrav::bag {

namespace {

StatusCode CodeOf(int rc) noexcept {
  switch (rc & 0xff) {
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
    case SQLITE_FORMAT:
    case SQLITE_SCHEMA:
    case SQLITE_ERROR:
    case SQLITE_MISMATCH:
    case SQLITE_TOOBIG:
      return StatusCode::kCorrupt;
    case SQLITE_CANTOPEN:
      return StatusCode::kNotFound;
    case SQLITE_NOMEM:
      return StatusCode::kBudgetExceeded;
    default:
      return StatusCode::kIoError;
  }
}

Status SqlError(sqlite3* db, int rc, const char* what) {
  return Status::Error(CodeOf(rc), "{}: {}", what,
                       db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc));
}

// A prepared statement, finalized on destruction.
class Statement {
 public:
  Statement() = default;
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  Status Prepare(sqlite3* db, const std::string& sql, const char* what) {
    sqlite3_finalize(stmt_);
    stmt_ = nullptr;
    const int rc =
        sqlite3_prepare_v2(db, sql.c_str(), static_cast<int>(sql.size()), &stmt_, nullptr);
    if (rc != SQLITE_OK) return SqlError(db, rc, what);
    return Status::Ok();
  }
  sqlite3_stmt* get() const noexcept { return stmt_; }

 private:
  sqlite3_stmt* stmt_ = nullptr;
};

// Steps `s`: *row = true with a row, false when done; an error names `what`.
Status Step(sqlite3* db, sqlite3_stmt* s, const char* what, bool* row) {
  const int rc = sqlite3_step(s);
  if (rc == SQLITE_ROW) {
    *row = true;
    return Status::Ok();
  }
  if (rc == SQLITE_DONE) {
    *row = false;
    return Status::Ok();
  }
  return SqlError(db, rc, what);
}

Status TextColumn(sqlite3_stmt* s, int col, const char* table, std::int64_t row, const char* name,
                  bool null_ok, std::string* out) {
  const int type = sqlite3_column_type(s, col);
  if (type == SQLITE_NULL && null_ok) {
    out->clear();
    return Status::Ok();
  }
  if (type != SQLITE_TEXT) {
    return Status::Error(StatusCode::kCorrupt, "{} row {}: column '{}' is not text", table, row,
                         name);
  }
  const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(s, col));
  out->assign(p != nullptr ? p : "", static_cast<std::size_t>(sqlite3_column_bytes(s, col)));
  return Status::Ok();
}

}  // namespace

struct Db3Reader::Impl {
  sqlite3* db = nullptr;
  std::vector<TopicInfo> topics;
  std::map<std::int64_t, std::size_t> topic_of_id;
  std::map<std::string, std::size_t> topic_of_name;
  Statement messages;
  std::int64_t last_time = INT64_MIN;  // of the row returned last
  bool done = false;
  bool failed = false;

  // close_v2: the connection goes once the statements (members, finalized after this body)
  // are gone.
  ~Impl() { sqlite3_close_v2(db); }

  // Names of the columns of `table`, or kCorrupt naming the table if it is not a table.
  Status Columns(const char* table, std::set<std::string>* out) {
    Statement kind;
    VOXTRAV_RETURN_IF_ERROR(
        kind.Prepare(db, "SELECT type FROM sqlite_master WHERE name = ?1", "reading the schema"));
    sqlite3_bind_text(kind.get(), 1, table, -1, SQLITE_STATIC);
    bool row = false;
    VOXTRAV_RETURN_IF_ERROR(Step(db, kind.get(), "reading the schema", &row));
    std::string type;
    if (row)
      VOXTRAV_RETURN_IF_ERROR(TextColumn(kind.get(), 0, "sqlite_master", 0, "type", true, &type));
    if (!row || type != "table") {
      return Status::Error(row ? StatusCode::kCorrupt : StatusCode::kNotFound,
                           "no table '{}' (not a rosbag2 database)", table);
    }
    Statement info;
    VOXTRAV_RETURN_IF_ERROR(
        info.Prepare(db, "SELECT name FROM pragma_table_info(?1)", "reading the schema"));
    sqlite3_bind_text(info.get(), 1, table, -1, SQLITE_STATIC);
    while (true) {
      VOXTRAV_RETURN_IF_ERROR(Step(db, info.get(), "reading the schema", &row));
      if (!row) break;
      std::string name;
      VOXTRAV_RETURN_IF_ERROR(TextColumn(info.get(), 0, table, 0, "name", true, &name));
      out->insert(std::move(name));
    }
    return Status::Ok();
  }

  static Status Require(const std::set<std::string>& have, const char* table,
                        std::initializer_list<const char*> names) {
    for (const char* n : names) {
      if (have.count(n) == 0) {
        return Status::Error(StatusCode::kCorrupt, "table '{}' has no column '{}'", table, n);
      }
    }
    return Status::Ok();
  }

  Status Open(const std::string& path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
      return Status::Error(StatusCode::kNotFound, "no such file");
    }
    int rc =
        sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX, nullptr);
    if (rc != SQLITE_OK) return SqlError(db, rc, "opening");
    // The file is untrusted: nothing in its schema (views, triggers, functions) may run.
    sqlite3_db_config(db, SQLITE_DBCONFIG_DEFENSIVE, 1, nullptr);
    sqlite3_db_config(db, SQLITE_DBCONFIG_TRUSTED_SCHEMA, 0, nullptr);
    sqlite3_db_config(db, SQLITE_DBCONFIG_ENABLE_TRIGGER, 0, nullptr);
    sqlite3_db_config(db, SQLITE_DBCONFIG_ENABLE_VIEW, 0, nullptr);

    std::set<std::string> topic_cols, message_cols;
    // A database without rosbag2's tables is not a bag: kCorrupt like any other malformed bag.
    auto required = [](const Status& missing) {
      return missing.code() == StatusCode::kNotFound
                 ? Status::Error(StatusCode::kCorrupt, "{}", missing.message())
                 : missing;
    };
    VOXTRAV_RETURN_IF_ERROR(required(Columns("topics", &topic_cols)));
    VOXTRAV_RETURN_IF_ERROR(
        Require(topic_cols, "topics", {"id", "name", "type", "serialization_format"}));
    VOXTRAV_RETURN_IF_ERROR(required(Columns("messages", &message_cols)));
    VOXTRAV_RETURN_IF_ERROR(
        Require(message_cols, "messages", {"id", "topic_id", "timestamp", "data"}));

    const bool has_qos = topic_cols.count("offered_qos_profiles") != 0;
    Statement t;
    VOXTRAV_RETURN_IF_ERROR(t.Prepare(db,
                                      std::string("SELECT id, name, type, serialization_format, ") +
                                          (has_qos ? "offered_qos_profiles" : "NULL") +
                                          " FROM topics ORDER BY id",
                                      "reading topics"));
    while (true) {
      bool row = false;
      VOXTRAV_RETURN_IF_ERROR(Step(db, t.get(), "reading topics", &row));
      if (!row) break;
      if (sqlite3_column_type(t.get(), 0) != SQLITE_INTEGER) {
        return Status::Error(StatusCode::kCorrupt, "topics: a row's id is not an integer");
      }
      const std::int64_t id = sqlite3_column_int64(t.get(), 0);
      TopicInfo info;
      VOXTRAV_RETURN_IF_ERROR(TextColumn(t.get(), 1, "topics", id, "name", false, &info.name));
      VOXTRAV_RETURN_IF_ERROR(TextColumn(t.get(), 2, "topics", id, "type", false, &info.type));
      VOXTRAV_RETURN_IF_ERROR(TextColumn(t.get(), 3, "topics", id, "serialization_format", false,
                                         &info.serialization_format));
      VOXTRAV_RETURN_IF_ERROR(TextColumn(t.get(), 4, "topics", id, "offered_qos_profiles", true,
                                         &info.offered_qos_profiles));
      if (topic_of_id.count(id) != 0) {
        return Status::Error(StatusCode::kCorrupt, "topics row {}: id used twice", id);
      }
      const auto [found, inserted] = topic_of_name.emplace(info.name, topics.size());
      const std::size_t index = found->second;
      if (inserted) {
        info.message_count = 0;
        topics.push_back(std::move(info));
      } else if (topics[index].type != info.type ||
                 topics[index].serialization_format != info.serialization_format) {
        return Status::Error(StatusCode::kCorrupt,
                             "topics row {}: topic '{}' listed again with type '{}' ({})", id,
                             info.name, info.type, info.serialization_format);
      }
      topic_of_id[id] = index;
    }

    std::set<std::string> def_cols;
    if (Columns("message_definitions", &def_cols).ok() &&
        Require(def_cols, "message_definitions",
                {"topic_type", "encoding", "encoded_message_definition"})
            .ok()) {
      Statement d;
      VOXTRAV_RETURN_IF_ERROR(d.Prepare(db,
                                        "SELECT topic_type, encoding, encoded_message_definition "
                                        "FROM message_definitions ORDER BY id",
                                        "reading message_definitions"));
      for (std::int64_t n = 1;; ++n) {
        bool row = false;
        VOXTRAV_RETURN_IF_ERROR(Step(db, d.get(), "reading message_definitions", &row));
        if (!row) break;
        std::string type, encoding, text;
        VOXTRAV_RETURN_IF_ERROR(
            TextColumn(d.get(), 0, "message_definitions", n, "topic_type", false, &type));
        VOXTRAV_RETURN_IF_ERROR(
            TextColumn(d.get(), 1, "message_definitions", n, "encoding", true, &encoding));
        VOXTRAV_RETURN_IF_ERROR(TextColumn(d.get(), 2, "message_definitions", n,
                                           "encoded_message_definition", true, &text));
        if (text.empty()) continue;
        for (TopicInfo& topic : topics) {
          if (topic.type == type && topic.definition.empty()) {
            topic.definition_encoding = encoding;
            topic.definition = text;
          }
        }
      }
    }

    Statement c;
    VOXTRAV_RETURN_IF_ERROR(
        c.Prepare(db, "SELECT topic_id, COUNT(*), MIN(id) FROM messages GROUP BY topic_id",
                  "counting messages"));
    while (true) {
      bool row = false;
      VOXTRAV_RETURN_IF_ERROR(Step(db, c.get(), "counting messages", &row));
      if (!row) break;
      const std::int64_t first = sqlite3_column_int64(c.get(), 2);
      if (sqlite3_column_type(c.get(), 0) != SQLITE_INTEGER) {
        return Status::Error(StatusCode::kCorrupt, "messages row {}: topic_id is not an integer",
                             first);
      }
      const std::int64_t topic_id = sqlite3_column_int64(c.get(), 0);
      const auto it = topic_of_id.find(topic_id);
      if (it == topic_of_id.end()) {
        return Status::Error(StatusCode::kCorrupt,
                             "messages row {}: topic_id {} is not in the topics table", first,
                             topic_id);
      }
      *topics[it->second].message_count +=
          static_cast<std::uint64_t>(sqlite3_column_int64(c.get(), 1));
    }
    return messages.Prepare(db,
                            "SELECT id, topic_id, timestamp, data FROM messages "
                            "ORDER BY timestamp, id",
                            "reading messages");
  }

  Status Next(MessageView* msg, bool* more) {
    if (failed) return Status::Error(StatusCode::kInternal, "reader used after an error");
    if (done) {
      *more = false;
      return Status::Ok();
    }
    sqlite3_stmt* s = messages.get();
    bool row = false;
    Status st = Step(db, s, "reading messages", &row);
    if (!st.ok()) {
      failed = true;
      return st;
    }
    if (!row) {
      done = true;
      *more = false;
      return Status::Ok();
    }
    const std::int64_t id = sqlite3_column_int64(s, 0);
    const char* bad = sqlite3_column_type(s, 0) != SQLITE_INTEGER   ? "id is not an integer"
                      : sqlite3_column_type(s, 1) != SQLITE_INTEGER ? "topic_id is not an integer"
                      : sqlite3_column_type(s, 2) != SQLITE_INTEGER ? "timestamp is not an integer"
                      : sqlite3_column_type(s, 3) != SQLITE_BLOB    ? "data is not a blob"
                                                                    : nullptr;
    if (bad != nullptr) {
      failed = true;
      return Status::Error(StatusCode::kCorrupt, "messages row {}: {}", id, bad);
    }
    const std::int64_t topic_id = sqlite3_column_int64(s, 1);
    const auto it = topic_of_id.find(topic_id);
    if (it == topic_of_id.end()) {
      failed = true;
      return Status::Error(StatusCode::kCorrupt,
                           "messages row {}: topic_id {} is not in the topics table", id, topic_id);
    }
    const std::int64_t timestamp = sqlite3_column_int64(s, 2);
    if (timestamp < last_time) {
      // SQLite follows timestamp_idx; an index that disagrees with its table (a corrupt file)
      // would hand rows out of order.
      failed = true;
      return Status::Error(StatusCode::kCorrupt,
                           "messages row {}: timestamp {} before the previous row's {} (the "
                           "timestamp index disagrees with the table)",
                           id, timestamp, last_time);
    }
    last_time = timestamp;
    msg->topic = it->second;
    msg->log_time_ns = timestamp;
    msg->publish_time_ns = msg->log_time_ns;
    msg->sequence = 0;
    msg->data = static_cast<const std::uint8_t*>(sqlite3_column_blob(s, 3));
    msg->size = static_cast<std::size_t>(sqlite3_column_bytes(s, 3));
    if (msg->data == nullptr && msg->size != 0) {
      failed = true;
      return SqlError(db, sqlite3_errcode(db), "reading messages");
    }
    *more = true;
    return Status::Ok();
  }
};

Db3Reader::Db3Reader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Db3Reader::~Db3Reader() = default;

Status Db3Reader::Open(const std::string& path, std::unique_ptr<Db3Reader>* out) {
  auto impl = std::make_unique<Impl>();
  VOXTRAV_RETURN_IF_ERROR(impl->Open(path));
  out->reset(new Db3Reader(std::move(impl)));
  return Status::Ok();
}

const std::vector<TopicInfo>& Db3Reader::topics() const { return impl_->topics; }
Status Db3Reader::Next(MessageView* msg, bool* more) { return impl_->Next(msg, more); }

struct Db3Writer::Impl {
  std::string path;
  sqlite3* db = nullptr;
  Statement insert_topic;
  Statement insert_definition;
  Statement insert_message;
  std::set<std::string> defined;
  bool closed = false;

  ~Impl() { sqlite3_close_v2(db); }  // as Db3Reader::Impl

  Status Exec(const char* sql, const char* what) {
    char* err = nullptr;
    const int rc = sqlite3_exec(db, sql, nullptr, nullptr, &err);
    if (rc != SQLITE_OK) {
      const Status s = Status::Error(CodeOf(rc), "{}: {}: {}", path, what,
                                     err != nullptr ? err : sqlite3_errstr(rc));
      sqlite3_free(err);
      return s;
    }
    return Status::Ok();
  }
};

Db3Writer::Db3Writer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Db3Writer::~Db3Writer() = default;

Status Db3Writer::Create(const std::string& path, int page_size, std::unique_ptr<Db3Writer>* out) {
  if (page_size < 512 || page_size > 65536 || (page_size & (page_size - 1)) != 0) {
    return Status::Error(StatusCode::kInvalidArgument, "page size {} (512 .. 65536, a power of 2)",
                         page_size);
  }
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) {
    return Status::Error(StatusCode::kInvalidArgument, "{} exists", path);
  }
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  const int rc =
      sqlite3_open_v2(path.c_str(), &impl->db,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) return SqlError(impl->db, rc, path.c_str());
  const std::string pragma = fmt::format("PRAGMA page_size = {};", page_size);
  VOXTRAV_RETURN_IF_ERROR(impl->Exec(pragma.c_str(), "page size"));
  VOXTRAV_RETURN_IF_ERROR(impl->Exec(
      "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);"
      "CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, "
      "metadata TEXT NOT NULL);"
      "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, "
      "serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL, "
      "type_description_hash TEXT NOT NULL);"
      "CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL, "
      "encoding TEXT NOT NULL, encoded_message_definition TEXT NOT NULL, "
      "type_description_hash TEXT NOT NULL);"
      "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, "
      "timestamp INTEGER NOT NULL, data BLOB NOT NULL);"
      "CREATE INDEX timestamp_idx ON messages (timestamp ASC);"
      "INSERT INTO schema(schema_version, ros_distro) VALUES (4, 'voxtrav');"
      "BEGIN;",
      "creating the tables"));
  VOXTRAV_RETURN_IF_ERROR(impl->insert_topic.Prepare(
      impl->db,
      "INSERT INTO topics(name, type, serialization_format, offered_qos_profiles, "
      "type_description_hash) VALUES (?1, ?2, 'cdr', ?3, '')",
      "preparing"));
  VOXTRAV_RETURN_IF_ERROR(impl->insert_definition.Prepare(
      impl->db,
      "INSERT INTO message_definitions(topic_type, encoding, encoded_message_definition, "
      "type_description_hash) VALUES (?1, 'ros2msg', ?2, '')",
      "preparing"));
  VOXTRAV_RETURN_IF_ERROR(impl->insert_message.Prepare(
      impl->db, "INSERT INTO messages(topic_id, timestamp, data) VALUES (?1, ?2, ?3)",
      "preparing"));
  out->reset(new Db3Writer(std::move(impl)));
  return Status::Ok();
}

Status Db3Writer::AddTopic(std::string_view name, std::string_view type, std::string_view qos,
                           std::string_view definition, std::int64_t* id) {
  Impl& m = *impl_;
  sqlite3_stmt* s = m.insert_topic.get();
  sqlite3_reset(s);
  sqlite3_bind_text(s, 1, name.data(), static_cast<int>(name.size()), SQLITE_TRANSIENT);
  sqlite3_bind_text(s, 2, type.data(), static_cast<int>(type.size()), SQLITE_TRANSIENT);
  sqlite3_bind_text(s, 3, qos.data(), static_cast<int>(qos.size()), SQLITE_TRANSIENT);
  bool row = false;
  VOXTRAV_RETURN_IF_ERROR(Step(m.db, s, "inserting a topic", &row));
  *id = sqlite3_last_insert_rowid(m.db);
  if (!definition.empty() && m.defined.insert(std::string(type)).second) {
    sqlite3_stmt* d = m.insert_definition.get();
    sqlite3_reset(d);
    sqlite3_bind_text(d, 1, type.data(), static_cast<int>(type.size()), SQLITE_TRANSIENT);
    sqlite3_bind_text(d, 2, definition.data(), static_cast<int>(definition.size()),
                      SQLITE_TRANSIENT);
    VOXTRAV_RETURN_IF_ERROR(Step(m.db, d, "inserting a message definition", &row));
  }
  return Status::Ok();
}

Status Db3Writer::Write(std::int64_t topic_id, std::int64_t timestamp_ns, const std::uint8_t* data,
                        std::size_t size) {
  Impl& m = *impl_;
  sqlite3_stmt* s = m.insert_message.get();
  sqlite3_reset(s);
  sqlite3_bind_int64(s, 1, topic_id);
  sqlite3_bind_int64(s, 2, timestamp_ns);
  static const std::uint8_t kEmpty = 0;
  sqlite3_bind_blob64(s, 3, size == 0 ? &kEmpty : data, size, SQLITE_STATIC);
  bool row = false;
  return Step(m.db, s, "inserting a message", &row);
}

Status Db3Writer::Close() {
  Impl& m = *impl_;
  if (m.closed) return Status::Ok();
  VOXTRAV_RETURN_IF_ERROR(m.Exec("COMMIT;", "committing"));
  m.closed = true;
  return Status::Ok();
}

}  // namespace voxtrav::bag

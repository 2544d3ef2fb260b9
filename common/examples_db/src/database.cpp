#include "tbt/examples/database.hpp"
#include "tbt/core/files.hpp"
#include "tbt/core/text.hpp"
#include "interchange.hpp"

#include <fcntl.h>
#include <stdio.h>  // renameat2
#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <bit>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <string_view>
#include <thread>

namespace tbt::examples {
namespace {

// "TbTE" in the SQLite header: tells our files from other applications' SQLite files.
constexpr std::int32_t kApplicationId = 0x54625445;
// Long enough that a second process (editor + interpreter on one profile) waits instead of failing.
constexpr int kBusyTimeoutMs = 10000;

template <class... A>
std::string cat(const A&... parts) {
  std::ostringstream out;
  (out << ... << parts);
  return out.str();
}

// ---- vectors as little-endian BLOBs (explicit byte order: the file is portable) ----

template <class T>
using Bits = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>;

template <class T>
std::vector<unsigned char> encode(const std::vector<T>& v) {
  std::vector<unsigned char> out(v.size() * sizeof(T));
  for (std::size_t i = 0; i < v.size(); ++i) {
    const auto bits = std::bit_cast<Bits<T>>(v[i]);
    for (std::size_t b = 0; b < sizeof(T); ++b) {
      out[i * sizeof(T) + b] = static_cast<unsigned char>(bits >> (8 * b));
    }
  }
  return out;
}

template <class T>
std::vector<T> decode(const unsigned char* p, std::size_t count) {
  std::vector<T> out(count);
  for (std::size_t i = 0; i < count; ++i) {
    Bits<T> bits = 0;
    for (std::size_t b = 0; b < sizeof(T); ++b) {
      bits |= static_cast<Bits<T>>(p[i * sizeof(T) + b]) << (8 * b);
    }
    out[i] = std::bit_cast<T>(bits);
  }
  return out;
}

std::optional<ExampleState> state_from_int(std::int64_t v) {
  if (v == static_cast<int>(ExampleState::kActive)) return ExampleState::kActive;
  if (v == static_cast<int>(ExampleState::kDisabled)) return ExampleState::kDisabled;
  return std::nullopt;
}

Result<void> fsync_dir(const std::filesystem::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0)
    return make_error(cat(dir.string(), ": cannot open directory: ", std::strerror(errno)));
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0) return make_error(cat(dir.string(), ": fsync of directory: ", std::strerror(err)));
  return {};
}

std::filesystem::path dir_of(const std::filesystem::path& file) {
  auto dir = file.parent_path();
  return dir.empty() ? std::filesystem::path(".") : dir;
}

struct DbClose {
  void operator()(sqlite3* db) const { sqlite3_close_v2(db); }
};
struct StmtFinalize {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using DbPtr = std::unique_ptr<sqlite3, DbClose>;
using StmtPtr = std::unique_ptr<sqlite3_stmt, StmtFinalize>;

// A kept statement is reset (and its bindings cleared) whatever path leaves the scope.
class Use {
 public:
  explicit Use(sqlite3_stmt* s) : s_(s) {}
  ~Use() {
    sqlite3_reset(s_);
    sqlite3_clear_bindings(s_);
  }
  Use(const Use&) = delete;
  Use& operator=(const Use&) = delete;

 private:
  sqlite3_stmt* s_;
};

// What open() found: nothing yet, ours at this build's schema, or ours at an older one.
enum class State { kFresh, kOurs, kOlder };

constexpr const char* kCreateSchema = R"sql(
CREATE TABLE meta (
  singleton INTEGER PRIMARY KEY CHECK (singleton = 1),
  schema_version INTEGER NOT NULL,
  robot_name TEXT NOT NULL,
  fingerprint TEXT NOT NULL,
  motors INTEGER NOT NULL,
  sensors INTEGER NOT NULL,
  context INTEGER NOT NULL,
  created REAL NOT NULL
);
CREATE TABLE examples (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  episode INTEGER NOT NULL,
  user TEXT NOT NULL,
  time REAL NOT NULL,
  touch BLOB NOT NULL,
  context BLOB NOT NULL,
  shown BLOB NOT NULL,
  stored BLOB NOT NULL,
  prediction_before BLOB NOT NULL,
  motion TEXT NOT NULL,
  keyframe INTEGER NOT NULL,
  config TEXT NOT NULL,
  original_id INTEGER,
  state INTEGER NOT NULL DEFAULT 0 CHECK (state IN (0, 1))
);
CREATE TABLE deleted (
  id INTEGER PRIMARY KEY,
  episode INTEGER NOT NULL,
  user TEXT NOT NULL,
  time REAL NOT NULL
);
)sql";

// Schema 1 -> 2: every example active, no tombstones yet. In open()'s write transaction, with the
// version in the header and in meta, so the migration happens whole or not at all.
constexpr const char* kMigrate1To2 = R"sql(
ALTER TABLE examples ADD COLUMN state INTEGER NOT NULL DEFAULT 0 CHECK (state IN (0, 1));
CREATE TABLE deleted (
  id INTEGER PRIMARY KEY,
  episode INTEGER NOT NULL,
  user TEXT NOT NULL,
  time REAL NOT NULL
);
UPDATE meta SET schema_version = 2 WHERE singleton = 1;
PRAGMA user_version = 2;
)sql";

// Schema 2 -> 3: meta.context becomes the base length (the joints and the tilt); every example
// keeps its context as it is, of the layout the file had (a file made with the CoG velocity has
// meta.context = cog_context: its rows stay of that layout, which schema 3 reads as such). Run
// after kContextLengthsOfSchema2 found every row of the length schema 2 gave it, in the same
// write transaction as the steps before it: whole or not at all.
constexpr const char* kMigrate2To3 = R"sql(
UPDATE meta SET context = motors + 2, schema_version = 3 WHERE singleton = 1;
PRAGMA user_version = 3;
)sql";
// The first example whose context BLOB is not of the one length schemas 1 and 2 give every
// example (meta.context): damaged there, and schema 3 could read it as an example of the other
// layout, so the migration refuses it instead. (A context that is no BLOB is damage that schema 3
// reports as such on reading.)
constexpr const char* kContextLengthsOfSchema2 =
    "SELECT id, length(context), (SELECT context FROM meta WHERE singleton = 1) FROM examples "
    "WHERE typeof(context) = 'blob' AND "
    "length(context) != 8 * (SELECT context FROM meta WHERE singleton = 1) ORDER BY id LIMIT 1";

#define TBT_EXAMPLE_COLUMNS                                                                    \
  "SELECT id, episode, user, time, touch, context, shown, stored, prediction_before, motion, " \
  "keyframe, config, original_id, state FROM examples "
constexpr const char* kSelectAll = TBT_EXAMPLE_COLUMNS "ORDER BY id";
constexpr const char* kSelectOne = TBT_EXAMPLE_COLUMNS "WHERE id = ?1";
#undef TBT_EXAMPLE_COLUMNS

double unix_now() {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

// An SQLite file without tables where a database is expected: not ours (we link ours into place
// whole), so not taken over.
Error not_ours_empty(const std::string& name) {
  return Error{ErrorCode::kInvalidArgument,
               cat(name, ": not a TbT examples database (an SQLite file with no tables, not made "
                         "by TbT); remove it to start this profile anew")};
}

}  // namespace

struct Database::Impl {
  std::filesystem::path path;
  std::string name;  // the path as text, for messages
  RobotInfo robot;
  DbPtr db;  // declared before the statements: destroyed after them
  StmtPtr begin, commit, rollback, insert, select_all, select_one, count, update_state, drop_row,
      add_tombstone, select_tombstones;
  mutable std::mutex mutex;  // one statement set, so one user at a time

  std::string sql_error(std::string_view what) const {
    return cat(name, ": ", what, ": ", sqlite3_errmsg(db.get()));
  }

  std::unexpected<Error> not_sqlite() const {
    return make_error(cat(name, ": not a TbT examples database (not an SQLite file: ",
                          sqlite3_errmsg(db.get()), ")"));
  }

  Result<void> exec(const char* sql, std::string_view what) const {
    char* msg = nullptr;
    if (sqlite3_exec(db.get(), sql, nullptr, nullptr, &msg) != SQLITE_OK) {
      std::string text = msg ? msg : sqlite3_errmsg(db.get());
      sqlite3_free(msg);
      return make_error(cat(name, ": ", what, ": ", text));
    }
    return {};
  }

  Result<StmtPtr> prepare(const char* sql, bool keep) const {
    sqlite3_stmt* s = nullptr;
    const unsigned flags = keep ? SQLITE_PREPARE_PERSISTENT : 0;
    const int rc = sqlite3_prepare_v3(db.get(), sql, -1, flags, &s, nullptr);
    if (rc == SQLITE_NOTADB) return not_sqlite();
    if (rc != SQLITE_OK) return make_error(sql_error(cat("cannot prepare '", sql, "'")));
    return StmtPtr(s);
  }

  // The one value of a single-row query, e.g. a PRAGMA. SQLITE_NOTADB is the "not SQLite" case.
  Result<std::int64_t> query_int(const char* sql) const {
    auto s = prepare(sql, false);
    if (!s) return std::unexpected(s.error());
    const int rc = sqlite3_step(s->get());
    if (rc == SQLITE_NOTADB) return not_sqlite();
    if (rc != SQLITE_ROW) return make_error(sql_error(cat("cannot read (", sql, ")")));
    return sqlite3_column_int64(s->get(), 0);
  }

  Result<RobotInfo> read_meta(std::int64_t user_version) const {
    auto s = prepare(
        "SELECT schema_version, robot_name, fingerprint, motors, sensors, context FROM meta "
        "WHERE singleton = 1",
        false);
    if (!s) return std::unexpected(s.error());
    const int rc = sqlite3_step(s->get());
    if (rc == SQLITE_DONE) return make_error(cat(name, ": damaged: the meta table is empty"));
    if (rc != SQLITE_ROW) return make_error(sql_error("cannot read the meta table"));
    sqlite3_stmt* q = s->get();
    const auto version = sqlite3_column_int64(q, 0);
    if (version != user_version) {
      return make_error(cat(name, ": damaged: the meta table says schema version ", version,
                            ", the file header ", user_version));
    }
    RobotInfo r;
    const auto* text = sqlite3_column_text(q, 1);
    r.name = text ? reinterpret_cast<const char*>(text) : "";
    const auto* fp = sqlite3_column_text(q, 2);
    auto fingerprint = interchange::parse_hex16(fp ? reinterpret_cast<const char*>(fp) : "");
    if (!fingerprint)
      return make_error(cat(name, ": damaged: the meta fingerprint is not 16 hex digits"));
    r.fingerprint = *fingerprint;
    for (int col = 3; col <= 5; ++col) {
      if (sqlite3_column_type(q, col) != SQLITE_INTEGER || sqlite3_column_int64(q, col) < 0) {
        return make_error(
            cat(name, ": damaged: meta column ", sqlite3_column_name(q, col), " is not a count"));
      }
    }
    r.motors = static_cast<std::size_t>(sqlite3_column_int64(q, 3));
    r.sensors = static_cast<std::size_t>(sqlite3_column_int64(q, 4));
    r.context = static_cast<std::size_t>(sqlite3_column_int64(q, 5));
    return r;
  }

  // What the file is: fresh (to be created), or ours and for this robot; anything else refused.
  // Reads only, so a refused file is left exactly as it was.
  Result<State> inspect() const {
    auto app = query_int("PRAGMA application_id");
    if (!app) return std::unexpected(app.error());
    auto version = query_int("PRAGMA user_version");
    if (!version) return std::unexpected(version.error());
    auto objects = query_int("SELECT count(*) FROM sqlite_master");
    if (!objects) return std::unexpected(objects.error());
    if (*app == 0 && *version == 0 && *objects == 0) return State::kFresh;
    if (*app != kApplicationId) {
      return make_error(cat(name,
                            ": not a TbT examples database (an SQLite file of another "
                            "application: application_id ",
                            *app, ", ", *objects, " schema objects)"));
    }
    if (*version > kSchemaVersion) {
      return make_error(cat(name, ": schema version ", *version, " is newer than this build's (",
                            kSchemaVersion, "); open it with a newer TbT (the file is unchanged)"));
    }
    if (*version < 1) {
      return make_error(cat(name, ": not a TbT examples database (schema version ", *version, ")"));
    }
    std::vector<const char*> tables = {"meta", "examples"};
    if (*version >= 2) tables.push_back("deleted");
    for (const char* table : tables) {
      auto has = query_int(
          cat("SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = '", table, "'")
              .c_str());
      if (!has) return std::unexpected(has.error());
      if (*has == 0) {
        return make_error(
            cat(name, ": not a TbT examples database (or damaged): no '", table, "' table"));
      }
    }
    auto theirs = read_meta(*version);
    if (!theirs) return std::unexpected(theirs.error());
    if (*version >= 3 && theirs->context != base_context(theirs->motors)) {
      return make_error(cat(name, ": damaged: the meta table says context ", theirs->context,
                            ", schema ", *version, " keeps the base length there (",
                            base_context(theirs->motors), " for ", theirs->motors, " motors)"));
    }
    if (auto m = interchange::robot_mismatch(*theirs, robot)) return make_error(cat(name, ": ", *m));
    return *version < kSchemaVersion ? State::kOlder : State::kOurs;
  }

  // Brings a file of an older schema to this build's, inside the caller's write transaction.
  Result<void> migrate() const {
    auto version = query_int("PRAGMA user_version");
    if (!version) return std::unexpected(version.error());
    if (*version == 1) {
      if (auto r = exec(kMigrate1To2, "cannot migrate schema 1 to 2"); !r) return r;
    }
    if (*version <= 2) {
      auto s = prepare(kContextLengthsOfSchema2, false);
      if (!s) return std::unexpected(s.error());
      const int rc = sqlite3_step(s->get());
      if (rc == SQLITE_ROW) {
        const auto id = sqlite3_column_int64(s->get(), 0);
        const auto bytes = sqlite3_column_int64(s->get(), 1);
        const auto count = sqlite3_column_int64(s->get(), 2);
        return make_error(cat(name, ": example ", id, " is damaged: field 'context' is ", bytes,
                              " bytes, expected ", 8 * count, " (", count, " float64) in a schema-",
                              *version, " file; not migrated to schema ", kSchemaVersion,
                              " (the file is left at schema ", *version, ")"));
      }
      if (rc != SQLITE_DONE) return make_error(sql_error("cannot check the examples' contexts"));
      if (auto r = exec(kMigrate2To3, "cannot migrate schema 2 to 3"); !r) return r;
    }
    return {};
  }

  Result<void> create_schema() const {
    if (auto r = exec(kCreateSchema, "cannot create the schema"); !r) return r;
    auto s = prepare(
        "INSERT INTO meta (singleton, schema_version, robot_name, fingerprint, motors, sensors, "
        "context, created) VALUES (1, ?1, ?2, ?3, ?4, ?5, ?6, ?7)",
        false);
    if (!s) return std::unexpected(s.error());
    sqlite3_stmt* q = s->get();
    const auto fp = interchange::hex16(robot.fingerprint);
    sqlite3_bind_int(q, 1, kSchemaVersion);
    sqlite3_bind_text(q, 2, robot.name.data(), static_cast<int>(robot.name.size()),
                      SQLITE_TRANSIENT);
    sqlite3_bind_text(q, 3, fp.data(), static_cast<int>(fp.size()), SQLITE_TRANSIENT);
    sqlite3_bind_int64(q, 4, static_cast<std::int64_t>(robot.motors));
    sqlite3_bind_int64(q, 5, static_cast<std::int64_t>(robot.sensors));
    sqlite3_bind_int64(q, 6, static_cast<std::int64_t>(base_context(robot.motors)));
    sqlite3_bind_double(q, 7, unix_now());
    if (sqlite3_step(q) != SQLITE_DONE) return make_error(sql_error("cannot write the meta table"));
    const auto header = cat("PRAGMA application_id = ", kApplicationId,
                            "; PRAGMA user_version = ", kSchemaVersion, ";");
    return exec(header.c_str(), "cannot write the schema version");
  }

  Result<void> step_done(sqlite3_stmt* s, std::string_view what) const {
    Use use(s);
    if (sqlite3_step(s) != SQLITE_DONE) return make_error(sql_error(what));
    return {};
  }

  void rollback_if_open() const {
    if (!sqlite3_get_autocommit(db.get())) {
      Use use(rollback.get());
      sqlite3_step(rollback.get());
    }
  }

  // One row, no transaction of its own: insert() and import_file() wrap it.
  Result<std::uint64_t> insert_row(const Record& r) const {
    sqlite3_stmt* q = insert.get();
    Use use(q);
    auto bind_blob = [q](int i, const std::vector<unsigned char>& b) {
      // A null pointer would bind NULL; an empty vector must still be a (zero-length) BLOB.
      if (b.empty()) return sqlite3_bind_zeroblob(q, i, 0);
      return sqlite3_bind_blob(q, i, b.data(), static_cast<int>(b.size()), SQLITE_TRANSIENT);
    };
    auto bind_text = [q](int i, const std::string& s) {
      return sqlite3_bind_text(q, i, s.data(), static_cast<int>(s.size()), SQLITE_TRANSIENT);
    };
    sqlite3_bind_int64(q, 1, static_cast<std::int64_t>(r.episode));  // bit pattern kept
    bind_text(2, r.user);
    sqlite3_bind_double(q, 3, r.time);
    bind_blob(4, encode(r.touch));
    bind_blob(5, encode(r.context));
    bind_blob(6, encode(r.shown));
    bind_blob(7, encode(r.stored));
    bind_blob(8, encode(r.prediction_before));
    bind_text(9, r.motion);
    sqlite3_bind_int(q, 10, r.keyframe);
    bind_text(11, r.config);
    if (r.original_id != 0) {
      sqlite3_bind_int64(q, 12, static_cast<std::int64_t>(r.original_id));
    } else {
      sqlite3_bind_null(q, 12);
    }
    sqlite3_bind_int(q, 13, static_cast<int>(r.state));
    if (sqlite3_step(q) != SQLITE_DONE) return make_error(sql_error("cannot insert the example"));
    return static_cast<std::uint64_t>(sqlite3_last_insert_rowid(db.get()));
  }

  // A row back into a Record, every column checked: a damaged row is an error naming its id.
  Result<Record> read_row(sqlite3_stmt* q) const {
    Record r;
    r.id = static_cast<std::uint64_t>(sqlite3_column_int64(q, 0));
    auto damaged = [&](const std::string& what) {
      return make_error(cat(name, ": example ", r.id, " is damaged: ", what));
    };
    auto text = [&](int col, std::string& out) -> bool {
      if (sqlite3_column_type(q, col) != SQLITE_TEXT) return false;
      const auto* p = sqlite3_column_text(q, col);
      out.assign(reinterpret_cast<const char*>(p),
                 static_cast<std::size_t>(sqlite3_column_bytes(q, col)));
      return true;
    };
    // `count` values, or `other` (the context's other layout) where that is not 0.
    auto blob = [&]<class T>(int col, std::size_t count, std::vector<T>& out,
                             std::size_t other = 0) -> Result<void> {
      const char* field = sqlite3_column_name(q, col);
      if (sqlite3_column_type(q, col) != SQLITE_BLOB) {
        return damaged(cat("field '", field, "' is not a BLOB"));
      }
      const auto* p = static_cast<const unsigned char*>(sqlite3_column_blob(q, col));
      const auto bytes = static_cast<std::size_t>(sqlite3_column_bytes(q, col));
      if (other != 0 && bytes == other * sizeof(T)) count = other;
      if (bytes != count * sizeof(T)) {
        return damaged(cat("field '", field, "' is ", bytes, " bytes, expected ", count * sizeof(T),
                           " (", count, " float", 8 * sizeof(T), ")",
                           other == 0 ? std::string()
                                      : cat(" or ", other * sizeof(T), " (", other, " float",
                                            8 * sizeof(T), ")")));
      }
      out = decode<T>(p, count);
      return {};
    };
    if (sqlite3_column_type(q, 1) != SQLITE_INTEGER)
      return damaged("field 'episode' is not an integer");
    r.episode = static_cast<std::uint64_t>(sqlite3_column_int64(q, 1));
    if (!text(2, r.user)) return damaged("field 'user' is not text");
    const int time_type = sqlite3_column_type(q, 3);
    if (time_type != SQLITE_FLOAT && time_type != SQLITE_INTEGER) {
      return damaged("field 'time' is not a number");
    }
    r.time = sqlite3_column_double(q, 3);
    if (auto b = blob(4, robot.sensors, r.touch); !b) return std::unexpected(b.error());
    // Either layout, each example its own (schema 3).
    if (auto b = blob(5, base_context(robot.motors), r.context, cog_context(robot.motors)); !b)
      return std::unexpected(b.error());
    if (auto b = blob(6, robot.motors, r.shown); !b) return std::unexpected(b.error());
    if (auto b = blob(7, robot.motors, r.stored); !b) return std::unexpected(b.error());
    if (auto b = blob(8, robot.motors, r.prediction_before); !b) return std::unexpected(b.error());
    if (!text(9, r.motion)) return damaged("field 'motion' is not text");
    const auto keyframe = sqlite3_column_int64(q, 10);
    if (sqlite3_column_type(q, 10) != SQLITE_INTEGER || keyframe > INT_MAX || keyframe < INT_MIN) {
      return damaged("field 'keyframe' is not an int");
    }
    r.keyframe = static_cast<int>(keyframe);
    if (!text(11, r.config)) return damaged("field 'config' is not text");
    const int orig_type = sqlite3_column_type(q, 12);
    if (orig_type == SQLITE_INTEGER && sqlite3_column_int64(q, 12) > 0) {
      r.original_id = static_cast<std::uint64_t>(sqlite3_column_int64(q, 12));
    } else if (orig_type != SQLITE_NULL) {
      return damaged("field 'original_id' is not a positive integer or NULL");
    }
    const auto state = state_from_int(sqlite3_column_int64(q, 13));
    if (sqlite3_column_type(q, 13) != SQLITE_INTEGER || !state) {
      return damaged("field 'state' is not 0 (active) or 1 (disabled)");
    }
    r.state = *state;
    if (auto problem = check_record(r, robot)) return damaged(*problem);
    return r;
  }

  Result<std::optional<Record>> one_locked(std::uint64_t id) const {
    sqlite3_stmt* q = select_one.get();
    Use use(q);
    sqlite3_bind_int64(q, 1, static_cast<std::int64_t>(id));
    const int rc = sqlite3_step(q);
    if (rc == SQLITE_DONE) return std::optional<Record>();
    if (rc != SQLITE_ROW) return make_error(sql_error(cat("cannot read example ", id)));
    auto r = read_row(q);
    if (!r) return std::unexpected(r.error());
    return std::optional<Record>(std::move(*r));
  }

  Result<std::vector<Tombstone>> tombstones_locked() const {
    sqlite3_stmt* q = select_tombstones.get();
    Use use(q);
    std::vector<Tombstone> out;
    for (;;) {
      const int rc = sqlite3_step(q);
      if (rc == SQLITE_DONE) break;
      if (rc != SQLITE_ROW) return make_error(sql_error("cannot read the deleted examples"));
      Tombstone t;
      t.id = static_cast<std::uint64_t>(sqlite3_column_int64(q, 0));
      const int time_type = sqlite3_column_type(q, 3);
      if (sqlite3_column_type(q, 1) != SQLITE_INTEGER || sqlite3_column_type(q, 2) != SQLITE_TEXT ||
          (time_type != SQLITE_FLOAT && time_type != SQLITE_INTEGER)) {
        return make_error(cat(name, ": deleted example ", t.id, " is damaged"));
      }
      t.episode = static_cast<std::uint64_t>(sqlite3_column_int64(q, 1));
      t.user.assign(reinterpret_cast<const char*>(sqlite3_column_text(q, 2)),
                    static_cast<std::size_t>(sqlite3_column_bytes(q, 2)));
      t.time = sqlite3_column_double(q, 3);
      out.push_back(std::move(t));
    }
    return out;
  }

  Result<std::vector<Record>> all_locked() const {
    sqlite3_stmt* q = select_all.get();
    Use use(q);
    std::vector<Record> out;
    for (;;) {
      const int rc = sqlite3_step(q);
      if (rc == SQLITE_DONE) break;
      if (rc != SQLITE_ROW) return make_error(sql_error("cannot read the examples"));
      auto r = read_row(q);
      if (!r) return std::unexpected(r.error());
      out.push_back(std::move(*r));
    }
    return out;
  }
};

Database::~Database() = default;

Result<std::unique_ptr<Database>> Database::open(const std::filesystem::path& file,
                                                 const RobotInfo& robot) {
  const std::string name = file.string();
  if (!is_valid_utf8(robot.name))
    return make_error(cat(name, ": the robot name is not valid UTF-8"));
  if (robot.context != base_context(robot.motors) && robot.context != cog_context(robot.motors)) {
    return make_error(cat(name, ": the robot's context of ", robot.context, " values is neither ",
                          base_context(robot.motors), " (the joints and the tilt) nor ",
                          cog_context(robot.motors), " (with the CoG velocity) for ", robot.motors,
                          " motors"));
  }
  std::error_code ec;
  const auto st = std::filesystem::status(file, ec);
  if (ec && ec != std::errc::no_such_file_or_directory) {
    return make_error(cat(name, ": cannot open: ", ec.message()));
  }
  if (!std::filesystem::exists(st)) {
    // A new database is made whole beside the target and linked into place: a file at `file`
    // is then always a complete one (a crash while creating leaves no file, at worst a stray
    // temporary), and two processes creating it at once both end up with the one that won.
    static std::atomic<unsigned> counter{0};
    const auto temp = dir_of(file) / cat(".", file.filename().string(), ".new-", ::getpid(), "-",
                                         counter++);
    {
      auto made = open_as(temp, robot, true);
      if (!made) {
        std::filesystem::remove(temp, ec);
        return make_error(cat(name, ": cannot create: ", made.error().message));
      }
    }  // closed: SQLite checkpoints and removes its WAL; the file alone is the database
    const int fd = ::open(temp.c_str(), O_RDONLY | O_CLOEXEC);
    const bool synced = fd >= 0 && ::fsync(fd) == 0;
    if (fd >= 0) ::close(fd);
    int linked = synced ? ::link(temp.c_str(), file.c_str()) : -1;
    if (synced && linked != 0 && (errno == EPERM || errno == EOPNOTSUPP || errno == ENOSYS)) {
      // A file system without hard links (vfat): a rename that refuses to replace does the same.
      linked = ::renameat2(AT_FDCWD, temp.c_str(), AT_FDCWD, file.c_str(), RENAME_NOREPLACE);
    }
    const int err = errno;
    std::filesystem::remove(temp, ec);
    if (!synced) return make_error(cat(name, ": cannot create: fsync: ", std::strerror(err)));
    if (linked != 0 && err != EEXIST) {
      return make_error(cat(name, ": cannot create: ", std::strerror(err)));
    }
    // EEXIST: another process created it first; theirs is opened below like any other.
  } else if (std::filesystem::is_regular_file(st) && std::filesystem::file_size(file, ec) == 0 &&
             !ec) {
    // This build never leaves an empty file there (see above): a 0-byte file is a database that
    // lost its content (a failed copy, a full disk, a truncation). Starting a new, empty one in
    // its place would hide that the examples are gone.
    return make_error(cat(name,
                          ": the examples database is empty (0 bytes): its examples are not in "
                          "it (a failed copy or a full disk?). Restore it from a backup or an "
                          "export (--import), or remove the file to start this profile anew"));
  }
  return open_as(file, robot, false);
}

Result<std::unique_ptr<Database>> Database::open_as(const std::filesystem::path& file,
                                                    const RobotInfo& robot, bool create) {
  std::unique_ptr<Database> self(new Database());
  self->impl_ = std::make_unique<Impl>();
  Impl& im = *self->impl_;
  im.path = file;
  im.name = file.string();
  im.robot = robot;
  if (!is_valid_utf8(robot.name))
    return make_error(cat(im.name, ": the robot name is not valid UTF-8"));

  sqlite3* raw = nullptr;
  const int rc =
      sqlite3_open_v2(file.c_str(), &raw,
                      SQLITE_OPEN_READWRITE | (create ? SQLITE_OPEN_CREATE : 0), nullptr);
  im.db.reset(raw);
  if (rc != SQLITE_OK) {
    return make_error(
        cat(im.name, ": cannot open: ", raw ? sqlite3_errmsg(raw) : sqlite3_errstr(rc)));
  }
  sqlite3_busy_timeout(raw, kBusyTimeoutMs);

  // Look first, change nothing until the file is known to be ours (or empty). One read
  // transaction, so another process creating the file meanwhile is seen before or after, whole.
  if (auto r = im.exec("BEGIN DEFERRED", "cannot begin"); !r) return std::unexpected(r.error());
  auto looked = im.inspect();
  (void)im.exec("ROLLBACK", "rollback");
  if (!looked) return std::unexpected(looked.error());
  if (*looked == State::kFresh && !create) return std::unexpected(not_ours_empty(im.name));

  // Switching a new file to WAL needs an exclusive lock, and SQLite does not call the busy
  // handler for it: wait here, so a second process creating the same file at once doesn't fail.
  std::string journal;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::milliseconds(kBusyTimeoutMs);
  for (;;) {
    auto mode = im.prepare("PRAGMA journal_mode = WAL", false);
    if (!mode) return std::unexpected(mode.error());
    const int step = sqlite3_step(mode->get());
    if (step == SQLITE_ROW) {
      const auto* got = sqlite3_column_text(mode->get(), 0);
      journal = got ? reinterpret_cast<const char*>(got) : "";
      break;
    }
    if ((step & 0xff) != SQLITE_BUSY && (step & 0xff) != SQLITE_LOCKED) {
      return make_error(im.sql_error("cannot set the WAL journal"));
    }
    if (std::chrono::steady_clock::now() > give_up) {
      return make_error(im.sql_error("cannot set the WAL journal (busy)"));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  if (journal != "wal") {
    return make_error(
        cat(im.name, ": the file system refused the WAL journal (journal mode '", journal, "')"));
  }
  // FULL: every commit fsyncs the WAL, so an acknowledged example survives power loss too.
  if (auto r = im.exec("PRAGMA synchronous = FULL; PRAGMA cell_size_check = ON;", "pragma"); !r) {
    return std::unexpected(r.error());
  }

  // Creation under a write lock, re-inspected inside it: two processes creating at once is fine.
  if (auto r = im.exec("BEGIN IMMEDIATE", "cannot lock"); !r) return std::unexpected(r.error());
  auto state = im.inspect();
  if (state && *state == State::kFresh && !create) {
    state = std::unexpected(not_ours_empty(im.name));
  } else if (state && *state == State::kFresh) {
    if (auto r = im.create_schema(); !r) state = std::unexpected(r.error());
  } else if (state && *state == State::kOlder) {
    if (auto r = im.migrate(); !r) state = std::unexpected(r.error());
  }
  if (!state) {
    (void)im.exec("ROLLBACK", "rollback");
    return std::unexpected(state.error());
  }
  if (auto r = im.exec("COMMIT", "cannot commit the schema"); !r) {
    (void)im.exec("ROLLBACK", "rollback");
    return std::unexpected(r.error());
  }
  // SQLite syncs the directory for its WAL file, not for the database file it created.
  if (auto r = fsync_dir(dir_of(file)); !r) return std::unexpected(r.error());

  struct Kept {
    StmtPtr* slot;
    const char* sql;
  };
  const Kept kept[] = {
      {&im.begin, "BEGIN IMMEDIATE"},
      {&im.commit, "COMMIT"},
      {&im.rollback, "ROLLBACK"},
      {&im.insert,
       "INSERT INTO examples (episode, user, time, touch, context, shown, stored, "
       "prediction_before, motion, keyframe, config, original_id, state) "
       "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)"},
      {&im.select_all, kSelectAll},
      {&im.select_one, kSelectOne},
      {&im.count, "SELECT count(*) FROM examples"},
      {&im.update_state, "UPDATE examples SET state = ?2 WHERE id = ?1"},
      {&im.drop_row, "DELETE FROM examples WHERE id = ?1"},
      {&im.add_tombstone, "INSERT INTO deleted (id, episode, user, time) VALUES (?1, ?2, ?3, ?4)"},
      {&im.select_tombstones, "SELECT id, episode, user, time FROM deleted ORDER BY id"},
  };
  for (const auto& k : kept) {
    auto s = im.prepare(k.sql, true);
    if (!s) return std::unexpected(s.error());
    *k.slot = std::move(*s);
  }
  return self;
}

const std::filesystem::path& Database::path() const {
  return impl_->path;
}

const RobotInfo& Database::robot() const {
  return impl_->robot;
}

Result<std::uint64_t> Database::insert(Record& record) {
  Impl& im = *impl_;
  if (auto problem = check_record(record, im.robot)) {
    return make_error(cat(im.name, ": example not inserted: ", *problem));
  }
  // Either layout is plausible (an import carries both), a new example has this process's.
  if (record.context.size() != im.robot.context) {
    return make_error(cat(im.name, ": example not inserted: field 'context': ",
                          record.context.size(), " values, expected ", im.robot.context,
                          im.robot.context == cog_context(im.robot.motors)
                              ? " (the database is open with the CoG velocity)"
                              : " (the database is open without the CoG velocity)"));
  }
  std::lock_guard lock(im.mutex);
  if (auto r = im.step_done(im.begin.get(), "cannot begin a transaction"); !r) {
    return std::unexpected(r.error());
  }
  auto id = im.insert_row(record);
  if (!id) {
    im.rollback_if_open();
    return id;
  }
  if (auto r = im.step_done(im.commit.get(), "cannot commit the example"); !r) {
    im.rollback_if_open();
    return std::unexpected(r.error());
  }
  record.id = *id;
  return id;
}

Result<std::vector<Record>> Database::all() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->all_locked();
}

Result<std::optional<Record>> Database::set_state(std::uint64_t id, ExampleState state) {
  Impl& im = *impl_;
  if (!state_from_int(static_cast<int>(state))) {
    return make_error(cat(im.name, ": example ", id, ": state ", static_cast<int>(state),
                          " is not active or disabled"));
  }
  std::lock_guard lock(im.mutex);
  if (auto r = im.step_done(im.begin.get(), "cannot begin a transaction"); !r) {
    return std::unexpected(r.error());
  }
  {
    Use use(im.update_state.get());
    sqlite3_bind_int64(im.update_state.get(), 1, static_cast<std::int64_t>(id));
    sqlite3_bind_int(im.update_state.get(), 2, static_cast<int>(state));
    if (sqlite3_step(im.update_state.get()) != SQLITE_DONE) {
      auto e = make_error(im.sql_error(cat("cannot set the state of example ", id)));
      im.rollback_if_open();
      return e;
    }
  }
  if (sqlite3_changes(im.db.get()) == 0) {
    im.rollback_if_open();
    return std::optional<Record>();
  }
  auto record = im.one_locked(id);
  if (!record) {
    im.rollback_if_open();
    return std::unexpected(record.error());
  }
  if (auto r = im.step_done(im.commit.get(), "cannot commit the state"); !r) {
    im.rollback_if_open();
    return std::unexpected(r.error());
  }
  return record;
}

Result<std::optional<Tombstone>> Database::remove(std::uint64_t id) {
  Impl& im = *impl_;
  std::lock_guard lock(im.mutex);
  if (auto r = im.step_done(im.begin.get(), "cannot begin a transaction"); !r) {
    return std::unexpected(r.error());
  }
  auto fail = [&](std::string_view what) {
    auto e = make_error(im.sql_error(cat("cannot delete example ", id, ": ", what)));
    im.rollback_if_open();
    return e;
  };
  auto record = im.one_locked(id);
  if (!record) {
    im.rollback_if_open();
    return std::unexpected(record.error());
  }
  if (!*record) {
    im.rollback_if_open();
    return std::optional<Tombstone>();
  }
  Tombstone t{id, (*record)->episode, (*record)->user, unix_now()};
  {
    sqlite3_stmt* q = im.add_tombstone.get();
    Use use(q);
    sqlite3_bind_int64(q, 1, static_cast<std::int64_t>(t.id));
    sqlite3_bind_int64(q, 2, static_cast<std::int64_t>(t.episode));
    sqlite3_bind_text(q, 3, t.user.data(), static_cast<int>(t.user.size()), SQLITE_TRANSIENT);
    sqlite3_bind_double(q, 4, t.time);
    if (sqlite3_step(q) != SQLITE_DONE) return fail("tombstone");
  }
  {
    sqlite3_stmt* q = im.drop_row.get();
    Use use(q);
    sqlite3_bind_int64(q, 1, static_cast<std::int64_t>(id));
    if (sqlite3_step(q) != SQLITE_DONE) return fail("row");
  }
  if (auto r = im.step_done(im.commit.get(), "cannot commit the deletion"); !r) {
    im.rollback_if_open();
    return std::unexpected(r.error());
  }
  return std::optional<Tombstone>(std::move(t));
}

Result<std::vector<Tombstone>> Database::tombstones() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->tombstones_locked();
}

Result<std::size_t> Database::count() const {
  Impl& im = *impl_;
  std::lock_guard lock(im.mutex);
  Use use(im.count.get());
  if (sqlite3_step(im.count.get()) != SQLITE_ROW) return make_error(im.sql_error("cannot count"));
  return static_cast<std::size_t>(sqlite3_column_int64(im.count.get(), 0));
}

Result<void> Database::integrity_check() const {
  Impl& im = *impl_;
  std::lock_guard lock(im.mutex);
  auto s = im.prepare("PRAGMA integrity_check", false);
  if (!s) return std::unexpected(s.error());
  std::string problems;
  for (;;) {
    const int rc = sqlite3_step(s->get());
    if (rc == SQLITE_DONE) break;
    if (rc != SQLITE_ROW) return make_error(im.sql_error("integrity check"));
    const auto* t = sqlite3_column_text(s->get(), 0);
    const std::string line = t ? reinterpret_cast<const char*>(t) : "";
    if (line != "ok") problems += problems.empty() ? line : "; " + line;
  }
  if (!problems.empty()) return make_error(cat(im.name, ": integrity check failed: ", problems));
  auto rows = im.all_locked();
  if (!rows) return std::unexpected(rows.error());
  auto deleted = im.tombstones_locked();
  if (!deleted) return std::unexpected(deleted.error());
  return {};
}

// ---- the interchange file ----

Result<void> Database::export_file(const std::filesystem::path& file) const {
  auto records = all();
  if (!records) return std::unexpected(records.error());
  auto text = interchange::write(impl_->robot, *records, static_cast<std::int64_t>(std::time(nullptr)));
  if (!text) return make_error(cat(file.string(), ": ", text.error().message));
  return write_file_atomically(file, *text);
}

Result<std::size_t> Database::import_file(const std::filesystem::path& file) {
  Impl& im = *impl_;
  const std::string name = file.string();
  std::ifstream in(file, std::ios::binary);
  if (!in) return make_error(cat(name, ": cannot read: ", std::strerror(errno)));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return make_error(cat(name, ": cannot read"));
  const std::string content = buffer.str();

  // Validate every line before touching the database.
  auto parsed = interchange::parse(name, content, im.robot);
  if (!parsed) return std::unexpected(parsed.error());

  // All or nothing: one transaction.
  std::lock_guard lock(im.mutex);
  if (auto r = im.step_done(im.begin.get(), "cannot begin a transaction"); !r) {
    return std::unexpected(r.error());
  }
  for (std::size_t i = 0; i < parsed->records.size(); ++i) {
    if (auto id = im.insert_row(parsed->records[i]); !id) {
      im.rollback_if_open();
      return make_error(cat(id.error().message, " (importing ", name, " line ", parsed->lines[i],
                            "; nothing imported)"));
    }
  }
  if (auto r = im.step_done(im.commit.get(), "cannot commit the import"); !r) {
    im.rollback_if_open();
    return make_error(cat(r.error().message, " (importing ", name, "; nothing imported)"));
  }
  return parsed->records.size();
}


}  // namespace tbt::examples

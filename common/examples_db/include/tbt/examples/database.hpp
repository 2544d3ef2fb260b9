#pragma once
// The examples database: one SQLite file per user profile, on disk, nothing taught ever lost.
// WAL journal, synchronous=FULL, a versioned schema, and every example with its full provenance.
// insert() returns only once the example is durable: a crash (kill -9, power loss after the
// disk acknowledged) at any instant afterwards loses nothing, and never leaves the file unreadable.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tbt/core/error.hpp"
#include "tbt/examples/record.hpp"  // Record, RobotInfo, ExampleState, check_record

namespace tbt::examples {

// What is left of a deleted example: its id (never handed out again, never exported, never
// loaded), the episode it was taught from (so episode ids keep increasing across restarts) and
// its user. Its data is gone.
struct Tombstone {
  std::uint64_t id = 0;
  std::uint64_t episode = 0;
  std::string user;
  double time = 0.0;  // UNIX time of the deletion, s
};

class Database {
 public:
  // 3: meta.context is the base length, each example's context either layout (record.hpp:
  // base_context, cog_context). 2: examples.state and the deleted table (tombstones). A file of
  // version 1 or 2 is migrated by open().
  static constexpr int kSchemaVersion = 3;

  // Opens or creates `file` for `robot`, whose context may be either layout (base_context or
  // cog_context of its motors: the same robot, with the CoG velocity or without; any other length
  // is refused). Refuses, with a message naming the file and what differs: a database of another
  // robot (fingerprint, motor/sensor counts, the context's base length), a schema version newer
  // than this build's, a file that is not a TbT examples database. A file of an older schema (of
  // this robot) is migrated in one transaction: all or nothing. A 0-byte file is refused (its
  // examples are gone: it is not replaced by an empty database); a new file is made whole
  // beside `file` and linked into place, so there never is a partly created one.
  static Result<std::unique_ptr<Database>> open(const std::filesystem::path& file,
                                                const RobotInfo& robot);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // Checks the record (check_record: lengths, finiteness, and with the robot's limits its
  // plausibility; its context of robot().context values, the layout this database was opened
  // with), assigns the id, commits. Durable on return.
  // On success record.id is the new id; on failure nothing is written and record is unchanged.
  Result<std::uint64_t> insert(Record& record);
  // Every example that is not deleted (active and disabled), by id; each context as stored, of
  // either layout whatever robot().context is (fit_context makes it the interpreter's).
  Result<std::vector<Record>> all() const;
  // Examples that are not deleted (active and disabled).
  Result<std::size_t> count() const;
  // Sets an example's state, durably (committed when it returns). nullopt: there is no example
  // with that id (never taught, or deleted). Returns the example with its new state.
  Result<std::optional<Record>> set_state(std::uint64_t id, ExampleState state);
  // Deletes an example for good, durably: its row and data go, a tombstone keeps its id.
  // nullopt: there is no example with that id (never taught, or already deleted).
  Result<std::optional<Tombstone>> remove(std::uint64_t id);
  // The deleted examples, by id.
  Result<std::vector<Tombstone>> tombstones() const;
  const std::filesystem::path& path() const;
  const RobotInfo& robot() const;
  // SQLite's `PRAGMA integrity_check` plus a decode of every row (lengths, finiteness): an error
  // names the file and the first problem found.
  Result<void> integrity_check() const;

  // The documented interchange file (see common/examples_db/README.md): a JSON-lines text file, a
  // header line (format, version, robot) then one example per line. Export writes to a temporary
  // file and renames it, so a crash leaves either the old file or the whole new one.
  Result<void> export_file(const std::filesystem::path& file) const;
  // Imports every example of `file` in one transaction (new ids; provenance kept, the original id
  // recorded), or none: a malformed line, another robot or an unknown version fails with the line
  // number and what is wrong, and the database is unchanged. Returns the number imported.
  // Export leaves deleted examples out and writes each one's state; import keeps the state.
  Result<std::size_t> import_file(const std::filesystem::path& file);

 private:
  Database() = default;
  // open() once `file` exists (or, with `create`, a file of our own making to be created).
  static Result<std::unique_ptr<Database>> open_as(const std::filesystem::path& file,
                                                   const RobotInfo& robot, bool create);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tbt::examples

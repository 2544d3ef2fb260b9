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

namespace tbt::examples {

// What makes a database belong to one robot. A database of another robot is refused, not misread.
struct RobotInfo {
  std::string name;              // the description's robot name (informative)
  std::uint64_t fingerprint = 0; // robot::Description::fingerprint()
  std::size_t motors = 0;
  std::size_t sensors = 0;
  std::size_t context = 0;       // context vector length (motors + 2 [+ 3 with CoG velocity])
};

// Whether the kernel uses an example. A deleted example is no Record at all: it leaves a
// Tombstone (see Database::remove).
enum class ExampleState { kActive = 0, kDisabled = 1 };
const char* to_string(ExampleState state);  // "active", "disabled"

struct Record {
  std::uint64_t id = 0;           // assigned by insert(): 1, 2, 3 ... never reused
  std::uint64_t episode = 0;      // the touch episode the example was taught from
  std::string user;
  double time = 0.0;              // UNIX time, s
  std::vector<float> touch;       // sensors
  std::vector<double> context;    // context
  std::vector<double> shown;      // motors: the change the teacher showed
  std::vector<double> stored;     // motors: what the kernel stores (shown, or its residual)
  std::vector<double> prediction_before;  // motors: the interpretation before teaching
  std::string motion;             // motion name, may be empty
  int keyframe = -1;              // keyframe index, -1 when none
  std::string config;             // interpreter configuration it was taught under (free text)
  // Provenance of an imported example: its id in the database it was exported from. 0 when it was
  // taught here. insert() stores it as given; import_file() sets it from the file's `id`.
  std::uint64_t original_id = 0;
  ExampleState state = ExampleState::kActive;  // insert() stores it as given
};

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
  // 2: examples.state and the deleted table (tombstones). A version-1 file is migrated by open().
  static constexpr int kSchemaVersion = 2;

  // Opens or creates `file` for `robot`. Refuses, with a message naming the file and what differs:
  // a database of another robot (fingerprint, motor/sensor/context counts), a schema version newer
  // than this build's, a file that is not a TbT examples database. A file of an older schema (of
  // this robot) is migrated in one transaction: all or nothing.
  static Result<std::unique_ptr<Database>> open(const std::filesystem::path& file,
                                                const RobotInfo& robot);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // Validates lengths against the robot (and finiteness), assigns the id, commits. Durable on return.
  // Also refused: keyframe < -1, strings that are not valid UTF-8 (they could not be exported).
  // On success record.id is the new id; on failure nothing is written and record is unchanged.
  Result<std::uint64_t> insert(Record& record);
  // Every example that is not deleted (active and disabled), by id.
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
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tbt::examples

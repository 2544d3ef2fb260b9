#pragma once
// The examples database: one SQLite file per user profile, on disk, nothing taught ever lost.
// WAL journal, synchronous=FULL, a versioned schema, and every example with its full provenance.
// insert() returns only once the example is durable: a crash (kill -9, power loss after the
// disk acknowledged) at any instant afterwards loses nothing, and never leaves the file unreadable.
#include <cstdint>
#include <filesystem>
#include <memory>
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
};

class Database {
 public:
  static constexpr int kSchemaVersion = 1;

  // Opens or creates `file` for `robot`. Refuses, with a message naming the file and what differs:
  // a database of another robot (fingerprint, motor/sensor/context counts), a schema version newer
  // than this build's, a file that is not a TbT examples database.
  static Result<std::unique_ptr<Database>> open(const std::filesystem::path& file,
                                                const RobotInfo& robot);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // Validates lengths against the robot (and finiteness), assigns the id, commits. Durable on return.
  // Also refused: keyframe < -1, strings that are not valid UTF-8 (they could not be exported).
  // On success record.id is the new id; on failure nothing is written and record is unchanged.
  Result<std::uint64_t> insert(Record& record);
  Result<std::vector<Record>> all() const;
  Result<std::size_t> count() const;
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
  Result<std::size_t> import_file(const std::filesystem::path& file);

 private:
  Database() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tbt::examples

// Crash safety: a child process inserts in a tight loop and acknowledges each id once insert()
// has returned; it is killed with SIGKILL at an arbitrary moment. The file must open, pass
// PRAGMA integrity_check and hold every acknowledged example exactly.
// (This is a process crash. Power loss is covered by synchronous=FULL's fsync, not tested here.)
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <random>
#include <thread>

#include "test_support.hpp"

namespace tbt::examples {
namespace {

using test::m3neony;
using test::make_record;

struct Ack {
  std::uint64_t id;
  std::uint64_t k;
};

// k is encoded in the example itself (episode = 0xF000… + k), so any row can be checked.
std::uint64_t k_of(const Record& r) {
  return r.episode - 0xF000000000000000ULL;
}

[[noreturn]] void child_loop(const std::filesystem::path& file, std::uint64_t first_k, int out) {
  auto db = Database::open(file, m3neony());
  if (!db) {
    std::fprintf(stderr, "child: %s\n", db.error().message.c_str());
    ::_exit(2);
  }
  for (std::uint64_t k = first_k;; ++k) {
    auto r = make_record(m3neony(), k);
    auto id = (*db)->insert(r);
    if (!id) {
      std::fprintf(stderr, "child: %s\n", id.error().message.c_str());
      ::_exit(3);
    }
    const Ack ack{*id, k};
    // 16 bytes < PIPE_BUF: the write is atomic, an ack is in the pipe whole or not at all.
    if (::write(out, &ack, sizeof ack) != sizeof ack) ::_exit(4);
  }
}

// One round: fork, wait for `threshold` acks, wait `delay` more, SIGKILL. Returns every ack sent,
// including those still in the pipe when the child died.
std::vector<Ack> run_round(const std::filesystem::path& file, std::uint64_t first_k,
                           std::size_t threshold, std::chrono::microseconds delay) {
  int fds[2];
  if (::pipe(fds) != 0) {
    ADD_FAILURE() << "pipe";
    return {};
  }
  const pid_t child = ::fork();
  if (child < 0) {
    ADD_FAILURE() << "fork";
    return {};
  }
  if (child == 0) {
    ::close(fds[0]);
    child_loop(file, first_k, fds[1]);
  }
  ::close(fds[1]);
  std::vector<Ack> acks;
  auto read_some = [&](int timeout_ms) {
    pollfd p{fds[0], POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return false;
    Ack buf[64];
    const ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n <= 0) return false;  // EOF: the child is gone
    EXPECT_EQ(n % static_cast<ssize_t>(sizeof(Ack)), 0);
    acks.insert(acks.end(), buf, buf + n / static_cast<ssize_t>(sizeof(Ack)));
    return true;
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (acks.size() < threshold && std::chrono::steady_clock::now() < deadline) {
    if (!read_some(100)) {
      int status = 0;
      if (::waitpid(child, &status, WNOHANG) == child) {
        ADD_FAILURE() << "child exited early, status " << status;
        ::close(fds[0]);
        return acks;
      }
    }
  }
  EXPECT_GE(acks.size(), threshold) << "too slow: no acks within 10 s";
  if (delay.count() > 0) std::this_thread::sleep_for(delay);
  ::kill(child, SIGKILL);
  int status = 0;
  EXPECT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)
      << "the child must die of the kill, not of an error; status " << status;
  while (read_some(0)) {
  }
  ::close(fds[0]);
  return acks;
}

// Opens the file after a kill and checks it against every ack so far.
void verify(const std::filesystem::path& file, const std::map<std::uint64_t, std::uint64_t>& acked,
            std::size_t round) {
  EXPECT_EQ(test::raw_integrity(file), "ok") << "round " << round;
  auto db = Database::open(file, m3neony());
  ASSERT_TRUE(db.has_value()) << "round " << round << ": " << db.error().message;
  auto check = (*db)->integrity_check();
  ASSERT_TRUE(check.has_value()) << check.error().message;
  auto all = (*db)->all();
  ASSERT_TRUE(all.has_value()) << all.error().message;
  std::map<std::uint64_t, const Record*> by_id;
  std::uint64_t last = 0;
  for (const Record& r : *all) {
    EXPECT_GT(r.id, last) << "ids increase";
    last = r.id;
    by_id[r.id] = &r;
    // Committed but not yet acknowledged rows may exist; they too must be whole.
    EXPECT_TRUE(test::same_content(r, make_record(m3neony(), k_of(r)))) << "row " << r.id;
  }
  for (auto [id, k] : acked) {
    auto it = by_id.find(id);
    ASSERT_NE(it, by_id.end()) << "round " << round << ": acknowledged id " << id << " lost";
    EXPECT_EQ(k_of(*it->second), k) << "id " << id;
    EXPECT_TRUE(test::same_content(*it->second, make_record(m3neony(), k))) << "id " << id;
  }
  // The child inserts one at a time: at most one unacknowledged commit per round.
  EXPECT_LE(all->size(), acked.size() + round + 1);
}

class CrashTest : public test::ScratchDir {};

TEST_F(CrashTest, KillNineLosesNoAcknowledgedExample) {
  const auto file = dir_ / "examples.sqlite";
  const unsigned seed = std::random_device{}();
  std::printf("seed %u\n", seed);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> delay_us(0, 3000);
  std::uniform_int_distribution<std::size_t> threshold_of(1, 50);
  std::map<std::uint64_t, std::uint64_t> acked;  // id -> k, over all rounds
  std::uint64_t max_id = 0;
  const auto start = std::chrono::steady_clock::now();
  std::size_t round = 0;
  // Bounded: up to 30 rounds or 4 s, whichever comes first (at least 3 rounds on a slow disk).
  while (round < 30 &&
         (round < 3 || std::chrono::steady_clock::now() - start < std::chrono::seconds(4))) {
    const std::size_t threshold = round == 0 ? 1 : threshold_of(rng);
    // Every third round kills right after an ack (mid-way through the next insert).
    const auto delay = std::chrono::microseconds(round % 3 == 0 ? 0 : delay_us(rng));
    const auto acks = run_round(file, 1'000'000 * (round + 1), threshold, delay);
    for (const Ack& a : acks) {
      EXPECT_GT(a.id, max_id) << "id reused or out of order";
      max_id = std::max(max_id, a.id);
      acked[a.id] = a.k;
    }
    verify(file, acked, round);
    if (HasFatalFailure()) return;
    ++round;
  }
  std::printf("%zu rounds, %zu acknowledged examples, all present\n", round, acked.size());
  EXPECT_GE(round, 3u);
}

// A kill while the file is being created (first open, schema, first inserts) must leave a file
// that opens: the schema is one transaction.
TEST_F(CrashTest, KillNineWhileCreatingLeavesAUsableFile) {
  std::mt19937 rng(std::random_device{}());
  std::uniform_int_distribution<int> delay_us(0, 3000);
  for (int round = 0; round < 8; ++round) {
    const auto file = dir_ / ("new" + std::to_string(round) + ".sqlite");
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      const int devnull = ::open("/dev/null", O_WRONLY);
      child_loop(file, 1, devnull);
    }
    std::this_thread::sleep_for(std::chrono::microseconds(delay_us(rng)));
    ::kill(child, SIGKILL);
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    auto db = Database::open(file, m3neony());
    ASSERT_TRUE(db.has_value()) << "round " << round << ": " << db.error().message;
    EXPECT_TRUE((*db)->integrity_check().has_value());
    auto r = make_record(m3neony(), 5);
    EXPECT_TRUE((*db)->insert(r).has_value());
  }
}

}  // namespace
}  // namespace tbt::examples

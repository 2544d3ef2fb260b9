// A hostile client against the running editor: raw sockets on loopback, from several threads at
// once, send requests made from valid API calls by mutation and from nothing — random methods,
// paths (not UTF-8, `..`, 100 KB long), headers (huge, many, a lying Content-Length), bodies
// (bytes, deep or long JSON, 17 MiB), requests cut off half-way and connections left open.
// Meanwhile the autosave is read again and again. Asserts: the editor lives and answers, every
// reply is HTTP with a status, every JSON reply parses, the autosave always parses, and the
// editor stops cleanly.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tbt/testing/editor_client.hpp"
#include "tbt/testing/process.hpp"
#include "tbt/testing/sim_client.hpp"

namespace {

using json = nlohmann::json;
using tbt::testing::Process;

constexpr int kThreads = 6;
constexpr auto kDuration = std::chrono::seconds(20);

// One exchange on a fresh connection: what came back (maybe nothing), bounded in time and size.
std::string exchange(int port, const std::string& request, bool read_reply,
                     std::chrono::milliseconds wait = std::chrono::seconds(5)) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return {};
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string reply;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) {
    std::size_t sent = 0;
    while (sent < request.size()) {
      const ssize_t n = ::send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
      if (n <= 0) break;  // the editor closed it (too large, a bad header): fine
      sent += static_cast<std::size_t>(n);
    }
    const auto deadline = std::chrono::steady_clock::now() + wait;
    char buf[8192];
    while (read_reply && std::chrono::steady_clock::now() < deadline && reply.size() < (1u << 20)) {
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 200) <= 0) continue;
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) break;
      reply.append(buf, static_cast<std::size_t>(n));
    }
  }
  ::close(fd);
  return reply;
}

class Mutator {
 public:
  explicit Mutator(unsigned seed) : rng_(seed) {}
  std::size_t pick(std::size_t n) {
    return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng_);
  }
  bool coin() { return pick(2) == 0; }

  std::string garbage(std::size_t max) {
    std::string s(pick(max + 1), '\0');
    for (auto& c : s) c = static_cast<char>(pick(256));
    return s;
  }
  std::string mutate(std::string s) {
    const std::size_t edits = 1 + pick(4);
    for (std::size_t e = 0; e < edits && !s.empty(); ++e) {
      const std::size_t at = pick(s.size());
      switch (pick(5)) {
        case 0:
          s[at] = static_cast<char>(pick(256));
          break;
        case 1:
          s.erase(at, 1 + pick(8));
          break;
        case 2:
          s.insert(at, garbage(8));
          break;
        case 3:
          s.insert(at, std::string(1 + pick(3), "{}[]\",:9e-"[pick(10)]));
          break;
        default:
          s.insert(at, s.substr(0, pick(s.size())));
          break;  // repeat a part
      }
    }
    return s;
  }

  // A request line, headers and body: from a valid call mutated, or from nothing.
  // Whether the last request cannot be answered at once (cut off, a body shorter than its
  // Content-Length, an event stream): its reply is waited for 1 s, not 5, so that the clients
  // spend their time sending, not waiting on the editor's read timeout.
  bool open_ended() const { return open_ended_; }

  std::string request(int port) {
    static const std::vector<std::pair<std::string, std::string>> valid = {
        {"GET /api/state", ""},
        {"POST /api/keyframes", R"({"time": 1.5})"},
        {"POST /api/joints", R"({"m00.neckY": 0.2, "m01.neckP": -0.1})"},
        {"POST /api/seek", R"({"time": 0.5})"},
        {"POST /api/play", R"({"speed": 1})"},
        {"POST /api/pause", "{}"},
        {"POST /api/undo", "{}"},
        {"POST /api/keyframes/move", R"({"index": 0, "time": 2})"},
        {"POST /api/keyframes/delete", R"({"index": 1})"},
        {"POST /api/keyframes/delete_selection", R"({"indices": [0, 1]})"},
        {"POST /api/keyframes/shift", R"({"indices": [1, 0], "shift": 0.25})"},
        {"POST /api/touch", R"({"sensor": 3, "force": 2})"},
        {"POST /api/pedal", R"({"pressed": true, "episode": 1})"},
        {"PUT /api/motion",
         R"({"format":"tbt-motion","version":1,"name":"f","joints":["m00.neckY"],"interpolation":"linear","keyframes":[{"time":0,"position":[0.1]},{"time":1,"position":[0.2]}]})"},
        {"POST /api/save", R"({"name": "fuzzed"})"},
        {"POST /api/load", R"({"name": "fuzzed"})"},
        {"POST /api/new", "{}"},
        {"POST /api/interpolation", R"({"interpolation": "cubic"})"},
        {"POST /api/keyframes/mirror", R"({"index": 0})"},
        {"POST /api/keyframes/paste",
         R"({"keyframes":[{"time":0.5,"position":[0.3]},{"time":1.5,"position":[0.1],"mask":[true]}]})"},
        {"POST /api/compliant", R"({"joints": ["m16.lShP"]})"},
        {"POST /api/examples/1/disable", "{}"},
        {"GET /api/examples", ""},
        {"GET /api/robot", ""},
        {"POST /api/export", R"({"rate": 100})"},
        {"GET /api/events", ""},
        {"GET /", ""},
    };
    const auto& [line, body0] = valid[pick(valid.size())];
    std::string start = line, body = body0;
    switch (pick(8)) {
      case 0:
        start = mutate(start);
        break;
      case 1:
        body = mutate(body);
        break;
      case 2:
        body = garbage(2048);
        break;
      case 3:
        body = std::string(1 + pick(200000), '[');
        break;  // deep
      case 4:
        start += std::string(100000, 'a');
        break;  // a 100 KB path
      case 5:
        start = std::string(coin() ? "GET" : "BREW") + " /api/%FF%00../../etc/passwd";
        break;
      case 6:
        body = std::string(17u << 20, ' ') + "{}";
        break;  // past the 16 MiB bound
      default:
        break;  // valid
    }
    std::ostringstream r;
    r << start << " HTTP/1.1\r\nHost: 127.0.0.1:" << port << "\r\n";
    if (pick(6) == 0) r << "X-Junk: " << std::string(pick(70000), 'h') << "\r\n";
    if (pick(6) == 0) {
      for (int i = 0; i < 200; ++i) r << "X-" << i << ": " << i << "\r\n";
    }
    r << "Content-Type: " << (pick(8) == 0 ? "text/plain" : "application/json") << "\r\n";
    const bool lie = pick(6) == 0;
    const std::size_t length = lie ? body.size() + 1 + pick(1000) : body.size();
    open_ended_ = lie || start.find("/api/events") != std::string::npos;
    r << "Content-Length: " << length << "\r\nConnection: close\r\n\r\n" << body;
    std::string out = r.str();
    if (pick(10) == 0) {
      out.resize(pick(out.size()));  // cut off half-way
      open_ended_ = true;
    }
    return out;
  }

 private:
  std::mt19937 rng_;
  bool open_ended_ = false;
};

class HttpFuzz : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    port_ = 18900 + std::atoi(std::getenv("TBT_DOMAIN_ID") ? std::getenv("TBT_DOMAIN_ID") : "0");
    data_ = std::filesystem::path(tbt::testing::log_path("http_fuzz_" + name + "_data"))
                .replace_extension();
    std::filesystem::remove_all(data_);
    sim_ = std::make_unique<Process>(TBT_SIM_EXE, std::vector<std::string>{},
                                     tbt::testing::log_path("http_fuzz_sim_" + name));
    editor_ =
        std::make_unique<Process>(TBT_EDITOR_EXE,
                                  std::vector<std::string>{"--http-port", std::to_string(port_),
                                                           "--data-dir", data_.string()},
                                  tbt::testing::log_path("http_fuzz_editor_" + name));
    api_ = std::make_unique<tbt::testing::EditorClient>(port_);
    ASSERT_TRUE(api_->wait_up()) << "the editor's API did not come up on port " << port_;
    ASSERT_TRUE(api_->wait_state([](const json& s) { return s["health"]["robot"] == true; },
                                 std::chrono::seconds(30)));
  }
  void TearDown() override {
    if (editor_) {
      EXPECT_EQ(editor_->stop(), 0) << "the editor did not stop cleanly";
    }
    if (sim_) {
      EXPECT_EQ(sim_->stop(), 0);
    }
  }
  std::optional<std::filesystem::path> autosave() const {
    std::error_code ec;
    for (auto it = std::filesystem::recursive_directory_iterator(data_, ec);
         !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
      if (it->path().filename() == "autosave.motion.json") return it->path();
    }
    return std::nullopt;
  }

  int port_ = 0;
  std::filesystem::path data_;
  std::unique_ptr<Process> sim_, editor_;
  std::unique_ptr<tbt::testing::EditorClient> api_;
};

TEST_F(HttpFuzz, RandomRequestsFromManyClientsNeverEndTheEditorOrBreakTheAutosave) {
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 0.0}}).status, 200);
  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> requests{0}, answered{0}, bad_replies{0}, autosave_reads{0},
      autosave_broken{0};
  std::string first_bad;
  std::mutex bad_mutex;
  std::vector<std::thread> clients;
  for (int t = 0; t < kThreads; ++t) {
    clients.emplace_back([&, t] {
      Mutator m(static_cast<unsigned>(1000 + t + port_));
      while (!stop) {
        const std::string request = m.request(port_);
        const std::string reply = exchange(
            port_, request, true,
            m.open_ended() ? std::chrono::milliseconds(1000) : std::chrono::milliseconds(5000));
        ++requests;
        if (reply.empty()) continue;  // closed without an answer (a cut-off request): allowed
        ++answered;
        const bool http = reply.rfind("HTTP/1.1 ", 0) == 0 && reply.size() >= 12;
        bool json_ok = true;
        const auto head_end = reply.find("\r\n\r\n");
        if (http && head_end != std::string::npos &&
            reply.find("Content-Type: application/json") < head_end) {
          json_ok = json::accept(reply.substr(head_end + 4));
        }
        if (!http || !json_ok) {
          ++bad_replies;
          std::lock_guard<std::mutex> l(bad_mutex);
          if (first_bad.empty()) first_bad = reply.substr(0, 300);
        }
      }
    });
  }
  // Slow sockets: connections that send half a request and wait.
  std::thread slow([&] {
    while (!stop)
      exchange(port_, "POST /api/joints HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Le", false);
  });
  std::thread reader([&] {
    while (!stop) {
      if (auto p = autosave()) {
        std::ifstream in(*p, std::ios::binary);
        std::stringstream text;
        text << in.rdbuf();
        ++autosave_reads;
        if (!json::accept(text.str())) ++autosave_broken;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  const auto end = std::chrono::steady_clock::now() + kDuration;
  while (std::chrono::steady_clock::now() < end && editor_->running()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  stop = true;
  for (auto& c : clients) c.join();
  slow.join();
  reader.join();
  std::printf("http fuzz: %llu requests, %llu answered, %llu autosave reads\n",
              static_cast<unsigned long long>(requests.load()),
              static_cast<unsigned long long>(answered.load()),
              static_cast<unsigned long long>(autosave_reads.load()));
  ASSERT_TRUE(editor_->running()) << "the editor ended under the fuzzer";
  EXPECT_EQ(bad_replies.load(), 0u)
      << "a reply that is not HTTP or whose JSON does not parse: " << first_bad;
  EXPECT_GT(autosave_reads.load(), 0u);
  EXPECT_EQ(autosave_broken.load(), 0u) << "an autosave that did not parse";
  EXPECT_GT(answered.load(), 20u) << "the editor answered almost nothing";
  // Still the editor a user relies on: it answers, and its state is whole.
  auto s = api_->get("/api/state");
  ASSERT_EQ(s.status, 200);
  EXPECT_TRUE(s.body.contains("keyframes"));
}

}  // namespace

// tbt-editor: owns the motion being developed, plays it on rt/tbt/joint_command, runs the pedal's
// teaching loop with tbt-interpreter, and serves its control API and page (HTTP + JSON + SSE,
// loopback by default). See editor.hpp and README.md here ("The editor's control API").

#include <cstdio>
#include <cstdlib>
#include <thread>

#include "api.hpp"
#include "editor.hpp"
#include "tbt/cli/program.hpp"
#include "tbt/core/files.hpp"

// Last: it pulls in <resolv.h>, whose `_res` macro breaks Eigen headers included after it.
#include <httplib.h>

#include "task_pool.hpp"  // after Eigen: httplib.h brings <resolv.h>, whose _res macro breaks Eigen

namespace {

constexpr const char* kUsage =
    "usage: tbt-editor [--robot DIR] [--domain N] [--profiles FILE] [--motion FILE]\n"
    "                  [--http-host ADDR] [--http-port PORT] [--rate HZ] [--soft-speed RAD_S]\n"
    "                  [--data-dir DIR] [--no-autosave] [--user NAME] [--web DIR]\n"
    "                  [--allow-host NAMES]\n"
    "  --http-host ADDR   where the control API listens (default 127.0.0.1: this machine only)\n"
    "  --allow-host NAMES host names (comma-separated) the page may be opened under besides\n"
    "                     127.0.0.1 and localhost, e.g. this machine's name with --http-host\n"
    "                     0.0.0.0; a request addressed to any other host is refused\n"
    "  --http-port PORT   default 8080; 0 picks a free port (printed on start)\n"
    "  --rate HZ          joint_command rate while playing (default 50)\n"
    "  --soft-speed RAD_S joint speed of the soft start, seek and send-once (default 1.0)\n"
    "  --data-dir DIR     motions live in DIR/motions (default $TBT_DATA_DIR, else\n"
    "                     $HOME/.local/share/tbt); the autosave there is reloaded when no\n"
    "                     --motion is given\n"
    "  --no-autosave      do not write DIR/motions/autosave.motion.json after each edit\n"
    "  --user NAME        user profile sent with teach requests (default: the interpreter's)\n"
    "  --web DIR          the page served at / (default: the built page, if any)\n";

const tbt::cli::Program program("tbt-editor", kUsage);

}  // namespace

int main(int argc, char** argv) {
  auto args = program.parse(argc, argv,
                            {"robot", "motion", "http-host", "http-port", "rate", "soft-speed",
                             "data-dir", "user", "web", "allow-host"},
                            {"no-autosave"});
  if (!args) return program.usage_error(args.error().message);
  if (args->flag("help")) return program.help();
  auto bus = program.bus_options(*args);
  if (!bus) return program.usage_error(bus.error().message);
  auto port = args->number("http-port", 8080, 0, 65535);
  auto rate = args->number("rate", 50, 1, 1000);
  auto soft = args->number("soft-speed", 1.0, 0.01, 10.0);
  for (const auto* r : {&port, &rate, &soft}) {
    if (!*r) return program.usage_error(r->error().message);
  }
  auto robot = tbt::robot::Description::load(args->get("robot", TBT_DEFAULT_ROBOT));
  if (!robot) return program.fail(robot.error());

  tbt::editor::EditorOptions options;
  options.rate_hz = *rate;
  options.soft_speed = *soft;
  options.motions_dir =
      std::filesystem::path(args->get("data-dir", tbt::default_data_dir().string())) / "motions";
  options.autosave = !args->flag("no-autosave");
  options.user = args->get("user", "");

  auto participant = program.join_bus(*bus);
  if (!participant) return program.fail(participant.error());

  tbt::editor::Editor editor(*robot, **participant, options);
  if (auto s = editor.start(); !s) return program.fail(s.error());
  if (args->has("motion")) {
    auto m = tbt::motion::Motion::load(args->get("motion"));
    if (!m) return program.fail(m.error());
    if (auto r = editor.set_motion(std::move(*m)); !r)
      return program.fail({r.error().code, args->get("motion") + ": " + r.error().message});
  } else if (options.autosave && std::filesystem::exists(editor.autosave_path())) {
    // Recovery: the last edited motion comes back after a crash or a restart.
    auto m = tbt::motion::Motion::load(editor.autosave_path());
    if (!m) {
      std::fprintf(stderr, "tbt-editor: ignoring the autosave: %s\n", m.error().message.c_str());
    } else if (auto r = editor.set_motion(std::move(*m)); !r) {
      std::fprintf(stderr, "tbt-editor: ignoring the autosave %s: %s\n",
                   editor.autosave_path().c_str(), r.error().message.c_str());
    } else {
      std::fprintf(stderr, "tbt-editor: recovered the autosaved motion from %s\n",
                   editor.autosave_path().c_str());
    }
  }

  httplib::Server server;
  // A connection holds a worker until answered (an SSE stream for good, a slow client for as
  // long as it trickles): workers grow with the connections, up to 128 (task_pool.hpp).
  server.new_task_queue = [] { return new tbt::editor::GrowingPool(128); };
  const std::string host = args->get("http-host", "127.0.0.1");
  tbt::editor::ApiOptions api;
  api.static_dir = args->get("web", TBT_DEFAULT_WEB_DIR);
  if (host != "0.0.0.0" && host != "::") api.allowed_hosts.push_back(host);
  for (std::string names = args->get("allow-host", ""); !names.empty();) {
    const auto comma = names.find(',');
    if (std::string name = names.substr(0, comma); !name.empty()) api.allowed_hosts.push_back(name);
    names = comma == std::string::npos ? "" : names.substr(comma + 1);
  }
  // Slow or silent sockets give their worker back; bodies are bounded.
  server.set_read_timeout(3, 0);
  // An idle kept-alive connection (and one after a request too malformed to parse, which the
  // server answers 400 but cannot close: it never read "Connection: close") holds a worker until
  // this passes: 2 s, not httplib's 5, is plenty for a page's next fetch.
  server.set_keep_alive_timeout(2);
  server.set_payload_max_length(16u << 20);
  tbt::editor::install_api(server, editor, api);
  int bound = static_cast<int>(*port);
  if (bound == 0) {
    bound = server.bind_to_any_port(host);
  } else if (!server.bind_to_port(host, bound)) {
    bound = -1;
  }
  if (bound < 0)
    return program.fail(
        {tbt::ErrorCode::kUnavailable,
         "cannot listen on " + host + ":" + std::to_string(static_cast<int>(*port))});
  std::thread http([&server] { server.listen_after_bind(); });
  std::fprintf(stderr,
               "tbt-editor: control API on http://%s:%d/api/state, domain %d, motions in %s\n",
               host.c_str(), bound, (*participant)->domain_id(), options.motions_dir.c_str());
  std::fflush(stderr);
  editor.run();
  server.stop();
  http.join();
  std::fprintf(stderr, "tbt-editor: stopped\n");
  return 0;
}

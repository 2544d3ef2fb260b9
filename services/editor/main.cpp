// tbt-editor: owns the motion being developed, plays it on rt/tbt/joint_command, runs the pedal's
// teaching loop with tbt-interpreter, and serves its control API and page (HTTP + JSON + SSE,
// loopback by default). See editor.hpp and README.md here ("The editor's control API").

#include <cstdio>
#include <cstdlib>
#include <thread>

#include "api.hpp"
#include "editor.hpp"
#include "tbt/cli/args.hpp"
#include "tbt/core/exit.hpp"
#include "tbt/core/files.hpp"
#include "tbt/dds/shutdown.hpp"

// Last: it pulls in <resolv.h>, whose `_res` macro breaks Eigen headers included after it.
#include <httplib.h>

namespace {

constexpr const char* kUsage =
    "usage: tbt-editor [--robot DIR] [--domain N] [--profiles FILE] [--motion FILE]\n"
    "                  [--http-host ADDR] [--http-port PORT] [--rate HZ] [--soft-speed RAD_S]\n"
    "                  [--data-dir DIR] [--no-autosave] [--user NAME] [--web DIR]\n"
    "  --http-host ADDR   where the control API listens (default 127.0.0.1: this machine only)\n"
    "  --http-port PORT   default 8080; 0 picks a free port (printed on start)\n"
    "  --rate HZ          joint_command rate while playing (default 50)\n"
    "  --soft-speed RAD_S joint speed of the soft start, seek and send-once (default 1.0)\n"
    "  --data-dir DIR     motions live in DIR/motions (default $TBT_DATA_DIR, else\n"
    "                     $HOME/.local/share/tbt); the autosave there is reloaded when no\n"
    "                     --motion is given\n"
    "  --no-autosave      do not write DIR/motions/autosave.motion.json after each edit\n"
    "  --user NAME        user profile sent with teach requests (default: the interpreter's)\n"
    "  --web DIR          the page served at / (default: the built page, if any)\n";

int fail(const tbt::Error& e) {
  return tbt::report_failure("tbt-editor", e);
}
int usage_error(const std::string& message) {
  tbt::report_usage("tbt-editor", message);
  std::fputs(kUsage, stderr);
  return tbt::kExitUsage;
}

}  // namespace

int main(int argc, char** argv) {
  using tbt::dds::ShutdownSignal;
  auto args = tbt::cli::Args::parse(argc, argv,
                                    {"robot", "domain", "profiles", "motion", "http-host",
                                     "http-port", "rate", "soft-speed", "data-dir", "user", "web"},
                                    {"help", "no-autosave"});
  if (!args) return usage_error(args.error().message);
  if (args->flag("help")) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  auto port = args->number("http-port", 8080, 0, 65535);
  auto rate = args->number("rate", 50, 1, 1000);
  auto domain = args->number("domain", -1, -1, 232);
  auto soft = args->number("soft-speed", 1.0, 0.01, 10.0);
  for (const auto* r : {&port, &rate, &domain, &soft}) {
    if (!*r) return usage_error(r->error().message);
  }
  auto robot = tbt::robot::Description::load(args->get("robot", TBT_DEFAULT_ROBOT));
  if (!robot) return fail(robot.error());

  tbt::editor::EditorOptions options;
  options.rate_hz = *rate;
  options.soft_speed = *soft;
  options.motions_dir =
      std::filesystem::path(args->get("data-dir", tbt::default_data_dir().string())) / "motions";
  options.autosave = !args->flag("no-autosave");
  options.user = args->get("user", "");

  ShutdownSignal::install();
  tbt::dds::ParticipantOptions po;
  po.domain_id = static_cast<int>(*domain);
  po.profiles_file = args->get("profiles");
  po.name = "tbt-editor";
  auto participant = tbt::dds::Participant::create(po);
  if (!participant) return fail(participant.error());

  tbt::editor::Editor editor(*robot, **participant, options);
  if (auto s = editor.start(); !s) return fail(s.error());
  if (args->has("motion")) {
    auto m = tbt::motion::Motion::load(args->get("motion"));
    if (!m) return fail(m.error());
    if (auto r = editor.set_motion(std::move(*m)); !r)
      return fail({r.error().code, args->get("motion") + ": " + r.error().message});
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
  // SSE streams hold a worker each: room for several pages and scripts at once.
  server.new_task_queue = [] { return new httplib::ThreadPool(16); };
  tbt::editor::install_api(server, editor, args->get("web", TBT_DEFAULT_WEB_DIR));
  const std::string host = args->get("http-host", "127.0.0.1");
  int bound = static_cast<int>(*port);
  if (bound == 0) {
    bound = server.bind_to_any_port(host);
  } else if (!server.bind_to_port(host, bound)) {
    bound = -1;
  }
  if (bound < 0)
    return fail({tbt::ErrorCode::kUnavailable,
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

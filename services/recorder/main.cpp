// tbt-recorder: keeps every stream of the bus in an MCAP file, describes a file, plays one back
// (common/analysis/README.md). See recording.hpp; the file format is common/mcap.
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "recording.hpp"
#include "tbt/cli/program.hpp"
#include "tbt/core/text.hpp"
#include "tbt/dds/diagnostics.hpp"

namespace {

constexpr const char* kUsage =
    "usage: tbt-recorder record --out FILE [--topics T1,T2] [--compression zstd|lz4|none]\n"
    "                           [--chunk-size BYTES] [--duration S] [--domain N] [--profiles "
    "FILE]\n"
    "                           [--split-size BYTES] [--split-duration S] [--keep BYTES]\n"
    "                           [--min-free BYTES] [--profile tbt|ros2]\n"
    "       tbt-recorder play FILE [--rate X] [--loop] [--topics T1,T2] [--domain N] [--profiles "
    "FILE]\n"
    "       tbt-recorder info FILE\n"
    "       tbt-recorder topics\n"
    "  record   every topic (or the chosen ones) until Ctrl-C / SIGTERM or --duration seconds\n"
    "           --split-size / --split-duration: a new file (FILE's stem _0, _1, ...) past either\n"
    "           --keep: after each split, delete the oldest of tbt-recorder's files in FILE's\n"
    "             directory until they total at most BYTES\n"
    "           --min-free: refuse to start, or stop with the file closed whole, when FILE's\n"
    "             file system has less free (default 256M; 0 = no floor)\n"
    "           BYTES: a number with an optional K, M, G or T (powers of 1024)\n"
    "           --profile ros2: a ROS 2 bag (ROS topic and type names, ros2msg schemas, QoS)\n"
    "  play     back onto the bus at the recorded pace times --rate (default 1), --loop to repeat\n"
    "  info     topics, counts, rates, duration, losses; says if the file was cut short\n"
    "exit status: 0 done, 1 a failure (not MCAP, corrupt, ...), 2 a bad command line,\n"
    "  3 (play, info) the file holds messages that do not decode or hold implausible values:\n"
    "    play skipped them (never published) and played the rest; both say where they are\n";

const tbt::cli::Program program("tbt-recorder", kUsage);

// "512M" -> 536870912; refused with what and where.
tbt::Result<std::uint64_t> bytes(const tbt::cli::Args& args, const std::string& name,
                                 std::uint64_t fallback) {
  if (!args.has(name)) return fallback;
  const std::string text = args.get(name);
  std::size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  double scale = 1.0;
  if (used > 0 && used + 1 == text.size()) {
    const char* units = "KMGT";
    const char* u = std::strchr(units, std::toupper(static_cast<unsigned char>(text.back())));
    if (u != nullptr && *u != '\0')
      scale = std::pow(1024.0, 1 + (u - units));
    else
      used = 0;
  } else if (used != text.size()) {
    used = 0;
  }
  if (used == 0 || !std::isfinite(v) || v < 0.0 || v * scale > 1e18) {
    return tbt::make_error("--" + name + " '" + tbt::to_valid_utf8(text) +
                           "': expected a size in bytes, e.g. 4096, 512M or 2G");
  }
  return static_cast<std::uint64_t>(v * scale);
}

int record(const tbt::cli::Args& args) {
  if (!args.has("out")) return program.usage_error("record needs --out FILE");
  auto compression = tbt::mcap::compression_from_string(args.get("compression", "zstd"));
  if (!compression) return program.usage_error(compression.error().message);
  auto chunk = args.number("chunk-size", 1 << 20, 1024, 1 << 30);
  auto duration = args.number("duration", 0, 0, 1e9);
  auto split_duration = args.number("split-duration", 0, 0, 1e9);
  auto split_size = bytes(args, "split-size", 0);
  auto keep = bytes(args, "keep", 0);
  auto min_free = bytes(args, "min-free", 256ull << 20);
  if (!chunk) return program.usage_error(chunk.error().message);
  if (!duration) return program.usage_error(duration.error().message);
  if (!split_duration) return program.usage_error(split_duration.error().message);
  for (const auto* b : {&split_size, &keep, &min_free}) {
    if (!*b) return program.usage_error(b->error().message);
  }
  if (*split_size > 0 && *split_size < (1u << 20))
    return program.usage_error("--split-size: at least 1M (a file holds at least a chunk)");
  if (*keep > 0 && *split_size == 0 && *split_duration == 0)
    return program.usage_error(
        "--keep needs --split-size or --split-duration (it applies at a split)");
  auto bus = program.bus_options(args);
  if (!bus) return program.usage_error(bus.error().message);
  auto p = program.join_bus(*bus);
  if (!p) return program.fail(p.error());
  tbt::recorder::RecordOptions o;
  o.out = args.get("out");
  o.topics = args.list("topics");
  o.compression = *compression;
  o.chunk_size = static_cast<std::size_t>(*chunk);
  o.split_bytes = *split_size;
  o.split_seconds = *split_duration;
  o.keep_bytes = *keep;
  o.min_free_bytes = *min_free;
  const std::string profile = args.get("profile", "tbt");
  if (profile != "tbt" && profile != "ros2")
    return program.usage_error("--profile '" + tbt::to_valid_utf8(profile) +
                               "': tbt (the default) or ros2");
  o.ros2 = profile == "ros2";
  auto rec = tbt::recorder::Recorder::start(**p, o);
  if (!rec) return program.fail(rec.error());
  auto diag = tbt::dds::DiagnosticsPublisher::create(**p, "tbt-recorder");
  if (!diag) return program.fail(diag.error());
  (*diag)->set_value("file", o.out.string());
  std::fprintf(stderr, "tbt-recorder: recording %s topics into %s, domain %d\n",
               o.topics.empty() ? "all" : args.get("topics").c_str(), o.out.c_str(),
               (*p)->domain_id());
  std::fflush(stderr);
  const auto start = std::chrono::steady_clock::now();
  while (!tbt::dds::ShutdownSignal::wait_for(std::chrono::milliseconds(200))) {
    std::uint64_t lost = 0, received = 0;
    for (const auto& [topic, s] : (*rec)->stats()) {
      (*diag)->set_value("lost." + topic, std::to_string(s.lost));
      lost += s.lost;
      received += s.received;
    }
    (*diag)->set_value("received", std::to_string(received));
    (*diag)->set_value("written", std::to_string((*rec)->written()));
    (*diag)->set_value("file", (*rec)->current_file().string());
    (*diag)->set_value("lost", std::to_string(lost));
    if (auto e = (*rec)->error(); !e.empty()) {
      (*diag)->set(tbt_msgs::msg::DIAG_ERROR, e);
      (*diag)->publish();
      std::fprintf(stderr, "tbt-recorder: %s\n", e.c_str());
      (void)(*rec)->stop();
      return 1;
    }
    if (auto why = (*rec)->stopped(); !why.empty()) {
      const auto last = (*rec)->current_file();
      (void)(*rec)->stop();
      const std::string text =
          "stopped recording: " + why + "; " + last.string() + " is closed whole up to here";
      (*diag)->set(tbt_msgs::msg::DIAG_ERROR, text);
      (*diag)->publish();
      std::fprintf(stderr, "tbt-recorder: %s\n", text.c_str());
      return 1;
    }
    (*diag)->set(lost ? tbt_msgs::msg::DIAG_WARN : tbt_msgs::msg::DIAG_OK,
                 lost ? "samples lost" : "recording");
    (*diag)->publish_if_due();
    if (*duration > 0 &&
        std::chrono::steady_clock::now() - start >= std::chrono::duration<double>(*duration))
      break;
  }
  auto stats = (*rec)->stats();
  if (auto r = (*rec)->stop(); !r) return program.fail(r.error());
  std::uint64_t received = 0, lost = 0;
  for (const auto& [t, s] : stats) received += s.received, lost += s.lost;
  const std::size_t files = (*rec)->files();
  const std::string where =
      files > 1 ? std::to_string(files) + " files up to " + (*rec)->current_file().string()
                : (*rec)->current_file().string();
  std::fprintf(stderr, "tbt-recorder: wrote %s: %llu messages, %llu lost\n", where.c_str(),
               static_cast<unsigned long long>(received), static_cast<unsigned long long>(lost));
  return 0;
}

int play(const std::string& file, const tbt::cli::Args& args) {
  auto rate = args.number("rate", 1.0, 1e-3, 1e3);
  if (!rate) return program.usage_error(rate.error().message);
  auto bus = program.bus_options(args);
  if (!bus) return program.usage_error(bus.error().message);
  auto p = program.join_bus(*bus);
  if (!p) return program.fail(p.error());
  tbt::recorder::PlayOptions o;
  o.rate = *rate;
  o.loop = args.flag("loop");
  o.topics = args.list("topics");
  std::atomic<bool> stop{false};
  std::thread watch([&] {
    while (!stop) {
      if (tbt::dds::ShutdownSignal::wait_for(std::chrono::milliseconds(100))) stop = true;
    }
  });
  auto n = tbt::recorder::play(**p, file, o, stop);
  stop = true;
  watch.join();
  if (!n) return program.fail(n.error());
  const std::string name = tbt::to_valid_utf8(file);
  std::fprintf(stderr, "tbt-recorder: played %llu messages from %s\n",
               static_cast<unsigned long long>(n->published), name.c_str());
  if (n->refused > 0)
    std::fprintf(stderr, "tbt-recorder: %llu valid messages were refused by the middleware\n",
                 static_cast<unsigned long long>(n->refused));
  if (const auto bad = tbt::recorder::total(n->invalid); bad > 0) {
    std::fprintf(stderr,
                 "tbt-recorder: %s holds %llu invalid messages (they do not decode as their "
                 "topic's type or hold implausible values); skipped, none was published:\n%s",
                 name.c_str(), static_cast<unsigned long long>(bad),
                 tbt::recorder::summarize(n->invalid).c_str());
    return tbt::recorder::kExitInvalidMessages;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0) {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string command = argv[1];
  // Subcommand, then an optional file, then options.
  std::string file;
  int first_option = 2;
  if (argc > 2 && std::strncmp(argv[2], "--", 2) != 0) file = argv[2], first_option = 3;
  std::vector<char*> rest = {argv[0]};
  for (int i = first_option; i < argc; ++i) rest.push_back(argv[i]);
  auto args = program.parse(static_cast<int>(rest.size()), rest.data(),
                            {"out", "topics", "compression", "chunk-size", "duration", "rate",
                             "split-size", "split-duration", "keep", "min-free", "profile"},
                            {"loop"});
  if (!args) return program.usage_error(args.error().message);
  if (args->flag("help")) return program.help();
  if (command == "record") {
    if (!file.empty()) return program.usage_error("record takes --out FILE, not '" + file + "'");
    return record(*args);
  }
  if (command == "topics") {
    for (const auto& t : tbt::recorder::all_topics())
      std::printf("%-24s %s\n", t.name.c_str(), t.type_name.c_str());
    return 0;
  }
  if (command == "play" || command == "info") {
    if (file.empty()) return program.usage_error(command + " needs a FILE");
    if (command == "play") return play(file, *args);
    auto d = tbt::recorder::describe(file);
    if (!d) return program.fail(d.error());
    std::fputs(d->text.c_str(), stdout);
    return d->invalid.empty() ? 0 : tbt::recorder::kExitInvalidMessages;
  }
  return program.usage_error("unknown command '" + command + "'");
}

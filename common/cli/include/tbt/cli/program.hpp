#pragma once
// The prologue every process on the bus shares, written once: its name on every message, the
// exit statuses (tbt/core/exit.hpp: 1 a run-time failure, 2 a bad command line), the options it
// takes on top of its own (--domain N, --profiles FILE, --help), SIGINT/SIGTERM shutdown, and the
// participant. Target tbt::cli_program (links tbt::dds); args.hpp alone needs no DDS.
//
//   const tbt::cli::Program program("tbt-x", kUsage);
//   auto args = program.parse(argc, argv, {"robot"}, {"verbose"});
//   if (!args) return program.usage_error(args.error().message);
//   if (args->flag("help")) return program.help();
//   auto bus = program.bus_options(*args);             // a bad --domain: before anything runs
//   if (!bus) return program.usage_error(bus.error().message);
//   ...                                                 // the program's own options and files
//   auto participant = program.join_bus(*bus);         // handlers installed, then the participant
//   if (!participant) return program.fail(participant.error());
#include <cstdio>
#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <utility>

#include "tbt/cli/args.hpp"
#include "tbt/core/exit.hpp"
#include "tbt/dds/participant.hpp"
#include "tbt/dds/shutdown.hpp"

namespace tbt::cli {

class Program {
 public:
  // `usage`: the text --help prints, and a usage error after its message.
  Program(std::string name, std::string usage) : name_(std::move(name)), usage_(std::move(usage)) {}

  const std::string& name() const { return name_; }

  // "name: message", then the usage, on stderr; returns kExitUsage.
  int usage_error(std::string_view message) const {
    report_usage(name_, message);
    std::fputs(usage_.c_str(), stderr);
    return kExitUsage;
  }
  // "name: message" on stderr; returns kExitFailure.
  int fail(const Error& e) const { return report_failure(name_, e); }
  // The usage on stdout; returns 0.
  int help() const {
    std::fputs(usage_.c_str(), stdout);
    return 0;
  }

  // The program's own options (taking a value) and flags, plus --domain, --profiles and --help.
  Result<Args> parse(int argc, char** argv, std::set<std::string> options,
                     std::set<std::string> flags) const {
    options.insert({"domain", "profiles"});
    flags.insert("help");
    return Args::parse(argc, argv, options, flags);
  }

  // The participant from --domain (-1: $TBT_DOMAIN_ID, else 0) and --profiles, named after the
  // program. An error is a bad command line.
  Result<dds::ParticipantOptions> bus_options(const Args& args) const {
    auto domain = args.number("domain", -1, -1, 232);
    if (!domain) return std::unexpected(domain.error());
    dds::ParticipantOptions po;
    po.domain_id = static_cast<int>(*domain);
    po.profiles_file = args.get("profiles");
    po.name = name_;
    return po;
  }

  // Installs the SIGINT/SIGTERM handlers (dds::ShutdownSignal), then creates the participant:
  // a signal from the moment the process is on the bus ends it cleanly.
  Result<std::unique_ptr<dds::Participant>> join_bus(const dds::ParticipantOptions& options) const {
    dds::ShutdownSignal::install();
    return dds::Participant::create(options);
  }

 private:
  std::string name_;
  std::string usage_;
};

}  // namespace tbt::cli

#pragma once
// The exit statuses of every TbT program, the same in every main(): 0 done, 1 a run-time failure
// (whatever its ErrorCode: a file, a peer, the bus, a bug), 2 a bad command line.
#include <cstdio>
#include <string_view>

#include "tbt/core/error.hpp"

namespace tbt {

inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

// Prints "program: message" on stderr; returns kExitFailure.
inline int report_failure(std::string_view program, const Error& e) {
  std::fprintf(stderr, "%.*s: %s\n", static_cast<int>(program.size()), program.data(),
               e.message.c_str());
  return kExitFailure;
}

// Prints "program: message" on stderr for a command line it cannot run; returns kExitUsage.
inline int report_usage(std::string_view program, std::string_view message) {
  std::fprintf(stderr, "%.*s: %.*s\n", static_cast<int>(program.size()), program.data(),
               static_cast<int>(message.size()), message.data());
  return kExitUsage;
}

}  // namespace tbt

#pragma once
// Reading a process's rt/tbt/diagnostics sample in a test.
#include <optional>
#include <string>
#include <string_view>

#include "tbt/dds/topics.hpp"

namespace tbt::testing {

// The value of `key` in the sample's key/values, if it has one.
inline std::optional<std::string> diagnostics_value(const tbt_msgs::msg::dds_::Diagnostics_& d,
                                                    std::string_view key) {
  for (const auto& kv : d.values()) {
    if (kv.key() == key) return kv.value();
  }
  return std::nullopt;
}

}  // namespace tbt::testing

#pragma once
#include <chrono>
#include <cmath>

#include "builtin_interfaces.h"

namespace tbt::dds {

inline builtin_interfaces::msg::dds_::Time_ to_stamp(double seconds) {
  builtin_interfaces::msg::dds_::Time_ t;
  double whole = std::floor(seconds);
  t.sec(static_cast<int32_t>(whole));
  t.nanosec(static_cast<uint32_t>(std::llround((seconds - whole) * 1e9)) % 1000000000u);
  return t;
}

inline double to_seconds(const builtin_interfaces::msg::dds_::Time_& t) {
  return t.sec() + t.nanosec() * 1e-9;
}

inline builtin_interfaces::msg::dds_::Time_ stamp_now() {
  using namespace std::chrono;
  auto ns = duration_cast<nanoseconds>(system_clock::now().time_since_epoch()).count();
  builtin_interfaces::msg::dds_::Time_ t;
  t.sec(static_cast<int32_t>(ns / 1000000000));
  t.nanosec(static_cast<uint32_t>(ns % 1000000000));
  return t;
}

}  // namespace tbt::dds

#pragma once
#include <chrono>
#include <cmath>
#include <cstdint>

#include "builtin_interfaces.h"

namespace tbt::dds {

inline builtin_interfaces::msg::dds_::Time_ to_stamp(double seconds) {
  builtin_interfaces::msg::dds_::Time_ t;
  double whole = std::floor(seconds);
  // Rounded to the nanosecond, carrying into the seconds: 1000.99999999 is 1001 s, not the
  // 1000 s a bare "% 1e9" made of it (a stamp one second in the past).
  std::int64_t nanos = std::llround((seconds - whole) * 1e9);
  if (nanos >= 1000000000) {
    nanos -= 1000000000;
    whole += 1.0;
  }
  t.sec(static_cast<int32_t>(whole));
  t.nanosec(static_cast<uint32_t>(nanos));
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

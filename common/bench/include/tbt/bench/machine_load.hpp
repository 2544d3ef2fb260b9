#pragma once
// Whether a benchmark's figures mean anything: how much of its run some runnable task waited for a
// CPU (the kernel's pressure stall information, /proc/pressure/cpu "some"), with the load average
// beside it. On a machine shared with builds and other work a latency or loss figure measures the
// scheduler, not TbT; the process benchmarks print this verdict under their tables, and where a
// run cannot finish (an event that never came) they say whether the machine was the reason.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

namespace tbt::bench {

struct LoadSnapshot {
  std::chrono::steady_clock::time_point at = std::chrono::steady_clock::now();
  double stall_us = -1.0;  // cumulative "some" stall time; < 0: no PSI in this kernel
  double loadavg = -1.0;   // 1-minute load average
};

inline LoadSnapshot load_snapshot() {
  LoadSnapshot s;
  std::ifstream psi("/proc/pressure/cpu");
  std::string line;
  while (std::getline(psi, line)) {
    if (line.rfind("some ", 0) != 0) continue;
    const auto at = line.find("total=");
    if (at != std::string::npos) s.stall_us = std::stod(line.substr(at + 6));
  }
  std::ifstream avg("/proc/loadavg");
  avg >> s.loadavg;
  if (!avg) s.loadavg = -1.0;
  return s;
}

struct LoadVerdict {
  double cpu_pressure = NAN;  // share of the interval some task waited for a CPU; NaN: unknown
  double loadavg = -1.0;
  unsigned cores = 0;
  bool meaningful = true;
  std::string text;
};

// Above `max_pressure` of the run spent with a task waiting for a CPU the figures are not
// comparable with a quiet machine's (the benchmark's own processes count too: a half is far more
// than any of TbT's benchmarks makes on its own on two cores).
inline LoadVerdict judge_load(const LoadSnapshot& from, const LoadSnapshot& to,
                              double max_pressure = 0.5) {
  LoadVerdict v;
  v.cores = std::thread::hardware_concurrency();
  v.loadavg = to.loadavg;
  const double wall_us = std::chrono::duration<double, std::micro>(to.at - from.at).count();
  if (from.stall_us >= 0.0 && to.stall_us >= from.stall_us && wall_us > 0.0)
    v.cpu_pressure = (to.stall_us - from.stall_us) / wall_us;
  if (std::isfinite(v.cpu_pressure)) {
    v.meaningful = v.cpu_pressure <= max_pressure;
  } else {
    v.meaningful = !(v.cores > 0 && v.loadavg > 2.0 * v.cores);  // no PSI: the load average
  }
  std::ostringstream t;
  t.precision(2);
  t << std::fixed << "machine load: ";
  if (std::isfinite(v.cpu_pressure))
    t << "a task waited for a CPU " << 100.0 * v.cpu_pressure << " % of the run, ";
  t << "load average " << v.loadavg << " on " << v.cores << " cores: ";
  if (v.meaningful) {
    t << "figures meaningful";
  } else {
    t << "TOO LOADED for a meaningful figure (above " << 100.0 * max_pressure
      << " % waiting): latencies and losses below measure the scheduler; run again on a quiet "
         "machine";
  }
  v.text = t.str();
  return v;
}

// The verdict since `from`, printed on its own line; returns it.
inline LoadVerdict print_load_verdict(const LoadSnapshot& from, std::FILE* out = stdout) {
  const LoadVerdict v = judge_load(from, load_snapshot());
  std::fprintf(out, "%s\n", v.text.c_str());
  return v;
}

// A benchmark that cannot finish (an event that never came): says what, and whether the machine
// was the reason. The exit status to return: 0 when it was too loaded (no figure is to be had
// here, and that is said), 1 on a quiet machine (a fault to look into).
inline int cannot_finish(const char* what, const LoadSnapshot& from) {
  const LoadVerdict v = judge_load(from, load_snapshot());
  std::fprintf(stderr, "%s\n%s\n", what, v.text.c_str());
  if (v.meaningful) return 1;
  std::printf("no figure: the machine was too loaded for this benchmark to finish (%s)\n", what);
  return 0;
}

}  // namespace tbt::bench

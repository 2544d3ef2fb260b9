#!/bin/bash
# Several simulated robots: N tbt-sim processes, one per robot on its own DDS domain, paced to the
# wall clock; prints the CPU they use, in all and per robot, over SECONDS once started.
# Usage: sim/bench/multi_sim.sh N [SECONDS] [BUILD_DIR]   (domains 150 .. 150+N-1)
set -euo pipefail
n=${1:?robots}
secs=${2:-10}
build=${3:-build}
pids=()
for ((i = 0; i < n; i++)); do
  "$build/sim/tbt-sim" --domain $((150 + i)) >"/tmp/multi_sim_$i.log" 2>&1 &
  pids+=($!)
done
trap 'kill -INT "${pids[@]}" 2>/dev/null || true' EXIT
sleep 3  # start-up: the participant, the robot description
cpu() { awk '{print $14 + $15}' "/proc/$1/stat"; }
declare -A t0
for p in "${pids[@]}"; do t0[$p]=$(cpu "$p"); done
sleep "$secs"
total=0
for p in "${pids[@]}"; do total=$((total + $(cpu "$p") - ${t0[$p]})); done
kill -INT "${pids[@]}"
wait || true
trap - EXIT
hz=$(getconf CLK_TCK)
awk -v t="$total" -v hz="$hz" -v s="$secs" -v n="$n" \
  'BEGIN { printf "robots %d: %.3f cores in all, %.3f per robot\n", n, t / hz / s, t / hz / s / n }'
for ((i = 0; i < n; i++)); do grep -h "stopped" "/tmp/multi_sim_$i.log" || true; done

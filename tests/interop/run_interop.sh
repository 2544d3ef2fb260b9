#!/usr/bin/env bash
# Runs tbt-sim (Fast DDS) and the Cyclone DDS tactile probe on one DDS domain; exits with the
# probe's status. The sim is stopped on every exit path (TERM, then KILL after a bound), so a
# failing or interrupted test never leaves a publisher behind on the domain.
#
#   run_interop.sh <tbt-sim> <probe> <domain> [probe options...]
#   (default probe options: --expect-values 90 --samples 5 --timeout 20)
#
# Both processes run on this host's loopback, as a third-party subscriber on the robot's host
# would. TBT_INTEROP_NETNS=1 runs them instead in a private network namespace holding only `lo`
# (a belt-and-braces isolation; earlier, before the participant profile was applied by name, Fast
# DDS announced eth0 addresses and only the namespace made Cyclone match).
# Exit 77 (ctest: skipped) when no network namespace can be created here.
# TBT_INTEROP_LIMIT_S bounds the probe process itself (default 45 s), in case it hangs.
set -u

if [[ ${TBT_INTEROP_NETNS:-0} == 1 ]]; then
  # unshare without --fork execs in place: same pid, so ctest's timeout still reaches us.
  if unshare --net true 2>/dev/null; then
    exec unshare --net -- env TBT_INTEROP_NETNS=inside bash "$0" "$@"
  elif unshare --net --map-root-user true 2>/dev/null; then
    exec unshare --net --map-root-user -- env TBT_INTEROP_NETNS=inside bash "$0" "$@"
  fi
  echo "run_interop: SKIP cannot create a network namespace (unshare --net); see the header" >&2
  exit 77
fi
if [[ ${TBT_INTEROP_NETNS:-} == inside ]]; then
  if ! ip link set lo up 2>/dev/null; then
    echo "run_interop: SKIP cannot bring up lo in the network namespace (needs iproute2's ip)" >&2
    exit 77
  fi
fi

if [[ $# -lt 3 ]]; then
  echo "usage: $0 <tbt-sim> <probe> <domain> [probe options...]" >&2
  exit 2
fi
sim=$1 probe=$2 domain=$3
shift 3
probe_args=("$@")
[[ ${#probe_args[@]} -eq 0 ]] && probe_args=(--expect-values 90 --samples 5 --timeout 20)
limit_s=${TBT_INTEROP_LIMIT_S:-45}
stop_grace_s=5

sim_log=$(mktemp "${TMPDIR:-/tmp}/tbt_interop_sim.XXXXXX")
sim_pid=""
probe_pid=""

stop() {  # stop <pid> <name>: TERM, wait up to stop_grace_s, then KILL
  local pid=$1 name=$2 i
  kill -0 "$pid" 2>/dev/null || return 0
  kill -TERM "$pid" 2>/dev/null
  for ((i = 0; i < stop_grace_s * 10; i++)); do
    kill -0 "$pid" 2>/dev/null || { wait "$pid" 2>/dev/null; return 0; }
    sleep 0.1
  done
  echo "run_interop: $name (pid $pid) ignored SIGTERM for ${stop_grace_s} s; sending SIGKILL" >&2
  kill -KILL "$pid" 2>/dev/null
  wait "$pid" 2>/dev/null
}

cleanup() {
  local rc=$?
  trap - EXIT INT TERM HUP
  [[ -n $probe_pid ]] && stop "$probe_pid" probe
  [[ -n $sim_pid ]] && stop "$sim_pid" tbt-sim
  if [[ $rc -ne 0 && -s $sim_log ]]; then
    echo "run_interop: last lines of tbt-sim's output:" >&2
    tail -n 40 "$sim_log" >&2
  fi
  rm -f "$sim_log"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 129' HUP
trap 'exit 130' INT
trap 'exit 143' TERM

"$sim" --domain "$domain" >"$sim_log" 2>&1 &
sim_pid=$!
echo "run_interop: tbt-sim pid $sim_pid on domain $domain (netns: ${TBT_INTEROP_NETNS:-0}); probe ${probe_args[*]}"

timeout --kill-after=5 "$limit_s" "$probe" --domain "$domain" "${probe_args[@]}" &
probe_pid=$!

# Whichever ends first: the probe (its status is the test's), or the sim (a crash: fail now
# instead of letting the probe wait out its timeout).
first=""
wait -n -p first "$sim_pid" "$probe_pid"
rc=$?
if [[ $first == "$probe_pid" ]]; then
  probe_pid=""
  [[ $rc -eq 124 || $rc -eq 137 ]] && echo "run_interop: FAIL probe still running after ${limit_s} s" >&2
  exit "$rc"
fi
sim_pid=""
echo "run_interop: FAIL tbt-sim exited (status $rc) before the probe finished" >&2
exit 1

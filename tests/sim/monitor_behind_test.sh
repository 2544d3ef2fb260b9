#!/usr/bin/env bash
# tbt-monitor says when the simulator runs below real time: tbt-sim at 10 kHz physics with 1000
# solver iterations a step cannot keep up on any machine this runs on (a few hundredths of real
# time), and its line in the monitor must carry BEHIND REAL TIME within 40 monitor seconds.
#   monitor_behind_test.sh TBT_SIM TBT_MONITOR OUTDIR
set -euo pipefail
sim=$1 monitor=$2 out=$3
mkdir -p "$out"
"$sim" --physics-rate 10000 --iterations 1000 --quiet >"$out/sim.log" 2>&1 &
pid=$!
trap 'kill "$pid" 2>/dev/null; wait "$pid" 2>/dev/null || true' EXIT
# grep ends at the first such line; the monitor ends on its next write (SIGPIPE: not a failure
# here, so no pipefail for this pipeline) or after 40 summaries.
set +o pipefail
if timeout 60 "$monitor" --count 40 2>&1 | tee "$out/monitor.log" |
    grep -q -m1 'tbt-sim@.*BEHIND REAL TIME'; then
  echo "monitor: the slow simulator is marked behind real time"
  exit 0
fi
echo "monitor_behind: FAIL: no 'BEHIND REAL TIME' for tbt-sim; the monitor printed:" >&2
tail -20 "$out/monitor.log" >&2
exit 1

#!/usr/bin/env bash
# A hostile peer on the bus against the whole stack as the main job runs it (deploy/launch.sh all:
# tbt-sim in real time, tbt-interpreter, tbt-editor, tbt-recorder, tbt-monitor): the Cyclone DDS
# fuzzer publishes malformed samples on every topic they read. Asserts that every process lives,
# the robot does not move (the fuzzer's own check), nothing reaches the editor's state (motion,
# counters, mode), the examples database or the autosave, and the editor counted the forged
# interpretations it refused.
#   run_bus_fuzz.sh ROOT BUILD FUZZER DOMAIN PORT OUTDIR SECONDS
set -u
root=$1 build=$2 fuzzer=$3 domain=$4 port=$5 out=$6 seconds=$7
rm -rf "$out" && mkdir -p "$out"
log=$out/stack.log
fail() {
  echo "bus fuzz: FAIL: $*" >&2
  echo "--- last lines of the stack's log ($log):" >&2
  tail -n 60 "$log" >&2
  exit 1
}
command -v jq >/dev/null && command -v curl >/dev/null || { echo "bus fuzz: SKIPPED: needs jq and curl"; exit 77; }

source "$root/tests/support/stack.sh"  # stack_start, api, wait_for
stack_start

processes() { ps -o pid=,comm= -s "$stack" | grep ' tbt-' | sort; }
# What a hostile sample must not change: the motion, the counters, the mode, the examples.
snapshot() {
  api GET /api/state | jq -c '{keyframes, revision, touches, taught, teach_failed, mode, motion}'
  api GET /api/examples | jq -c '[.examples[] | .id]'
}

wait_for '.health.robot and .health.interpreter and .health.interpreter_ready' \
  "the stack never came up" 90
# Something to protect: a motion of two keyframes, autosaved.
api POST /api/keyframes '{"time": 0}' >/dev/null
api POST /api/keyframes '{"time": 2}' >/dev/null
wait_for '.keyframes == 2' "the keyframes were not made" 10
autosave() { find "$out/data" -name autosave.motion.json 2>/dev/null | head -n 1; }
for _ in $(seq 100); do
  f=$(autosave)
  [[ -n $f ]] && jq -e '.keyframes | length == 2' "$f" >/dev/null 2>&1 && break
  sleep 0.1
done
[[ -n $(autosave) ]] || fail "the motion was not autosaved"
before_procs=$(processes)
[[ $(echo "$before_procs" | wc -l) -ge 5 ]] || fail "the stack is not all there: $before_procs"
before=$(snapshot)
echo "bus fuzz: stack up on domain $domain ($(echo "$before_procs" | awk '{print $2}' | tr '\n' ' '))"

"$fuzzer" --domain "$domain" --seconds "$seconds" --seed "$domain" || fail "the fuzzer failed (above)"

after_procs=$(processes)
[[ $after_procs == "$before_procs" ]] || fail "a process died: before
$before_procs
after
$after_procs"
after=$(snapshot)
[[ $after == "$before" ]] || fail "state changed: before $before, after $after"
jq -e '.keyframes | length == 2' "$(autosave)" >/dev/null ||
  fail "the autosave does not parse or lost its keyframes"
refused=$(api GET /api/state | jq '.refused_interpretations')
[[ $refused -gt 0 ]] || fail "the editor counted no refused interpretation (did the samples arrive?)"
echo "bus fuzz: every process lives, nothing changed; the editor refused $refused interpretations"

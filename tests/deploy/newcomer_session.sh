#!/usr/bin/env bash
# A newcomer's session, compressed: the main job exactly as `bash deploy/run.sh` runs it
# (deploy/launch.sh all: tbt-sim in real time, tbt-interpreter and tbt-editor with their own
# defaults, the recorder and the monitor), driven through the editor's API as the page drives it:
# slider edits at several postures, touches, pedal teachings bound to the episode shown, the
# taught touch used at another posture, playback, a push that topples the robot, Stand up.
# Asserts: no phantom touch (the robot's own weight shifts and self-contact are never a touch),
# every teaching is the episode that was shown, the taught touch is answered right elsewhere,
# the fall aborts the touch and Stand up brings the robot back, and the counters match the
# script.
#   newcomer_session.sh ROOT BUILD DOMAIN PORT OUTDIR
set -u
root=$1 build=$2 domain=$3 port=$4 out=$5
rm -rf "$out" && mkdir -p "$out"
log=$out/stack.log
fail() {
  echo "newcomer: FAIL: $*" >&2
  echo "--- last lines of the stack's log ($log):" >&2
  tail -n 40 "$log" >&2
  exit 1
}
command -v jq >/dev/null && command -v curl >/dev/null || { echo "newcomer: needs jq and curl"; exit 77; }

# The stack with the user's own settings, and the API helpers (api, status, wait_for).
source "$root/tests/support/stack.sh"
stack_start

state() { api GET /api/state | jq -r "$1"; }
quiet_for() {  # quiet_for <seconds> <why>: no touch is counted meanwhile (the bound is the point)
  local before t0
  before=$(state .touches)
  t0=$(date +%s.%N)
  while awk -v a="$(date +%s.%N)" -v b="$t0" -v s="$1" 'BEGIN { exit !(a - b < s) }'; do
    [[ $(state .touches) == "$before" ]] || fail "a phantom touch: $2 (touches $before -> $(state .touches); $(state .teach_episode))"
    sleep 0.1
  done
}

wait_for '.health.robot and .health.interpreter and .health.interpreter_ready' \
  "the stack never came up (the editor sees no robot or interpreter)" 90
grep -q "tbt: ready" "$log" || sleep 0.5
echo "newcomer: the stack is up on domain $domain, page on port $port"

sensor() { api GET /api/robot | jq --arg n "$1" '.sensors[] | select(.name == $n) | .id'; }
motor() { api GET /api/robot | jq --arg n "$1" '[.motors[].name] | index($n)'; }
head=$(sensor s80.headTopF) back=$(sensor s43.upBack) neck=$(motor m01.neckP)
[[ -n $head && -n $back && -n $neck ]] || fail "the robot lacks the sensors or joints this script uses"

touch_sensor() {  # touch_sensor <id> <force N> <duration s>
  api POST /api/touch "{\"sensor\": $1, \"force\": $2, \"duration\": $3}" >/dev/null
  [[ $(status) == 200 ]] || fail "touch refused: $(cat "$out/body")"
}
neck_now() { state ".posture[$neck]"; }

# One sample of what the page's event stream says: `event` is tactile or joints, `field` a jq path.
event_now() {  # event_now <event> <jq path>
  curl -sN -m 5 "http://127.0.0.1:$port/api/events" 2>/dev/null |
    awk -v e="event: $1" '$0 == e { getline; sub(/^data: /, ""); print; exit }' | jq -r "$2"
}

# 1. Slider edits at four instants: the arms forward, a lean, a squat, a deep squat. The weight
#    moves on the soles each time, and in the deep squat the thighs rest on the calves; none of it
#    is a touch.
for t in 0 2 4 6; do
  api POST /api/keyframes "{\"time\": $t}" >/dev/null
  [[ $(status) == 200 ]] || fail "keyframe at t=$t refused: $(cat "$out/body")"
done
api POST /api/seek '{"time": 2}' >/dev/null
api POST /api/joints '{"m16.lShP": -1.2, "m19.rShP": -1.2, "m03.waistP": 0.2}' >/dev/null
[[ $(status) == 200 ]] || fail "slider edit refused: $(cat "$out/body")"
api POST /api/seek '{"time": 4}' >/dev/null
api POST /api/joints '{"m06.lHipP": -0.5, "m07.lKnee": 1.0, "m08.lAnkP": -0.5, "m12.rHipP": -0.5, "m13.rKnee": 1.0, "m14.rAnkP": -0.5}' >/dev/null
[[ $(status) == 200 ]] || fail "squat edit refused: $(cat "$out/body")"
quiet_for 3 "after slider edits (squatting)"
api POST /api/seek '{"time": 6}' >/dev/null
api POST /api/joints '{"m06.lHipP": -1.2, "m07.lKnee": 2.2, "m08.lAnkP": -1.0, "m12.rHipP": -1.2, "m13.rKnee": 2.2, "m14.rAnkP": -1.0}' >/dev/null
[[ $(status) == 200 ]] || fail "deep squat edit refused: $(cat "$out/body")"
lknee=$(motor m07.lKnee) lcalf=$(sensor s07.lCalf)
wait_for ".posture[$lknee] == 2.2" "the deep squat was not taken" 5
# Held a while: a servo told to stay put must hold against a slow drift (the waist once crept to
# its limit here, and the weight on the heels then made phantom touches on the soles).
quiet_for 12 "in a deep squat (thighs resting on the calves)"
waist=$(motor m03.waistP)
knee=$(event_now joints ".position[$lknee]") calf=$(event_now tactile ".pressure[$lcalf]")
waist_now=$(event_now joints ".position[$waist]")
awk -v k="$knee" -v c="$calf" 'BEGIN { exit !(k > 2.15 && k < 2.25 && c > 0.5) }' ||
  fail "in the deep squat the thigh should rest on the calf (knee $knee rad, calf reads $calf)"
awk -v w="$waist_now" 'BEGIN { exit !(w > -0.05 && w < 0.05) }' ||
  fail "in the deep squat the waist drifted to $waist_now rad (commanded 0)"
echo "newcomer: a deep squat, the thigh on the calf (knee $knee rad, calf $calf), no phantom touch"
api POST /api/seek '{"time": 2}' >/dev/null
quiet_for 3 "after a seek to the lean with the arms forward"
api POST /api/seek '{"time": 0}' >/dev/null
quiet_for 3 "after a seek back to standing"
[[ $(state .touches) == 0 ]] || fail "touches counted before any touch"
echo "newcomer: 21 s of slider edits and seeks, no phantom touch"

# 2. A touch on the head top, taught through the pedal as the page does it: the episode shown.
touch_sensor "$head" 4 0.3
wait_for '.touches == 1' "the first head touch was not interpreted"
shown=$(state .teach_episode.episode)
api POST /api/pedal "{\"pressed\": true, \"episode\": $shown}" >/dev/null
[[ $(status) == 200 ]] || fail "pedal for the shown episode refused: $(cat "$out/body")"
wait_for '.mode == "teach"' "pedal pressed: no teach mode"
api POST /api/joints "{\"m01.neckP\": 0.3}" >/dev/null
api POST /api/pedal '{"pressed": false}' >/dev/null
wait_for '.taught == 1' "the interpreter did not acknowledge the example"
taught_episode=$(api GET /api/examples | jq '[.examples[] | .episode] | max')
[[ $taught_episode == "$shown" ]] || fail "taught episode $taught_episode, but the page showed $shown"
echo "newcomer: taught episode $shown, the one shown"

# 3. The same touch in other postures: the neck moves as taught (about 0.3 rad), nothing else.
for at in 2 4; do
  api POST /api/seek "{\"time\": $at}" >/dev/null
  quiet_for 2 "after a seek to t=$at"
  before=$(neck_now) touches=$(state .touches)
  touch_sensor "$head" 4 0.3
  wait_for ".touches == $((touches + 1))" "the taught touch at t=$at was not interpreted"
  wait_for '.mode == "pause"' "the editor is not paused after the touch"
  after=$(neck_now)
  awk -v b="$before" -v a="$after" 'BEGIN { d = a - b; exit !(d > 0.2 && d < 0.4) }' ||
    fail "at t=$at the taught touch moved the neck $before -> $after, not about 0.3 rad"
  echo "newcomer: at t=$at the taught touch moved the neck $before -> $after"
  # The pedal for the episode taught before (no longer the one shown) is refused.
  api POST /api/pedal "{\"pressed\": true, \"episode\": $shown}" >/dev/null
  [[ $(status) == 409 ]] || fail "a stale episode ($shown while $(state .teach_episode.episode) is shown) was not refused: $(status)"
  [[ $(state .mode) == pause && $(state .taught) == 1 ]] || fail "a refused pedal changed the mode or taught"
done

# 4. Playback of the whole motion, then paused: the robot's own motion is no touch.
touches=$(state .touches)
api POST /api/seek '{"time": 0}' >/dev/null
api POST /api/play '{"speed": 1}' >/dev/null
[[ $(status) == 200 ]] || fail "play refused: $(cat "$out/body")"
wait_for '.mode == "play"' "no playback"
wait_for '.playhead >= 6' "the playback did not reach the end of the motion (6 s)" 20
api POST /api/pause "{}" >/dev/null
quiet_for 2 "after playback"
[[ $(state .touches) == "$touches" ]] || fail "playback was counted as touches ($(state .teach_episode))"
echo "newcomer: a playback, no phantom touch"

# 5. A push that topples the robot: the touch is aborted (not a touch), Stand up brings it back.
api POST /api/seek '{"time": 0}' >/dev/null
quiet_for 2 "before the push"
before_push=$(state .touches)
touch_sensor "$back" 15 0.5
wait_for '.health.fallen' "a 15 N push on the upper back did not topple the robot" 10
# The push may have ended as a touch before the fall showed (it is one: the user pushed); lying
# on the floor, the skin that touches it is none.
pushed=$(state .touches)
(( pushed <= before_push + 1 )) || fail "the push counted as $((pushed - before_push)) touches"
quiet_for 3 "while the robot lies on the floor"
api POST /api/stand_up "{}" >/dev/null
[[ $(status) == 200 ]] || fail "Stand up refused ($(status)): $(cat "$out/body")"
wait_for '(.health.fallen | not) and .mode == "pause"' "Stand up did not bring the robot back" 20
quiet_for 3 "after Stand up"
before=$(neck_now) touches=$(state .touches)
# Counted once the robot is up again: the push's episode may end after the fall was seen.
push_count=$((touches - before_push))
(( push_count <= 1 )) || fail "the push and the fall counted as $push_count touches"
touch_sensor "$head" 4 0.3
wait_for ".touches == $((touches + 1))" "after Stand up the head touch was not interpreted"
after=$(neck_now)
awk -v b="$before" -v a="$after" 'BEGIN { d = a - b; exit !(d > 0.2 && d < 0.4) }' ||
  fail "after Stand up the taught touch moved the neck $before -> $after"
echo "newcomer: fell, stood up, the taught touch works again"

# 6. The counters match the script: 4 head touches (one taught) and perhaps the push.
counters=$(api GET /api/counters)
expected=$((4 + push_count))
echo "$counters" | jq -e --argjson n "$expected" '.touches == $n and .taught == 1 and .teach_failed == 0' >/dev/null ||
  fail "counters $(echo "$counters" | jq -c '{touches, taught, teach_failed}'), expected $expected touches, 1 taught"
echo "newcomer: PASS (counters $(echo "$counters" | jq -c '{touches, taught, ratio}'))"

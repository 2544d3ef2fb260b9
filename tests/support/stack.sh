# Sourced by the shell tests that run the main job's stack (deploy/launch.sh all) and drive it
# through the editor's API: the start with the user's own settings, the clean stop, and the API
# helpers. The caller sets root, build, domain, port, out and log, and defines fail.

# Starts the stack in a session of its own (its processes stop together) with the settings a user
# would export (README), nothing test-only; stops it when the script exits.
stack_start() {
  export TBT_DOMAIN_ID=$domain TBT_EDITOR_PORT=$port TBT_DATA_DIR=$out/data TBT_BUILD_DIR=$build
  setsid bash "$root/deploy/launch.sh" all >"$log" 2>&1 &
  stack=$!
  trap stack_stop EXIT
}
stack_stop() {
  kill -INT -- "-$stack" 2>/dev/null
  for _ in $(seq 100); do kill -0 "$stack" 2>/dev/null || return 0; sleep 0.1; done
  kill -KILL -- "-$stack" 2>/dev/null
}

api() {  # api <method> <path> [json] -> body; the status code is in $out/status
  curl -s -m 10 -o "$out/body" -w '%{http_code}' -X "$1" -H 'Content-Type: application/json' \
    ${3:+-d "$3"} "http://127.0.0.1:$port$2" >"$out/status"
  cat "$out/body"
}
status() { cat "$out/status"; }
wait_for() {  # wait_for <jq condition on /api/state> <what> [seconds]: bounded, else fail
  local cond=$1 what=$2 limit=${3:-30} s=""
  for _ in $(seq $((limit * 10))); do
    s=$(api GET /api/state)
    [[ -n $s ]] && echo "$s" | jq -e "$cond" >/dev/null 2>&1 && return 0
    sleep 0.1
  done
  fail "$what (last state: ${s:-none})"
}

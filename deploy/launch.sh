#!/usr/bin/env bash
# Starts the TbT processes of one host role from an existing build, supervises them, and stops
# them all (SIGTERM, then SIGKILL after 5 s) when one dies or on Ctrl-C.
#   launch.sh all          simulator + interpreter + editor + recorder + monitor on this machine
#                          (the main job)
#   launch.sh robot        the robot host: tbt-bridge to the board (TBT_CAN, e.g. socketcan://can0)
#   launch.sh sim          the simulator host: tbt-sim
#   launch.sh workstation  interpreter + editor + recorder
#   launch.sh interpreter | editor | recorder | monitor   one process
#   launch.sh discovery    a Fast DDS discovery server (fastdds discovery -i 0) on
#                          TBT_DDS_INTERFACE:TBT_DISCOVERY_PORT (11811), for networks without multicast
# Extra arguments go to the role's main process (tbt-sim for all and sim).
# Settings come from the environment, or from an env file (TBT_ENV_FILE, else /etc/tbt/tbt.env if
# it exists; see deploy/tbt.env.example):
#   TBT_DOMAIN_ID  DDS domain (0)          TBT_ROBOT  robot description dir (the shipped M3-Neony)
#   TBT_USER       user profile (default)  TBT_DATA_DIR  examples, motions, recordings
#   TBT_INTERPRETER_OPTIONS  options for tbt-interpreter wherever it starts (all, workstation,
#                  interpreter), split at spaces: e.g. "--kernel tbt --push-prior"
#   TBT_EDITOR_HOST / TBT_EDITOR_PORT      where the editor listens (127.0.0.1:8080)
#   TBT_DDS_INTERFACE [TBT_DDS_PEERS | TBT_DISCOVERY_SERVER] : several machines; the
#                  profiles file is then written by deploy/dds/make_profiles.sh for this interface
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
env_file=${TBT_ENV_FILE:-/etc/tbt/tbt.env}
if [[ -n ${TBT_ENV_FILE:-} || -f $env_file ]]; then
  [[ -f $env_file ]] || { echo "launch.sh: env file $env_file not found" >&2; exit 2; }
  set -a
  # shellcheck disable=SC1090
  source "$env_file"
  set +a
fi
build=${TBT_BUILD_DIR:-$root/build}
role=${1:-all}
shift || true
export TBT_DOMAIN_ID=${TBT_DOMAIN_ID:-0}
if [[ -n ${TBT_DDS_INTERFACE:-} && -z ${TBT_DDS_PROFILES:-} ]]; then
  profiles_dir=${TBT_RUNTIME_DIR:-${XDG_RUNTIME_DIR:-/tmp}}
  mkdir -p "$profiles_dir"
  export TBT_DDS_PROFILES=$profiles_dir/tbt-profiles-$role-$$.xml
  bash "$root/deploy/dds/make_profiles.sh" "$TBT_DDS_PROFILES"
fi
export TBT_DDS_PROFILES=${TBT_DDS_PROFILES:-$root/deploy/dds/profiles.xml}
robot_args=()
[[ -n ${TBT_ROBOT:-} ]] && robot_args=(--robot "$TBT_ROBOT")

pids=()
stop_all() {
  trap - INT TERM EXIT
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for _ in $(seq 50); do
    alive=0
    for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [[ $alive == 0 ]] && break
    sleep 0.1
  done
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  [[ -n ${profiles_dir:-} ]] && rm -f "$TBT_DDS_PROFILES"
  echo "tbt: stopped"
}
stopping=0  # a stop asked for (Ctrl-C, SIGTERM: systemctl stop) ends with status 0
trap 'stopping=1; stop_all' INT TERM
trap stop_all EXIT

start() {  # start <name> <command...>
  local name=$1
  shift
  "$@" &
  pids+=($!)
  echo "tbt: started $name (pid $!)"
}

interpreter_args=(--user "${TBT_USER:-default}")
read -ra interpreter_options <<<"${TBT_INTERPRETER_OPTIONS:-}"
interpreter_args+=("${interpreter_options[@]}")
editor_args=(--http-port "${TBT_EDITOR_PORT:-8080}" --http-host "${TBT_EDITOR_HOST:-127.0.0.1}")
[[ -n ${TBT_USER:-} ]] && editor_args+=(--user "$TBT_USER")
data_dir=${TBT_DATA_DIR:-$HOME/.local/share/tbt}
recording() {  # a new recording per start, under the data dir
  mkdir -p "$data_dir/recordings"
  echo "$data_dir/recordings/$(date -u +%Y%m%dT%H%M%SZ)-$$.mcap"
}
# The main job's recording cannot fill the disk: a file per 10 minutes, the oldest of the
# directory's recordings deleted past TBT_RECORD_KEEP, and none written below TBT_RECORD_MIN_FREE.
record_args=(--split-duration "${TBT_RECORD_SPLIT_S:-600}" --keep "${TBT_RECORD_KEEP:-4G}"
             --min-free "${TBT_RECORD_MIN_FREE:-1G}")
if [[ -n ${TBT_DATA_DIR:-} ]]; then
  interpreter_args+=(--data-dir "$TBT_DATA_DIR")
  editor_args+=(--data-dir "$TBT_DATA_DIR")
fi
editor_url="http://${TBT_EDITOR_HOST:-127.0.0.1}:${TBT_EDITOR_PORT:-8080}"

# Waits (up to 60 s) until the editor sees the robot and the interpreter, so the URL printed is
# ready to use; says which one is missing otherwise. Fails at once when a process has ended.
wait_for_peers() {
  local state=""
  for _ in $(seq 120); do
    for p in "${pids[@]}"; do
      kill -0 "$p" 2>/dev/null || return 1  # one has ended already: the stack stops (below)
    done
    state=$(curl -sf "$editor_url/api/state" 2>/dev/null || true)
    if [[ $state == *'"interpreter":true'* && $state == *'"robot":true'* ]]; then
      echo "tbt: ready: the editor sees the robot and the interpreter"
      return 0
    fi
    sleep 0.5
  done
  echo "tbt: WARNING: after 60 s the editor still does not see everything: ${state:-no answer from $editor_url}" >&2
}

case $role in
  all)
    start tbt-sim "$build/sim/tbt-sim" "${robot_args[@]}" "$@"
    start tbt-interpreter "$build/services/interpreter/tbt-interpreter" "${robot_args[@]}" "${interpreter_args[@]}"
    start tbt-editor "$build/services/editor/tbt-editor" "${robot_args[@]}" "${editor_args[@]}"
    start tbt-recorder "$build/services/recorder/tbt-recorder" record --out "$(recording)" "${record_args[@]}"
    start tbt-monitor "$build/services/monitor/tbt-monitor"
    if wait_for_peers; then echo "tbt: the editor: $editor_url/ (page), $editor_url/api/state (API)"; fi
    ;;
  editor)
    start tbt-editor "$build/services/editor/tbt-editor" "${robot_args[@]}" "${editor_args[@]}" "$@"
    echo "tbt: the editor: $editor_url/ (page), $editor_url/api/state (API)"
    ;;
  sim) start tbt-sim "$build/sim/tbt-sim" "${robot_args[@]}" "$@" ;;
  interpreter)
    start tbt-interpreter "$build/services/interpreter/tbt-interpreter" "${robot_args[@]}" "${interpreter_args[@]}" "$@"
    ;;
  workstation)
    start tbt-interpreter "$build/services/interpreter/tbt-interpreter" "${robot_args[@]}" "${interpreter_args[@]}"
    start tbt-editor "$build/services/editor/tbt-editor" "${robot_args[@]}" "${editor_args[@]}"
    start tbt-recorder "$build/services/recorder/tbt-recorder" record --out "$(recording)" "${record_args[@]}"
    if wait_for_peers; then echo "tbt: the editor: $editor_url/ (page), $editor_url/api/state (API)"; fi
    ;;
  recorder) start tbt-recorder "$build/services/recorder/tbt-recorder" record --out "$(recording)" "${record_args[@]}" "$@" ;;
  robot)
    [[ -x $build/hw/bridge/tbt-bridge ]] || { echo "launch.sh: $build/hw/bridge/tbt-bridge is not built" >&2; exit 2; }
    start tbt-bridge "$build/hw/bridge/tbt-bridge" "${robot_args[@]}" --can "${TBT_CAN:-socketcan://can0}" "$@"
    ;;
  discovery)
    [[ -n ${TBT_DDS_INTERFACE:-} ]] || { echo "launch.sh: the discovery role needs TBT_DDS_INTERFACE" >&2; exit 2; }
    start fastdds-discovery fastdds discovery -i 0 -l "$TBT_DDS_INTERFACE" -p "${TBT_DISCOVERY_PORT:-11811}"
    ;;
  monitor) start tbt-monitor "$build/services/monitor/tbt-monitor" ;;
  *)
    echo "launch.sh: unknown role '$role' (all, robot, sim, workstation, interpreter, editor, recorder, monitor, discovery)" >&2
    exit 2
    ;;
esac
echo "tbt: domain $TBT_DOMAIN_ID, profiles $TBT_DDS_PROFILES; Ctrl-C to stop"
# Whichever process ends first ends the stack: a half-running stack is worse than none. Its exit
# status is the stack's (a process that refused its options: that process's).
status=0
wait -n "${pids[@]}" || status=$?
[[ $stopping == 1 ]] && status=0
exit "$status"

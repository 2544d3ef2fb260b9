#!/usr/bin/env bash
# The teaching loop across three "machines": network namespaces joined by veth links to a bridge
# (in a fourth namespace, the "switch"), UDP, each host started by
# deploy/launch.sh with its role and a profiles file made for its interface by make_profiles.sh:
#   sim host          launch.sh sim
#   interpreter host  launch.sh interpreter
#   editor host       launch.sh editor
# Mode peers: unicast discovery between the three. Mode discovery: a Fast DDS discovery server
# (launch.sh discovery) on the switch's own address, every host its client. (A client in the same
# namespace as the server did not connect with Fast DDS 2.9 here: see the README's known limits.)
# The test plays the teacher through the editor's API (from inside the editor's namespace):
# touch the head (the virtual finger, a sim/touch sample that crosses to the sim host), pedal,
# slider, release -> taught (acknowledged across from the interpreter host); the same touch at
# another instant moves the neck as taught.
#   netns_teaching.sh ROOT BUILD DOMAIN OUTDIR [peers|discovery]
# Exit 77 (ctest: skipped) where network namespaces cannot be made (not root, no iproute2).
set -u
root=$1 build=$2 domain=$3 out=$4 mode=${5:-peers}
rm -rf "$out"  # a fresh data dir per run: no autosave or examples from an earlier one
mkdir -p "$out"
tag="t${domain}${mode:0:1}"
net="10.213.$domain"
hosts=(sim int ed)
declare -A ip=([sim]="$net.1" [int]="$net.2" [ed]="$net.3")
pids=()

fail() { echo "netns_teaching: FAIL: $*" >&2; exit 1; }
cleanup() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null; done
  for _ in $(seq 60); do
    alive=0
    for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [[ $alive == 0 ]] && break
    sleep 0.1
  done
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null; done
  for h in "${hosts[@]}" sw; do ip netns del "$tag$h" 2>/dev/null; done
}
trap cleanup EXIT

if ! ip netns add "${tag}sw" 2>/dev/null; then
  echo "netns_teaching: SKIP cannot create network namespaces here (needs root and iproute2)" >&2
  exit 77
fi
ip netns exec "${tag}sw" ip link add br0 type bridge || fail "no bridge device"
ip netns exec "${tag}sw" ip link set br0 up
ip netns exec "${tag}sw" ip addr add "$net.254/24" dev br0  # the discovery server's host, if any
ip netns exec "${tag}sw" ip link set lo up
for h in "${hosts[@]}"; do
  ip netns add "$tag$h" || fail "netns $tag$h"
  ip link add "v$tag$h" type veth peer name "p$tag$h" || fail "veth for $h"
  ip link set "v$tag$h" netns "$tag$h"
  ip link set "p$tag$h" netns "${tag}sw"
  ip netns exec "${tag}sw" ip link set "p$tag$h" master br0 up
  ip netns exec "$tag$h" ip addr add "${ip[$h]}/24" dev "v$tag$h"
  ip netns exec "$tag$h" ip link set "v$tag$h" up
  ip netns exec "$tag$h" ip link set lo up
done

# Each host: its own env, as /etc/tbt/tbt.env would give it.
host_env() {  # host_env <host>: the settings of that host
  local h=$1 peers=()
  for o in "${hosts[@]}"; do [[ $o != "$h" ]] && peers+=("${ip[$o]}"); done
  echo TBT_DOMAIN_ID="$domain" TBT_DDS_INTERFACE="${ip[$h]}" TBT_BUILD_DIR="$build" \
    TBT_DATA_DIR="$out/data_$h" TBT_RUNTIME_DIR="$out/run_$h" TBT_USER=teacher TBT_EDITOR_PORT=8080 HOME="$out"
  if [[ $mode == discovery ]]; then
    echo TBT_DISCOVERY_SERVER="$net.254:11811"
  else
    echo TBT_DDS_PEERS="$(IFS=,; echo "${peers[*]}")"
  fi
}
launch() {  # launch <host> <role> [args...]
  local h=$1 role=$2
  shift 2
  # shellcheck disable=SC2046
  ip netns exec "$tag$h" env $(host_env "$h") bash "$root/deploy/launch.sh" "$role" "$@" \
    >"$out/$h-$role.log" 2>&1 &
  pids+=($!)
}
if [[ $mode == discovery ]]; then
  # shellcheck disable=SC2046
  ip netns exec "${tag}sw" env $(host_env sim) TBT_DDS_INTERFACE="$net.254" bash "$root/deploy/launch.sh" discovery \
    >"$out/sim-discovery.log" 2>&1 &
  pids+=($!)
  for _ in $(seq 100); do grep -q "Server is running" "$out/sim-discovery.log" 2>/dev/null && break; sleep 0.1; done
  grep -q "Server is running" "$out/sim-discovery.log" || fail "the discovery server did not start"
fi
launch sim sim
launch int interpreter
launch ed editor

api() {  # api <method> <path> [json]: the editor's API from inside its host
  ip netns exec "${tag}ed" curl -s -m 5 -X "$1" -H 'Content-Type: application/json' ${3:+-d "$3"} \
    "http://127.0.0.1:8080$2"
}
wait_state() {  # wait_state <jq condition> <what> [seconds]
  local cond=$1 what=$2 limit=${3:-60} s
  for _ in $(seq $((limit * 5))); do
    s=$(api GET /api/state)
    [[ -n $s ]] && echo "$s" | jq -e "$cond" >/dev/null 2>&1 && return 0
    sleep 0.2
  done
  fail "$what (last state: ${s:-none})"
}

wait_state '.health.robot and .health.interpreter and .health.interpreter_ready' \
  "the editor host never saw the sim host's robot and a ready interpreter host" 90
echo "netns_teaching: the three hosts see each other ($mode)"
head=$(api GET /api/robot | jq '.sensors[] | select(.name == "s80.headTopF") | .id')
[[ -n $head ]] || fail "no head-top sensor"
neck=$(api GET /api/robot | jq '[.motors[].name] | index("m01.neckP")')
api POST /api/keyframes '{"time": 0}' >/dev/null
api POST /api/keyframes '{"time": 2}' >/dev/null
api POST /api/seek '{"time": 0}' >/dev/null
touch_head() { api POST /api/touch "{\"sensor\": $head, \"force\": 5, \"duration\": 0.3}" | jq -e .playhead >/dev/null ||
  fail "touch refused"; }

touch_head
wait_state '.touches == 1' "the touch was not interpreted across the hosts"
[[ $(api GET /api/state | jq .keyframes) == 2 ]] || fail "an untaught touch changed the motion"
api POST /api/pedal '{"pressed": true}' >/dev/null
wait_state '.mode == "teach"' "pedal"
api POST /api/joints '{"m01.neckP": 0.3}' | jq -e '.mode == "teach"' >/dev/null || fail "slider"
api POST /api/pedal '{"pressed": false}' >/dev/null
wait_state '.taught == 1' "the interpreter host did not acknowledge the example"
echo "netns_teaching: taught across the hosts"
api POST /api/joints '{"m01.neckP": 0.0}' >/dev/null
api POST /api/seek '{"time": 1}' >/dev/null
before=$(api GET /api/state | jq ".posture[$neck]")
touch_head
wait_state '.touches == 2 and .keyframes == 3' "the taught touch was not applied at the new instant"
after=$(api GET /api/state | jq ".posture[$neck]")
awk -v b="$before" -v a="$after" 'BEGIN { d = a - b; exit !(d > 0.22 && d < 0.38) }' ||
  fail "the neck moved by $before -> $after, not the taught 0.3 rad"
echo "netns_teaching: PASS ($mode): the taught touch moved the neck $before -> $after across three namespaces"

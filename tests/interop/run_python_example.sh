#!/usr/bin/env bash
# The Python example (examples/python/joint_listener.py) as its docstring says to run it: tbt-sim
# and tbt-foxglove on one domain, the example connected to tbt-foxglove's WebSocket; exits with
# the example's status. Both processes are stopped on every exit path.
#   run_python_example.sh <tbt-sim> <tbt-foxglove> <example.py> <domain>
# Exit 77 (skipped) when /usr/bin/python3 has no websockets module (python3-websockets).
set -u
sim=$1 fox=$2 example=$3 domain=$4
if ! /usr/bin/python3 -c 'import websockets' 2>/dev/null; then
  echo "run_python_example: SKIP /usr/bin/python3 has no websockets module (apt-get install python3-websockets)" >&2
  exit 77
fi
export TBT_DOMAIN_ID=$domain
fox_log=$(mktemp "${TMPDIR:-/tmp}/tbt_python_example.XXXXXX")
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null; done
  rm -f "$fox_log"
}
trap cleanup EXIT
"$sim" --quiet >/dev/null 2>&1 &
pids+=($!)
"$fox" --port 0 >"$fox_log" 2>&1 &
pids+=($!)
# Its first line names the port it took (--port 0: a free one); bounded by the file's appearance.
url=""
for ((i = 0; i < 200; i++)); do
  url=$(grep -o 'ws://127.0.0.1:[0-9]*' "$fox_log" | head -1)
  [[ -n $url ]] && break
  kill -0 "${pids[1]}" 2>/dev/null || { echo "run_python_example: tbt-foxglove ended:" >&2; cat "$fox_log" >&2; exit 1; }
  sleep 0.1
done
[[ -n $url ]] || { echo "run_python_example: tbt-foxglove named no port in 20 s" >&2; exit 1; }
echo "run_python_example: $url, domain $domain"
timeout --kill-after=5 45 /usr/bin/python3 "$example" --url "$url" --samples 3 --timeout 30

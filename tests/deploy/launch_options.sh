#!/usr/bin/env bash
# The interpreter's options reach it through deploy/launch.sh (TBT_INTERPRETER_OPTIONS), as a user
# chooses a baseline kernel or the push prior for the main job; a refused option ends launch.sh
# with the interpreter's own exit status and message, not a stack that looks started; a stop asked
# for (Ctrl-C) ends it with 0.
#   launch_options.sh ROOT BUILD DOMAIN OUTDIR
set -u
root=$1 build=$2 domain=$3 out=$4
rm -rf "$out" && mkdir -p "$out"
fail() { echo "launch_options: FAIL: $*" >&2; for f in "$out"/*.log; do echo "--- $f" >&2; tail -n 20 "$f" >&2; done; exit 1; }
export TBT_BUILD_DIR=$build TBT_DOMAIN_ID=$domain TBT_DATA_DIR=$out/data
unset TBT_ENV_FILE

# A refused option: launch.sh ends (bounded) with the interpreter's status 2 and its message.
TBT_INTERPRETER_OPTIONS="--kernel bogus" timeout 30 bash "$root/deploy/launch.sh" interpreter \
  >"$out/refused.log" 2>&1
status=$?
[[ $status == 2 ]] || fail "a refused option ended launch.sh with $status, not the interpreter's 2"
grep -q "unknown kernel 'bogus'" "$out/refused.log" || fail "the interpreter's message is not in the log"

# The same in the main job (launch.sh all): the stack stops with status 2 at once, without
# announcing an editor's page that is going away.
TBT_EDITOR_PORT=$((21000 + domain)) TBT_INTERPRETER_OPTIONS="--kernel bogus" timeout 60 \
  bash "$root/deploy/launch.sh" all >"$out/refused_all.log" 2>&1
status=$?
[[ $status == 2 ]] || fail "the main job with a refused option ended with $status, not 2"
grep -q "unknown kernel 'bogus'" "$out/refused_all.log" || fail "no message in the main job's log"
! grep -q "^tbt: the editor:" "$out/refused_all.log" || fail "the main job announced its page anyway"

# Accepted options: the interpreter reports the configuration it runs (its first log line).
TBT_INTERPRETER_OPTIONS="--kernel tbt  --push-prior" setsid bash "$root/deploy/launch.sh" interpreter \
  >"$out/accepted.log" 2>&1 &
stack=$!
line=""
for _ in $(seq 300); do
  line=$(grep -m1 "^tbt-interpreter: user" "$out/accepted.log")
  [[ -n $line ]] && break
  kill -0 "$stack" 2>/dev/null || break
  sleep 0.1
done
kill -INT -- "-$stack" 2>/dev/null
for _ in $(seq 100); do kill -0 "$stack" 2>/dev/null || break; sleep 0.1; done
kill -KILL -- "-$stack" 2>/dev/null
wait "$stack"
stopped=$?
[[ -n $line ]] || fail "the interpreter never reported its configuration"
[[ $line == *" kernel=tbt "* ]] || fail "not the papers' kernel: $line"
[[ $line == *" push_prior=1"* ]] || fail "no push prior: $line"
[[ $line == *"domain $domain"* ]] || fail "not on domain $domain: $line"
[[ $stopped == 0 ]] || fail "a stop asked for (Ctrl-C) ended launch.sh with $stopped, not 0"
echo "launch_options: ok ($line)"

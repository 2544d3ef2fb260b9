#!/usr/bin/env bash
# The VM harness itself (run_in_vm.sh): the command's output, exit status, directory and TBT_*
# environment come back; the writable directory is shared; the time-out ends the VM with 124; a
# killed harness takes qemu with it; nothing is left behind; a missing qemu or kernel is a skip.
#
#   harness_test.sh CACHE_DIR WORK_DIR
set -uo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
cache=${1:?cache directory}
work=${2:?work directory}
rm -rf "$work"
mkdir -p "$work/tmp"
export TMPDIR=$work/tmp  # where the harness makes its own temporary directory
vm() { "$here/run_in_vm.sh" --cache "$cache" "$@"; }
fails=0
fail() {
  echo "FAIL: $*"
  fails=$((fails + 1))
}
# qemu processes started for this test's share (the share's path is on qemu's command line).
our_qemus() { pgrep -f "qemu-system-x86_64.*path=$work" || true; }

# Everything a skip needs comes before the boot; a VM that can run here must run.
out=$(TBT_VM_QEMU=/nonexistent/qemu vm -- true 2>&1)
rc=$?
[ $rc -eq 77 ] || fail "without qemu: exit $rc, not 77 (skip)"
grep -q 'SKIPPED: the VM cannot run here: no qemu-system-x86_64 at /nonexistent/qemu' <<<"$out" ||
  fail "without qemu, the message does not say why: $out"
out=$(TBT_VM_KERNEL=/nonexistent/vmlinuz-0 vm -- true 2>&1)
rc=$?
[ $rc -eq 77 ] || fail "without a kernel image: exit $rc, not 77"
grep -q 'no kernel image /nonexistent/vmlinuz-0' <<<"$out" || fail "the message: $out"
probe=$("$here/run_in_vm.sh" --cache "$cache" -- true 2>&1)
if [ $? -eq 77 ]; then
  echo "$probe"
  exit 77
fi

# Output, status, the directory, the environment, the shared directory, the guest's kernel.
cd "$work"
out=$(TBT_HARNESS_PROBE='a b$c' vm --dir "$work/share" -- bash -c \
  'echo "out $PWD"; echo err >&2; echo "env $TBT_HARNESS_PROBE"; uname -r >share/kernel;
   modprobe vcan && grep -q "^vcan " /proc/modules && echo can;
   [ -w /usr ] && echo root-writable; exit 7' 2>/dev/null)
rc=$?
[ $rc -eq 7 ] || fail "exit status $rc, not the command's 7"
grep -qx "out $work" <<<"$out" || fail "not run in the caller's directory: $out"
grep -qx "err" <<<"$out" || fail "stderr did not come back: $out"
grep -qx 'env a b$c' <<<"$out" || fail "a TBT_ variable did not arrive whole: $out"
grep -qx can <<<"$out" || fail "no vcan module in the guest: $out"
grep -q root-writable <<<"$out" && fail "the guest could write to this machine's /usr"
[ -s "$work/share/kernel" ] || fail "the guest's file in --dir is not here"
[ "$(ls -A "$work/share")" = kernel ] || fail "the harness left files in --dir: $(ls -A "$work/share")"

# The time-out: the VM is ended, 124, nothing left.
start=$(date +%s)
vm --timeout 20 --dir "$work/t" -- sleep 600 >/dev/null 2>"$work/timeout.err"
rc=$?
took=$(($(date +%s) - start))
[ $rc -eq 124 ] || fail "past --timeout: exit $rc, not 124"
[ $took -lt 60 ] || fail "the time-out of 20 s took $took s"
grep -q 'ran past --timeout 20 s' "$work/timeout.err" || fail "no time-out message: $(cat "$work/timeout.err")"
[ -z "$(our_qemus)" ] || fail "qemu still runs after the time-out"
[ -z "$(ls -A "$work/t")" ] || fail "the timed-out harness left files in --dir: $(ls -A "$work/t")"
[ -z "$(ls -A "$work/tmp")" ] || fail "the harness left temporary files: $(ls -A "$work/tmp")"

# A harness killed with SIGKILL (no trap runs) takes its qemu with it.
"$here/run_in_vm.sh" --cache "$cache" --dir "$work/k" -- sleep 600 >/dev/null 2>&1 &
harness=$!  # the harness itself, not a subshell around it
for _ in $(seq 1 600); do
  ls "$work"/k/.vm.*/boot_s >/dev/null 2>&1 && break
  sleep 0.1  # polls for the guest's start, at most 60 s
done
ls "$work"/k/.vm.*/boot_s >/dev/null 2>&1 || fail "the guest never started the command"
[ -n "$(our_qemus)" ] || fail "no qemu seen while the command ran"
kill -KILL "$harness"
wait "$harness" 2>/dev/null
for _ in $(seq 1 100); do
  [ -z "$(our_qemus)" ] && break
  sleep 0.1  # at most 10 s for the kernel to deliver the parent-death signal
done
[ -z "$(our_qemus)" ] || fail "qemu outlived its harness: $(our_qemus)"

cd /
if [ $fails -eq 0 ]; then
  echo "harness_test: all checks passed"
  rm -rf "$work"
fi
[ $fails -eq 0 ]

#!/usr/bin/env bash
# Runs one command inside a virtual machine that boots Debian's own kernel (linux-image-amd64)
# under qemu, without KVM (TCG), and returns the command's output and exit status. The guest sees
# this machine's whole filesystem read-only, at the same paths, so the build tree's binaries run
# there unchanged; one directory (--dir) is shared writable. The guest has no network but loopback.
#
#   run_in_vm.sh [--timeout S] [--cache DIR] [--dir DIR] [--memory MB] [--cpus N] -- COMMAND...
#
# --timeout S  the whole run, boot included (default 300 s); then the VM is killed: exit 124
# --cache DIR  where the uncompressed kernel and the initramfs are kept between runs
#              (default: $XDG_CACHE_HOME or ~/.cache, tbt-vm); rebuilt when their inputs change
# --dir DIR    shared writable, at the same path in the guest (created; kept). Default: a
#              temporary directory, removed at the end
# --memory MB  guest memory (default 2048); --cpus N  virtual CPUs (default 1)
#
# The command runs in the current directory (which the guest must see: anywhere on this machine's
# filesystem), as root, with PATH, HOME (a tmpfs), TERM=dumb and every TBT_* variable of the
# caller; /tmp, /run and /dev/shm are fresh tmpfs; stdin is /dev/null. Its stdout and stderr come
# back merged, on this script's stdout, as they are written.
#
# Exit status: the command's; 124 when the time-out ended the VM; 77 when the VM cannot run here
# (no qemu-system-x86_64, no readable kernel image or modules, qemu cannot start: the reason on
# stderr, for ctest's SKIP_RETURN_CODE); 125 when the VM ended without the command's status (a
# boot failure: the guest's console is printed). Everything this script starts is gone when it
# returns, on every path (qemu dies with it, even on SIGKILL).
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
timeout_s=300
cache=${XDG_CACHE_HOME:-${HOME:-/root}/.cache}/tbt-vm
dir=""
memory=2048
cpus=1
cpu=max
usage() {
  sed -n '7,14p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//' >&2
  exit 2
}
while [ $# -gt 0 ]; do
  case $1 in
    --timeout) timeout_s=${2:?}; shift 2 ;;
    --cache) cache=${2:?}; shift 2 ;;
    --dir) dir=${2:?}; shift 2 ;;
    --memory) memory=${2:?}; shift 2 ;;
    --cpus) cpus=${2:?}; shift 2 ;;
    --cpu) cpu=${2:?}; shift 2 ;;
    --) shift; break ;;
    -h | --help) usage ;;
    *) echo "run_in_vm.sh: unknown option '$1'" >&2; usage ;;
  esac
done
[ $# -gt 0 ] || { echo "run_in_vm.sh: no command given" >&2; usage; }
case $timeout_s in '' | *[!0-9]*) echo "run_in_vm.sh: --timeout must be whole seconds" >&2; exit 2 ;; esac

skip() {
  echo "SKIPPED: the VM cannot run here: $*" >&2
  exit 77
}

# ---- what is needed ---------------------------------------------------------------------------
qemu=${TBT_VM_QEMU:-$(command -v qemu-system-x86_64 || true)}
[ -n "$qemu" ] && [ -x "$qemu" ] ||
  skip "no qemu-system-x86_64${TBT_VM_QEMU:+ at $TBT_VM_QEMU} (Debian package qemu-system-x86; deploy/bootstrap.sh installs it)"
busybox=""
for b in /bin/busybox /usr/bin/busybox; do
  if [ -x "$b" ] && "$b" --list 2>/dev/null | grep -qx switch_root && ! ldd "$b" >/dev/null 2>&1; then
    busybox=$b
    break
  fi
done
[ -n "$busybox" ] || skip "no statically linked busybox (Debian package busybox-static)"
for tool in cpio python3 setpriv timeout; do
  command -v "$tool" >/dev/null || skip "no $tool"
done

# The newest Debian kernel in /boot whose modules are installed (the running kernel is not asked:
# in a container it is the host's). TBT_VM_KERNEL=/boot/vmlinuz-VERSION picks one;
# TBT_VM_QEMU=PATH another qemu-system-x86_64.
vmlinuz=${TBT_VM_KERNEL:-}
if [ -z "$vmlinuz" ]; then
  for k in $(ls /boot/vmlinuz-* 2>/dev/null | sort -V -r); do
    if [ -d "/lib/modules/${k#/boot/vmlinuz-}/kernel/fs/9p" ]; then
      vmlinuz=$k
      break
    fi
  done
fi
[ -n "$vmlinuz" ] || skip "no kernel image /boot/vmlinuz-* with its modules (Debian package linux-image-amd64)"
[ -f "$vmlinuz" ] || skip "no kernel image $vmlinuz"
[ -r "$vmlinuz" ] || skip "the kernel image $vmlinuz is not readable by $(id -un)"
kver=${vmlinuz#/boot/vmlinuz-}
mods=/lib/modules/$kver
[ -d "$mods" ] || skip "no modules for kernel $kver in $mods"

# ---- the boot files, built once and kept in the cache -----------------------------------------
# The initramfs loads virtio and 9p, mounts this machine's / (read-only) and switch_roots into it
# (not chroot: the kernel runs modprobe for module autoloading in PID 1's root), then runs
# vm_init.sh from this tree as PID 1.
initramfs_init='#!/bin/busybox sh
/bin/busybox mkdir -p /proc /dev /sys /newroot
/bin/busybox mount -t proc proc /proc
/bin/busybox mount -t devtmpfs devtmpfs /dev
for m in $(/bin/busybox cat /modules); do
  /bin/busybox insmod "/lib/$m.ko" || { echo "initramfs: insmod $m failed"; /bin/busybox poweroff -f; }
done
for a in $(/bin/busybox cat /proc/cmdline); do
  case $a in tbt.init=*) init=${a#tbt.init=} ;; esac
done
/bin/busybox mount -t 9p -o trans=virtio,version=9p2000.L,ro,cache=loose,msize=262144 hostroot /newroot ||
  { echo "initramfs: cannot mount the host root"; /bin/busybox poweroff -f; }
/bin/busybox umount /proc
/bin/busybox umount /dev
exec /bin/busybox switch_root /newroot /bin/bash "$init"
'
# Modules in dependency order (modinfo's depends, depth first).
ordered=()
add_module() {
  local m=$1 d
  for d in "${ordered[@]}"; do [ "$d" = "$m" ] && return 0; done
  for d in $(modinfo -k "$kver" -F depends "$m" | tr ',' ' '); do add_module "$d"; done
  ordered+=("$m")
}
for m in virtio_pci 9pnet_virtio 9p; do add_module "$m"; done

key=$( {
  echo "$initramfs_init" "${ordered[*]}"
  stat -c '%n %s %Y' "$vmlinuz" "$busybox"
} | sha256sum | cut -c1-16)
boot=$cache/$kver-$key
mkdir -p "$cache"
(
  flock 9
  if [ ! -f "$boot/ready" ]; then
    echo "run_in_vm.sh: preparing the boot files for $kver in $boot (once)" >&2
    rm -rf "$cache/$kver"-* "$cache"/.prepare.*
    work=$(mktemp -d "$cache/.prepare.XXXXXX")
    trap 'rm -rf "$work"' EXIT
    # The uncompressed kernel (ELF, booted through its PVH entry): decompressing the bzImage in
    # the guest is half the boot time under TCG.
    python3 - "$vmlinuz" "$work/vmlinux" <<'EOF'
import lzma, sys, zlib
data = open(sys.argv[1], "rb").read()
for magic, make in ((b"\xfd7zXZ\x00", lambda: lzma.LZMADecompressor()),
                    (b"\x1f\x8b\x08", lambda: zlib.decompressobj(31))):
    at = data.find(magic)
    while at >= 0:
        try:
            out = make().decompress(data[at:])
            if out[:4] == b"\x7fELF":
                open(sys.argv[2], "wb").write(out)
                sys.exit(0)
        except Exception:
            pass
        at = data.find(magic, at + 1)
sys.exit("no xz or gzip payload holding an ELF kernel in " + sys.argv[1])
EOF
    root=$work/initramfs
    mkdir -p "$root/bin" "$root/lib"
    cp "$busybox" "$root/bin/busybox"
    printf '%s' "$initramfs_init" >"$root/init"
    chmod 755 "$root/init"
    for m in "${ordered[@]}"; do
      f=$(modinfo -k "$kver" -n "$m")
      case $f in
        *.ko) cp "$f" "$root/lib/$m.ko" ;;
        *.ko.xz) xz -dc "$f" >"$root/lib/$m.ko" ;;
        *.ko.zst) zstd -qdc "$f" >"$root/lib/$m.ko" ;;
        *) echo "run_in_vm.sh: cannot read module $f" >&2; exit 1 ;;
      esac
    done
    printf '%s\n' "${ordered[@]}" >"$root/modules"
    (cd "$root" && find . | cpio -o -H newc --quiet) >"$work/initramfs.cpio"
    mkdir -p "$boot"
    mv "$work/vmlinux" "$work/initramfs.cpio" "$boot/"
    touch "$boot/ready"
  fi
) 9>"$cache/.lock"

# ---- one run ----------------------------------------------------------------------------------
tmp=$(mktemp -d "${TMPDIR:-/tmp}/tbt-vm.XXXXXX")
qemu_pid=""
tail_pid=""
cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  [ -n "$qemu_pid" ] && kill -KILL "$qemu_pid" 2>/dev/null && wait "$qemu_pid" 2>/dev/null
  [ -n "$tail_pid" ] && kill "$tail_pid" 2>/dev/null && wait "$tail_pid" 2>/dev/null
  [ -n "${ctl:-}" ] && rm -rf "$ctl"
  rm -rf "$tmp"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 143' INT TERM

if [ -z "$dir" ]; then
  dir=$tmp/share
fi
mkdir -p "$dir"
dir=$(cd "$dir" && pwd -P)
ctl=$(mktemp -d "$dir/.vm.XXXXXX")

# Qemu must be able to start here at all; anything after this is a failure, not a skip.
if ! probe=$(echo quit | "$qemu" -machine pc,accel=tcg -nodefaults -display none -monitor stdio \
  -S -m 64 2>&1 >/dev/null); then
  skip "qemu-system-x86_64 does not start: $probe"
fi

{
  printf 'cd %q || exit 125\n' "$PWD"
  printf 'export PATH=%q TERM=dumb\n' "$PATH"
  while IFS= read -r v; do printf 'export %s=%q\n' "$v" "${!v}"; done < <(compgen -e | grep '^TBT_' || true)
  printf 'exec'
  printf ' %q' "$@"
  printf ' </dev/null\n'
} >"$ctl/command.sh"
: >"$ctl/output"

bios=()
[ -f /usr/share/qemu/qboot.rom ] && bios=(-bios /usr/share/qemu/qboot.rom)
cmdline="console=ttyS0 loglevel=4 panic=-1 acpi=noirq cryptomgr.notests mitigations=off"
cmdline+=" random.trust_cpu=on tbt.init=$here/vm_init.sh tbt.ctl=$ctl tbt.dir=$dir"

start=$(date +%s%N)
# setpriv --pdeathsig: qemu (and the timeout above it) die with this script, however it ends.
setpriv --pdeathsig KILL -- timeout -k 5 "$timeout_s" \
  setpriv --pdeathsig KILL -- "$qemu" -machine pc,accel=tcg -cpu "$cpu" -smp "$cpus" -m "$memory" \
  "${bios[@]}" -nodefaults -display none -no-reboot -monitor none \
  -serial "file:$tmp/console.log" \
  -kernel "$boot/vmlinux" -initrd "$boot/initramfs.cpio" -append "$cmdline" \
  -virtfs local,path=/,mount_tag=hostroot,security_model=none,readonly=on,multidevs=remap \
  -virtfs "local,path=$dir,mount_tag=share,security_model=none,multidevs=remap" \
  >"$tmp/qemu.log" 2>&1 &
qemu_pid=$!
tail -n +1 -f --pid="$qemu_pid" "$ctl/output" &
tail_pid=$!
set +e
wait "$qemu_pid"
qemu_rc=$?
set -e
qemu_pid=""
wait "$tail_pid" 2>/dev/null || true
tail_pid=""
elapsed_ms=$((($(date +%s%N) - start) / 1000000))
elapsed=$((elapsed_ms / 1000)).$(printf %03d $((elapsed_ms % 1000)))

if [ "$qemu_rc" -eq 124 ] || [ "$qemu_rc" -eq 137 ]; then
  echo "run_in_vm.sh: the VM ran past --timeout $timeout_s s and was killed" >&2
  exit 124
fi
if [ ! -s "$ctl/status" ]; then
  echo "run_in_vm.sh: the VM ended (qemu status $qemu_rc) without the command's exit status; qemu said:" >&2
  cat "$tmp/qemu.log" >&2
  echo "--- guest console ---" >&2
  cat "$tmp/console.log" >&2
  exit 125
fi
status=$(cat "$ctl/status")
[ -f "$ctl/boot_s" ] && echo "run_in_vm.sh: booted in $(cat "$ctl/boot_s") s (guest uptime at the command), ran ${elapsed} s in all, exit $status" >&2
exit "$status"

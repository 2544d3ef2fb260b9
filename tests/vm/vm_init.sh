#!/bin/bash
# PID 1 inside the VM run_in_vm.sh starts, after the initramfs switched root to this machine's
# filesystem (read-only over 9p): fresh /proc, /sys, /dev, tmpfs where programs write, loopback
# up, the writable share mounted at its own path; then the command, its exit status written to
# the share, and power off. Never returns (PID 1 must not exit).
export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
arg() {
  local a
  for a in $(</proc/cmdline); do
    case $a in "tbt.$1="*) echo "${a#tbt.$1=}" ;; esac
  done
}
off() {
  sync
  busybox poweroff -f
  sleep 60
}

mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
mkdir -p /dev/shm /dev/pts
mount -t tmpfs -o mode=1777 tmpfs /dev/shm
mount -t devpts devpts /dev/pts
# The host's /tmp, before a tmpfs covers it: a build tree or a clone made by `mktemp -d` (as the
# README's clean-clone test does) lives there, and the command runs from it.
mkdir -p /dev/.host-tmp && mount --bind /tmp /dev/.host-tmp
for d in /tmp /run /var/tmp /root; do mount -t tmpfs -o mode=1777 tmpfs "$d"; done
# Each of the host's directories in /tmp stays visible at its own path (read-only, as the whole
# host is); /tmp itself is the guest's, writable.
for d in /dev/.host-tmp/*/ /dev/.host-tmp/.[!.]*/; do
  [[ -d $d ]] || continue
  n=$(basename "$d")
  mkdir -p "/tmp/$n" && mount --bind "$d" "/tmp/$n"
done
ip link set lo up

ctl=$(arg ctl)
dir=$(arg dir)
# The share may lie under a tmpfs just mounted (a directory in /tmp): make its mount point there.
mkdir -p "$dir" 2>/dev/null
if ! mount -t 9p -o trans=virtio,version=9p2000.L,cache=mmap,msize=262144 share "$dir"; then
  echo "vm_init: cannot mount the shared directory at $dir" >/dev/console
  off
fi
cut -d' ' -f1 /proc/uptime >"$ctl/boot_s"
HOME=/root bash "$ctl/command.sh" >>"$ctl/output" 2>&1
echo $? >"$ctl/status"
off

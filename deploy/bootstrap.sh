#!/usr/bin/env bash
# Installs every Debian package TbT needs. Idempotent: a second run installs nothing
# and takes seconds. Run as root on Debian bookworm.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
  libeigen3-dev
  libbullet-dev libbullet-extras-dev
  liburdfdom-dev liburdfdom-headers-dev
  libsqlite3-dev sqlite3
  libgtest-dev libgmock-dev libbenchmark-dev
  cyclonedds-dev cyclonedds-tools
  libtinyxml2-dev nlohmann-json3-dev libcpp-httplib-dev libwebsocketpp-dev
  clang-16 libc++-16-dev libc++abi-16-dev libclang-rt-16-dev
  iproute2 procps curl stress-ng python3 python3-websockets
  gdb  # a test's process that ignores SIGTERM has its threads' backtraces printed
  chromium
  libzstd-dev liblz4-dev
  openssl libssl-dev
  # SocketCAN on a real kernel, for the tests in tests/vm: Debian's kernel under qemu (no KVM
  # needed), a static busybox and cpio for its initramfs, can-utils on its virtual buses.
  qemu-system-x86 linux-image-amd64 busybox-static cpio can-utils
)
# Node.js and npm for the page's packages and its browser test: Debian's, unless a newer one is
# already installed (e.g. from NodeSource), which is kept.
command -v npm >/dev/null 2>&1 || packages+=(nodejs npm)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "bootstrap: installing ${missing[*]}"
  if [ "$(id -u)" -ne 0 ]; then
    echo "bootstrap: packages are missing and this is not root; run as root: $0" >&2
    exit 1
  fi
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "bootstrap: all Debian packages present"
fi

bash "$(dirname "${BASH_SOURCE[0]}")/web_setup.sh"

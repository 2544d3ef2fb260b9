#!/usr/bin/env bash
# Installs what is missing (bootstrap.sh) and builds TbT into $TBT_BUILD_DIR (default: build/).
# Idempotent and incremental: a second run rebuilds only what changed.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${TBT_BUILD_DIR:-$root/build}
bash "$root/deploy/bootstrap.sh"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE="${TBT_BUILD_TYPE:-Release}" >/dev/null
cmake --build "$build" -j "${TBT_JOBS:-$(nproc)}"

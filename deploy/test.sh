#!/usr/bin/env bash
# The test command: install, build, run every test (unit, process-level, interop) in parallel.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${TBT_BUILD_DIR:-$root/build}
bash "$root/deploy/build.sh"
cd "$build"
# No retries: a test that fails now and then is a bug to find, not to hide.
ctest -j "${TBT_TEST_JOBS:-2}" --output-on-failure --timeout 600 "$@"

#!/usr/bin/env bash
# The test command: install, build, run every test (unit, process-level, interop) in parallel.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${TBT_BUILD_DIR:-$root/build}
bash "$root/deploy/build.sh"
cd "$build"
# One retry for a failed test: tbt_interpreter_process_test failed once in ~8 full parallel runs
# (not reproduced since; see README, known limits). A retry that passes still prints the failure.
ctest -j "${TBT_TEST_JOBS:-2}" --output-on-failure --timeout 600 --repeat until-pass:2 "$@"

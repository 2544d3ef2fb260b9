#!/usr/bin/env bash
# The main job: the whole stack on the simulator, on this machine. Installs and builds first.
# The stack (deploy/launch.sh all): tbt-sim in real time, tbt-interpreter, tbt-editor with its
# page, tbt-recorder and tbt-monitor's live console summary of the bus. Ctrl-C stops everything.
#   TBT_DOMAIN_ID   DDS domain (default 0)     TBT_ROBOT  robot description dir
#   TBT_DDS_PROFILES  Fast DDS profiles file (default deploy/dds/profiles.xml: loopback only)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${TBT_BUILD_DIR:-$root/build}
bash "$root/deploy/build.sh"
exec bash "$root/deploy/launch.sh" all "$@"

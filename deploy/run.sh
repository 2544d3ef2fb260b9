#!/usr/bin/env bash
# The main job: the whole stack on the simulator, on this machine. Installs and builds first.
# Today the stack is tbt-sim in real time plus tbt-monitor's live console summary of the bus;
# later services join here. Ctrl-C stops everything cleanly.
#   TBT_DOMAIN_ID   DDS domain (default 0)     TBT_ROBOT  robot description dir
#   TBT_DDS_PROFILES  Fast DDS profiles file (default deploy/dds/profiles.xml: loopback only)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${TBT_BUILD_DIR:-$root/build}
bash "$root/deploy/build.sh"
exec bash "$root/deploy/launch.sh" all "$@"

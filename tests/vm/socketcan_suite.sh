#!/usr/bin/env bash
# Runs inside the VM (run_in_vm.sh): brings up the two virtual CAN buses, then one suite of tests
# on them. A test that skips fails the suite: here every prerequisite is there.
#
#   socketcan_suite.sh SUITE BUILD_DIR
#
#   transport       the SocketCAN transport's unit tests
#   bridge-classic  tbt-sim --board socketcan://vcan0 -> tbt-bridge -> tbt-interpreter, classic
#   bridge-fd       the same on vcan1 in CAN FD mode (1 kHz state)
#   bus             candump and the protocol document's checker, bad traffic from cangen and
#                   cansend, the bus load measured on the kernel's counters
#
# vcan0 is a classic bus (MTU 16), vcan1 a CAN FD bus (MTU 72).
set -uo pipefail
suite=${1:?suite}
build=${2:?build directory}

for m in vcan can_raw; do
  if ! modprobe "$m" 2>/dev/null; then
    echo "SKIPPED: this kernel ($(uname -r)) has no module $m"
    exit 77
  fi
done
ip link add dev vcan0 type vcan && ip link set vcan0 mtu 16 up || exit 1
ip link add dev vcan1 type vcan && ip link set vcan1 mtu 72 up || exit 1
export TBT_TEST_SOCKETCAN=vcan0 TBT_TEST_SOCKETCAN_FD=vcan1
# Bounds on waits (not the assertions) four times longer: the CPU is emulated.
export TBT_TEST_TIME_SCALE=4

failed=0
# Runs a gtest binary; fails when it fails, runs nothing, or skips anything.
run() {
  local log=${TBT_TEST_OUTPUT:-/tmp}/suite_$suite.$$.log rc
  echo "== $*"
  "$@" 2>&1 | tee "$log"
  rc=${PIPESTATUS[0]}
  if [ "$rc" -ne 0 ]; then
    failed=1
  elif grep -q '^\[  SKIPPED \]' "$log"; then
    echo "FAILED: a test skipped inside the VM, where SocketCAN is there: $*"
    failed=1
  elif ! grep -q '^\[  PASSED  \] [1-9]' "$log"; then
    echo "FAILED: no test ran: $*"
    failed=1
  fi
  rm -f "$log"
}

# What the UDP bridge tests assert, now on a kernel bus: topics and names, commands move the
# robot, hold then torque off, board lost and back, the latched emergency stop; then the chain to
# the interpreter.
bridge_tests='BridgeProcess.PublishesTheSimulatorsTopicsWithTheDescriptionsNames'
bridge_tests+=':BridgeProcess.AJointCommandMovesTheSimulatedJoint'
bridge_tests+=':BridgeTimeouts.CommandsThatStopHoldAndLaterTorqueOff'
bridge_tests+=':BridgeBoardLost.AKilledBoardIsReportedLostAndItsTopicsStop'
bridge_tests+=':BridgeEstop.EmergencyStopLatchesUntilReenabled'

case $suite in
  transport)
    run "$build/hw/can/tbt_can_transport_test" \
      --gtest_filter='SocketCan.*:-SocketCan.AKernelWithoutCanIsNamedAsSuch'
    ;;
  bridge-classic)
    run "$build/tests/bridge/tbt_bridge_process_test" --gtest_filter="$bridge_tests"
    run "$build/tests/bridge/tbt_bridge_chain_test" --gtest_filter='BridgeChain.*'
    ;;
  bridge-fd)
    export TBT_TEST_CAN_MODE=fd
    run "$build/tests/bridge/tbt_bridge_process_test" \
      --gtest_filter="$bridge_tests:BridgeFdRealTime.StreamsAt1kHzInFdFramesAndFollowsCommands"
    run "$build/tests/bridge/tbt_bridge_chain_test" --gtest_filter='BridgeChain.*'
    ;;
  bus)
    run "$build/tests/vm/tbt_socketcan_bus_test"
    ;;
  *)
    echo "socketcan_suite.sh: unknown suite '$suite'" >&2
    exit 2
    ;;
esac
for i in vcan0 vcan1; do ip -s link show "$i"; done
exit $failed
